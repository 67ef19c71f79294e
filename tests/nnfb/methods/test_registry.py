"""The methods' shared interface (nnfb.methods, nnfb.methods.base): registry, parameters, cache keys."""

from __future__ import annotations

import numpy as np
import pytest

from nnfb.constraints import Constraints, FeedbackProblem
from nnfb.errors import InputError
from nnfb.methods import METHODS, get_method
from nnfb.methods.base import search_each


@pytest.mark.parametrize("name", sorted(METHODS))
def test_every_method_reads_its_parameters_back_and_has_one_cache_key(name):
    method = get_method(name)
    cls = METHODS[name]
    assert method.short_name and method.label and method.model_kind in ("nn", "forest")
    assert cls(**method.get_params()).params_key == method.params_key
    assert method.params_key.startswith(f'{{"name":"{name}",')
    assert dict(method.params) == method.get_params()  # the defaults already have their declared types
    method.validate_params()


def test_only_the_papers_nnfb_is_labelled_the_papers_method():
    """The report lists its methods by label: 'NNFB (neural network, the paper's method)' beside 'NNFB as
    published … (for the paper's tables)' said twice that each was the paper's method, and the first is not: its
    targets are chosen where experts are (README, "How the target is chosen"; the dashboard calls it "NNFB:
    neural network, a value experts use")."""
    assert "paper" not in METHODS["nnfb"].label, METHODS["nnfb"].label
    assert "experts" in METHODS["nnfb"].label, METHODS["nnfb"].label
    assert "published" in METHODS["nnfb-paper"].label
    assert len({m.label for m in METHODS.values()}) == len(METHODS)


def test_equal_settings_share_a_key_across_number_types():
    assert get_method("nnfb", lam=0).params_key == get_method("nnfb", lam=0.0).params_key
    assert get_method("nnfb", lam=np.float64(0.1)).params_key == get_method("nnfb", lam=0.1).params_key
    assert get_method("nnfb", lam=0.1).params_key != get_method("nnfb", lam=0.2).params_key
    assert get_method("ri").params_key != get_method("sv").params_key


def test_parameters_are_keyword_only_and_unknown_ones_are_an_input_error():
    with pytest.raises(TypeError):
        METHODS["nnfb"](0.1)
    with pytest.raises(InputError, match="Method 'nnfb': .*unexpected keyword argument 'lamda'"):
        get_method("nnfb", lamda=0.1)


@pytest.mark.parametrize(
    ("name", "params", "message"),
    [
        ("nnfb", {"max_iter": 0}, "max_iter must be at least 1, got 0"),
        ("nnfb", {"n_checkpoints": 0}, "n_checkpoints must be at least 1, got 0"),
        ("nnfb", {"selection": "best"}, "selection must be 'advice' or 'paper', got 'best'"),
        ("nnfb", {"max_iter": 2.5}, "parameter 'max_iter' must be int"),
        ("exhaustive", {"grid_size": 1}, "grid_size must be at least 2, got 1"),
        ("ilp", {"time_limit": float("nan")}, "time_limit must be a positive number of seconds"),
    ],
)
def test_bad_parameters_are_refused_with_one_wording(name, params, message):
    with pytest.raises(InputError, match=message):
        get_method(name, **params).validate_params()


def test_search_each_times_every_stroke_and_keeps_the_strokes_order():
    m = 3
    problem = FeedbackProblem(
        np.arange(12.0).reshape(4, m) / 12, Constraints(np.zeros(m), np.ones(m), np.ones(m, bool), 1, ("a", "b", "c"))
    )
    seen = []

    def target(i, x, lower, upper):
        seen.append(i)
        out = x.copy()
        out[0] = upper[0]
        return out

    output = search_each(problem, target)
    assert seen == [0, 1, 2, 3] and output.optimal is None
    assert output.seconds.shape == (4,) and (output.seconds >= 0).all()
    np.testing.assert_array_equal(output.X_f[:, 0], 1.0)
    np.testing.assert_array_equal(output.X_f[:, 1:], problem.X[:, 1:])


def test_the_methods_import_neither_torch_nor_scikit_learn():
    import subprocess
    import sys

    code = "import sys, nnfb.methods; print(','.join(m for m in ('torch', 'sklearn') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == ""
