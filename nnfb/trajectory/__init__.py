"""From the simulator's raw log to strokes.

* :mod:`nnfb.trajectory.log` — the raw log format and its validation (:func:`load_raw_log`);
* :mod:`nnfb.trajectory.segment` — cutting the trajectory into strokes, in batch (:func:`segment_log`) or one
  sample at a time (:class:`StreamSegmenter`), with the same result; its parameters (:class:`SegmentationParams`)
  in :mod:`~nnfb.trajectory.windows`, its least-squares kernels in :mod:`~nnfb.trajectory.kernels` and the
  engine that segments one run in :mod:`~nnfb.trajectory.engine`;
* :mod:`nnfb.trajectory.metrics` — the six skill metrics of a stroke (:func:`stroke_metrics`);
* :mod:`nnfb.trajectory.convert` — a log's strokes as a stroke table (:func:`log_to_strokes`);
* :mod:`nnfb.trajectory.scoring` — F1 of recovered boundaries against known ones (:func:`boundary_scores`).
* :mod:`nnfb.trajectory.live` — feedback on raw samples as each stroke ends (:class:`RawFeedbackStream`, behind
  ``python -m nnfb stream --raw``; imported on its own, as it loads the models' code).

Typical use::

    from nnfb.trajectory import load_raw_log, log_to_strokes
    extraction = log_to_strokes(load_raw_log("sample_data/raw/expert_E03_30hz.csv"))
    extraction.table        # a StrokeTable, as nnfb.load_strokes would return for the CSV
"""

from __future__ import annotations

from nnfb.trajectory.convert import StrokeExtraction, log_to_strokes, strokes_frame
from nnfb.trajectory.log import RawLog, SessionSpan, load_raw_log, validate_raw_frame
from nnfb.trajectory.metrics import FEATURES, stroke_metrics
from nnfb.trajectory.scoring import BoundaryScores, boundary_scores
from nnfb.trajectory.segment import SegmentedStroke, StreamSegmenter, segment_log, stream_log
from nnfb.trajectory.windows import SegmentationParams, decision_delay, smoothing_samples

__all__ = [
    "FEATURES",
    "BoundaryScores",
    "RawLog",
    "SegmentationParams",
    "SegmentedStroke",
    "SessionSpan",
    "StreamSegmenter",
    "StrokeExtraction",
    "boundary_scores",
    "decision_delay",
    "load_raw_log",
    "log_to_strokes",
    "segment_log",
    "smoothing_samples",
    "stream_log",
    "stroke_metrics",
    "strokes_frame",
    "validate_raw_frame",
]
