"""Feedback runs to the library's JSON columns and back: a loaded run equals the one saved."""

from __future__ import annotations

import json
from collections.abc import Sequence
from typing import Any

import numpy as np

from nnfb.results import FeedbackResult
from nnfb.store.records import StoredRun


def jsonable(value: Any) -> Any:
    """``value`` with tuples as lists and numpy scalars as Python numbers, as it reads back from JSON."""
    return json.loads(json.dumps(value, default=_json_default))


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (set, frozenset)):
        return sorted(value)
    raise TypeError(f"{type(value).__name__} is not JSON serialisable")


def canonical(value: Any) -> str:
    return json.dumps(value, sort_keys=True, default=_json_default)


def settings_match(stored: dict[str, Any], wanted: dict[str, Any]) -> bool:
    """Every key of ``wanted`` agrees with ``stored``; ``method_params`` agree per given method and parameter."""
    for key, value in wanted.items():
        if key == "method_params" and isinstance(value, dict):
            have = stored.get(key, {})
            if any(
                not isinstance(have.get(m), dict) or any(have[m].get(k, object()) != v for k, v in p.items())
                for m, p in value.items()
            ):
                return False
        elif stored.get(key, object()) != value:
            return False
    return True


def result_record(result: FeedbackResult) -> dict[str, Any]:
    """The CLI's JSON record plus what rebuilds the result exactly (its target stroke and method parameters)."""
    record = result.to_dict()
    record["target"] = list(result.target)
    record["params"] = [[k, v] for k, v in result.params]
    return jsonable(record)


def result_from_record(record: dict[str, Any]) -> FeedbackResult:
    return FeedbackResult.from_dict(record)


def _tupled(value: Any) -> Any:
    return tuple(_tupled(v) for v in value) if isinstance(value, list) else value


def stored_run(row: Sequence[Any]) -> StoredRun:
    """A ``feedback_runs`` row (id, session_id, methods_json, model_id, nnfb_version, seed, created_at,
    results_json, settings_json, model_hash) as its summary record."""
    return StoredRun(
        id=int(row[0]),
        session_id=int(row[1]),
        methods=tuple(json.loads(row[2])),
        model_id=row[3],
        nnfb_version=row[4],
        seed=row[5],
        created_at=row[6],
        n_results=len(json.loads(row[7])),
        settings=json.loads(row[8]),
        model_hash=row[9],
    )
