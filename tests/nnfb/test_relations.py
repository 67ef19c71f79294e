"""Relations: parsed without eval, applied by ratio, equal to the formula where the stroke obeys it."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from nnfb.errors import InputError
from nnfb.relations import Relations, parse_relation
from tests.schemas import speed_relation_schema

SCHEMA = speed_relation_schema()


def test_parse_products_quotients_and_constants():
    r = parse_relation("1000 * stroke_length / duration")
    assert r.inputs == ("stroke_length", "duration") and r.exponents == (1, -1) and r.constant == 1000
    assert r.evaluate([2.0, 4.0]) == pytest.approx(500.0)


@pytest.mark.parametrize("text", ["a +", "a / / b", "__import__('os')", "a ** 2", "a / a", "", "2 * 3"])
def test_anything_but_a_monomial_is_refused(text):
    with pytest.raises(InputError):
        parse_relation(text)


def test_a_change_of_an_input_moves_the_derived_metric_by_its_ratio():
    relations = Relations.from_schema(SCHEMA)
    base = np.array([[6.0, 19.0, 0.3, 0.5]])  # recorded speed 19, not exactly 6 / 0.3 = 20
    candidate = base.copy()
    candidate[0, 2] = 0.4
    out = relations.apply(base, candidate)
    assert out[0, 1] == pytest.approx(19.0 * 0.3 / 0.4)  # the stroke's own value, scaled
    assert out[0, 3] == 0.5 and out[0, 0] == 6.0
    unchanged = relations.apply(base, base)
    assert np.array_equal(unchanged, base)  # nothing moved, nothing recomputed


def test_a_zero_input_falls_back_to_the_formula():
    relations = Relations.from_schema(SCHEMA)
    base = np.array([[0.0, 0.0, 0.3, 0.5]])
    candidate = base.copy()
    candidate[0, 0] = 3.0
    assert relations.apply(base, candidate)[0, 1] == pytest.approx(10.0)


@given(
    length=st.floats(0.1, 50),
    duration=st.floats(0.05, 5),
    new_length=st.floats(0.1, 50),
    new_duration=st.floats(0.05, 5),
)
def test_when_the_stroke_obeys_the_relation_the_consequence_is_the_formula(length, duration, new_length, new_duration):
    relations = Relations.from_schema(SCHEMA)
    base = np.array([[length, length / duration, duration, 1.0]])
    candidate = base.copy()
    candidate[0, 0], candidate[0, 2] = new_length, new_duration
    assert relations.apply(base, candidate)[0, 1] == pytest.approx(new_length / new_duration, rel=1e-9)


def test_dependants_and_derived_mask():
    relations = Relations.from_schema(SCHEMA)
    dep = relations.dependants(4)
    assert dep[0, 1] and dep[2, 1] and not dep[3, 1] and not dep[1].any()
    assert relations.derived_mask(4).tolist() == [False, True, False, False]
