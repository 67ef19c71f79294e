"""Cells into numbers and label codes, and what is wrong with them: text where a number is expected, empty cells,
values beyond the 32-bit float range, unreadable labels (each counted over every chunk, the first one named);
values outside the schema's bounds and strokes with equal values but both labels (kept, with a warning)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from nnfb.errors import InputError
from nnfb.limits import MAX_VALUE
from nnfb.schema import Schema
from nnfb.text import count_text, format_value, names_text, quote, range_text, with_unit

_MISSING_TEXT = ("", "nan", "na", "n/a", "null", "none")
_GOLDEN = np.uint64(0x9E3779B97F4A7C15)


@dataclass
class _BadCells:
    """Cells with one kind of problem so far, chunk after chunk: how many, and the first one's line (and text)."""

    count: int = 0
    line: int = 0
    value: str = ""

    def note(self, bad: np.ndarray, lines: np.ndarray, text: Callable[[int], str] | None = None) -> None:
        """Count the cells ``bad`` marks; if none was counted before, keep the first one's line (and ``text(row)``)."""
        if not bad.any():
            return
        if not self.count:
            row = int(np.flatnonzero(bad)[0])
            self.line = int(lines[row])
            if text is not None:
                self.value = text(row)
        self.count += int(bad.sum())


@dataclass
class _NumberProblems:
    """What is wrong with one numeric column so far, chunk after chunk: the first of each kind and how many."""

    boolean: bool = False
    text: _BadCells = field(default_factory=_BadCells)
    missing: _BadCells = field(default_factory=_BadCells)
    large: _BadCells = field(default_factory=_BadCells)

    def note(self, missing: np.ndarray, large: np.ndarray, lines: np.ndarray) -> None:
        self.missing.note(missing, lines)
        self.large.note(large, lines)

    def check(self, name: str, where: str) -> None:
        """Raise the column's first problem, in the order: true/false values, text, missing, too large."""
        if self.boolean:
            raise InputError(f"{where}: column {quote(name)} holds true/false values; it must hold numbers.")
        if self.text.count:
            raise InputError(
                f"{where}: column {quote(name)} has text {quote(self.text.value)} on line {self.text.line} where a "
                f"number is expected ({count_text(self.text.count, 'such cell')}); fix or remove those rows."
            )
        if self.missing.count:
            raise InputError(
                f"{where}: column {quote(name)} has {count_text(self.missing.count, 'empty or NaN value')}, first on line "
                f"{self.missing.line}; fill them in or remove those rows."
            )
        if self.large.count:
            raise InputError(
                f"{where}: column {quote(name)} has {count_text(self.large.count, 'infinite or too large value')}, first on line "
                f"{self.large.line}; replace them with finite numbers within ±{MAX_VALUE:.2g}."
            )


@dataclass
class _LabelProblems(_BadCells):
    """Unreadable labels so far: the first one, how many, and the five smallest distinct spellings seen."""

    seen: set[str] = field(default_factory=set)

    def check(self, where: str) -> None:
        if not self.count:
            return
        if self.value == "":
            raise InputError(
                f"{where}: column 'label' is empty on line {self.line} "
                f"({count_text(self.count, 'unlabelled or unreadable cell')}); label every stroke expert or novice (or 1/0), or remove those rows."
            )
        raise InputError(
            f"{where}: column 'label' has unexpected value {quote(self.value)} on line {self.line} "
            f"({count_text(self.count, 'such cell')}; values seen: {names_text(sorted(self.seen))}); use expert/novice "
            "or 1/0."
        )


def _column_numbers(
    column: pd.Series | np.ndarray, shown: np.ndarray | None, lines: np.ndarray, problems: _NumberProblems
) -> np.ndarray:
    """One column (or one chunk of it) as float64, with what is wrong noted in ``problems``; ``shown`` is the
    text to quote for a bad cell when ``column`` was rewritten (decimal commas)."""
    if isinstance(column, pd.Series) and pd.api.types.is_bool_dtype(column):
        problems.boolean = True
        return np.zeros(len(column))
    if isinstance(column, pd.Series) and pd.api.types.is_numeric_dtype(column):
        values: Any = column.to_numpy(dtype=np.float64, na_value=np.nan)
    elif (values := _all_numbers(np.asarray(column, dtype=object))) is not None:
        pass
    else:
        text = (
            pd.Series(np.asarray(column, dtype=object))
            .map(lambda v: "" if v is None or (isinstance(v, float) and np.isnan(v)) else str(v))
            .astype(object)
            .str.strip()
        )
        values = pd.to_numeric(text, errors="coerce")
        bad = values.isna().to_numpy() & ~text.str.lower().isin(_MISSING_TEXT).to_numpy()
        problems.text.note(bad, lines, lambda row: text.iloc[row] if shown is None else str(shown[row]).strip())
    array = _as_floats(values)
    missing = np.isnan(array)
    problems.note(missing, ~(np.abs(array) <= MAX_VALUE) & ~missing, lines)
    return array


def _as_floats(values: Any) -> np.ndarray:
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            return np.asarray(values, dtype=np.float64)
    except (OverflowError, ValueError, TypeError):  # e.g. a 400-digit integer, which pandas keeps as a Python int
        return np.array([_to_float(v) for v in np.asarray(values, dtype=object)], dtype=np.float64)


