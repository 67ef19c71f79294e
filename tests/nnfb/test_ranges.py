"""Advice ranges: the experts' quantiles unless the educator or the schema says otherwise, always valid."""

from __future__ import annotations

import numpy as np
import pytest

from nnfb.errors import InputError
from nnfb.ranges import check_expert_quantile, expert_quantile_table, quantile_from_table, resolve_ranges
from nnfb.schema import Schema

RNG = np.random.default_rng(0)
EXPERTS = np.column_stack([RNG.normal(10, 2, 500), RNG.uniform(0, 1, 500)])
TABLE = expert_quantile_table(EXPERTS)


def test_default_is_the_experts_5th_to_95th_percentile_without_a_schema():
    schema = Schema.infer(["a", "b"])
    ranges = resolve_ranges(schema, np.array([0.0, 0.0]), np.array([30.0, 1.0]), TABLE)
    assert ranges.lower == pytest.approx(np.quantile(EXPERTS, 0.05, axis=0), rel=1e-3)
    assert ranges.upper == pytest.approx(np.quantile(EXPERTS, 0.95, axis=0), rel=1e-3)
    assert set(ranges.source_lower) == {"experts"}
    assert ranges.valid_upper.tolist() == [30.0, 1.0]  # the data's range where the schema gives none


def test_experts_range_is_kept_inside_the_valid_range_of_a_schema():
    schema = Schema.from_dict({"version": 2, "features": {"a": {"lower": 11, "upper": 12}, "b": {}}})
    ranges = resolve_ranges(schema, np.array([0.0, 0.0]), np.array([30.0, 1.0]), TABLE)
    assert ranges.lower[0] == 11 and ranges.upper[0] == 12


def test_educator_bounds_then_schema_advice_then_the_policy():
    schema = Schema.from_dict({"version": 2, "features": {"a": {"advice_lower": 8}, "b": {}}})
    ranges = resolve_ranges(schema, np.array([0.0, 0.0]), np.array([30.0, 1.0]), TABLE, bounds={"b": (0.2, None)})
    assert ranges.lower[0] == 8 and ranges.source_lower[0] == "schema"
    assert ranges.lower[1] == 0.2 and ranges.source_lower[1] == "educator"
    assert ranges.source_upper[1] == "experts"
    record = ranges.to_dict()["features"]["b"]
    assert record["applied"][0] == 0.2 and record["source"] == "educator/experts"


def test_data_policy_is_the_papers_valid_range():
    schema = Schema.infer(["a", "b"])
    ranges = resolve_ranges(schema, np.array([0.0, 0.0]), np.array([30.0, 1.0]), TABLE, policy="data")
    assert ranges.lower.tolist() == [0.0, 0.0] and ranges.upper.tolist() == [30.0, 1.0]


@pytest.mark.parametrize("q", [0.0, 0.01, 0.25, 0.49])
def test_any_quantile_is_read_off_the_table(q):
    assert quantile_from_table(TABLE, q) == pytest.approx(np.quantile(EXPERTS, q, axis=0), rel=1e-6)


@pytest.mark.parametrize("q", [0.05, 0.06, 0.1, 0.25, 0.3, 0.35, 0.5])
def test_a_quantile_on_a_level_of_the_table_is_that_level_exactly(q):
    # 1 − 0.05 against linspace's 0.9500000000000001 interpolated a hair below level 95: a whole-number metric's
    # experts' range read 0–3.999999999999989 instead of 0–4.
    levels = np.linspace(0.0, 1.0, 101)
    table = np.repeat(np.arange(101.0)[:, None], 2, axis=1)
    table[:, 1] = np.round(levels * 4)  # a count: whole numbers at every level
    for level in (q, 1.0 - q):
        row = int(round(level * 100))
        assert np.array_equal(quantile_from_table(table, level), table[row])


@pytest.mark.parametrize(
    "bounds, match",
    [
        ({"a": (-5.0, None)}, "outside what the simulator can produce"),
        ({"a": (20.0, 10.0)}, "above its upper bound"),
        ({"zz": (1.0, 2.0)}, "Unknown feature 'zz'"),
        ({"a": (float("nan"), None)}, "finite number"),
    ],
)
def test_bad_bounds_are_refused(bounds, match):
    with pytest.raises(InputError, match=match):
        resolve_ranges(Schema.infer(["a", "b"]), np.array([0.0, 0.0]), np.array([30.0, 1.0]), TABLE, bounds=bounds)


@pytest.mark.parametrize("q", [-0.1, 0.5, 2, "x", float("nan")])
def test_bad_quantiles_are_refused(q):
    with pytest.raises(InputError, match=r"\[0, 0.5\)"):
        check_expert_quantile(q)


def test_experts_policy_needs_expert_strokes():
    with pytest.raises(InputError, match="records no expert strokes"):
        resolve_ranges(Schema.infer(["a"]), np.array([0.0]), np.array([1.0]), None)
