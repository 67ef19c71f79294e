"""Generated raw logs for the trajectory tests (sample_data/generate_raw.py), cached per process.

The tests use the cohort of seed 2017 with session streams 500 and up; the segmentation defaults were tuned on the
cohorts of seeds 11 and 23 (benchmarks/bench_trajectory.py tune), so no test runs on a tuning log.
"""

from __future__ import annotations

import functools
import importlib.util
import sys
from pathlib import Path

import pandas as pd

from nnfb.trajectory import RawLog, validate_raw_frame

SAMPLE = Path(__file__).resolve().parents[3] / "sample_data"
TEST_SEED = 2017


@functools.cache
def generator():
    """sample_data/generate_raw.py as a module (it imports generate.py from its own folder)."""
    if str(SAMPLE) not in sys.path:
        sys.path.insert(0, str(SAMPLE))
    spec = importlib.util.spec_from_file_location("generate_raw", SAMPLE / "generate_raw.py")
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    sys.modules["generate_raw"] = module  # dataclasses look their module up while the class is built
    spec.loader.exec_module(module)
    return module


@functools.cache
def session(
    participant: str, rate: float, drill: bool = True, strokes: int = 80, stream: int = 500, noise: float = 0.05
) -> tuple[RawLog, pd.DataFrame]:
    gen = generator()
    settings = gen.RawSettings(rate=rate, drill_column=drill, noise_mm=noise)
    log, truth = gen.raw_session(TEST_SEED, participant, strokes, settings, stream=stream)
    return validate_raw_frame(log, name=f"{participant}-{rate:g}Hz.csv"), truth