def _to_float(value: object) -> float:
    try:
        return float(value)  # type: ignore[arg-type]
    except OverflowError:
        return float("inf") if value > 0 else float("-inf")  # type: ignore[operator]
    except (TypeError, ValueError):
        return float("nan")


def _all_numbers(cells: np.ndarray) -> Any:
    """The cells as numbers if every one parses (the common case, fast), else None to explain what failed."""
    try:
        return pd.to_numeric(cells)
    except (ValueError, TypeError, OverflowError):
        return None


def _contradiction_warnings(X: np.ndarray, labels: np.ndarray, lines: np.ndarray) -> list[str]:
    """One warning when strokes with exactly the same feature values carry both labels (no model can separate
    them), saying how many strokes and where the first pair is."""
    n = len(X)
    if n < 2:
        return []
    # Rows hashed (equal rows, equal keys) and sorted by key: equal rows are neighbours, and a run of equal keys
    # with both labels holds the candidate rows.
    keys = _row_keys(X)
    order = np.argsort(keys, kind="stable")
    keys = keys[order]
    starts = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
    del keys
    sorted_labels = labels[order]
    both = np.minimum.reduceat(sorted_labels, starts) != np.maximum.reduceat(sorted_labels, starts)
    if not both.any():
        return []
    candidates = np.sort(order[np.repeat(both, np.diff(np.r_[starts, n]))])
    # A hash may collide, values cannot: group the candidates by their exact values.
    rows = np.ascontiguousarray(X[candidates] + 0.0)
    _, group = np.unique(
        rows.view(np.dtype((np.void, rows.dtype.itemsize * rows.shape[1]))).ravel(), return_inverse=True
    )
    group = group.ravel()
    mixed = pd.Series(labels[candidates]).groupby(group).transform("nunique").to_numpy() > 1
    if not mixed.any():
        return []
    involved = candidates[mixed]
    pair = candidates[group == group[mixed][0]]
    n_groups = len(np.unique(group[mixed]))
    return [
        f"{involved.size} strokes ({count_text(n_groups, 'group')} of equal feature values) are labelled both expert and novice, "
        f"first on lines {int(lines[pair[0]])} and {int(lines[pair[1]])}; no model can tell them apart, so check "
        "those labels (the model is trained on them as they are)."
    ]


def _row_keys(X: np.ndarray, block: int = 64) -> np.ndarray:
    """A 64-bit key per row, equal for rows of equal values (0.0 and -0.0 alike): each value mixed with its column
    (splitmix64), the row's mixed values combined by XOR. Vectorised over tiles of at most 64 columns and 2**20
    values, so a wide table costs a few array operations per 64 columns (not a call per column) and a long one a
    few megabytes of temporaries (not copies of the whole table)."""
    n, m = X.shape
    keys = np.zeros(n, dtype=np.uint64)
    rows = max(1, (1 << 20) // block)
    with np.errstate(over="ignore"):
        for start in range(0, m, block):
            columns = slice(start, min(m, start + block))
            salt = _GOLDEN * np.arange(columns.start + 1, columns.stop + 1, dtype=np.uint64)
            for first in range(0, n, rows):
                values = np.ascontiguousarray(X[first : first + rows, columns]) + 0.0
                z = values.view(np.uint64) + salt
                z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
                z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
                keys[first : first + rows] ^= np.bitwise_xor.reduce(z ^ (z >> np.uint64(31)), axis=1)
    return keys


_UNIT_HINT_ROWS = 5  # strokes, all outside a metric's range, that make the warning ask about the column's unit


def _range_text(lower: float | None, upper: float | None) -> str:
    """A valid range as the Tuning page writes it, to a precision that suits its span: "1.0–89.3", not
    "[1, 89.2912]" (a range taken from the training data's min/max has every digit of them)."""
    if lower is not None and upper is not None:
        return range_text(lower, upper, upper - lower)
    if lower is not None:
        return f"from {format_value(lower, abs(lower))}"
    return f"up to {format_value(upper, abs(upper))}" if upper is not None else "(none)"


def bounds_warnings(frame: pd.DataFrame, schema: Schema, lines: np.ndarray) -> list[str]:
    """One warning per feature with values outside the schema's range (kept: a trainee may exceed it)."""
    warnings = []
    for spec in schema.features:
        values = frame[spec.name].to_numpy(dtype=np.float64)
        outside = np.zeros(len(values), dtype=bool)
        if spec.lower is not None:
            outside |= values < spec.lower
        if spec.upper is not None:
            outside |= values > spec.upper
        if outside.any():
            allowed = _range_text(spec.lower, spec.upper)
            # Every value outside (a few strokes at least) is more likely a unit than a trainee: s for ms, m for mm.
            unit = (
                " Every value is outside it: is the column recorded in another unit"
                f"{f' (the range is in {spec.unit})' if spec.unit else ''}?"
                if outside.all() and len(values) >= _UNIT_HINT_ROWS
                else ""
            )
            warnings.append(
                f"Column {quote(spec.name)} has {count_text(int(outside.sum()), 'value')} outside its range {with_unit(allowed, spec.unit)}, "
                f"first on line {lines[int(np.flatnonzero(outside)[0])]}; they are kept as recorded, and feedback "
                f"searches from the value moved into the range.{unit}"
            )
    return warnings
