"""The schema: valid vs advice ranges, relations, units read off column names, version 1 still read."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from nnfb.errors import InputError
from nnfb.schema import Schema, unit_from_name


@pytest.mark.parametrize(
    ("name", "label", "unit"),
    [
        ("duration_s", "duration", "s"),
        ("acceleration_mm_s2", "acceleration", "mm/s²"),
        ("drill_speed_mm_s", "drill speed", "mm/s"),
        ("drill_force_N", "drill force", "N"),
        ("drill_speed", "drill speed", ""),
        ("stroke_length", "stroke length", ""),
        ("angle_deg", "angle", "°"),
        ("irrigation_flow_ml_min", "irrigation flow", "ml/min"),  # was "irrigation flow ml" in min
        ("dose_ul", "dose", "µl"),
        ("s", "s", ""),  # a name is never all unit
        # A speed written with "per" read as a time: "speed mm per (s)"; "sec" was not read as seconds.
        ("speed_mm_per_s", "speed", "mm/s"),
        ("irrigation_flow_ml_per_min", "irrigation flow", "ml/min"),
        ("duration_sec", "duration", "s"),
        # A lone lower-case "n" is newtons in a force's name only; elsewhere a count or an index, with no unit.
        ("drill_force_n", "drill force", "N"),
        ("contact_force_N", "contact force", "N"),
        ("tip_load_n", "tip load", "N"),
        ("max_force_peak_n", "max force peak", "N"),
        ("forces_n", "forces", "N"),
        ("grip_tension_n_mm", "grip tension", "N/mm"),
        ("tool_force_mn", "tool force", "mN"),
        ("count_n", "count n", ""),
        ("trial_n", "trial n", ""),
        ("attempts_n", "attempts n", ""),
        ("n_corrections", "n corrections", ""),
        ("drill_n", "drill n", ""),
        # A capital N is the unit's own symbol: newtons in any name.
        ("m02_N", "m02", "N"),
        ("contact_N", "contact", "N"),
        ("count_n_per_min", "count n per", "min"),  # not "count (N/min)"
        # A torque in newton-metres, energies, temperatures (read as "N/m" or as no unit before).
        ("torque_Nm", "torque", "N·m"),
        ("torque_N_m", "torque", "N·m"),
        ("drill_moment_N_m", "drill moment", "N·m"),
        ("spring_stiffness_N_m", "spring stiffness", "N/m"),
        ("tip_offset_nm", "tip offset", "nm"),
        ("energy_J", "energy", "J"),
        ("energy_kj", "energy", "kJ"),
        ("temp_C", "temp", "°C"),
        ("tissue_temp_degC", "tissue temp", "°C"),
        ("trial_c", "trial c", ""),
    ],
)
def test_units_are_read_off_column_names(name, label, unit):
    assert unit_from_name(name) == (label, unit)
    spec = Schema.infer([name]).features[0]
    assert spec.unit == unit
    assert spec.title == (f"{label} ({unit})" if unit else label)


def test_version_1_schema_is_read_and_written_as_version_2(tmp_path):
    data = {"version": 1, "features": {"f": {"unit": "N", "lower": 0, "upper": 2}}}
    schema = Schema.from_dict(data)
    assert schema["f"].lower == 0 and schema["f"].advice_lower is None
    path = tmp_path / "s.json"
    schema.save(path)
    again = json.loads(path.read_text())
    assert again["version"] == 2 and Schema.load(path) == schema


def test_advice_range_and_relation_round_trip():
    data = {
        "version": 2,
        "features": {
            "stroke_length": {"unit": "mm", "lower": 0, "upper": 30},
            "duration": {"unit": "s", "lower": 0.05, "upper": 5, "advice_lower": 0.2, "advice_upper": 0.6},
            "drill_speed": {"unit": "mm/s", "derived": "stroke_length / duration"},
        },
    }
    schema = Schema.from_dict(data)
    assert schema["duration"].advice_lower == 0.2 and schema["drill_speed"].is_derived
    assert Schema.from_dict(schema.to_dict()) == schema


@pytest.mark.parametrize(
    ("features", "match"),
    [
        ({"a": {"lower": 0, "upper": 1, "advice_lower": 2}}, "outside the valid range"),
        ({"a": {"advice_lower": 3, "advice_upper": 1}}, "advice_lower 3.0 is above advice_upper"),
        ({"a": {"derived": "a / b"}, "b": {}}, "cannot be derived from itself"),
        ({"a": {"derived": "b / c"}, "b": {}}, "'c' is not a feature"),
        ({"a": {"derived": "b / c"}, "b": {"derived": "c * 2"}, "c": {}}, "is itself derived"),
        ({"a": {"derived": "b + c"}, "b": {}, "c": {}}, "cannot read"),
        ({"a": {"derived": "b / 0"}, "b": {}}, "positive finite"),
        ({"a": {"derived": ""}, "b": {}}, "must be an expression"),
    ],
)
def test_bad_advice_ranges_and_relations_are_refused_with_the_feature_named(features, match):
    with pytest.raises(InputError, match=match):
        Schema.from_dict({"version": 2, "features": features})


def test_version_1_refuses_version_2_keys():
    with pytest.raises(InputError, match="need schema version 2"):
        Schema.from_dict({"version": 1, "features": {"a": {"advice_lower": 1}}})


def test_restricting_drops_a_relation_whose_inputs_are_gone():
    schema = Schema.from_dict({"version": 2, "features": {"l": {}, "d": {}, "v": {"derived": "l / d"}}})
    assert schema.restricted_to(["l", "v"])["v"].derived is None
    assert schema.restricted_to(["v", "d", "l"])["v"].derived == "l / d"


def test_a_schema_entry_without_a_unit_keeps_the_unit_of_the_column_name():
    """A schema written to freeze one metric ({"jerk_m_s3": {"mutable": false}}) lost the unit the column name
    gives: every page and sentence said "jerk m s3" with no unit, where the same table without a schema says
    "jerk (m/s³)". A unit given in the schema, even "" (no unit), is kept as given."""
    schema = Schema.from_dict(
        {"version": 2, "features": {"jerk_m_s3": {"mutable": False}, "force_N": {"unit": ""}, "tilt_deg": {}}}
    )
    assert [(f.unit, f.title) for f in schema.features] == [
        ("m/s³", "jerk (m/s³)"),
        ("", "force N"),
        ("°", "tilt (°)"),
    ]
    assert Schema.from_dict(schema.to_dict()) == schema  # a bundle's stored schema reads back the same


def test_a_schema_path_that_is_a_folder_or_a_device_is_refused_before_it_is_read(tmp_path):
    """The library's loader (the session library's import and convert-model use it without the CLI's checks)
    refuses a folder and a device such as /dev/zero in one line that says what to give, and never reads them
    whole (/dev/zero never ends)."""
    for path in (tmp_path, Path("/dev/zero")):
        with pytest.raises(InputError, match=r"is not a JSON file of at most 16 MiB .* give the schema's \.json file"):
            Schema.load(path)


def test_a_valid_range_of_one_value_is_refused_naming_the_metric_and_the_fix(tmp_path):
    """lower == upper says the simulator records one value: every other recorded value was then flagged at load
    (2,998 of 3,000 training strokes), and each suggestion was rated with that metric moved to the one value (195
    of 196 confidences of novice13_session1 differed) while nothing said it was changed. Refused at load, as an
    inverted range is; the dashboard's uploader reads the same document (Schema.from_dict)."""
    document = {"version": 2, "features": {"drill_force": {"unit": "N", "lower": 0.5, "upper": 0.5}, "duration": {}}}
    message = (
        r"schema: feature 'drill_force': lower and upper are both 0.5, a valid range of one value .*; give the range "
        r"the simulator can produce \(lower below upper\), or leave lower and upper out and set \"mutable\": false"
    )
    with pytest.raises(InputError, match=message):
        Schema.from_dict(document)
    path = tmp_path / "eq.schema.json"
    path.write_text(json.dumps(document))
    with pytest.raises(InputError, match="feature 'drill_force': lower and upper are both 0.5"):
        Schema.load(path)
    frozen = {"version": 2, "features": {"drill_force": {"lower": 0.5, "upper": 0.5, "mutable": False}}}
    with pytest.raises(InputError, match="lower and upper are both 0.5"):
        Schema.from_dict(frozen)
    # A model's own schema keeps a constant training metric's range of one value (it is frozen at training).
    assert Schema.from_dict(document, stored=True)["drill_force"].lower == 0.5
    # An advice range of one value is still advice (every expert records the metric alike).
    Schema.from_dict({"version": 2, "features": {"a": {"lower": 0, "upper": 9, "advice_lower": 3, "advice_upper": 3}}})
