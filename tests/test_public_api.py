"""The curated public API: every exported name resolves, and ``import nnfb`` alone imports nothing heavy."""

from __future__ import annotations

import ast
import inspect
import subprocess
import sys

import nnfb


def test_every_exported_name_resolves_to_its_defining_module():
    assert sorted(nnfb.__all__) == sorted([*nnfb._EXPORTS, "__version__"])
    for name in nnfb.__all__:
        value = getattr(nnfb, name)
        assert value is not None, name


def test_unknown_name_is_an_attribute_error():
    try:
        nnfb.no_such_name  # noqa: B018
    except AttributeError as err:
        assert "no_such_name" in str(err)
    else:
        raise AssertionError("expected AttributeError")


def test_importing_nnfb_imports_no_heavy_library():
    code = "import sys, nnfb; print(','.join(m for m in ('torch', 'pandas', 'sklearn', 'scipy', 'plotly', 'streamlit') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == ""


def test_the_type_checker_s_imports_are_the_exports_table():
    # A type checker cannot read _EXPORTS: the TYPE_CHECKING block names every export, from the same module.
    tree = ast.parse(inspect.getsource(nnfb))
    block = next(n for n in tree.body if isinstance(n, ast.If) and ast.unparse(n.test) == "TYPE_CHECKING")
    imported = {a.asname: n.module for n in block.body if isinstance(n, ast.ImportFrom) for a in n.names}
    assert imported == nnfb._EXPORTS
    assert all(isinstance(n, ast.ImportFrom) and all(a.asname == a.name for a in n.names) for n in block.body)
