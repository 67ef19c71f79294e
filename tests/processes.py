"""Python in a fresh process: for what only a new interpreter shows, such as which modules an import pulls in or
which configuration file Streamlit reads."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path


def fresh_python(code: str, cwd: Path | None = None) -> str:
    """What ``python -c CODE`` prints (stripped), run in a new interpreter in ``cwd`` (default: this one's);
    ``CODE`` may be indented as a whole. A failing program fails the test with its standard error."""
    done = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], cwd=cwd, capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()
