"""The protocol's results: frozen records per method, fold and run, and their strict-JSON file format."""

from __future__ import annotations

import json
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, ClassVar, Self

import numpy as np

from nnfb.errors import InputError
from nnfb.export import plain_floats
from nnfb.text import quote
from nnfb.version import __version__

RESULTS_FORMAT = "nnfb-benchmark"
RESULTS_FORMAT_VERSION = 1


@dataclass(frozen=True)
class _Record:
    """A frozen result that converts to a plain dict (fields in declaration order) and back.

    ``from_dict`` converts each value to its field's type (records inside tuples included); a missing key is
    a ``KeyError`` unless ``_json_defaults`` gives it (files written by older versions). ``None`` stays ``None``:
    that is how strict JSON holds a NaN (see :func:`results_to_json`).
    """

    _json_defaults: ClassVar[Mapping[str, Any]] = {}

    def to_dict(self) -> dict[str, Any]:
        return {f.name: _plain(getattr(self, f.name)) for f in fields(self)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Self:
        hints = typing.get_type_hints(cls)
        values = {}
        for f in fields(cls):
            raw = cls._json_defaults[f.name] if f.name not in data and f.name in cls._json_defaults else data[f.name]
            values[f.name] = _typed(hints[f.name], raw)
        return cls(**values)


def _plain(value: Any) -> Any:
    if isinstance(value, _Record):
        return value.to_dict()
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _typed(annotation: Any, raw: Any) -> Any:
    if raw is None:
        return None
    origin = typing.get_origin(annotation)
    if origin is tuple:
        item = typing.get_args(annotation)[0]
        if isinstance(item, type) and issubclass(item, _Record):
            return tuple(item.from_dict(entry) for entry in raw)
        return tuple(raw)
    if origin is dict:
        return dict(raw)
    if annotation in (str, int, float):
        return annotation(raw)
    return raw


@dataclass(frozen=True, kw_only=True)
class MethodScores(_Record):
    """One method on one fold. Shares are in [0, 1]; seconds are per stroke; distances in scaled units."""

    method: str
    params: dict[str, Any]
    n_strokes: int
    effectiveness: dict[str, float]
    seconds_mean: float
    seconds_std: float
    latency_mean: float
    latency_std: float
    mean_changes: float
    mean_l1: float
    violations: int
    violation_examples: tuple[str, ...]
    plausibility: float
    own_share_expert: float
    own_mean_p_after: float
    share_inside_experts: float = float("nan")
    share_on_edge: float = float("nan")
    median_change_iqr: float = float("nan")

    _json_defaults: ClassVar[Mapping[str, Any]] = {
        "violation_examples": (),
        "share_inside_experts": None,
        "share_on_edge": None,
        "median_change_iqr": None,
    }

    @property
    def mean_effectiveness(self) -> float:
        """Mean effectiveness over the evaluation classifiers."""
        return float(np.mean(list(self.effectiveness.values())))


@dataclass(frozen=True, kw_only=True)
class FoldSplit:
    """Who a leave-one-novice-out fold held out and what it trained and tested on: what each of its training
    steps records (:class:`~nnfb.evaluation.steps.FoldFacts`) and its result keeps, declared once for both."""

    novice: str
    seed: int
    n_train: int
    n_test: int
    n_evaluated: int
    train_participants: tuple[str, ...]

    def split(self) -> dict[str, Any]:
        """These fields alone, by name (to pass them on to a record of the same fold)."""
        return {f.name: getattr(self, f.name) for f in fields(FoldSplit)}


@dataclass(frozen=True, kw_only=True)
class FoldResult(_Record, FoldSplit):
    """One leave-one-novice-out fold: who was held out, what trained (:class:`FoldSplit`, its first fields), and
    every method's scores."""

    baseline: dict[str, float]  # share of the *unchanged* test strokes each classifier already labels expert
    train_seconds: float
    methods: tuple[MethodScores, ...]

    def method(self, name: str) -> MethodScores:
        for scores in self.methods:
            if scores.method == name:
                return scores
        raise KeyError(name)


@dataclass(frozen=True, kw_only=True)
class ProtocolResult(_Record):
    """The whole protocol on one data set: its configuration and one :class:`FoldResult` per test novice."""

    dataset: str
    data_sha256: str = ""
    nnfb_version: str = __version__
    config: dict[str, Any]
    seconds: float
    folds: tuple[FoldResult, ...]

    # A file that does not say which version or data wrote it: unknown, not this version.
    _json_defaults: ClassVar[Mapping[str, Any]] = {"nnfb_version": "", "data_sha256": ""}

    @property
    def methods(self) -> tuple[str, ...]:
        return tuple(self.config["methods"])


def results_to_json(results: Sequence[ProtocolResult]) -> str:
    """Strict JSON (no NaN) of one or more protocol runs, as written by ``python -m nnfb benchmark --out``."""
    document = {
        "format": RESULTS_FORMAT,
        "format_version": RESULTS_FORMAT_VERSION,
        "nnfb_version": __version__,
        "results": [r.to_dict() for r in results],
    }
    return json.dumps(plain_floats(_finite(document)), indent=2, allow_nan=False, ensure_ascii=False)


def load_results(source: str | Path) -> tuple[ProtocolResult, ...]:
    """Read a results file written by :func:`results_to_json`; :class:`InputError` if it is not one."""
    path = Path(source)
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"Results file {quote(str(path))} does not exist; run 'python -m nnfb benchmark'.") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise InputError(f"Results file {quote(str(path))} is not readable JSON ({err}).") from err
    if not isinstance(document, dict) or document.get("format") != RESULTS_FORMAT:
        raise InputError(f"{quote(str(path))} is not an nnfb benchmark results file (wrong format tag).")
    try:
        return tuple(ProtocolResult.from_dict(r) for r in document["results"])
    except (KeyError, TypeError, ValueError) as err:
        raise InputError(f"{quote(str(path))} is a damaged benchmark results file ({type(err).__name__}).") from err


def _finite(value: Any) -> Any:
    """Replace NaN/inf (e.g. the std of an empty set) by None so that the JSON stays strict."""
    if isinstance(value, float):
        return value if np.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


__all__ = [
    "RESULTS_FORMAT",
    "RESULTS_FORMAT_VERSION",
    "FoldResult",
    "FoldSplit",
    "MethodScores",
    "ProtocolResult",
    "load_results",
    "results_to_json",
]
