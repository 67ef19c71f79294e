"""The report as JSON (one document) and as CSV (one row per stroke and method), and the CSV read back."""

from __future__ import annotations

import csv
import io
import json
import math
from typing import Any

import numpy as np
import pandas as pd

from nnfb.export import frame_to_csv, restore_cell, to_json
from nnfb.report.inputs import StrokeDecision
from nnfb.report.model import Report
from nnfb.results import Change

JSON_LAYOUT = """\
{
  "format": "nnfb-report", "format_version": 2,
  "summary": {"title", "session_name", "scope": "session" | "trainee", "participants": [...], "sessions": [...],
              "session_list": [{"participant", "session", "n_strokes", "n_novice", "novice_share", "time_start",
                                "time_end"}],
              "time_start", "time_end", "n_strokes", "n_novice", "novice_share", "n_labelled_novice",
              "primary_method", "methods": [...], "n_searched", "n_reached", "n_no_change",
              "outcomes": [{"method", "n_searched", "reached", "smaller_preferred", "not_reached", "no_change"}],
              "mean_p_expert_before", "mean_p_expert_after",
              "advice": [{"feature", "direction", "text", "count", "share"}], "generated_at"},
  "debrief": {"participants", "sessions", "session_date", "generated_at", "n_strokes", "n_novice",
              "novice_share", "outcomes": {...}, "history": [{"name", "date", "novice_share"}],
              "change_from_previous", "coaching": [{"feature", "direction", "count", "share", "range": {...},
              "example": {"row", "stroke", "message", "outcome", "p_expert_before", "p_expert_after"}}],
              "decisions": {"accept", "reject", "edit"}, "reviewed_by": [...], "note"},
  "settings": {"methods", "primary_method", "method_params": {method: {...}}, "lambda", "epsilon",
               "max_changes", "bounds": {feature: [lo, hi]}, "frozen": [...], "advice_range": "experts" | "data",
               "expert_quantile", "advice_ranges": {"policy", "expert_quantile", "features": {feature:
               {"valid", "experts", "applied", "source"}}},
               "effective_bounds": {feature: {"lower", "upper", "unit", "mutable", "derived", "source", "experts",
               "valid"}}, "random_state", "model_id", "nnfb_version", "report_nnfb_version", "threshold",
               "model_training": {...}, "source": {"model_dir", "training", "train_rows", "model_seed", "schema",
               "session", "picked", "reference", "log", "previous", "decisions", "title", "note", "date"}, "scope", "session": {"name", "sha256", "n_strokes", "participant",
               "session_id"}, "reference": {...} | null, "schema": {...}, "command": "python -m nnfb report ..."},
  "expert_ranges": [{"feature", "unit", "lower", "upper", "source", "experts": [lo, hi], "valid": [lo, hi],
                     "median"}],
  "strokes": [{"row", "stroke", "participant", "session", "time", "label", "p_expert", "values": {feature: v}}],
  "records": [ the records of `python -m nnfb feedback --format json` ],
  "decisions": [{"row", "stroke", "action", "suggested_by", "method", "changes": [...], "note", "educator",
                 "decided_at"}],
  "warnings": [...]
}"""

# The CSV's leading columns; then one "value:<feature>" and one "target:<feature>" column per feature. The
# "educator_*" columns hold the educator's decision on the row's suggestion (an edit's change is the educator's,
# never the method's: the method's own columns are unchanged).
CSV_COLUMNS = (
    "row",
    "stroke",
    "participant",
    "session",
    "time",
    "method",
    "model",
    "predicted_novice",
    "p_expert_before",
    "p_expert_after",
    "reached_expert",
    "outcome",
    "n_changes",
    "changes",
    "consequences",
    "message",
    "seconds",
    "optimal",
    "drivers",
    "alternatives",
    "educator_decision",
    "educator_decision_on",
    "educator_changes",
    "educator_note",
    "educator",
    "decided_at",
    "model_id",
    "params",
    "max_changes",
    "frozen",
    "bounds",
    "advice_range",
    "expert_quantile",
    "random_state",
    "nnfb_version",
)


# -- JSON -------------------------------------------------------------------------------------------------------
def report_to_json(report: Report) -> str:
    """Strict JSON (no NaN tokens) in the layout of :data:`JSON_LAYOUT`."""
    return to_json(_finite(report.to_dict()))


