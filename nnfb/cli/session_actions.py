"""The actions of ``python -m nnfb sessions`` (see :mod:`nnfb.cli.sessions` for the command line): each takes
the parsed options, acts on the session library as the ``--educator`` given (or the local install) and returns the
exit status.
"""

from __future__ import annotations

import argparse
import json

from nnfb.cli.library_text import cell_text, column_table, say, short_cell, terminal_json
from nnfb.cli.outputs import require_stdout
from nnfb.errors import InputError
from nnfb.export import frame_to_csv
from nnfb.store import Actor, SessionStore, StoredSession, decisions_csv
from nnfb.store.files import check_output, write_text_atomic
from nnfb.text import count_text, quote


def _store(args: argparse.Namespace) -> SessionStore:
    require_stdout("sessions")
    return SessionStore(args.db)


def _open(args: argparse.Namespace, *, out: str | None = None) -> tuple[SessionStore, Actor | None]:
    """The library and the educator acting on it; ``out`` (a file to write) is checked first, before any work:
    never over the library or into a model bundle."""
    store = _store(args)
    if out is not None:
        check_output(out, library=store.path)
    return store, acting(store, args.educator)


def acting(store: SessionStore, name: str | None) -> Actor | None:
    """The actor ``--educator NAME`` names (with the role recorded for it), or ``None`` (the local install)."""
    if name is None:
        return None
    account = store.account(name)
    if account is None:
        raise InputError(
            f"--educator {quote(name)} is not an educator of {quote(str(store.path))}; "
            "'python -m nnfb accounts list' shows them, 'accounts add NAME' adds one."
        )
    return Actor(account.username, account.role)


def _output(args: argparse.Namespace, text: str, what: str) -> None:
    if args.out is None:
        print(text if not text.endswith("\n") else text[:-1])
        return
    write_text_atomic(args.out, text)
    say(f"Wrote {what} to {args.out}")


def _share(value: float | None) -> str:
    return "–" if value is None else f"{value:.0%}"


def import_files(args: argparse.Namespace) -> int:
    store = _store(args)
    if args.date is not None and not args.date.strip():
        raise InputError("--date needs a date (YYYY-MM-DD), got an empty one; give one, or leave --date out.")
    actor = acting(store, args.educator)
    if bool(args.files) == bool(args.log):
        raise InputError(
            "sessions import: give stroke tables (FILE ...) or raw logs (--log RAW.csv), not "
            f"{'both' if args.files else 'neither'} (see 'nnfb sessions import --help')."
        )
    for path in args.files:
        result = store.import_file(path, schema=args.schema, trainee=args.trainee, date=args.date, actor=actor)
        from nnfb.cli import warn

        for message in result.warnings:  # e.g. columns that are not features, as every other command says
            warn(message)
        say(result.message)
    for path in args.log:
        from pathlib import Path

        from nnfb.cli import warn
        from nnfb.trajectory.convert import session_from_log

        extraction = session_from_log(path, schema=args.schema and _schema(args.schema))
        for message in extraction.warnings:
            warn(message)
        result = store.import_table(
            extraction.table,
            Path(path).name,
            content_sha256=extraction.table.content_hash,
            trainee=args.trainee,
            date=args.date,
            actor=actor,
        )
        say(result.message)
    return 0


def _schema(path: str):
    from nnfb.schema import Schema

    return Schema.load(path)


def list_sessions(args: argparse.Namespace) -> int:
    store, actor = _open(args)
    if args.deleted:
        sessions = [s for s in store.deleted_sessions(actor=actor) if args.trainee is None or s.trainee == args.trainee]
    else:
        sessions = store.list_sessions(trainee=args.trainee, actor=actor)
    if args.format == "json":
        print(terminal_json([s.to_dict() for s in sessions]))
        return 0
    if not sessions:
        where = f" for trainee {quote(args.trainee)}" if args.trainee else ""
        kind = "deleted" if args.deleted else "stored"
        say(f"No {kind} sessions{where} in {store.path}; add some with 'python -m nnfb sessions import FILE'.")
        return 0
    columns: tuple[str, ...] = ("id", "trainee", "session", "date", "strokes", "novice", "runs", "source", "imported")
    rows = [_row(s) for s in sessions]
    if args.deleted:
        columns += ("deleted", "purged after")
        for row, s in zip(rows, sessions, strict=True):
            row["deleted"] = (s.deleted_at or "")[:16].replace("T", " ")
            row["purged after"] = (store.purge_date(s) or "")[:10]
    say(column_table(rows, columns))
    return 0


def _row(s: StoredSession) -> dict[str, str]:
    return {
        "id": str(s.id),
        "trainee": short_cell(s.trainee or "–"),
        "session": short_cell(s.session),
        "date": s.date or "–",
        "strokes": f"{s.n_strokes:,}",
        "novice": _share(s.novice_share),
        "runs": str(s.n_runs),
        "source": short_cell(s.source_name),
        "imported": s.imported_at[:19].replace("T", " "),
    }


