"""A raw log's strokes as a stroke table: loadable as is, ids and context carried, clear refusals."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from nnfb.bundle import train_bundle
from nnfb.data import load_strokes
from nnfb.errors import InputError
from nnfb.results import NOVICE_THRESHOLD
from nnfb.trajectory import boundary_scores, load_raw_log, log_to_strokes, segment_log, validate_raw_frame
from tests.conftest import FEATURES
from tests.nnfb.trajectory._logs import SAMPLE, generator, session

RAW = SAMPLE / "raw"
SAMPLES = sorted(p for p in RAW.glob("*.csv") if not p.name.endswith(".truth.csv"))


def test_the_stroke_table_loads_as_is_with_ids_metrics_and_context(tmp_path):
    log, _ = session("E02", 30.0, True, 40, stream=540)
    extraction = log_to_strokes(log)
    frame = extraction.table.frame
    assert list(frame.columns[:4]) == ["participant", "session", "stroke", "time"]
    assert extraction.table.feature_names == (*FEATURES, "magnification")
    assert frame["stroke"].tolist() == [str(i) for i in range(1, len(frame) + 1)]  # ids are text
    assert (np.diff(frame["time"]) > 0).all()
    path = tmp_path / "strokes.csv"
    path.write_text(extraction.to_csv(), encoding="utf-8")
    loaded = load_strokes(path)
    assert len(loaded) == len(extraction.strokes) and loaded.feature_names == extraction.table.feature_names
    np.testing.assert_allclose(loaded.X, extraction.table.X, rtol=1e-9)
    assert extraction.warnings == ()


def test_a_label_column_becomes_the_stroke_label_and_text_context_is_left_out():
    frame, _ = generator().raw_session(2017, "N04", 20, generator().RawSettings(rate=30.0), stream=541)
    frame = frame.assign(label="novice", procedure="mastoid")
    extraction = log_to_strokes(validate_raw_frame(frame, name="n04.csv"))
    assert extraction.table.has_labels and set(extraction.table.labels.tolist()) == {0}
    assert "procedure" not in extraction.table.frame.columns
    assert any("Text column 'procedure' of" in w for w in extraction.warnings)


def test_without_force_there_is_no_drill_force_and_a_warning():
    frame, _ = generator().raw_session(2017, "E01", 20, generator().RawSettings(rate=30.0), stream=542)
    extraction = log_to_strokes(validate_raw_frame(frame.drop(columns=["force"]), name="noforce.csv"))
    assert "drill_force" not in extraction.table.feature_names
    assert any("has no force column" in w for w in extraction.warnings)


def test_context_that_changes_inside_a_stroke_is_reported():
    frame, _ = generator().raw_session(2017, "E01", 20, generator().RawSettings(rate=30.0), stream=543)
    frame["temperature"] = np.linspace(20, 30, len(frame))  # not constant over a stroke
    extraction = log_to_strokes(validate_raw_frame(frame, name="temp.csv"))
    assert any("'temperature' changes within" in w for w in extraction.warnings)


def test_a_log_without_strokes_is_refused_with_one_line():
    t = np.arange(200) / 30.0
    frame = pd.DataFrame({"time": t, "x": 5.0, "y": 1.0, "z": 0.0})  # the tip never moves
    with pytest.raises(InputError, match=r"'still.csv': no strokes found in 200 samples \(about 30 Hz\)"):
        log_to_strokes(validate_raw_frame(frame, name="still.csv"))


@pytest.mark.parametrize("path", SAMPLES, ids=[p.stem for p in SAMPLES])
def test_committed_sample_logs_come_with_their_true_strokes(path):
    log = load_raw_log(path)
    truth = pd.read_csv(path.with_name(path.stem + ".truth.csv"))
    assert log.warnings == ()
    assert path.stat().st_size < 150_000
    scores = boundary_scores(truth[["start_row", "end_row"]].to_numpy(), [(s.start, s.end) for s in segment_log(log)])
    floor = 0.9 if log.sample_rate < 20 else 0.94
    assert scores.f1 >= floor, scores.f1


def test_sample_logs_are_regenerated_byte_for_byte(tmp_path):
    generator().main(["--out", str(tmp_path)])
    for path in RAW.glob("*.csv"):
        assert (tmp_path / path.name).read_bytes() == path.read_bytes(), path.name


def test_a_model_trained_on_the_sample_table_rates_experts_raw_strokes_higher():
    table = load_strokes(SAMPLE / "mastoidectomy.csv", require_labels=True)
    rows = np.sort(np.random.default_rng(0).choice(len(table), 4000, replace=False))
    bundle = train_bundle(
        table.subset(rows), kinds=("nn",), params={"nn": {"hidden_size": 32, "max_epochs": 60}}, random_state=0
    )
    scores = {}
    for group, people in (("expert", ("E03", "E06")), ("novice", ("N02", "N08"))):
        p = []
        for i, person in enumerate(people):
            log, _ = session(person, 30.0, True, 60, stream=560 + i)
            X = log_to_strokes(log).table.frame[list(bundle.feature_names)].to_numpy(dtype=float)
            p.append(bundle.expert_probability(X))
        scores[group] = np.concatenate(p)
    assert np.median(scores["expert"]) > np.median(scores["novice"]) + 0.1
    assert (scores["expert"] >= NOVICE_THRESHOLD).mean() > (scores["novice"] >= NOVICE_THRESHOLD).mean() + 0.15


def test_sample_folder_layout():
    assert Path(RAW, "expert_E03_30hz.truth.csv").is_file() and len(SAMPLES) == 4
