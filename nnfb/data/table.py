"""The stroke table: what a loaded table is, the labels' codes (:data:`EXPERT`, :data:`NOVICE`, the one
definition of "expert = 1"), the id and label columns, and what a table needs to train a model on."""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import pandas as pd

from nnfb.errors import InputError
from nnfb.schema import Schema
from nnfb.text import quote

ID_COLUMNS = ("participant", "session", "stroke", "time")
LABEL_COLUMN = "label"
EXPERT, NOVICE = 1, 0
_LABEL_NAMES = {EXPERT: "expert", NOVICE: "novice"}  # as the frame stores them; codes are 0 and 1
LABEL_SPELLINGS = {"expert": EXPERT, "novice": NOVICE, "1": EXPERT, "0": NOVICE, "1.0": EXPERT, "0.0": NOVICE}
MIN_STROKES_PER_CLASS = 10


@dataclass(frozen=True, eq=False)
class StrokeTable:
    """A validated stroke table. ``frame`` keeps the id columns and the features in original units."""

    frame: pd.DataFrame
    feature_names: tuple[str, ...]
    labels: np.ndarray | None = None
    name: str = "table"
    content_hash: str = ""
    warnings: tuple[str, ...] = field(default_factory=tuple)
    schema: Schema | None = None

    @cached_property
    def X(self) -> np.ndarray:
        """Feature values, shape (n_strokes, n_features), float64, original units (read-only, computed once)."""
        values = self.frame.loc[:, list(self.feature_names)].to_numpy(dtype=np.float64, copy=True)
        values.flags.writeable = False  # shared by every caller: a stray in-place edit must fail loudly
        return values

    @cached_property
    def fingerprint(self) -> str:
        """The one content hash of a table: its columns, values and labels, whatever file they came from.

        ``content_hash`` identifies the source bytes; this identifies the strokes, so the same strokes saved with
        other line endings or quoting get the same fingerprint, and subsets of one file get different ones.
        """
        digest = hashlib.sha256(json.dumps([list(map(str, self.frame.columns)), list(self.feature_names)]).encode())
        digest.update(pd.util.hash_pandas_object(self.frame, index=False).to_numpy().tobytes())
        if self.labels is not None:
            digest.update(np.ascontiguousarray(self.labels, dtype=np.int64).tobytes())
        return digest.hexdigest()

    @property
    def has_labels(self) -> bool:
        return self.labels is not None

    @property
    def id_columns(self) -> tuple[str, ...]:
        return tuple(c for c in ID_COLUMNS if c in self.frame.columns)

    def __len__(self) -> int:
        return len(self.frame)

    def stroke_ids(self, rows: np.ndarray | Sequence[int] | None = None) -> list[str]:
        """A readable id per stroke (of ``rows``, positions, when given): the ``stroke`` column if present, else the
        1-based row number."""
        positions = range(len(self.frame)) if rows is None else [int(r) for r in rows]
        if "stroke" in self.frame.columns:
            return [str(v) for v in self._values("stroke", rows)]
        return [str(i + 1) for i in positions]

    def column_or_none(self, name: str, rows: np.ndarray | Sequence[int] | None = None) -> list[str | None]:
        """Column ``name`` as text (of ``rows``, positions, when given), ``None`` where it is empty or absent."""
        if name in self.frame.columns:
            return [None if pd.isna(v) else str(v) for v in self._values(name, rows)]
        return [None] * (len(self.frame) if rows is None else len(rows))

    def _values(self, name: str, rows: np.ndarray | Sequence[int] | None) -> list:
        # Only the rows asked for: feedback on one stroke of a long session must not convert the whole column.
        column = self.frame[name]
        return column.tolist() if rows is None else column.iloc[np.asarray(rows, dtype=np.int64)].tolist()

    def subset(self, rows: np.ndarray | Sequence[int], name: str | None = None) -> StrokeTable:
        """The same table restricted to ``rows`` (positions), e.g. one participant's strokes."""
        rows = np.asarray(rows, dtype=np.int64)
        # A subset is different data: give it its own hash, so caches and model ids never confuse the two.
        digest = hashlib.sha256(self.content_hash.encode() + rows.tobytes()).hexdigest()
        return StrokeTable(
            frame=self.frame.iloc[rows].reset_index(drop=True),
            feature_names=self.feature_names,
            labels=None if self.labels is None else self.labels[rows],
            name=name or self.name,
            content_hash=digest,
            warnings=self.warnings,
            schema=self.schema,
        )


def check_training_table(table: StrokeTable, min_per_class: int = MIN_STROKES_PER_CLASS) -> None:
    """A table a model can learn from: labelled, both classes, enough strokes of each, ranges a float can hold.

    One constant feature is allowed here (:func:`nnfb.bundle.train_bundle` freezes it with a warning); a table
    whose every feature is constant is not.
    """
    where = quote(table.name)
    if table.labels is None:
        raise InputError(f"{where}: column 'label' is missing; training needs expert/novice labels.")
    n_expert = int((table.labels == EXPERT).sum())
    n_novice = int((table.labels == NOVICE).sum())
    if n_expert == 0 or n_novice == 0:
        only = "expert" if n_novice == 0 else "novice"
        raise InputError(f"{where}: every stroke is labelled {only}; training needs both expert and novice strokes.")
    if min(n_expert, n_novice) < min_per_class:
        raise InputError(
            f"{where}: only {n_expert} expert and {n_novice} novice strokes; training needs at least "
            f"{min_per_class} of each class. Add more labelled strokes."
        )
    X = table.X
    with np.errstate(over="ignore", invalid="ignore"):
        span = X.max(axis=0) - X.min(axis=0)
    for j in np.flatnonzero(~np.isfinite(span)):
        raise InputError(
            f"{where}: column {quote(table.feature_names[j])} ranges from {X[:, j].min():g} to {X[:, j].max():g}, "
            "too wide to scale; check its unit or remove the extreme values."
        )
    if (span <= 0).all():
        raise InputError(f"{where}: every feature is constant; no model can be learned from it.")
