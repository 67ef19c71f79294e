"""Stroke metrics equal their analytic values on simple shapes, and match the generator's strokes on raw logs."""

from __future__ import annotations

import time

import numpy as np
import pytest

from nnfb.trajectory import segment_log, stroke_metrics
from tests.nnfb.trajectory._logs import session

RATE = 100.0


def line(v: float, seconds: float, direction=(3.0, 4.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(int(round(seconds * RATE)) + 1) / RATE
    u = np.asarray(direction) / np.linalg.norm(direction)
    return t, t[:, None] * v * u + np.array([1.0, -2.0, 5.0])


@pytest.mark.parametrize("smoothing", [0, 4])
def test_straight_line_at_constant_speed(smoothing):
    t, p = line(12.0, 0.5)
    force = np.full(len(t), 0.3)
    m = stroke_metrics(t, p, force, 0, len(t) - 1, smoothing=smoothing)
    assert m["duration"] == pytest.approx(0.5, rel=1e-12)
    assert m["stroke_length"] == pytest.approx(6.0, rel=1e-12)
    assert m["drill_speed"] == pytest.approx(12.0, rel=1e-12)
    assert m["acceleration"] == pytest.approx(0.0, abs=1e-9)
    assert m["straightness"] == pytest.approx(1.0, rel=1e-12)
    assert m["drill_force"] == pytest.approx(0.3, rel=1e-12)


# Without smoothing the values are exact up to the chords of a sampled circle. The moving average (5 samples each
# side: the default at 100 Hz) shrinks towards the stroke's ends, which bends an arc there a little: its mean
# |acceleration| reads a few per cent high.
@pytest.mark.parametrize(("smoothing", "rel"), [(0, 1e-4), (5, 6e-2)])
def test_circle_arc(smoothing, rel):
    radius, omega = 4.0, 3.0
    t = np.arange(71) / RATE
    phase = omega * t
    angle = omega * t[-1]  # 120 degrees
    p = np.column_stack([radius * np.cos(phase), radius * np.sin(phase), np.zeros_like(t)])
    m = stroke_metrics(t, p, None, 0, len(t) - 1, smoothing=smoothing)
    v = radius * omega
    assert m["stroke_length"] == pytest.approx(radius * angle, rel=rel)
    assert m["drill_speed"] == pytest.approx(v, rel=rel)
    assert m["acceleration"] == pytest.approx(v**2 / radius, rel=rel)
    assert m["straightness"] == pytest.approx(2 * np.sin(angle / 2) / angle, rel=rel)
    assert "drill_force" not in m


@pytest.mark.parametrize("smoothing", [0, 4])
def test_stop_and_go(smoothing):
    v, go, stop = 10.0, 0.3, 0.2  # move 0.3 s, stand 0.2 s, move 0.3 s on along the same line
    n_go, n_stop = int(go * RATE), int(stop * RATE)
    steps = np.concatenate([np.full(n_go, v), np.zeros(n_stop), np.full(n_go, v)]) / RATE
    x = np.concatenate([[0.0], np.cumsum(steps)])
    t = np.arange(len(x)) / RATE
    p = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    force = np.linspace(0.2, 0.6, len(t))  # rises evenly: its time average is the midpoint
    m = stroke_metrics(t, p, force, 0, len(t) - 1, smoothing=smoothing)
    duration = 2 * go + stop
    assert m["duration"] == pytest.approx(duration, rel=1e-12)
    assert m["stroke_length"] == pytest.approx(2 * go * v, rel=1e-9)
    assert m["drill_speed"] == pytest.approx(2 * go * v / duration, rel=1e-9)
    assert m["acceleration"] == pytest.approx(2 * v / duration, rel=1e-9)  # two speed changes of v
    assert m["straightness"] == pytest.approx(1.0, rel=1e-12)
    assert m["drill_force"] == pytest.approx(0.4, rel=1e-12)


def test_a_stroke_cut_out_of_rest_gets_half_of_each_speed_change():
    v = 15.0
    steps = np.concatenate([np.zeros(30), np.full(40, v / RATE), np.zeros(30)])
    x = np.concatenate([[0.0], np.cumsum(steps)])
    t = np.arange(len(x)) / RATE
    p = np.column_stack([x, np.zeros_like(x), np.zeros_like(x)])
    m = stroke_metrics(t, p, None, 30, 70)  # the samples where the motion leaves and reaches rest
    assert m["stroke_length"] == pytest.approx(6.0, rel=1e-12)
    assert m["acceleration"] == pytest.approx(v / 0.4, rel=1e-9)  # (v/2 + v/2) over 0.4 s


def test_bad_stroke_bounds_are_refused():
    t, p = line(10.0, 0.1)
    with pytest.raises(ValueError, match="at least three samples"):
        stroke_metrics(t, p, None, 2, 3)
    with pytest.raises(ValueError, match="not inside"):
        stroke_metrics(t, p, None, 5, 50)


@pytest.mark.parametrize("rate", [30.0, 100.0])
def test_raw_log_strokes_have_the_generator_s_metrics(rate):
    log, truth = session("E05", rate, True, 60, stream=520)
    strokes = segment_log(log)
    ratios = {
        f: [] for f in ("stroke_length", "drill_speed", "acceleration", "duration", "straightness", "drill_force")
    }
    for row in truth.itertuples():
        stroke = next((s for s in strokes if abs(s.start - row.start_row) <= 1 and abs(s.end - row.end_row) <= 1), None)
        if stroke is None:
            continue
        for name in ratios:
            ratios[name].append(stroke.metrics[name] / getattr(row, name))
    assert len(ratios["duration"]) > 45  # most strokes found, within a sample at both ends
    median = {name: float(np.median(r)) for name, r in ratios.items()}
    for name in ("stroke_length", "drill_speed", "duration", "straightness", "drill_force"):
        assert median[name] == pytest.approx(1.0, abs=0.06), (name, median)
    assert median["acceleration"] == pytest.approx(1.0, abs=0.4), median  # noise and sampling blur it most


def _smoothed_one_width_at_a_time(q: np.ndarray, m: int) -> np.ndarray:
    """The moving average as first written (rows of one half-width at a time, offsets in order): the reference."""
    n = len(q)
    if m <= 0 or n < 3:
        return q
    rows = np.arange(n)
    half = np.minimum(np.minimum(rows, n - 1 - rows), m)
    out = np.empty_like(q)
    for h in np.unique(half).tolist():
        sel = rows[half == h]
        acc = np.zeros((len(sel), q.shape[1]))
        for d in range(-h, h + 1):
            acc += q[sel + d]
        out[half == h] = acc / (2 * h + 1)
    return out


@pytest.mark.parametrize(("samples", "smoothing"), [(3, 1), (4, 100), (7, 3), (30, 5), (300, 500), (2001, 20)])
def test_the_moving_average_is_the_reference_to_the_bit(samples, smoothing):
    rng = np.random.default_rng(samples)
    t = np.arange(samples) / RATE
    p = rng.normal(size=(samples, 3)).cumsum(axis=0) * 30.0
    smoothed = stroke_metrics(t, p, None, 0, samples - 1, smoothing=smoothing)
    assert smoothed == stroke_metrics(t, _smoothed_one_width_at_a_time(p, smoothing), None, 0, samples - 1)


def test_a_long_stroke_at_1_khz_is_measured_in_milliseconds():
    """At 1 kHz the metrics average 500 samples each side (sensor_noise / (100 mm/s² x interval²)); the average
    looped over every half-width and offset, 250,000 array operations for a 1,000-sample stroke (about 0.5-1 s),
    so a 30-minute log at 1 kHz (1.8 million samples, 3,300 strokes) took 9 minutes to cut."""
    t = np.arange(1000) / 1000.0
    p = np.random.default_rng(0).normal(size=(1000, 3)).cumsum(axis=0)
    start = time.perf_counter()
    stroke_metrics(t, p, None, 0, 999, smoothing=500, noise=0.05)
    assert time.perf_counter() - start < 0.1
