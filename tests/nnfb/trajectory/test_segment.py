"""Segmentation: known boundaries are recovered; simple motions are cut (or not) where a stroke ends."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from nnfb.errors import InputError
from nnfb.trajectory import (
    SegmentationParams,
    boundary_scores,
    decision_delay,
    log_to_strokes,
    segment_log,
    validate_raw_frame,
)
from tests.nnfb.trajectory._logs import session

# Two experts and one novice of each behaviour type of generate.py: hesitant, aggressive, inconsistent,
# near-expert (the slowest hesitant novice, N01, is in the benchmark's per-participant table).
MIX = ("E02", "E05", "N05", "N06", "N07", "N10")


def pooled(rate: float, drill: bool, strokes: int = 60):
    found = detected = true = 0
    lengths, missed = [], []
    for i, participant in enumerate(MIX):
        log, truth = session(participant, rate, drill, strokes, stream=500 + i)
        got = segment_log(log)
        scores = boundary_scores(truth[["start_row", "end_row"]].to_numpy(), [(s.start, s.end) for s in got])
        found, detected, true = found + scores.found, detected + scores.detected, true + scores.true
        rows = (truth["end_row"] - truth["start_row"] + 1).to_numpy()
        lengths.append(rows)
        missed.append(~scores.stroke_found)
        assert all(s.samples >= 3 for s in got)
    precision, recall = found / detected, found / true
    return 2 * precision * recall / (precision + recall), np.concatenate(lengths), np.concatenate(missed)


@pytest.mark.parametrize("drill", [True, False], ids=["drill-column", "no-drill-column"])
@pytest.mark.parametrize("rate", [30.0, 100.0])
def test_known_boundaries_are_recovered_at_30_and_100_hz(rate, drill):
    f1, _, _ = pooled(rate, drill)
    assert f1 >= 0.95, f"F1 {f1:.3f} at {rate:g} Hz"


def test_at_15_hz_no_stroke_under_three_samples_is_output():
    f1, samples, missed = pooled(15.0, True)  # pooled() checks every detected stroke has at least 3 samples
    assert (samples < 3).any(), "the mix should hold some true strokes of under three samples at 15 Hz"
    assert f1 >= 0.9, f"F1 {f1:.3f} at 15 Hz"
    assert missed[samples >= 3].mean() < 0.2  # strokes of three samples or more: both ends within one sample


# -- simple motions ----------------------------------------------------------------------------------------


def track(rate: float, pieces, *, noise: float = 0.05, seed: int = 0, drill_off=None, gap=None) -> pd.DataFrame:
    """A log from pieces ('rest', seconds) / ('move', seconds, (vx, vy, vz) mm/s) / ('arc', seconds, r, turn)."""
    rng = np.random.default_rng(seed)
    dt = 1.0 / rate
    t, p, pos = [0.0], [np.zeros(3)], np.zeros(3)
    heading = 0.0
    boundaries = [0]
    for piece in pieces:
        steps = int(round(piece[1] * rate))
        for _ in range(steps):
            if piece[0] == "move":
                pos = pos + np.asarray(piece[2], float) * dt
            elif piece[0] == "arc":
                radius, turn = piece[2], piece[3]
                step = turn / steps
                pos = pos + radius * 2 * np.sin(step / 2) * np.array(
                    [np.cos(heading + step / 2), np.sin(heading + step / 2), 0.0]
                )
                heading += step
            t.append(t[-1] + dt)
            p.append(pos.copy())
        boundaries.append(len(t) - 1)
    t, p = np.asarray(t), np.asarray(p) + rng.normal(0, noise, (len(t), 3))
    frame = pd.DataFrame({"time": np.round(t, 6), "x": p[:, 0], "y": p[:, 1], "z": p[:, 2], "force": 0.4})
    if drill_off is not None:
        frame["drill"] = [0 if drill_off[0] <= ti < drill_off[1] else 1 for ti in frame["time"]]
    if gap is not None:
        frame = frame[(frame["time"] < gap[0]) | (frame["time"] >= gap[1])].reset_index(drop=True)
    frame.attrs["boundaries"] = boundaries
    return frame


def cuts(frame: pd.DataFrame, **params):
    log = validate_raw_frame(frame)
    return [(s.start, s.end, s.cut_before, s.cut_after) for s in segment_log(log, SegmentationParams(**params))]


def near(a: int, b: int) -> bool:
    return abs(a - b) <= 1


RATES = [15.0, 30.0, 100.0]


@pytest.mark.parametrize("rate", RATES)
def test_one_sweep_between_pauses_is_one_stroke(rate):
    frame = track(rate, [("rest", 0.6), ("move", 0.4, (15, 0, 0)), ("rest", 0.6)])
    b = frame.attrs["boundaries"]
    ((start, end, before, after),) = cuts(frame)
    assert near(start, b[1]) and near(end, b[2]) and (before, after) == ("pause", "pause")


@pytest.mark.parametrize("rate", RATES)
def test_a_reversal_and_a_sharp_turn_cut_the_motion(rate):
    frame = track(
        rate,
        [
            ("rest", 0.6),
            ("move", 0.4, (15, 0, 0)),
            ("move", 0.4, (-15, 0, 0)),
            ("move", 0.4, (3, 14.7, 0)),
            ("rest", 0.6),
        ],
    )  # 180 and then 100 degrees
    b = frame.attrs["boundaries"]
    got = cuts(frame)
    assert [c[2:] for c in got] == [("pause", "turn"), ("turn", "turn"), ("turn", "pause")]
    assert all(near(c[0], b[i + 1]) and near(c[1], b[i + 2]) for i, c in enumerate(got))
    assert got[0][1] == got[1][0] and got[1][1] == got[2][0]  # strokes meeting at a turn share its sample


@pytest.mark.parametrize("rate", RATES)
def test_a_gentle_turn_and_a_smooth_arc_do_not_cut(rate):
    frame = track(rate, [("rest", 0.6), ("move", 0.3, (15, 0, 0)), ("move", 0.3, (13, 7.5, 0)), ("rest", 0.6)])
    assert len(cuts(frame)) == 1  # 30 degrees is not an abrupt change of direction
    arc = track(rate, [("rest", 0.6), ("arc", 0.5, 2.0, np.deg2rad(200)), ("rest", 0.6)])
    assert len(cuts(arc)) == 1  # straightness about 0.6 but no abrupt change


@pytest.mark.parametrize("rate", RATES)
def test_a_pause_cuts_even_without_a_change_of_direction(rate):
    frame = track(
        rate, [("rest", 0.6), ("move", 0.4, (15, 0, 0)), ("rest", 0.3), ("move", 0.4, (15, 0, 0)), ("rest", 0.6)]
    )
    b = frame.attrs["boundaries"]
    got = cuts(frame)
    assert len(got) == 2
    assert near(got[0][1], b[2]) and near(got[1][0], b[3])


@pytest.mark.parametrize("rate", RATES)
def test_drill_off_and_gaps_end_strokes(rate):
    pieces = [("rest", 0.6), ("move", 1.4, (10, 0, 0)), ("rest", 0.6)]
    got = cuts(track(rate, pieces, drill_off=(1.0, 1.2)))
    assert [(c[2], c[3]) for c in got] == [("pause", "drill"), ("drill", "pause")]
    got = cuts(track(rate, pieces, gap=(1.0, 1.3)))
    assert [(c[2], c[3]) for c in got] == [("pause", "gap"), ("gap", "pause")]


def test_too_slow_short_or_tiny_motions_are_not_strokes():
    assert cuts(track(100.0, [("rest", 0.6), ("move", 0.6, (0.8, 0, 0)), ("rest", 0.6)])) == []  # 0.8 mm/s
    two = track(15.0, [("rest", 0.6), ("move", 0.067, (30, 0, 0)), ("rest", 0.6)])
    assert cuts(two) == []  # 2 samples at 15 Hz
    assert cuts(track(100.0, [("rest", 0.6), ("move", 0.4, (15, 0, 0)), ("rest", 0.6)]), min_duration=0.5) == []


def test_sessions_are_segmented_apart_and_numbered_from_one():
    one = track(
        30.0, [("rest", 0.6), ("move", 0.4, (15, 0, 0)), ("rest", 0.6), ("move", 0.4, (-15, 0, 0)), ("rest", 0.6)]
    )
    frame = pd.concat([one.assign(participant="P", session="A"), one.assign(participant="P", session="B")])
    strokes = segment_log(validate_raw_frame(frame.reset_index(drop=True)))
    assert [(s.session, s.number) for s in strokes] == [("A", 1), ("A", 2), ("B", 1), ("B", 2)]
    assert strokes[2].start >= len(one) and strokes[2].cut_before == "pause"


def test_parameters_are_checked_by_name():
    with pytest.raises(InputError, match=r"turn_angle=190 must be between 0 and 180"):
        SegmentationParams(turn_angle=190)
    with pytest.raises(InputError, match=r"min_samples=2 must be a whole number of at least 3"):
        SegmentationParams(min_samples=2)
    with pytest.raises(InputError, match=r"rest_window=0 must be positive"):
        SegmentationParams(rest_window=0)
    with pytest.raises(InputError, match=r"unknown segmentation parameter 'speed'"):
        SegmentationParams().replace(speed=1)


def test_decision_delay_is_a_fraction_of_a_second():
    for rate in RATES:
        assert 0.1 < decision_delay(SegmentationParams(), rate) < 1.0


@pytest.mark.parametrize("rate", [1e300, 1e6, float("inf"), 0.0, -30.0])
def test_a_rate_no_simulator_samples_at_is_refused_by_name(rate):
    """A rate whose windows cannot be counted in samples (over 100 kHz: 1e300 Hz squared its interval to 0 and
    raised ZeroDivisionError) is refused with the rate, as a zero or negative one is."""
    log = validate_raw_frame(track(30.0, [("rest", 0.6), ("move", 0.4, (15, 0, 0)), ("rest", 0.6)]))
    with pytest.raises(InputError, match=r"sample rate .* must be a positive number of samples per second \(Hz\)"):
        segment_log(log, sample_rate=rate)


def test_a_log_of_single_samples_says_a_stroke_needs_three():
    """Every session one sample long: no rate can be read off it, and no stroke fits in it whatever the rate. It has
    no strokes (as any short log), and cutting it into a table says why; it said "cannot tell the sample rate ...;
    give sample_rate" (the library's argument, on the command line too)."""
    log = validate_raw_frame(pd.DataFrame({"time": ["0"], "x": ["0"], "y": ["0"], "z": ["0"]}), name="one.csv")
    assert segment_log(log) == []
    with pytest.raises(
        InputError,
        match=r"'one.csv': no strokes found: its longest session has 1 sample, and a "
        r"stroke needs at least 3",
    ) as caught:
        log_to_strokes(log)
    assert "sample_rate" not in str(caught.value)
