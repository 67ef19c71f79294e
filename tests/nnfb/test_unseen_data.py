"""The library on stroke tables unlike the sample (``tests/nnfb/unseen_tables.py``): other metrics, units, label
spellings, integer metrics, extra text columns, few participants, a metric every expert records alike."""

from __future__ import annotations

import re

import numpy as np
import pytest

from nnfb import FeedbackSettings, generate_feedback, load_strokes
from nnfb.bundle import train_bundle
from nnfb.errors import InputError
from tests.nnfb import unseen_tables


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("unseen")


def test_text_columns_of_a_table_without_schema_are_ignored_not_refused(folder):
    """An id such as 'trial_id' or a notes column holds no number: without a schema it is not a feature (the
    design: features are the numeric columns that are not ids), so the table loads with a warning naming them."""
    table = unseen_tables.wide()
    path = folder / "notes.csv"
    table.frame.to_csv(path, index=False)  # no schema next to it
    loaded = load_strokes(path, require_labels=True)
    assert "trial_id" not in loaded.feature_names and "notes" not in loaded.feature_names
    assert set(loaded.feature_names) == set(table.features)
    assert any("trial_id" in w and "notes" in w and "not features" in w for w in loaded.warnings)
    np.testing.assert_array_equal(loaded.frame["tremor_um"].to_numpy(), table.frame["tremor_um"].to_numpy())


def test_a_numeric_column_with_some_text_is_still_refused(folder):
    frame = unseen_tables.three().frame.astype({"grip_kpa": object})
    frame.loc[5, "grip_kpa"] = "strong"
    path = folder / "typo.csv"
    frame.to_csv(path, index=False)
    with pytest.raises(InputError, match=r"column 'grip_kpa' has text 'strong' on line 7"):
        load_strokes(path)


def test_a_table_of_text_columns_only_says_it_has_no_numbers(folder):
    path = folder / "words.csv"
    path.write_text("participant,notes,comment\nP1,steady,ok\nP2,fast,\n", encoding="utf-8")
    with pytest.raises(InputError, match=r"no numeric feature columns: 'notes' and 'comment' hold text"):
        load_strokes(path)


@pytest.fixture(scope="module")
def wide_bundle():
    table = validate(unseen_tables.wide())
    return table, train_bundle(table, kinds=("nn",), random_state=0)


@pytest.fixture(scope="module")
def constant_bundle():
    table = validate(unseen_tables.constant_expert())
    return table, train_bundle(table, kinds=("nn", "forest"), random_state=0)


def validate(unseen: unseen_tables.UnseenTable):
    from nnfb.data import validate_frame
    from nnfb.schema import Schema

    schema = Schema.from_dict(unseen.schema) if unseen.schema else None
    frame = unseen.frame.drop(columns=[c for c in ("trial_id", "notes") if c in unseen.frame])
    return validate_frame(frame.astype(str), name=f"{unseen.name}.csv", schema=schema, require_labels=True)


def novice_session(table):
    return table.subset(np.flatnonzero(table.labels == 0)[:150])


WORDS = re.compile(r"(?:from|to) (-?\d+(?:\.\d+)?)")


def test_a_whole_number_metric_is_advised_and_written_in_whole_numbers(wide_bundle):
    """``n_corrections`` (a count) is recorded in whole numbers: its advice targets are whole numbers inside the
    experts' range, and every sentence writes it without decimals ('decrease n corrections from 10 to 1', never
    'to 1.1' or 'from 10.0'); the frozen ``magnification`` too."""
    table, bundle = wide_bundle
    assert {"n_corrections", "magnification"} <= bundle.integer_features
    assert "smoothness" not in bundle.integer_features
    run = generate_feedback(bundle, novice_session(table), methods="nnfb", settings=FeedbackSettings.create(2))
    seen = 0
    for result in run.results:
        record = result.to_dict()
        for change in (*record["changes"], *(c for a in record["alternatives"] for c in a["changes"])):
            if change["feature"] == "n_corrections":
                seen += 1
                assert float(change["to"]) == round(float(change["to"])), change
        for text in _sentences(result):
            for fragment in re.findall(r"n corrections (?:from \S+ )?to [^ ;)]+", text):
                assert not re.search(r"\d\.\d", fragment), text
            for fragment in re.findall(r"magnification \(([^;]+); experts' median ([^)]+)\)", text):
                assert not any("." in part for part in fragment), text
    assert seen, "no advice on n_corrections: the test data no longer exercises whole numbers"


def _sentences(result):
    record = result.to_dict()
    return [record["message"], *(a["message"] for a in record["alternatives"])]


