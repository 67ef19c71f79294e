"""The table builder: a header and chunks of rows (or a DataFrame) into a :class:`~nnfb.data.table.StrokeTable`,
the one place where the loader's rules live (which columns are features, ids, time and label, in what order the
problems are raised, and how the table is assembled)."""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import Any

import numpy as np
import pandas as pd

from nnfb.data.cells import (
    _all_numbers,
    _as_floats,
    _column_numbers,
    _contradiction_warnings,
    _LabelProblems,
    _NumberProblems,
    bounds_warnings,
)
from nnfb.data.parse import canonical_column, check_unique_columns, decimal_comma_text
from nnfb.data.table import _LABEL_NAMES, ID_COLUMNS, LABEL_COLUMN, LABEL_SPELLINGS, StrokeTable
from nnfb.errors import InputError
from nnfb.limits import MAX_COLUMNS, MAX_VALUE
from nnfb.schema import Schema
from nnfb.text import names_text, quote


class _TableBuilder:
    """Builds a :class:`StrokeTable` from a header and chunks of rows: the one place where the loader's rules live.

    The header decides each column's role (feature, id, time, label or ignored) and is checked at once; a problem
    with the chosen features (one missing, a reserved name) is raised with the first row, so that a header-only file
    still says it has no strokes. Each chunk's cells are converted and stored as arrays, and what is wrong with them
    is counted (:class:`_NumberProblems`, :class:`_LabelProblems`); :meth:`finish` raises the first problem in the
    order the columns are checked (features in order, the label, the time), or assembles the table.
    """

    def __init__(
        self,
        columns: Sequence[object],
        *,
        name: str,
        schema: Schema | None,
        features: Sequence[str] | None,
        decimal_commas: bool = False,
        capacity: int = 0,
    ) -> None:
        self.name = name
        self.where = where = quote(name)
        self.schema = schema
        self.decimal_commas = decimal_commas
        if len(columns) > MAX_COLUMNS:
            raise InputError(
                f"{where} has {len(columns):,} columns, more than the {MAX_COLUMNS:,} nnfb reads; keep the feature, "
                "id and label columns (split a wider table into several files)."
            )
        canonical = [canonical_column(c) for c in columns]
        check_unique_columns(canonical, canonical, where)
        self.columns = canonical
        self.feature_names: list[str] = []
        self.warnings: list[str] = []
        # Without a model's or a schema's list, every other column is a candidate feature; one that holds no number
        # at all (ids such as 'trial_id', free-text notes) is then not a feature but ignored (see `finish`).
        self.features_given = features is not None or schema is not None
        self.plan_error: InputError | None = None
        try:
            self.feature_names = self._choose_features(features, schema)
        except InputError as err:
            self.plan_error = err
        index = {column: i for i, column in enumerate(canonical)}
        self.feature_at = [index[f] for f in self.feature_names]
        self.id_at = {c: index[c] for c in ID_COLUMNS if c in index and c != "time"}
        self.time_at = index.get("time")
        self.label_at = index.get(LABEL_COLUMN)
        self.numeric_at = self.feature_at + ([self.time_at] if self.time_at is not None else [])
        self.problems = {j: _NumberProblems() for j in self.numeric_at}
        self.label_problems = _LabelProblems()
        self.n_rows = 0
        self._numbers = _Rows(np.float64, len(self.numeric_at), capacity)  # features, then time
        self._labels = _Rows(np.int64, 0, capacity if self.label_at is not None else 0)
        self._ids: dict[str, list[pd.Series]] = {c: [] for c in self.id_at}
        self._lines = _Rows(np.int64, 0, capacity)

    def _choose_features(self, features: Sequence[str] | None, schema: Schema | None) -> list[str]:
        where = self.where
        candidates = [c for c in self.columns if c not in ID_COLUMNS and c != LABEL_COLUMN]
        wanted = list(features) if features is not None else (list(schema.names) if schema else None)
        if wanted is None:
            chosen = candidates
        else:
            wanted = [canonical_column(f) for f in wanted]
            reserved = [f for f in wanted if f in ID_COLUMNS or f == LABEL_COLUMN]
            if reserved:
                raise InputError(
                    f"{where}: {quote(reserved[0])} is an id or label column and cannot be a feature; give the model "
                    "features other than participant, session, stroke, time and label."
                )
            wanted_set = set(wanted)
            if len(wanted_set) != len(wanted):
                seen: set[str] = set()
                twice = next(f for f in wanted if f in seen or seen.add(f))  # type: ignore[func-returns-value]
                raise InputError(f"{where}: feature {quote(twice)} is listed twice; list each feature once.")
            present = set(self.columns)
            missing = [f for f in wanted if f not in present]
            if missing:
                near = _near_name(missing[0], [c for c in candidates if c not in wanted_set])
                raise InputError(
                    f"{where}: column {quote(missing[0])} is missing"
                    + (f" (and {len(missing) - 1} more)" if len(missing) > 1 else "")
                    + (
                        f"; the file has {quote(near)}, which differs only in case or spacing: rename it "
                        f"{quote(missing[0])}"
                        if near is not None
                        else ""
                    )
                    + f"; expected feature columns: {names_text(wanted)}. Rename or add the column."
                )
            extra = [c for c in candidates if c not in wanted_set]
            if extra:  # a wide file's list is cut: the warning stays one readable line
                # Without a model the schema's list decides: a schema written to freeze one metric drops the rest.
                why = (
                    "they are not features of this model."
                    if features is not None
                    else "the schema does not list them, so they are not trained on; to train on a metric column, "
                    'add it to the schema\'s "features".'
                )
                self.warnings.append(
                    f"Ignored column{'s' if len(extra) > 1 else ''} {names_text(extra, limit=10)}: {why}"
                )
            chosen = wanted
        if not chosen:
            raise InputError(
                f"{where} has no feature columns (only {names_text(self.columns)}); add numeric columns such as "
                "stroke_length or drill_force."
            )
        return chosen

    # -- chunks ---------------------------------------------------------------------------------------------------

    def add_rows(self, rows: list[list[str]], lines: Sequence[int]) -> None:
        """A chunk of CSV rows (lists of cell text, one per column) and the file line each starts on."""
        if self.plan_error is not None:
            raise self.plan_error
        block = np.empty((len(rows), len(self.columns)), dtype=object)
        block[:] = rows
        line_array = np.asarray(lines, dtype=np.int64)
        cells = block[:, self.numeric_at]
        shown = None
        if self.decimal_commas:  # "0,22" in a semicolon-separated file is 0.22
            shown = cells
            cells = np.array(decimal_comma_text(cells.ravel().tolist()), dtype=object).reshape(shown.shape)
        self._numbers.extend(self._convert_block(cells, shown, line_array))
        # Labels and ids repeat: each distinct cell is read once (factorize), then spread back to the rows.
        if self.label_at is not None:
            codes, distinct = pd.factorize(block[:, self.label_at])
            shown = pd.Series(distinct, dtype=object).str.strip()
            self._labels.extend(self._label_codes(shown, line_array, codes))
        for column, j in self.id_at.items():
            codes, distinct = pd.factorize(block[:, j])
            text = pd.Series(distinct, dtype=object).astype(str).str.strip()
            self._ids[column].append(pd.Series(text.array.take(codes)))
        self._lines.extend(line_array)
        self.n_rows += len(rows)

    def add_frame(self, frame: pd.DataFrame, lines: np.ndarray) -> None:
        """All rows of a DataFrame (any dtypes) as one chunk."""
        if self.plan_error is not None:
            raise self.plan_error
        numbers = np.empty((len(frame), len(self.numeric_at)), dtype=np.float64)
        for k, j in enumerate(self.numeric_at):
            numbers[:, k] = _column_numbers(frame.iloc[:, j], None, lines, self.problems[j])
        self._numbers.extend(numbers)
        if self.label_at is not None:
            column = frame.iloc[:, self.label_at]
            shown = column.map(lambda v: "" if v is None or (isinstance(v, float) and np.isnan(v)) else str(v).strip())
            self._labels.extend(self._label_codes(shown, lines))
        for name, j in self.id_at.items():
            self._ids[name].append(frame.iloc[:, j].astype(str).str.strip().reset_index(drop=True))
        self._lines.extend(lines)
        self.n_rows += len(frame)

    def _convert_block(self, cells: np.ndarray, shown: np.ndarray | None, lines: np.ndarray) -> np.ndarray:
        """The chunk's numeric cells as float64, in one conversion when every cell is a number (the common case,
        also for a wide header), else column by column to find and count what is wrong."""
        if cells.shape[1] == 0:
            return np.empty(cells.shape, dtype=np.float64)
        values = _all_numbers(cells.ravel())
        if values is None:
            out = np.empty(cells.shape, dtype=np.float64)
            for k, j in enumerate(self.numeric_at):
                out[:, k] = _column_numbers(
                    cells[:, k], None if shown is None else shown[:, k], lines, self.problems[j]
                )
            return out
        array = _as_floats(values).reshape(cells.shape)
        missing = np.isnan(array)
        large = ~(np.abs(array) <= MAX_VALUE) & ~missing
        if missing.any() or large.any():
            for k, j in enumerate(self.numeric_at):
                self.problems[j].note(missing[:, k], large[:, k], lines)
        return array

    def _label_codes(self, shown: pd.Series, lines: np.ndarray, codes: np.ndarray | None = None) -> np.ndarray:
        """Label codes of a chunk; ``shown`` holds the stripped cells, or with ``codes`` the distinct ones."""
        mapped = shown.str.lower().map(LABEL_SPELLINGS)
        bad_shown = mapped.isna().to_numpy()
        values = mapped.fillna(-1).to_numpy().astype(np.int64)
        if codes is not None:
            values, bad = values[codes], bad_shown[codes]
        else:
            bad = bad_shown
        if bad.any():
            problems = self.label_problems
            problems.note(bad, lines, lambda row: str(shown.iloc[row if codes is None else codes[row]]))
            problems.seen = set(sorted(problems.seen | set(shown[bad_shown]))[:5])
        return values

    # -- the table --------------------------------------------------------------------------------------------

    def finish(self, *, require_labels: bool, content_hash: str) -> StrokeTable:
        where = self.where
        if self.n_rows == 0:
            raise InputError(f"{where} has a header but no strokes; add at least one data row.")
        if self.plan_error is not None:
            raise self.plan_error
        if not self.features_given:
            self._drop_text_columns()
        for j, feature in zip(self.feature_at, self.feature_names, strict=True):
            self.problems[j].check(feature, where)
        labels = None
        if self.label_at is not None:
            self.label_problems.check(where)
            labels = self._labels.array()
        elif require_labels:
            raise InputError(
                f"{where}: column 'label' is missing; a training table needs a label column with expert/novice "
                "(or 1/0) per stroke."
            )
        if self.time_at is not None:
            self.problems[self.time_at].check("time", where)
        numbers = self._numbers.array()
        lines = self._lines.array()
        m = len(self.feature_names)
        frame = pd.DataFrame(
            numbers[:, :m] if numbers.shape[1] > m else numbers, columns=self.feature_names, copy=False
        )
        front: list[tuple[str, Any]] = [(c, pd.concat(self._ids[c], ignore_index=True)) for c in self.id_at]
        if self.time_at is not None:
            front.append(("time", numbers[:, m]))
        front.sort(key=lambda item: ID_COLUMNS.index(item[0]))
        if labels is not None:  # taken from two strings by code, never one Python string per row
            names = pd.Series([_LABEL_NAMES[code] for code in range(len(_LABEL_NAMES))], dtype=str)
            front.append((LABEL_COLUMN, names.array.take(labels)))
        for position, (column, values) in enumerate(front):
            frame.insert(position, column, values)
        warnings = list(self.warnings)
        schema = self.schema
        if schema is not None:
            schema = schema.restricted_to(self.feature_names)
            warnings.extend(bounds_warnings(frame, schema, lines))
        if labels is not None:
            warnings.extend(_contradiction_warnings(numbers[:, :m], labels, lines))
        return StrokeTable(frame, tuple(self.feature_names), labels, self.name, content_hash, tuple(warnings), schema)

    def _drop_text_columns(self) -> None:
        """Candidate features without a single number (every cell text or empty, some text) are not features: an
        id such as 'trial_id' or a notes column. They are ignored with one warning; a column mixing numbers and
        text stays a feature, and its text is refused as a typo would be."""
        text_columns = [
            k
            for k, j in enumerate(self.feature_at)
            if self.problems[j].text.count
            and not self.problems[j].boolean
            and self.problems[j].text.count + self.problems[j].missing.count >= self.n_rows
        ]
        if not text_columns:
            return
        names = [self.feature_names[k] for k in text_columns]
        keep = [k for k in range(len(self.feature_names)) if k not in text_columns]
        if not keep:
            raise InputError(
                f"{self.where} has no numeric feature columns: {names_text(names)} hold text, not numbers; add "
                "numeric columns such as stroke_length or drill_force."
            )
        self.warnings.append(
            f"Ignored column{'s' if len(names) > 1 else ''} {names_text(names, limit=10)}: they hold text, not numbers, so they are not features."
        )
        numbers = self._numbers.array()
        # The time column (if any) stays after the features.
        columns = keep + list(range(len(self.feature_names), numbers.shape[1]))
        self._numbers = _Rows(numbers.dtype, len(columns))
        self._numbers.extend(numbers[:, columns])
        self.feature_names = [self.feature_names[k] for k in keep]
        self.feature_at = [self.feature_at[k] for k in keep]


