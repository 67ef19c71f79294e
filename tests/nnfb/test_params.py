"""Hyper-parameters in the scikit-learn manner (nnfb.params): read back from __init__, typed, one key."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nnfb.errors import InputError
from nnfb.params import HasParams, check_param


@dataclass(kw_only=True, eq=False)
class _Thing(HasParams):
    rate: float = 0.5
    steps: int = 3
    mode: str = "fast"
    depth: int | None = None


class _Handwritten(HasParams):
    def __init__(self, size: int = 2, *args, **kwargs) -> None:
        self.size = size


def test_params_are_read_back_from_the_constructor():
    thing = _Thing(rate=0.1, depth=4)
    assert _Thing.param_names() == ("rate", "steps", "mode", "depth")
    assert thing.get_params() == {"rate": 0.1, "steps": 3, "mode": "fast", "depth": 4}
    assert _Handwritten().get_params() == {"size": 2}  # *args and **kwargs are not parameters
    assert repr(_Handwritten(size=5)) == "_Handwritten(size=5)"


def test_set_params_sets_and_returns_self_and_refuses_unknown_names():
    thing = _Thing()
    assert thing.set_params(steps=7) is thing and thing.steps == 7
    with pytest.raises(InputError, match=r"_Thing has no parameter 'stpes'; its parameters are 'rate'"):
        thing.set_params(stpes=1)


def test_scikit_learn_can_clone_them():
    from sklearn.base import clone

    thing = _Thing(rate=0.25, mode="slow")
    copy = clone(thing)
    assert copy is not thing and copy.get_params() == thing.get_params()


def test_params_are_typed_and_read_only():
    thing = _Thing(rate=1, steps=np.int64(4), depth=None)
    assert thing.params == {"rate": 1.0, "steps": 4, "mode": "fast", "depth": None}
    assert type(thing.params["rate"]) is float and type(thing.params["steps"]) is int
    with pytest.raises(TypeError):
        thing.params["rate"] = 2.0  # type: ignore[index]


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"steps": 2.5}, r"_Thing: parameter 'steps' must be int, got 2\.5\."),
        ({"rate": "0.5"}, r"parameter 'rate' must be float, got '0\.5'\."),
        ({"rate": True}, r"parameter 'rate' must be float, got True\."),
        ({"depth": "deep"}, r"parameter 'depth' must be int or None, got 'deep'\."),
        ({"mode": None}, r"parameter 'mode' must be str, got None\."),
    ],
)
def test_a_value_of_the_wrong_type_is_an_input_error(params, message):
    thing = _Thing(**params)  # the constructor stores what it is given, unchecked
    with pytest.raises(InputError, match=message):
        thing.validate_params()


@settings(max_examples=50, deadline=None, derandomize=True)
@given(rate=st.floats(0, 10), steps=st.integers(0, 100))
def test_equal_settings_have_one_key_and_different_settings_another(rate, steps):
    a, b = _Thing(rate=rate, steps=steps), _Thing(rate=np.float64(rate), steps=np.int32(steps))
    assert a.params_key == b.params_key
    assert _Thing(rate=rate, steps=steps + 1).params_key != a.params_key
    assert a.params_key.startswith('{"name":"_Thing","params":{')


def test_check_param_names_the_parameter_the_requirement_and_the_value():
    check_param(True, "eps", "in (0, 1)", 0.5)
    with pytest.raises(InputError, match=r"^eps must be in \(0, 1\), got 1\.5\.$"):
        check_param(False, "eps", "in (0, 1)", np.float64(1.5))
