"""The raw simulator log: one row per sample of the drill tip, validated at one boundary.

Columns (names in any case, any order; commas, semicolons with decimal commas, tabs or ``|``, as for stroke
tables):

========================== ======== =============================================================================
column                     unit     meaning
========================== ======== =============================================================================
``time``                   s        sample time; strictly increasing within a session (required)
``x``, ``y``, ``z``        mm       drill-tip position (required)
``force``                  N        magnitude of the tip force (optional) ...
``force_x/_y/_z``          N        ... or its three components (optional; the magnitude is used)
``drill``                           drill on/off: ``1``/``0``, ``on``/``off``, ``true``/``false``, ``yes``/``no``
                                    (optional; without it the drill counts as on throughout)
``participant``, ``session``        ids (optional); a log may hold several sessions, each in one block of rows
anything else                       *context* carried to every stroke (e.g. ``magnification``, ``label``): the
                                    value at the stroke's first sample
========================== ======== =============================================================================

``stroke`` is reserved (strokes are what segmentation produces). Everything unusable raises
:class:`~nnfb.errors.InputError` with one line saying what, where (column, line of the file) and how to fix it;
things that are usable but suspicious (gaps in the sampling, units that look like metres or milliseconds, a rate
outside 15–100 Hz) are returned in :attr:`RawLog.warnings`.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import pandas as pd

from nnfb.data import (
    DEFAULT_MAX_BYTES,
    Source,
    check_unique_columns,
    decode_text,
    numeric_column,
    parse_csv,
    read_bytes,
)
from nnfb.errors import InputError
from nnfb.text import count_text, names_text, quote

TIME, POSITION = "time", ("x", "y", "z")
FORCE, FORCE_COMPONENTS = "force", ("force_x", "force_y", "force_z")
DRILL = "drill"
SESSION_COLUMNS = ("participant", "session")
RESERVED = ("stroke",)
KNOWN_COLUMNS = (TIME, *POSITION, FORCE, *FORCE_COMPONENTS, DRILL, *SESSION_COLUMNS)
DRILL_SPELLINGS = {
    "1": True,
    "0": False,
    "1.0": True,
    "0.0": False,
    "on": True,
    "off": False,
    "true": True,
    "false": False,
    "yes": True,
    "no": False,
}
# A gap in the sampling of more than this many median intervals is reported (strokes never span a gap).
GAP_FACTOR = 3.0
# Segmentation is designed and measured for these rates (the paper's simulator logged ~15 Hz).
RATE_RANGE = (10.0, 1000.0)


@dataclass(frozen=True)
class SessionSpan:
    """The rows ``[start, stop)`` of one session in a log."""

    participant: str | None
    session: str | None
    start: int
    stop: int

    @property
    def label(self) -> str:
        parts = [p for p in (self.participant, self.session) if p is not None]
        return "/".join(parts) if parts else "the log"


@dataclass(frozen=True, eq=False)
class RawLog:
    """A validated raw log. Arrays are read-only, one entry per sample (row), in file order."""

    name: str
    time: np.ndarray
    position: np.ndarray
    force: np.ndarray | None
    drill: np.ndarray | None
    sessions: tuple[SessionSpan, ...]
    context: pd.DataFrame
    lines: np.ndarray
    content_hash: str = ""
    warnings: tuple[str, ...] = field(default_factory=tuple)

    def __len__(self) -> int:
        return len(self.time)

    @cached_property
    def sample_interval(self) -> float:
        """The median interval between consecutive samples of a session (s); the log's nominal 1 / rate."""
        return _median_interval(self.time, self.sessions)

    @property
    def sample_rate(self) -> float:
        return 1.0 / self.sample_interval

    @property
    def has_force(self) -> bool:
        return self.force is not None

    @property
    def context_columns(self) -> tuple[str, ...]:
        return tuple(self.context.columns)