class _Rows:
    """A growing array of rows (``width`` values each, or scalars with width 0), filled chunk by chunk.

    With a ``capacity`` (an upper bound on the rows, e.g. the file's size over its columns) the array is allocated
    once: the operating system only backs the pages that are written, so an over-estimate costs no memory and no
    chunk is ever copied twice. Without one, or beyond it, the array doubles as needed.
    """

    def __init__(self, dtype: Any, width: int, capacity: int = 0) -> None:
        self.width = width
        self.data = np.empty(self._shape(max(capacity, 1)), dtype=dtype)
        self.size = 0

    def _shape(self, rows: int) -> tuple[int, ...]:
        return (rows, self.width) if self.width else (rows,)

    def extend(self, values: np.ndarray) -> None:
        end = self.size + len(values)
        if end > len(self.data):
            grown = np.empty(self._shape(max(end, 2 * len(self.data))), dtype=self.data.dtype)
            grown[: self.size] = self.data[: self.size]
            self.data = grown
        self.data[self.size : end] = values
        self.size = end

    def array(self) -> np.ndarray:
        return self.data[: self.size]


def _loose_name(name: str) -> str:
    return re.sub(r"[\s_\-]+", "_", name.strip()).casefold()


def _near_name(wanted: str, columns: Sequence[str]) -> str | None:
    """The column of ``columns`` whose name is ``wanted`` but for case, spaces, underscores or hyphens
    (``Grip_Force_N``, ``grip force N`` for ``grip_force_N``), if there is one: what a spreadsheet's edit does."""
    loose = _loose_name(wanted)
    return next((c for c in columns if _loose_name(c) == loose), None)
