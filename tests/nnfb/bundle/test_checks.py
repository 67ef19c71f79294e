"""nnfb.bundle.checks: strict JSON and the consistency of every metadata value (beyond the BadBundle catalogue)."""

from __future__ import annotations

import copy
import json

import pytest

from nnfb.bundle import MODEL_KINDS
from nnfb.bundle.checks import check_metadata, parse_json
from nnfb.errors import BundleError

KINDS = {name: kind.filename for name, kind in MODEL_KINDS.items()}


@pytest.fixture(scope="module")
def metadata(small_bundle) -> dict:
    return json.loads(small_bundle.content_files()["metadata.json"])


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (b'{"a": ' + b"1" * 19 + b"}", r"it holds an integer of 19 digits"),
        (b'{"a": -' + b"9" * 5000 + b"}", r"it holds an integer of 5,000 digits"),
        (b'{"a": Infinity}', r"it holds Infinity, which is not a number JSON allows"),
        (b'{"a": -1e400}', r"it holds the number -1e400, too large for a float"),
        (b"[" * 40 + b"]" * 40, r"nested more than 32 levels deep"),
        (b"[" * 100_000 + b"]" * 100_000, r"is corrupt \("),
        (b"\xff\xfe{}", r"not UTF-8 text at byte 0"),
        (b'{"a": 1,}', r"not JSON: .* at line 1, column 9"),
    ],
)
def test_json_is_read_strictly_and_fails_in_one_line(text, message):
    with pytest.raises(BundleError, match=message) as info:
        parse_json(text, "metadata.json", "'m'")
    assert "\n" not in str(info.value)


def test_the_recorded_metadata_is_consistent(metadata):
    contents = check_metadata(copy.deepcopy(metadata), "'m'", KINDS)
    assert contents.expert_quantiles.shape == (101, 6) and set(contents.models) == {"nn"}