def load_raw_log(source: Source, *, name: str | None = None, max_bytes: int | None = None) -> RawLog:
    """Read and validate a raw log (a path, bytes or an open file); raises :class:`InputError` and nothing else.

    >>> log = load_raw_log(b"time,x,y,z\\n0,0,0,0\\n0.01,0.1,0,0\\n", name="tiny.csv")
    >>> len(log), log.sample_rate
    (2, 100.0)
    """
    raw, name = read_bytes(source, name, DEFAULT_MAX_BYTES if max_bytes is None else max_bytes)
    text = decode_text(raw, name)
    frame, lines = parse_csv(text, name)
    return validate_raw_frame(frame, name=name, line_numbers=lines, content_hash=hashlib.sha256(raw).hexdigest())


def validate_raw_frame(
    frame: pd.DataFrame,
    *,
    name: str = "log",
    line_numbers: Sequence[int] | None = None,
    content_hash: str = "",
) -> RawLog:
    """Validate an all-text (or typed) DataFrame into a :class:`RawLog`.

    ``line_numbers`` gives the file line of each row for messages (default: row ``i`` is line ``i + 2``).
    """
    where = quote(name)
    shown = [str(c).strip() for c in frame.columns]
    canonical = [_canonical(c) for c in shown]
    check_unique_columns(shown, canonical, where)
    frame = frame.set_axis(canonical, axis=1)
    if len(frame) == 0:
        raise InputError(f"{where} has a header but no samples; add at least one data row.")
    lines = np.arange(2, len(frame) + 2) if line_numbers is None else np.asarray(line_numbers, dtype=np.int64)
    if lines.shape != (len(frame),):
        raise InputError(f"line_numbers has {lines.size} entries for {len(frame)} rows; give one per row.")
    missing = [c for c in (TIME, *POSITION) if c not in frame.columns]
    if missing:
        raise InputError(
            f"{where}: column {quote(missing[0])} is missing; a raw log needs time (s) and x, y, z (mm), and may "
            f"have force (N), drill (on/off), participant and session (columns found: {names_text(shown, limit=8)}). "
            "Rename or add the column."
        )
    components = check_log_columns(list(frame.columns), where, "the log")
    warnings: list[str] = []
    time = _numeric(frame, TIME, where, lines)
    position = np.column_stack([_numeric(frame, c, where, lines) for c in POSITION])
    force = None
    if FORCE in frame.columns:
        force = _numeric(frame, FORCE, where, lines)
        negative = np.flatnonzero(force < 0)
        if negative.size:
            raise InputError(
                f"{where}: column 'force' has {count_text(negative.size, 'negative value')}, first {force[negative[0]]:g} on "
                f"line {lines[negative[0]]}; force is a magnitude in N (give signed components as force_x, "
                "force_y, force_z)."
            )
    elif components:
        vector = np.column_stack([_numeric(frame, c, where, lines) for c in FORCE_COMPONENTS])
        force = np.sqrt((vector * vector).sum(axis=1))
    drill = _drill(frame[DRILL], where, lines) if DRILL in frame.columns else None
    sessions = _sessions(frame, where, lines)
    _check_times(time, sessions, where, lines, frame)
    context_names = [c for c in frame.columns if c not in KNOWN_COLUMNS]
    context = pd.DataFrame(
        {c: _context_column(frame[c].reset_index(drop=True)) for c in context_names}, index=pd.RangeIndex(len(frame))
    )
    warnings.extend(_unit_warnings(where, time, position, force, sessions, lines))
    for array in (time, position, *(a for a in (force, drill) if a is not None)):
        array.flags.writeable = False
    lines.flags.writeable = False
    return RawLog(name, time, position, force, drill, sessions, context, lines, content_hash, tuple(warnings))