def _finite(value: Any) -> Any:
    """Replace NaN/±inf (e.g. a missing time) with None so that the JSON stays strict."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    if isinstance(value, np.generic):
        return _finite(value.item())
    return value


# -- CSV --------------------------------------------------------------------------------------------------------
def report_to_frame(report: Report) -> pd.DataFrame:
    """One row per (stroke, method): the record's fields, the stroke's values and the target, and the settings."""
    times = report.strokes["time"].to_numpy(dtype=float)
    names = report.feature_names
    settings = report.settings
    params = settings.get("method_params", {})
    placed = _decision_rows(report)
    rows = []
    for r in report.results:
        values = report.values[r.row]
        decision = placed.get((r.row, r.method))
        row = {
            "row": r.row,
            "stroke": r.stroke,
            "participant": r.participant,
            "session": r.session,
            "time": None if not math.isfinite(times[r.row]) else float(times[r.row]),
            "method": r.method,
            "model": r.model,
            **r.outcome_columns(),
            "changes": _json([c.to_dict() for c in r.changes]),
            "consequences": _json([c.to_dict() for c in r.consequences]),
            "message": r.message,
            "seconds": r.seconds,
            "optimal": r.optimal,
            "drivers": _json([d.to_dict() for d in r.drivers]),
            "alternatives": _json([a.to_dict() for a in r.alternatives]),
            "educator_decision": decision.action if decision else None,
            "educator_decision_on": decision.method if decision else None,
            "educator_changes": _json([c.to_dict() for c in decision.changes]) if decision else None,
            "educator_note": decision.note if decision else None,
            "educator": decision.educator if decision else None,
            "decided_at": decision.decided_at if decision else None,
            "model_id": settings.get("model_id"),
            "params": json.dumps(params.get(r.method, dict(r.params)), sort_keys=True, default=str),
            "max_changes": settings.get("max_changes"),
            "frozen": json.dumps(settings.get("frozen", []), ensure_ascii=False),
            "bounds": json.dumps(settings.get("bounds", {}), ensure_ascii=False),
            "advice_range": settings.get("advice_range"),
            "expert_quantile": settings.get("expert_quantile"),
            "random_state": settings.get("random_state"),
            "nnfb_version": settings.get("nnfb_version"),
        }
        for j, name in enumerate(names):
            row[f"value:{name}"] = float(values[j])
            row[f"target:{name}"] = r.target[j] if r.target else float(values[j])
        rows.append(row)
    columns = list(CSV_COLUMNS) + [f"{kind}:{n}" for n in names for kind in ("value", "target")]
    return pd.DataFrame(rows, columns=columns)


def _decision_rows(report: Report) -> dict[tuple[int, str], StrokeDecision]:
    """Which CSV row carries each decision: the row of the method it is about, else (an edit of no method in the
    report) the primary method's row of that stroke, else the stroke's first row."""
    methods: dict[int, list[str]] = {}
    for r in report.results:
        methods.setdefault(r.row, []).append(r.method)
    placed = {}
    for d in report.decisions:
        present = methods.get(d.row, [])
        if not present:
            continue
        primary = report.summary.primary_method
        method = d.method if d.method in present else (primary if primary in present else present[0])
        placed[(d.row, method)] = d
    return placed


def _json(value: Any) -> str:
    return json.dumps(_finite(value), ensure_ascii=False, allow_nan=False)


def report_to_csv(report: Report) -> str:
    """CSV text, one row per (stroke, method); any text cell a spreadsheet would run as a formula is quoted."""
    return frame_to_csv(report_to_frame(report))


def records_from_csv(text: str) -> list[dict[str, Any]]:
    """Read :func:`report_to_csv` output back into the records of ``feedback --format json`` (exact values)."""
    reader = csv.DictReader(io.StringIO(text))
    records = []
    for raw in reader:
        cell = {restore_cell(k): restore_cell(v) for k, v in raw.items()}
        records.append(
            {
                "stroke": cell["stroke"],
                "participant": cell["participant"] or None,
                "method": cell["method"],
                "predicted_novice": cell["predicted_novice"] == "True",
                "p_expert_before": float(cell["p_expert_before"]),
                "p_expert_after": float(cell["p_expert_after"]),
                "changes": json.loads(cell["changes"]),
                "message": cell["message"],
                "seconds": float(cell["seconds"]),
                "reached_expert": cell["reached_expert"] == "True",
                "drivers": json.loads(cell["drivers"]),
                "alternatives": json.loads(cell["alternatives"]),
                "session": cell["session"] or None,
                "row": int(cell["row"]),
                "model": cell["model"],
                "optimal": None if cell["optimal"] == "" else cell["optimal"] == "True",
                "outcome": cell["outcome"],
                "consequences": json.loads(cell["consequences"]),
            }
        )
    return records


def decisions_from_csv(text: str) -> list[StrokeDecision]:
    """The educator's decisions of a :func:`report_to_csv` file, in row order (the inverse of its ``educator_*``
    columns)."""
    reader = csv.DictReader(io.StringIO(text))
    decisions = []
    for raw in reader:
        cell = {restore_cell(k): restore_cell(v) for k, v in raw.items()}
        if not cell.get("educator_decision"):
            continue
        decisions.append(
            StrokeDecision(
                row=int(cell["row"]),
                action=cell["educator_decision"],
                method=cell["educator_decision_on"] or None,
                changes=tuple(Change.from_dict(c) for c in json.loads(cell["educator_changes"] or "[]")),
                note=cell["educator_note"],
                educator=cell["educator"] or None,
                decided_at=cell["decided_at"] or None,
                stroke=cell["stroke"],
            )
        )
    return sorted(decisions, key=lambda d: d.row)
