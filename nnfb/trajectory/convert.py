"""A raw log's strokes as a stroke table that :func:`nnfb.load_strokes` reads as is."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import pandas as pd

from nnfb.data import LABEL_COLUMN, StrokeTable, validate_frame
from nnfb.errors import InputError
from nnfb.export import frame_to_csv
from nnfb.text import count_text, names_text, quote
from nnfb.trajectory.log import RawLog
from nnfb.trajectory.metrics import FEATURES
from nnfb.trajectory.segment import SegmentedStroke, longest_session, segment_log
from nnfb.trajectory.windows import SegmentationParams

# Digits written per column (the sample tables' precision, one more where it costs nothing).
DECIMALS = {
    "time": 4,
    "stroke_length": 3,
    "drill_speed": 3,
    "acceleration": 2,
    "duration": 4,
    "straightness": 4,
    "drill_force": 4,
}


@dataclass(frozen=True)
class StrokeExtraction:
    """The strokes of a raw log, as a stroke table and as the segmented strokes (with their rows in the log)."""

    table: StrokeTable
    strokes: tuple[SegmentedStroke, ...]
    params: SegmentationParams
    sample_rate: float
    warnings: tuple[str, ...]
    log: RawLog | None = None  # the log the strokes were cut from (for drawing the trajectory)

    def to_csv(self) -> str:
        """The table as CSV text, text cells made safe for spreadsheets; :func:`nnfb.load_strokes` reads it back."""
        return frame_to_csv(self.table.frame)


# A given sample rate this close to the one the log's time stamps show is the same rate (a simulator's nominal
# rate beside its measured one); further off, the segmentation's windows are not the ones chosen.
_RATE_AGREES = (0.8, 1.25)


def log_to_strokes(
    log: RawLog, params: SegmentationParams | None = None, *, sample_rate: float | None = None
) -> StrokeExtraction:
    """Segment ``log`` and build its stroke table; raises :class:`InputError` if it holds no stroke at all.

    Columns: ``participant`` and ``session`` (when the log has them), ``stroke`` (1, 2, ... per session), ``time``
    (the stroke's first sample, s), the six metrics (``drill_force`` only with a force column) and the log's
    context columns at each stroke's first sample: numbers as they are, a ``label`` column as the stroke's label;
    other text columns cannot be part of a stroke table and are left out with a warning.
    """
    params = params or SegmentationParams()
    rate = log.sample_rate if sample_rate is None else sample_rate
    strokes = segment_log(log, params, sample_rate=rate)
    if not strokes:
        longest = longest_session(log)
        if longest < params.min_samples:
            raise InputError(
                f"{quote(log.name)}: no strokes found: its longest session has {count_text(longest, 'sample')}, and "
                f"a stroke needs at least {params.min_samples}; log the whole session."
            )
        raise InputError(
            f"{quote(log.name)}: no strokes found in {len(log)} samples (about {rate:.3g} Hz): the tip never moved "
            "like a stroke; check that x, y, z are in mm, time is in seconds and the drill column (if any) is 1 "
            "while drilling."
        )
    warnings = list(log.warnings)
    stretch = rate / log.sample_rate
    if sample_rate is not None and not _RATE_AGREES[0] <= stretch <= _RATE_AGREES[1]:
        warnings.append(
            f"{quote(log.name)} is sampled at about {log.sample_rate:.3g} Hz, but the segmentation was told "
            f"{rate:.3g} Hz: its windows, counted in samples of that rate, last {stretch:.2g} times as long as "
            "they should, so strokes may be merged or split; give the log's own rate, or leave the rate out to read "
            "it off the time stamps."
        )
    if log.force is None:
        warnings.append(
            f"{quote(log.name)} has no force column, so its strokes have no drill_force; a model that "
            "uses drill_force cannot rate them."
        )
    frame = strokes_frame(strokes, log)
    dropped = [
        c for c in log.context_columns if c != LABEL_COLUMN and not pd.api.types.is_numeric_dtype(log.context[c])
    ]
    if dropped:
        frame = frame.drop(columns=dropped)
        warnings.append(
            f"Text column{'s' if len(dropped) > 1 else ''} {names_text(dropped)} of {quote(log.name)} "
            f"{'are' if len(dropped) > 1 else 'is'} not carried into the stroke table "
            "(besides its ids and label, a stroke table holds numbers)."
        )
    warnings.extend(_context_warnings(strokes, log, [c for c in log.context_columns if c not in dropped]))
    table = validate_frame(frame, name=f"strokes of {log.name}", content_hash=log.content_hash)
    return StrokeExtraction(table, tuple(strokes), params, float(rate), tuple(warnings), log)


def strokes_frame(strokes: Sequence[SegmentedStroke], log: RawLog) -> pd.DataFrame:
    """One row per stroke: participant/session (if the log has them), stroke, time, the metrics, context."""
    columns: dict[str, list] = {}
    if any(s.participant is not None for s in log.sessions):
        columns["participant"] = [s.participant for s in strokes]
    if any(s.session is not None for s in log.sessions):
        columns["session"] = [s.session for s in strokes]
    columns["stroke"] = [s.number for s in strokes]
    columns["time"] = [s.start_time for s in strokes]
    for name in FEATURES:
        if name == "drill_force" and log.force is None:
            continue
        columns[name] = [s.metrics[name] for s in strokes]
    frame = pd.DataFrame(columns)
    for name, digits in DECIMALS.items():
        if name in frame.columns:
            frame[name] = frame[name].round(digits)
    rows = [s.start for s in strokes]
    for name in log.context_columns:
        frame[name] = log.context[name].to_numpy()[rows]
    return frame


def _context_warnings(strokes: Sequence[SegmentedStroke], log: RawLog, names: Sequence[str]) -> list[str]:
    out = []
    for name in names:
        values = log.context[name].to_numpy()
        varying = sum(1 for s in strokes if len(pd.unique(values[s.start : s.end + 1])) > 1)
        if varying:
            out.append(
                f"Context column {quote(name)} changes within {count_text(varying, 'stroke')}; each stroke carries its "
                "value at the stroke's first sample."
            )
    return out


def session_from_log(
    source,
    *,
    features: Sequence[str] | None = None,
    schema=None,
    name: str | None = None,
    params: SegmentationParams | None = None,
    sample_rate: float | None = None,
) -> StrokeExtraction:
    """A raw log (a path, bytes or an open file) as the session a model rates: its strokes, checked against the
    model's ``features`` and ``schema`` with the wording of :func:`nnfb.load_strokes` (e.g. a model that uses
    ``drill_force`` and a log without force). Raises :class:`InputError` and nothing else.

    The returned extraction's ``table`` is that checked table; its ``strokes`` say where each row is in the log.
    """
    from nnfb.trajectory.log import load_raw_log

    extraction = log_to_strokes(load_raw_log(source, name=name), params, sample_rate=sample_rate)
    if features is None and schema is None:
        return extraction
    table = validate_frame(
        extraction.table.frame,
        name=extraction.table.name,
        schema=schema,
        features=features,
        content_hash=extraction.table.content_hash,
    )
    return replace(extraction, table=table)