def check_log_columns(columns: Sequence[str], where: str, what: str) -> list[str]:
    """Refuse a reserved column, a force given both as a magnitude and as components, or an incomplete set of
    components, in ``columns`` (lower case) of a log or a stream's header (``what`` names it in the message).
    Returns the force components present (none or all three)."""
    for column in RESERVED:
        if column in columns:
            raise InputError(
                f"{where}: column {quote(column)} is reserved in a raw log (strokes are what segmentation "
                "produces); rename or remove it."
            )
    components = [c for c in FORCE_COMPONENTS if c in columns]
    if FORCE in columns and components:
        raise InputError(
            f"{where}: {what} has both 'force' and {quote(components[0])}; give the force either as one "
            "magnitude (force) or as components (force_x, force_y, force_z), not both."
        )
    if components and len(components) != 3:
        absent = next(c for c in FORCE_COMPONENTS if c not in components)
        raise InputError(
            f"{where}: force components need all three of force_x, force_y, force_z; {quote(absent)} is missing."
        )
    return components


def _canonical(name: str) -> str:
    lowered = name.lower()
    return lowered if lowered in KNOWN_COLUMNS or lowered in RESERVED else name


def _numeric(frame: pd.DataFrame, column: str, where: str, lines: np.ndarray) -> np.ndarray:
    # The stroke loader's number parsing and wording (text in a number column, empty/NaN, infinite values).
    values = numeric_column(frame[column], column, where, lines).to_numpy(dtype=np.float64, copy=True)
    return values


def _drill(column: pd.Series, where: str, lines: np.ndarray) -> np.ndarray:
    text = column.map(lambda v: "" if v is None or (isinstance(v, float) and np.isnan(v)) else str(v).strip())
    mapped = text.str.lower().map(DRILL_SPELLINGS)
    bad = mapped.isna().to_numpy()
    if bad.any():
        row = int(np.flatnonzero(bad)[0])
        raise InputError(
            f"{where}: column 'drill' has {quote(text.iloc[row])} on line {lines[row]} ({count_text(int(bad.sum()), 'such cell')}); "
            "write the drill state as 1/0, on/off, true/false or yes/no."
        )
    return mapped.to_numpy(dtype=bool)


def _sessions(frame: pd.DataFrame, where: str, lines: np.ndarray) -> tuple[SessionSpan, ...]:
    present = [c for c in SESSION_COLUMNS if c in frame.columns]
    n = len(frame)
    if not present:
        return (SessionSpan(None, None, 0, n),)
    ids = {
        c: frame[c].map(lambda v: "" if v is None or (isinstance(v, float) and np.isnan(v)) else str(v).strip())
        for c in present
    }
    for column, values in ids.items():
        empty = np.flatnonzero(values.to_numpy() == "")
        if empty.size:
            raise InputError(
                f"{where}: column {quote(column)} is empty on line {lines[empty[0]]} "
                f"({count_text(empty.size, 'empty cell')}); give every sample its {column}."
            )
    keys = list(zip(*(ids[c].tolist() for c in present), strict=True))
    change = np.flatnonzero([keys[i] != keys[i - 1] for i in range(1, n)]) + 1 if n > 1 else np.array([], int)
    starts = np.concatenate([[0], change]).astype(int)
    stops = np.concatenate([change, [n]]).astype(int)
    spans: list = []
    seen: dict[tuple, int] = {}
    for start, stop in zip(starts, stops, strict=True):
        key = keys[start]
        if key in seen:
            shown = "/".join(key)
            raise InputError(
                f"{where}: session {quote(shown)} appears again on line {lines[start]} after other sessions (first "
                f"block ends on line {lines[seen[key] - 1]}); keep each session's samples together (sort the log "
                "by participant, session and time)."
            )
        seen[key] = stop
        values = dict(zip(present, key, strict=True))
        spans.append(SessionSpan(values.get("participant"), values.get("session"), int(start), int(stop)))
    return tuple(spans)