def test_a_metric_every_expert_records_alike_is_advice_not_frozen(constant_bundle):
    """Every expert sets ``clamp_setting`` to 3 (novices vary): the advice range is that one value, and setting it
    is the advice for many strokes. It was treated as frozen — the sentence then said 'What holds it back most is
    clamp setting (1.00; experts' median 3.00), which the suggestions may not change' though nobody froze it."""
    table, bundle = constant_bundle
    session = novice_session(table)
    run = generate_feedback(bundle, session, methods="all", settings=FeedbackSettings.create(1))
    records = [r.to_dict() for r in run.results]
    clamp = [r for r in records if any(c["feature"] == "clamp_setting" for c in r["changes"])]
    assert {r["method"] for r in clamp} >= {"nnfb"}
    for record in clamp:
        (change,) = [c for c in record["changes"] if c["feature"] == "clamp_setting"]
        assert change["to"] == 3, (record["method"], change)
    nnfb = [r["message"] for r in clamp if r["method"] == "nnfb"]
    assert any(m.startswith(("Increase clamp setting from 1 to 3", "Decrease clamp setting from 5 to 3")) for m in nnfb)
    assert all("(experts: 3)" in m for m in nnfb)
    assert not any("clamp setting" in r["message"] and "may not change" in r["message"] for r in records)
    # Frozen by the educator, it is named as such again.
    frozen = generate_feedback(
        bundle, session, methods="nnfb", settings=FeedbackSettings.create(1, frozen=["clamp_setting"])
    )
    assert not any(c["feature"] == "clamp_setting" for r in frozen.results for c in r.to_dict()["changes"])


def test_ranges_with_negative_ends_do_not_read_as_a_minus_dash():
    from nnfb.wording import Rounding

    assert Rounding(1, "mm").span(-3.3, 1.5) == "-3.3 to 1.5 mm"
    assert Rounding(1, "mm").span(-4.0, -1.2) == "-4.0 to -1.2 mm"
    assert Rounding(2, "N").span(0.21, 0.6) == "0.21–0.60 N"
    assert Rounding(0, "").span(3, 3) == "3"


@pytest.mark.parametrize(
    ("name", "unit", "label"),
    [
        ("grip_kpa", "kPa", "grip"),  # was "grip kpa": 'Increase grip kpa from 35 kPa to 67 kPa'
        ("grip_KPA", "kPa", "grip"),
        ("tremor_um", "µm", "tremor"),
        ("reaction_ms", "ms", "reaction"),
        ("magnification", "×", "magnification"),
        ("kpa", "kPa", "kpa"),  # a name is never all unit
    ],
)
def test_a_unit_suffix_is_not_repeated_in_the_label(name, unit, label):
    from nnfb.schema import FeatureSpec, Schema

    assert FeatureSpec(name, unit=unit).label == label
    if name == "grip_kpa":  # without a schema, the suffix is read as the unit
        assert Schema.infer([name]).features[0].title == "grip (kPa)"


@pytest.mark.parametrize(
    ("bounds", "frozen", "feature", "says"),
    [
        ({"magnification": (6.0, 16.0)}, (), "magnification", 'not changeable ("mutable": false)'),
        ({"smoothness": (0.7, 0.9)}, ("smoothness",), "smoothness", "it is frozen"),
        ({"n_corrections": (2.2, 2.8)}, (), "n_corrections", "holds none"),
    ],
)
def test_a_bound_that_cannot_apply_says_so(wide_bundle, bounds, frozen, feature, says):
    """A bound was silently accepted where no suggestion may use it: on a metric the schema marks not changeable,
    on a frozen one, or a whole-number metric's range with no whole number in it."""
    table, bundle = wide_bundle
    settings = FeedbackSettings.create(1, bounds=bounds, frozen=frozen)
    run = generate_feedback(bundle, novice_session(table), methods="nnfb", settings=settings)
    assert any(feature in w and says in w and "no suggestion changes it" in w for w in run.warnings), run.warnings
    assert not any(c["feature"] == feature for r in run.results for c in r.to_dict()["changes"])
    plain = generate_feedback(bundle, novice_session(table), methods="nnfb", settings=FeedbackSettings.create(1))
    assert not any("no suggestion changes it" in w for w in plain.warnings)