def show_session(args: argparse.Namespace) -> int:
    store, actor = _open(args)
    session = store.get_session(args.session_id, actor=actor)
    runs = store.runs(session.id, actor=actor)
    model = store.session_model(session.id, actor=actor)
    if args.format == "json":
        print(
            terminal_json(
                {
                    **session.to_dict(),
                    "model": {"status": model.status, "model_id": model.model_id, "message": model.message},
                    "feedback_runs": [r.to_dict() for r in runs],
                }
            )
        )
        return 0
    t = cell_text
    labels = (
        f"{session.n_novice:,} of {session.n_labelled:,} labelled novice ({_share(session.novice_share)})"
        if session.n_labelled
        else "no labels (the dashboard rates them with the model)"
    )
    lines = [
        f"Session {session.id}: {t(session.session)} of trainee {t(session.trainee or '–')}",
        f"  owner:     {t(session.owner or 'local')}",
        f"  date:      {session.date or 'unknown'}",
        f"  source:    {t(session.source_name)} (sha256 {session.content_sha256[:16]}…)",
        f"  imported:  {session.imported_at}",
        f"  strokes:   {session.n_strokes:,}; {labels}",
        f"  features:  {', '.join(t(f) for f in session.feature_names)}",
        f"  model:     {t(model.model_id or model.model_hash or '') if model.status == 'stored' else model.message}",
    ]
    if not runs:
        lines.append("  feedback runs: none stored")
    for r in runs:
        settings = json.dumps({k: r.settings.get(k) for k in ("max_changes", "bounds", "frozen")}, ensure_ascii=True)
        lines.append(
            f"  run {r.id}: {', '.join(t(m) for m in r.methods)} · model {t(r.model_id)} (nnfb "
            f"{t(r.nnfb_version)}) · seed {r.seed} · {r.n_results:,} results · "
            f"{r.created_at[:19].replace('T', ' ')} · settings {settings}"
        )
    say("\n".join(lines))
    return 0


def export_session(args: argparse.Namespace) -> int:
    store, actor = _open(args, out=args.out)
    frame = store.session_frame(args.session_id, actor=actor)
    write_text_atomic(args.out, frame_to_csv(frame))
    say(f"Wrote session {args.session_id} ({count_text(len(frame), 'stroke')}) to {args.out}")
    return 0


def delete_session(args: argparse.Namespace) -> int:
    store, actor = _open(args)
    session = store.get_session(args.session_id, actor=actor)
    days = store.retention.days
    if not args.yes:
        raise InputError(
            f"Not deleted: session {session.id} ({cell_text(session.session)} of "
            f"{cell_text(session.trainee or 'no trainee')}, {session.n_strokes:,} strokes) would move to the "
            f"bin with its feedback runs (restorable for {days} days); add --yes to delete it."
        )
    store.delete_session(session.id, actor=actor)
    say(
        f"Deleted session {session.id} ({session.session}, {session.n_strokes:,} strokes) from {store.path}; "
        f"'sessions restore {session.id}' brings it back within {days} days."
    )
    return 0


def restore_session(args: argparse.Namespace) -> int:
    store = _store(args)
    session = store.restore_session(args.session_id, actor=acting(store, args.educator))
    say(f"Restored session {session.id} ({session.session}, {session.n_strokes:,} strokes).")
    return 0


def purge_sessions(args: argparse.Namespace) -> int:
    store, actor = _open(args)
    if not args.session_ids and not args.all_expired:
        raise InputError(
            "Say what to purge: --all-expired (past the retention period) or deleted session ids with --yes."
        )
    if args.session_ids and not args.yes:
        raise InputError(
            f"Not purged: sessions {', '.join(map(str, args.session_ids))} would be removed for good "
            "with their strokes, runs and decisions; add --yes to purge them."
        )
    purged = store.purge_sessions(args.session_ids, actor=actor) if args.session_ids else []
    if args.all_expired:
        purged += store.purge_expired(actor=actor)
    say(f"Purged {count_text(len(purged), 'session')}{': ' + ', '.join(map(str, purged)) if purged else ''}.")
    return 0


def erase_trainee(args: argparse.Namespace) -> int:
    store, actor = _open(args)
    if not args.yes:
        raise InputError(
            f"Not erased: every session, run and decision of trainee {quote(args.code)}, their strokes "
            "in stored training tables and the models trained on them would be removed for good; "
            "add --yes to erase them."
        )
    report = store.erase_trainee(args.code, actor=actor)
    say(
        f"Erased trainee {cell_text(args.code)}: {count_text(report.sessions, 'session')}, "
        f"{count_text(report.runs, 'feedback run')}, {count_text(report.decisions, 'decision')}; "
        f"{count_text(report.tables_rewritten, 'training table')} rewritten without them, "
        f"{report.tables_removed} removed; {count_text(report.models_deleted, 'model')} trained on their data deleted "
        f"({count_text(report.sessions_unlinked, 'other session')} "
        f"{'was' if report.sessions_unlinked == 1 else 'were'} reviewed with them and must be reviewed with another "
        "model)."
    )
    return 0


def show_audit(args: argparse.Namespace) -> int:
    store, actor = _open(args, out=args.out)
    entries = store.audit_log(actor=actor, action=args.only, limit=args.limit)
    if args.format == "json":
        _output(args, terminal_json([e.to_dict() for e in entries]) + "\n", "the audit")
        return 0
    if not entries:
        _output(args, "No audit rows.\n", "the audit")
        return 0
    rows = [
        {
            "id": str(e.id),
            "at": e.at[:19].replace("T", " "),
            "educator": cell_text(e.educator or "local"),
            "action": e.action,
            "object": cell_text(e.object or ""),
            "detail": cell_text(json.dumps(e.detail, sort_keys=True, ensure_ascii=True)),
        }
        for e in entries
    ]
    _output(args, column_table(rows, ("id", "at", "educator", "action", "object", "detail")) + "\n", "the audit")
    return 0


def show_decisions(args: argparse.Namespace) -> int:
    store, actor = _open(args, out=args.out)
    found = store.decisions(args.session_id, history=args.history, actor=actor)
    text = decisions_csv(found) if args.format == "csv" else terminal_json([d.to_dict() for d in found]) + "\n"
    if args.out is None and args.format == "csv":
        text = "\n".join(cell_text(line) for line in text.split("\n"))
    _output(args, text, f"{count_text(len(found), 'decision')} of session {args.session_id}")
    return 0
