"""The Progress page's tables: two sessions of a trainee side by side (novice share, confidence, every metric
against the experts' range, the advice that recurs), and the cohort of trainees. Plain pandas from the library's
records, so they are tested without a running app; every session is rated by the one model given."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from nnfb import ModelBundle, StoredSession
from nnfb.plots.progress import Advice, top_advice
from ui.advice import span_text, value_text
from ui.widgets import column_title

TOP_ADVICE = 3


@dataclass(frozen=True)
class SessionView:
    """One stored session as the comparison shows it: its label, its strokes (original units, the model's
    metrics), its rating by the model and NNFB's advice counts."""

    label: str
    X: np.ndarray
    novice_share: float
    confidence: float
    advice: Mapping[Advice, int]
    n_novice: int


def experts_ranges(advice_ranges: Mapping[str, Any] | None, bundle: ModelBundle) -> dict[str, tuple[float, float]]:
    """Per metric, the experts' range a run records (``settings["advice_ranges"]``); empty without one."""
    if not advice_ranges:
        return {}
    return {
        name: (float(r["experts"][0]), float(r["experts"][1]))
        for name, r in advice_ranges["features"].items()
        if name in bundle.feature_names
    }


def metrics_side_by_side(
    bundle: ModelBundle, ranges: Mapping[str, tuple[float, float]], views: Sequence[SessionView]
) -> pd.DataFrame:
    """One row per metric: the experts' range, then per session the median of its strokes and the share of them
    inside the experts' range (how the trainee's strokes sit against what experts do)."""
    spreads = {name: hi - lo for name, (lo, hi) in ranges.items()}
    rows = []
    for j, spec in enumerate(bundle.schema.features):
        low, high = ranges.get(spec.name, (np.nan, np.nan))
        row: dict[str, Any] = {
            "metric": column_title(spec),
            "experts' range": span_text(bundle, spec.name, low, high) if np.isfinite(low) else "",
        }
        for view in views:
            values = view.X[:, j] if len(view.X) else np.empty(0)
            median = float(np.median(values)) if values.size else np.nan
            inside = float(np.mean((values >= low) & (values <= high))) if values.size and np.isfinite(low) else np.nan
            row[f"{view.label}: median"] = value_text(bundle, spec.name, median, spreads) if np.isfinite(median) else ""
            row[f"{view.label}: in experts' range"] = inside
        rows.append(row)
    return pd.DataFrame(rows)


def advice_words(bundle: ModelBundle, advice: Advice) -> str:
    """``Increase drill force (N)``."""
    feature, direction = advice
    name = column_title(bundle.schema[feature]) if feature in bundle.feature_names else feature
    return f"{direction.capitalize()} {name}"


def recurring_advice(bundle: ModelBundle, views: Sequence[SessionView], top: int = TOP_ADVICE) -> pd.DataFrame:
    """The advice NNFB gives most often in either session (up to ``top`` of each), with the share of each
    session's novice strokes that got it; advice given in both sessions is what recurs."""
    chosen: list[Advice] = []
    for view in views:
        for advice, _ in sorted(view.advice.items(), key=lambda item: (-item[1], item[0]))[:top]:
            if advice not in chosen:
                chosen.append(advice)
    rows = []
    for advice in chosen:
        row: dict[str, Any] = {"advice": advice_words(bundle, advice)}
        given = 0
        for view in views:
            count = int(view.advice.get(advice, 0))
            given += count > 0
            row[f"{view.label}: of novice strokes"] = count / view.n_novice if view.n_novice else np.nan
        row["recurs"] = "yes" if given == len(views) and len(views) > 1 else ""
        rows.append(row)
    return pd.DataFrame(rows, columns=["advice", *[f"{v.label}: of novice strokes" for v in views], "recurs"])


def under_review_trainee(ctx: Any) -> str | None:
    """The participant of the session under review (an :class:`~ui.context.AppContext`), when it has exactly one."""
    session = getattr(ctx, "session", None)
    if session is None or not len(session):
        return None
    ids = {p for p in session.column_or_none("participant") if p is not None}
    return str(next(iter(ids))) if len(ids) == 1 else None