def test_a_small_value_of_a_heavy_tailed_metric_is_not_written_as_zero():
    """Experts' contact force spans 0.07–1.4 N (lognormal), so values are written to tenths; a target of 0.03 N was
    written 'decrease contact force to 0.0 N'. Float noise around a true 0 still reads 0."""
    from nnfb.wording import Rounding

    tenths = Rounding(1, "N")
    assert tenths.quantity(0.03) == "0.03 N"
    assert tenths.quantity(-0.04) == "-0.04 N"
    assert tenths.quantity(1e-12) == "0.0 N" and tenths.quantity(-1e-12) == "0.0 N"
    assert tenths.quantity(0.26) == "0.3 N"


def test_a_one_value_experts_range_is_visible_in_the_metric_panels(constant_bundle):
    """Every expert's clamp setting is 3: the shaded band of 3–3 had no area, so the panel showed no range."""
    from nnfb.plots.session import feature_ranges

    table, bundle = constant_bundle
    ranges = bundle.constraints(FeedbackSettings.create(1)).ranges
    fig = feature_ranges(
        novice_session(table).X, table.X, table.labels, bundle.schema, band=(ranges.lower, ranges.upper)
    )
    bands = [t for t in fig.data if t.type == "scatter" and t.fill == "toself"]
    flat = [t for t in bands if max(t.y) == min(t.y)]
    assert len(flat) == 1 and flat[0].y[0] == 3
    assert flat[0].line.width and flat[0].line.width > 0
    assert all(not t.line.width for t in bands if max(t.y) > min(t.y))


def test_a_kept_model_is_not_reused_for_the_same_strokes_under_another_schema(tmp_path):
    """The same strokes, first without a schema, then with one that marks magnification not changeable: the
    model kept on disk for the first was loaded for the second (its cache key held the strokes only), so the
    suggestions still changed magnification and the units were the column names' guesses."""
    from nnfb import load_or_train

    unseen = unseen_tables.wide(n=400)
    path = tmp_path / "wide.csv"
    unseen.frame.to_csv(path, index=False)
    plain = load_strokes(path, require_labels=True)
    first = load_or_train(plain, tmp_path / "cache", random_state=0)
    assert first.schema["magnification"].mutable
    unseen_tables.write(unseen, tmp_path)  # the same CSV, now with wide.schema.json next to it
    described = load_strokes(path, require_labels=True)
    assert described.fingerprint == plain.fingerprint  # the same strokes
    second = load_or_train(described, tmp_path / "cache", random_state=0)
    assert not second.schema["magnification"].mutable
    assert second.schema["magnification"].unit == "×"


def test_a_converted_format1_bundle_knows_its_whole_number_metrics(tmp_path):
    """``convert-model`` recomputes what a bundle derives from its training table: the whole-number metrics too,
    so advice from a converted bundle is the same as from a freshly trained one."""
    from nnfb.bundle.format1 import convert, read_format1
    from tests.nnfb.bad_inputs import write_format1

    table = validate(unseen_tables.wide(n=600))
    params = {"nn": {"hidden_size": 12, "max_epochs": 6}}
    bundle = train_bundle(table, kinds=("nn",), params=params, random_state=0)
    v1 = write_format1(bundle.save(tmp_path / "v2"), tmp_path / "v1")
    converted = convert(read_format1(v1), table)
    assert converted.integer_features == bundle.integer_features and "n_corrections" in bundle.integer_features
    np.testing.assert_array_equal(converted.expert_quantiles, bundle.expert_quantiles)


@pytest.fixture(scope="module")
def wide_both_bundle():
    table = validate(unseen_tables.wide())
    return table, train_bundle(table, kinds=("nn", "forest"), random_state=0)


def test_every_method_says_the_whole_number_it_recorded(wide_both_bundle):
    """The baselines and the paper's NNFB searched counts continuously and only their sentence rounded the target
    ('decrease n corrections to 1' while the record said 1.37, rated at 1.37). Now every method's recorded target of
    ``n_corrections`` is a whole number, and the sentence says that very number."""
    table, bundle = wide_both_bundle
    methods = ("nnfb", "nnfb-paper", "exhaustive", "rr", "ri", "sv", "ilp")
    run = generate_feedback(bundle, novice_session(table), methods=methods, settings=FeedbackSettings.create(2))
    said: dict[str, int] = {}
    for result in run.results:
        for change in result.changes:
            if change.feature != "n_corrections":
                continue
            assert change.to_value == round(change.to_value), (result.method, change)
            words = re.findall(r"n corrections (?:from -?\d+ )?to (-?\d+(?:\.\d+)?)", result.message)
            assert words and all(float(w) == change.to_value for w in words), (result.method, result.message)
            said[result.method] = said.get(result.method, 0) + 1
    assert {"nnfb", "nnfb-paper", "rr", "ri", "ilp", "exhaustive"} <= set(said), said
