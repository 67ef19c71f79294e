"""Streaming segmentation: fed one sample at a time it finds exactly the batch's strokes, soon after each ends."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nnfb.errors import InputError
from nnfb.trajectory import (
    SegmentationParams,
    StreamSegmenter,
    decision_delay,
    load_raw_log,
    segment_log,
    stream_log,
    validate_raw_frame,
)
from tests.nnfb.trajectory._logs import generator

piece = st.one_of(
    st.tuples(st.just("rest"), st.floats(0.02, 1.0)),
    st.tuples(st.just("move"), st.floats(0.02, 0.8), st.tuples(*[st.floats(-40, 40)] * 3)),
)


@st.composite
def logs(draw):
    """Random piecewise trajectories: rests and straight moves of any speed, sessions, drill toggles and gaps."""
    rate = draw(st.sampled_from([15.0, 30.0, 60.0, 100.0]))
    noise = draw(st.sampled_from([0.0, 0.01, 0.05, 0.2]))
    seed = draw(st.integers(0, 2**16))
    rng = np.random.default_rng(seed)
    frames = []
    for s in range(draw(st.integers(1, 2))):
        pieces = draw(st.lists(piece, min_size=1, max_size=8))
        t, pos, rows = 0.0, np.zeros(3), []
        for p in pieces:
            for _ in range(max(1, int(round(p[1] * rate)))):
                if p[0] == "move":
                    pos = pos + np.asarray(p[2]) / rate
                rows.append((t, *pos))
                t += 1.0 / rate
        rows.append((t, *pos))  # at least two samples, so the log has a rate
        frame = pd.DataFrame(rows, columns=["time", "x", "y", "z"])
        frame[["x", "y", "z"]] += rng.normal(0, noise, (len(frame), 3)) if noise else 0.0
        frame["force"] = rng.uniform(0, 1, len(frame))
        frame["drill"] = (rng.random(len(frame)) > draw(st.sampled_from([0.0, 0.01, 0.05]))).astype(int)
        if draw(st.booleans()) and len(frame) > 4:  # a gap in the sampling
            cut = int(rng.integers(1, len(frame) - 1))
            frame.loc[cut:, "time"] += draw(st.floats(0.1, 2.0))
        frame["session"] = f"S{s}"
        frames.append(frame)
    return validate_raw_frame(pd.concat(frames, ignore_index=True), name="random.csv")


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    log=logs(),
    params=st.sampled_from(
        [SegmentationParams(), SegmentationParams(turn_angle=45.0, rest_speed=3.0, sensor_noise=0.0)]
    ),
)
def test_stream_equals_batch_on_any_trajectory(log, params):
    assert stream_log(log, params) == segment_log(log, params)


@settings(max_examples=6, deadline=None)
@given(
    participant=st.sampled_from(["E01", "N02", "N05", "N07"]),
    rate=st.sampled_from([15.0, 30.0, 100.0]),
    drill=st.booleans(),
    stream=st.integers(0, 10_000),
)
def test_stream_equals_batch_on_generated_sessions(participant, rate, drill, stream):
    gen = generator()
    frame, _ = gen.raw_session(2017, participant, 12, gen.RawSettings(rate=rate, drill_column=drill), stream=stream)
    log = validate_raw_frame(frame)
    assert stream_log(log) == segment_log(log)


@pytest.mark.parametrize("rate", [15.0, 30.0, 100.0])
def test_each_stroke_is_emitted_within_the_decision_delay(rate):
    gen = generator()
    frame, _ = gen.raw_session(2017, "E04", 40, gen.RawSettings(rate=rate), stream=600)
    log = validate_raw_frame(frame)
    params = SegmentationParams()
    seg = StreamSegmenter(params, sample_rate=log.sample_rate, has_force=True, has_drill=True)
    bound = decision_delay(params, log.sample_rate)
    assert seg.decision_delay == pytest.approx(bound)
    waits = []
    for i in range(len(log)):
        for stroke in seg.push(
            float(log.time[i]),
            log.position[i],
            force=float(log.force[i]),
            drill=bool(log.drill[i]),
            participant="E04",
            session="E04-R1",
        ):
            waits.append(float(log.time[i]) - stroke.end_time)
    waits += [0.0 for _ in seg.close()]
    assert len(waits) == len(segment_log(log)) > 25
    assert max(waits) <= bound + 1e-9
    assert float(np.median(waits)) < 0.5


def test_stream_refuses_out_of_order_samples_with_one_line():
    seg = StreamSegmenter(sample_rate=30.0, name="sim")
    seg.push(0.0, (0, 0, 0), session="A")
    with pytest.raises(InputError, match=r"'sim': sample 2: time 0 repeats 0; time stamps must increase strictly"):
        seg.push(0.0, (0, 0, 0), session="A")
    seg.push(0.1, (0, 0, 0), session="B")
    with pytest.raises(InputError, match=r"sample 3 returns to session 'A' after other sessions"):
        seg.push(0.2, (0, 0, 0), session="A")
    with pytest.raises(InputError, match=r"not a finite number"):
        seg.push(0.3, (float("nan"), 0, 0), session="B")
    with pytest.raises(InputError, match=r"The sample rate 0 must be a positive number"):
        StreamSegmenter(sample_rate=0)
    forceful = StreamSegmenter(sample_rate=30.0, has_force=True)
    with pytest.raises(InputError, match=r"has no usable force"):
        forceful.push(0.0, (0, 0, 0), force=-1.0)


@pytest.mark.parametrize("spelling", ["١٢", "1_000", "0x1f", "12abc"])
def test_a_raw_sample_is_read_as_the_log_loader_reads_it(spelling):
    """float() alone accepts other scripts' digits and underscores; the raw log loader refuses them, so the stream
    (which must equal the batch segmentation of the same log) refuses them too."""
    from nnfb.trajectory.live import RawSampleParser

    parser = RawSampleParser("time,x,y,z\n", name="sim")
    assert parser.parse("0.5,1,2,3\n", 2)["position"] == (1.0, 2.0, 3.0)
    with pytest.raises(InputError, match=r"'sim'.*x is .*not a finite number"):
        parser.parse(f"0.6,{spelling},2,3\n", 3)
    with pytest.raises(InputError):  # and the loader refuses the same cell
        load_raw_log(f"time,x,y,z\n0.5,1,2,3\n0.6,{spelling},2,3\n".encode(), name="sim.csv")
