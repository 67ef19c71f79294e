"""Fixtures of the report tests: a 60-stroke session of one novice with feedback by two methods, its report, the
same report with the educator's decisions, a note and earlier sessions, a file with several sessions, and a report
whose ids, feature names, title, note and file names are all spreadsheet/HTML attacks. Package scope: built once
per worker."""

from __future__ import annotations

from datetime import UTC, datetime

import numpy as np
import pytest

from nnfb.bundle import ModelBundle, train_bundle
from nnfb.constraints import FeedbackSettings
from nnfb.data import StrokeTable, validate_frame
from nnfb.feedback import generate_feedback
from nnfb.report import Report, SessionPoint, StrokeDecision, build_report, report_to_html
from nnfb.results import Change, FeedbackRun
from tests.conftest import make_table

HOSTILE = ['=HYPERLINK("http://x")', "<script>alert(1)</script>", "+1", "@SUM(A1)", "-2+3"]
HOSTILE_NOTE = "</textarea><script>alert('note')</script><img src=x onerror=alert(2)> **bold** [link](http://x)"
STAMP = datetime(2025, 1, 2, 3, 4, 5, tzinfo=UTC)
SETTINGS = FeedbackSettings.create(max_changes=1, bounds={"drill_force": (0.1, 0.9)}, frozen=["duration"])
HISTORY = (SessionPoint("S1", "2024-12-01", 0.9), SessionPoint("S2", "2024-12-15", 0.8))
NOTE = "Work on a steadier force near the facial nerve."


def one_session_rows(table: StrokeTable, participant: str = "N05", n: int = 60) -> np.ndarray:
    """The first ``n`` strokes of one novice's session (in the synthetic table each participant has one)."""
    return np.flatnonzero(np.asarray(table.column_or_none("participant")) == participant)[:n]


@pytest.fixture(scope="package")
def session(small_table: StrokeTable) -> StrokeTable:
    return small_table.subset(one_session_rows(small_table), name="session.csv")


@pytest.fixture(scope="package")
def run(small_bundle: ModelBundle, session: StrokeTable) -> FeedbackRun:
    return generate_feedback(
        small_bundle,
        session,
        methods=("nnfb", "exhaustive"),
        settings=SETTINGS,
        method_params={"nnfb": {"lam": 0.07}},
        random_state=3,
    )


@pytest.fixture(scope="package")
def report(small_bundle: ModelBundle, session: StrokeTable, run: FeedbackRun, small_table: StrokeTable) -> Report:
    return build_report(small_bundle, session, run, small_table, generated_at=STAMP)


@pytest.fixture(scope="package")
def html_text(report: Report) -> str:
    return report_to_html(report)


def make_decisions(run: FeedbackRun) -> tuple[StrokeDecision, ...]:
    """An accept, a reject (of the baseline) and an edit of three novice strokes."""
    novice = [r for r in run.results if r.method == "nnfb" and r.predicted_novice and r.changes]
    first, second, third = novice[:3]
    force = next(d.value for d in third.drivers if d.feature == "drill_force")
    return (
        StrokeDecision(
            first.row,
            "accept",
            "nnfb",
            note="Good: slow down here.",
            educator="Dr. A",
            decided_at="2025-01-02T10:00:00Z",
        ),
        StrokeDecision(second.row, "reject", "exhaustive", note="Not for this step.", educator="Dr. A"),
        StrokeDecision(
            third.row,
            "edit",
            "nnfb",
            changes=(Change("drill_force", force, 0.55),),
            note="Press harder.",
            educator="Dr. B",
            decided_at="2025-01-02T10:05:00Z",
        ),
    )


@pytest.fixture(scope="package")
def decided(small_bundle: ModelBundle, session: StrokeTable, run: FeedbackRun, small_table: StrokeTable) -> Report:
    """The report with decisions, the educator's note, earlier sessions and a date."""
    return build_report(
        small_bundle,
        session,
        run,
        small_table,
        generated_at=STAMP,
        history=HISTORY,
        note=NOTE,
        decisions=make_decisions(run),
        session_date="2025-01-02",
    )


@pytest.fixture(scope="package")
def several(small_table: StrokeTable) -> StrokeTable:
    """One trainee's three sessions in one file, 20 strokes each (P11-S1, P11-S2, P11-S3)."""
    rows = one_session_rows(small_table, "N06", 60)
    frame = small_table.frame.iloc[rows].reset_index(drop=True).copy()
    frame["participant"] = "P11"
    frame["session"] = [f"P11-S{1 + i // 20}" for i in range(60)]
    return validate_frame(frame, name="p11.csv", content_hash="p11")


@pytest.fixture(scope="package")
def hostile() -> Report:
    """A table whose participant ids, session ids, stroke ids and feature names are all spreadsheet/HTML attacks;
    the report's title and note and a decision's note and educator are attacks too."""
    frame = make_table(n=500, seed=1).frame.copy()
    frame = frame.rename(
        columns={
            "drill_force": HOSTILE[0],
            "straightness": HOSTILE[1],
            "duration": HOSTILE[2],
            "acceleration": HOSTILE[3],
        }
    )
    frame["participant"] = [
        HOSTILE[i % len(HOSTILE)] + ("E" if lab == "expert" else "N") for i, lab in enumerate(frame["label"])
    ]
    frame["session"] = "<img src=http://x/a.png onerror=alert(1)>"
    frame["stroke"] = [HOSTILE[i % len(HOSTILE)] + str(i) for i in range(len(frame))]
    table = validate_frame(frame.astype(str), name="<b>evil</b>.csv", content_hash="hostile")
    bundle = train_bundle(table, kinds=("nn",), params={"nn": {"hidden_size": 16, "max_epochs": 20}}, random_state=0)
    participants = np.asarray(table.column_or_none("participant"))
    rows = np.flatnonzero(participants == HOSTILE[0] + "N")[:40]  # one (participant, session): a formula
    session = table.subset(rows, name='=cmd|"/c calc"!A1.csv')
    run = generate_feedback(bundle, session, methods=("nnfb",), settings=FeedbackSettings.create(frozen=[HOSTILE[2]]))
    novice = [r for r in run.results if r.predicted_novice]
    decisions = (StrokeDecision(novice[0].row, "accept", note=HOSTILE_NOTE, educator="<b>Dr. X</b>"),) if novice else ()
    return build_report(
        bundle,
        session,
        run,
        table,
        title="<script>alert('title')</script>",
        generated_at=STAMP,
        note=HOSTILE_NOTE,
        decisions=decisions,
        history=[(HOSTILE[1], None, 0.5)],
    )
