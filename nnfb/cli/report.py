"""``python -m nnfb report (--model DIR | --train CSV [--train-rows N]) --session CSV --out REPORT.(html|csv|json)``

The format follows the extension of ``--out``; ``--debrief FILE.html`` also writes the one-page debrief. A report
is about one session: a file with several is refused unless ``--participant`` / ``--session-id`` pick one or
``--all-sessions`` asks for every session of its trainee. Feedback is generated in chunks of strokes with a
progress bar on standard error (hidden when stderr is not a terminal, or with ``--quiet``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from nnfb.cli import warn
from nnfb.cli.inputs import REPORT_KINDS, check_small_file, read_feedback_inputs, reading_progress
from nnfb.cli.options import INPUT_FILE, OUTPUT_FILE, Whole, add_method_options, add_session_source
from nnfb.cli.outputs import write_output
from nnfb.errors import InputError
from nnfb.text import names_text, quote

if TYPE_CHECKING:
    from nnfb.bundle import ModelBundle
    from nnfb.data import StrokeTable
    from nnfb.report import SessionPoint, StrokeDecision

CHUNK_SIZE = Whole(1, 1_000_000)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_session_source(parser, "the session to report on")
    parser.add_argument(
        "--out",
        required=True,
        type=OUTPUT_FILE,
        metavar="REPORT.html",
        help="where to write the report; .html, .csv or .json decides the format",
    )
    parser.add_argument(
        "--debrief",
        type=OUTPUT_FILE,
        metavar="DEBRIEF.html",
        help="also write the one-page debrief (an HTML page that prints on one A4/Letter page)",
    )
    pick = parser.add_argument_group("which session of the file")
    pick.add_argument("--participant", metavar="P", help="the trainee, when the file holds several")
    pick.add_argument(
        "--session-id", metavar="S", help="the session (its 'session' column), when the file holds several"
    )
    pick.add_argument(
        "--all-sessions",
        action="store_true",
        help="report on every session of the file's (or --participant's) trainee together",
    )
    add_method_options(parser)
    parser.add_argument(
        "--reference",
        type=INPUT_FILE,
        metavar="TRAIN.csv",
        help="labelled table for the experts' median in the charts (default: the --train table)",
    )
    parser.add_argument("--title", help="report title (default: participant and session)")
    parser.add_argument(
        "--note",
        default="",
        metavar="TEXT",
        help="the educator's note on the debrief (plain text, as long as fits its box on the page)",
    )
    parser.add_argument("--date", metavar="YYYY-MM-DD", help="the session's date, shown on the debrief")
    parser.add_argument(
        "--previous",
        action="append",
        default=[],
        type=INPUT_FILE,
        metavar="SESSION.csv",
        help="an earlier session of the trainee (repeatable, oldest first): the debrief shows the "
        "novice share's trend, each rated by the same model",
    )
    parser.add_argument(
        "--decisions",
        type=INPUT_FILE,
        metavar="DECISIONS.json",
        help="the educator's decisions: a JSON list of {row, action (accept|reject|edit), method, "
        'changes, note, educator, decided_at}, e.g. a report\'s own "decisions"',
    )
    parser.add_argument(
        "--chunk-size",
        type=CHUNK_SIZE,
        default=None,
        metavar="N",
        help=f"strokes per progress step, 1 to {CHUNK_SIZE.maximum:,} (default: the report's)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from nnfb.report import (
        DEFAULT_CHUNK_SIZE,
        MAX_NOTE,
        ReportSource,
        build_report,
        feedback_in_chunks,
        format_for_path,
        render_report,
        select_sessions,
        table_sessions,
    )
    from nnfb.report.sessions import describe

    # Before any work: a wrong extension or option should fail at once.
    fmt = format_for_path(args.out)
    if args.debrief is not None and format_for_path(args.debrief) != "html":
        raise InputError(f"--debrief {quote(args.debrief)}: the debrief is an HTML page; end the name with .html.")
    chunk_size = DEFAULT_CHUNK_SIZE if args.chunk_size is None else args.chunk_size
    if len(args.note) > MAX_NOTE:
        raise InputError(f"--note has {len(args.note):,} characters; keep it to {MAX_NOTE:,} (it must fit the page).")
    decisions = _read_decisions(args.decisions) if args.decisions else ()
    # The whole bundle whatever the methods (REPORT_KINDS): the report names its model, and its printed command
    # must give the same one.
    inputs = read_feedback_inputs(args, outputs={"--out": args.out, "--debrief": args.debrief}, kinds=REPORT_KINDS)
    bundle, n_methods = inputs.bundle, len(inputs.methods)
    groups = table_sessions(inputs.session)
    if len(groups) > 1 and args.participant is None and args.session_id is None and not args.all_sessions:
        raise InputError(
            f"{quote(args.session or args.log)} holds {describe(groups)}; a report is about one session: pick one with "
            "--participant/--session-id, or report every session of one trainee with --all-sessions."
        )
    session = select_sessions(
        inputs.session, participant=args.participant, session=args.session_id, all_sessions=args.all_sessions
    )
    history = [point for path in args.previous for point in _previous(path, bundle, session)]
    reference = None
    if args.reference or args.train:
        from nnfb.data import load_strokes

        reference = load_strokes(
            args.reference or args.train, schema=args.schema or None, features=bundle.feature_names, require_labels=True
        )
    from tqdm import tqdm

    with tqdm(
        total=len(session) * n_methods,
        desc="feedback",
        unit="stroke",
        file=sys.stderr,
        disable=args.quiet or None,
        leave=False,
    ) as bar:
        run_ = feedback_in_chunks(
            bundle,
            session,
            **inputs.feedback_kwargs(),
            chunk_size=chunk_size,
            on_progress=lambda n: bar.update(n * n_methods),
        )
    source = ReportSource(
        model_dir=args.model,
        training=args.train,
        train_rows=args.train_rows,
        model_seed=args.seed,
        schema=args.schema,
        session=args.session or args.log,
        picked=args.participant is not None or args.session_id is not None,
        reference=args.reference,
        log=args.log is not None,  # --session and --log are exclusive
        previous=tuple(str(path) for path in args.previous),
        decisions=args.decisions,
        title=args.title,
        note=args.note,
        date=args.date,
    )
    report = build_report(
        bundle,
        session,
        run_,
        reference,
        title=args.title,
        all_sessions=args.all_sessions,
        history=history,
        note=args.note,
        decisions=decisions,
        source=source,
        session_date=args.date,
    )
    for message in report.warnings:
        warn(message)
    write_output(render_report(report, fmt), args.out)
    if args.debrief is not None:
        write_output(render_report(report, "debrief"), args.debrief)
    return 0


def _read_decisions(path: str) -> tuple[StrokeDecision, ...]:
    from nnfb.report import StrokeDecision

    check_small_file(path, "--decisions", "the decisions' JSON file")
    try:
        records = json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError(f"--decisions {quote(path)} does not exist; give the decisions' JSON file.") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise InputError(
            f"--decisions {quote(path)} is not a JSON file ({type(err).__name__}); give a JSON list of decisions."
        ) from None
    if isinstance(records, dict) and isinstance(records.get("decisions"), list):
        records = records["decisions"]  # a report's own JSON
    if not isinstance(records, list) or not all(isinstance(r, dict) for r in records):
        raise InputError(f"--decisions {quote(path)} must hold a JSON list of decision objects.")
    try:
        return tuple(StrokeDecision.from_dict(r) for r in records)
    except (KeyError, TypeError, ValueError) as err:
        raise InputError(
            f"--decisions {quote(path)}: a decision is incomplete ({type(err).__name__}: {err}); "
            "each needs row and action."
        ) from None


def _previous(path: str, bundle: ModelBundle, session: StrokeTable) -> list[SessionPoint]:
    """One point per session of an earlier file: its share of strokes the model rates novice.

    The trend is the trainee's own: a session of another participant (when both files name one), or the strokes
    of ``session`` itself, is refused with what it is."""
    from nnfb.data import load_strokes
    from nnfb.report import SessionPoint, table_sessions
    from nnfb.report.sessions import trainees
    from nnfb.results import NOVICE_THRESHOLD
    from nnfb.store import date_from_name

    table = load_strokes(path, features=bundle.feature_names, schema=bundle.schema, progress=reading_progress(path))
    date = date_from_name(Path(path).name)
    novice = bundle.expert_probability(table.X) < NOVICE_THRESHOLD if len(table) else None
    people = [p for p in trainees(table_sessions(session)) if p is not None]
    points = []
    for group in table_sessions(table):
        if novice is None or not len(group.rows):
            continue
        if group.participant is not None and people and group.participant not in people:
            raise InputError(
                f"--previous {quote(path)} is a session of {quote(group.participant)}, and this report is about "
                f"{names_text(people)}; the debrief's trend compares a trainee's own sessions: give their earlier "
                "sessions."
            )
        if table.subset(group.rows).fingerprint == session.fingerprint:
            raise InputError(
                f"--previous {quote(path)} holds the strokes of the session this report is about "
                f"({group.label}); give an earlier session."
            )
        points.append(SessionPoint(group.session or Path(path).stem, date, float(novice[group.rows].mean())))
    return points