def _set(meta: dict, path: str, value: object) -> dict:
    meta = copy.deepcopy(meta)
    node = meta
    keys = path.split(".")
    for key in keys[:-1]:
        node = node[int(key)] if isinstance(node, list) else node[key]
    node[int(keys[-1]) if isinstance(node, list) else keys[-1]] = value
    return meta


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        ("schema.features.drill_force.lower", 5.0, r"lower bound 5\.0 is above upper bound"),
        (
            "schema.features.drill_force.upper",
            None,
            r"schema\.features\['drill_force'\]\.upper must be a finite number",
        ),
        (
            "schema.features.drill_force.colour",
            "red",
            r"unknown key\(s\) 'colour'; allowed: 'advice_lower', .* or 'upper'",
        ),
        ("scaler.feature_names.0", "length", r"scaler\.feature_names must be the schema's features"),
        ("scaler.maximum.1", "40", r"scaler\.maximum\[1\] must be a finite number, got '40'"),
        ("training.n_strokes", True, r"training\.n_strokes must be a whole number from 2 to"),
        ("training.n_strokes", 10**13, r"training\.n_strokes must be a whole number from 2 to 1,000,000,000,000"),
        ("training.participants", ["E01", 7], r"training\.participants\[1\] must be text"),
        ("training.random_state", -1, r"training\.random_state must be a whole number from 0"),
        ("training.subset", {"rows": 5, "seed": 0}, r"training\.subset\.rows must be n_strokes \(1200\)"),
        ("training.valid_from_data.2", [True], r"training\.valid_from_data\[2\] must be a pair"),
        ("training.valid_from_data", [[True, True]], r"training\.valid_from_data must be a list of 6 entries"),
        (
            "training.validation.accuracy",
            1.5,
            r"training\.validation\.accuracy must be a finite number at least 0 and "
            r"at most 1, got '1\.5'",
        ),
        ("training.calibration.fitted_on", "none", r"'validation' exactly when there is a validation split"),
        ("training.calibration.temperature", 2.0, r"training\.calibration\.temperature must be the validation's"),
        ("training.model_id", "../../etc", r"training\.model_id must be text of the form"),
        ("training.data_fingerprint", "x", r"training\.data_fingerprint must be text of the form"),
        ("training.seconds", -1.0, r"training\.seconds must be a finite number at least 0"),
        ("expert_quantiles.levels.50", 0.49, r"expert_quantiles\.levels must be 0\.00, 0\.01, …, 1\.00"),
        ("expert_quantiles.values.3", [1.0], r"expert_quantiles\.values\[3\] must be a list of 6 entries"),
        ("advice.policy", "anywhere", r"advice\.policy must be one of 'experts' or 'data'"),
        ("advice.quantile", 0.5, r"advice\.quantile must be in \[0, 0\.5\)"),
        ("advice.plausibility", -0.5, r"advice\.plausibility must be a finite number at least 0"),
        ("advice.plausibility", "0.3", r"advice\.plausibility must be a finite number"),
        (
            "advice.plausibility_trials.strokes",
            0,
            r"advice\.plausibility_trials\.strokes must be a whole number from 1",
        ),
        (
            "advice.plausibility_trials.on_edge.0",
            [0.1, 1.5],
            r"advice\.plausibility_trials\.on_edge\[0\] must be \[β ≥ 0",
        ),
        (
            "advice.plausibility_trials.on_edge.0",
            [0.1],
            r"advice\.plausibility_trials\.on_edge\[0\] must be \[β ≥ 0, a share in \[0, 1\]\], got",
        ),
        ("warnings", "none", r"warnings must be a list"),
        ("nnfb_version", "x" * 100, r"nnfb_version must be text of at most 64 characters"),
        ("models.svm", {"file": "svm.bin"}, r"models must be an object without unknown keys 'svm'"),
        ("models.nn.file", "../nn.npz", r"models\.nn\.file must be 'nn\.npz'"),
        ("format_version", 1, r"metadata\.json says bundle format '1', but its manifest is of format 2"),
        # The format written as text: "says bundle format '2', but its manifest is of format 2" read as nonsense.
        ("format_version", "2", r"metadata\.json writes its bundle format as text \('2'\); it must be the number 2"),
        ("format_version", True, r"metadata\.json writes its bundle format as true/false"),
    ],
)
def test_an_inconsistent_value_is_refused_naming_its_key(metadata, path, value, message):
    with pytest.raises(BundleError, match=message) as info:
        check_metadata(_set(metadata, path, value), "'m'", KINDS)
    assert "\n" not in str(info.value) and str(info.value).startswith("'m'")


def test_no_model_is_refused(metadata):
    with pytest.raises(BundleError, match="holds no trained model"):
        check_metadata(_set(metadata, "models", {}), "'m'", KINDS)


def _key_paths(node: object, prefix: tuple = ()) -> list[tuple]:
    if not isinstance(node, dict):
        return []
    out = []
    for key, value in node.items():
        path = (*prefix, key)
        if path[:2] == ("schema", "features") and len(path) == 3:
            continue  # a feature's spec keys all have defaults
        out.append(path)
        out += _key_paths(value, path)
    return out


OPTIONAL_AS_A_WHOLE = {("stroke_distribution",), ("advice", "plausibility"), ("advice", "plausibility_trials")}


def test_every_key_of_the_metadata_is_required(small_bundle):
    from nnfb.bundle import ModelBundle
    from nnfb.integrity import build_manifest

    content = small_bundle.content_files()
    metadata = json.loads(content["metadata.json"])
    paths = _key_paths(metadata)
    assert len(paths) > 40
    for path in paths:
        if tuple(path) in OPTIONAL_AS_A_WHOLE:
            continue  # bundles saved before these existed have none; each of their keys is required
        meta = copy.deepcopy(metadata)
        node = meta
        for key in path[:-1]:
            node = node[key]
        del node[path[-1]]
        files = {**content, "metadata.json": json.dumps(meta).encode()}
        with pytest.raises(BundleError):
            ModelBundle.from_files({**files, "manifest.json": build_manifest(files, b"k" * 32)})