def default_trainee(
    trainees: Sequence[str], sessions: Sequence[StoredSession], bundle: ModelBundle, under_review: str | None = None
) -> str:
    """The trainee the Progress page opens on: the one under review when the library has them; else the one with
    the most sessions the model can rate (recorded with its metrics), then the most sessions. (The most sessions
    alone opened an educator's own model on a sample trainee it cannot rate.)"""
    if under_review in trainees:
        return str(under_review)
    rateable = {t: 0 for t in trainees}
    total = {t: 0 for t in trainees}
    wanted = set(bundle.feature_names)
    for s in sessions:
        if s.trainee in total:
            total[s.trainee] += 1
            rateable[s.trainee] += wanted <= set(s.feature_names)
    return max(trainees, key=lambda t: (rateable[t], total[t]))


def cohort_frame(sessions: Sequence[StoredSession], ratings: Mapping[int, tuple[float, float]]) -> pd.DataFrame:
    """One row per trainee: sessions stored and rated, the first and latest rated session's novice share (by the
    one model), the change, and the latest date. A trainee whose sessions the model cannot rate has blank cells."""
    by_trainee: dict[str, list[StoredSession]] = {}
    for s in sessions:
        if s.trainee:
            by_trainee.setdefault(s.trainee, []).append(s)
    rows = []
    for trainee, mine in by_trainee.items():
        rated = [s for s in mine if s.id in ratings]
        first = ratings[rated[0].id][0] if rated else np.nan
        last = ratings[rated[-1].id][0] if rated else np.nan
        rows.append(
            {
                "trainee": trainee,
                "sessions": len(mine),
                "rated": len(rated),
                "first session": rated[0].session if rated else "",
                "novice share, first": first,
                "latest session": rated[-1].session if rated else "",
                "novice share, latest": last,
                "change": _points(last - first) if len(rated) > 1 else "",
                "latest date": next((s.date for s in reversed(rated) if s.date), "") if rated else "",
            }
        )
    return pd.DataFrame(
        rows,
        columns=[
            "trainee",
            "sessions",
            "rated",
            "first session",
            "novice share, first",
            "latest session",
            "novice share, latest",
            "change",
            "latest date",
        ],
    )


def _points(change: float) -> str:
    """A change of a share in percentage points, never "−0": ``−12 points``, ``+3 points``, ``no change``."""
    points = int(round(change * 100))
    return f"{points:+d} points".replace("-", "−") if points else "no change"


def distinct_labels(sessions: Sequence[StoredSession]) -> list[str]:
    """The sessions' names as x labels, with the stored id where two share a name (e.g. the same session number in
    two procedures)."""
    names = [s.session for s in sessions]
    return [f"{s.session} (#{s.id})" if names.count(s.session) > 1 else s.session for s in sessions]


def advice_table(
    labels: Sequence[str],
    sessions: Sequence[StoredSession],
    counts: Sequence[Mapping[Advice, int]],
    novices: Sequence[int],
    feature_labels: Mapping[str, str],
) -> pd.DataFrame:
    """Per session: its strokes, how many are rated novice, and the advice NNFB gives most often (with its share of
    the novice strokes)."""
    rows = []
    for label, s, count, n in zip(labels, sessions, counts, novices, strict=True):
        top = top_advice(count)
        rows.append(
            {
                "session": label,
                "date": s.date or "",
                "strokes": s.n_strokes,
                "rated novice": n,
                "most frequent advice": ""
                if top is None
                else f"{top[0][1]} {feature_labels.get(top[0][0], top[0][0])}",
                "feature": "" if top is None else feature_labels.get(top[0][0], top[0][0]),
                "direction": "" if top is None else top[0][1],
                "of novice strokes": float("nan") if top is None or not n else top[1] / n,
            }
        )
    return pd.DataFrame(rows)