def _check_times(
    time: np.ndarray, sessions: tuple[SessionSpan, ...], where: str, lines: np.ndarray, frame: pd.DataFrame
) -> None:
    for span in sessions:
        step = np.diff(time[span.start : span.stop])
        bad = np.flatnonzero(step <= 0)
        if not bad.size:
            continue
        row = span.start + int(bad[0]) + 1
        inside = "" if span.participant is None and span.session is None else f" (session {quote(span.label)})"
        if step[bad[0]] == 0:
            raise InputError(
                f"{where}: time {time[row]:g} on line {lines[row]} repeats line {lines[row - 1]}{inside}; remove the "
                "duplicate sample (time stamps must increase strictly)."
            )
        raise InputError(
            f"{where}: time goes back from {time[row - 1]:g} to {time[row]:g} on line {lines[row]}{inside}; sort "
            "the samples by time (time stamps must increase strictly)."
        )


def _context_column(column: pd.Series) -> pd.Series:
    # Numbers stay numbers (so a numeric context such as magnification is one in the stroke table); text is kept.
    try:
        return pd.to_numeric(column)
    except (ValueError, TypeError):
        return column.map(lambda v: "" if v is None or (isinstance(v, float) and np.isnan(v)) else str(v).strip())


def _median_interval(time: np.ndarray, sessions: tuple[SessionSpan, ...]) -> float:
    steps = np.concatenate([np.diff(time[s.start : s.stop]) for s in sessions] or [np.array([])])
    if steps.size == 0:
        return float("nan")
    return float(np.median(steps))


def _unit_warnings(
    where: str,
    time: np.ndarray,
    position: np.ndarray,
    force: np.ndarray | None,
    sessions: tuple[SessionSpan, ...],
    lines: np.ndarray,
) -> list[str]:
    """Usable but suspicious: gaps, a rate outside the tuned range, magnitudes that suggest other units."""
    warnings = []
    interval = _median_interval(time, sessions)
    if np.isfinite(interval):
        if interval >= 1.0:
            warnings.append(
                f"{where}: the median interval between samples is {interval:g} 'seconds'; if time is in "
                "milliseconds, divide it by 1000 (segmentation expects seconds)."
            )
        elif not RATE_RANGE[0] <= 1.0 / interval <= RATE_RANGE[1]:
            warnings.append(
                f"{where}: the log is sampled at about {1.0 / interval:.3g} Hz; segmentation is designed and "
                "measured for 15-100 Hz, so strokes may be missed or split."
            )
        gaps: list = []
        for span in sessions:
            step = np.diff(time[span.start : span.stop])
            gaps.extend(span.start + int(i) for i in np.flatnonzero(step > GAP_FACTOR * interval))
        if gaps and interval < 1.0:
            warnings.append(
                f"{where}: {count_text(len(gaps), 'gap')} in the sampling longer than {GAP_FACTOR:g} x the median interval "
                f"({interval:.3g} s), first after line {lines[gaps[0]]}; no stroke spans a gap longer than the "
                "segmentation's max_gap."
            )
    extent = float(np.max(position.max(axis=0) - position.min(axis=0))) if len(position) else 0.0
    duration = float(sum(time[s.stop - 1] - time[s.start] for s in sessions))
    if duration >= 1.0 and 0 < extent < 0.5:
        warnings.append(
            f"{where}: the drill tip moves within {extent:.3g} units in {duration:.3g} s; if x, y, z are in "
            "metres, multiply them by 1000 (positions are expected in mm)."
        )
    elif extent > 5000:
        warnings.append(
            f"{where}: the drill tip spans {extent:.4g} units; if x, y, z are in micrometres, divide them by 1000 "
            "(positions are expected in mm)."
        )
    if force is not None and force.size and float(np.median(force)) > 20:
        warnings.append(
            f"{where}: the median force is {float(np.median(force)):.4g}; if force is in mN or grams-force, "
            "convert it to N (a drill tip presses with about 0.1-1.5 N)."
        )
    return warnings
