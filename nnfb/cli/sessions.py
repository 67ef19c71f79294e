"""``python -m nnfb sessions ACTION --db PATH ...``: the session library (nnfb.store).

* ``import FILE... [--trainee T] [--date YYYY-MM-DD] [--educator NAME]`` — store stroke tables (one session per
  participant and session of a file), owned by ``NAME`` (default: the local install); sessions whose strokes the
  owner already holds are reported and not stored twice.
* ``list [--trainee T] [--deleted] [--format table|json]`` — the stored (or deleted) sessions in time order.
* ``show SESSION_ID [--format table|json]`` — one session: strokes, novice share, model, feedback runs.
* ``export SESSION_ID --out FILE.csv`` — the session's stroke table as imported (reads back with load_strokes).
* ``delete SESSION_ID --yes`` — move a session to the bin (restorable for ``$NNFB_RETENTION_DAYS``, default 30).
* ``restore SESSION_ID`` — bring a deleted session back.
* ``purge --all-expired`` — remove for good what is past the retention period; ``purge ID... --yes`` removes
  deleted sessions now (administrators).
* ``erase-trainee CODE --yes`` — erase everything stored about a trainee (administrators; see nnfb.store.lifecycle).
* ``audit [--action A] [--limit N] [--format table|json] [--out FILE]`` — the audit, newest first.
* ``decisions SESSION_ID [--history] [--format csv|json] [--out FILE]`` — educators' decisions on suggestions.

Every action takes ``--educator NAME`` to act as that educator (an account of the library: see
``python -m nnfb accounts``), seeing only what they may; without it the command line is the local install, which
sees everything. Output files are written under a temporary name and renamed into place; an ``--out`` onto the
library, an input or into a model bundle is refused before any work. Ids printed to the terminal have their
control characters escaped. The database is ``--db PATH``, else ``$NNFB_DB``, else
``~/.local/share/nnfb/sessions.db``.
"""

from __future__ import annotations

import argparse
import json
import re
import unicodedata
from typing import Any

from nnfb.cli.options import INPUT_FILE
from nnfb.errors import InputError
from nnfb.export import frame_to_csv, to_json
from nnfb.store import DB_ENV, Actor, SessionStore, StoredSession, decisions_csv, default_db_path
from nnfb.store.files import check_output, write_text_atomic
from nnfb.text import quote

ACTIONS = ("import", "list", "show", "export", "delete", "restore", "purge", "erase-trainee", "audit", "decisions")


# Every character that may be a control or format character (C0, DEL, and anything outside ASCII); the
# categories are checked per match, so plain ASCII text passes at the speed of the regular expression.
_SUSPECT = re.compile(r"[^\x20-\x7e]")


def _unsafe(ch: str) -> bool:
    return unicodedata.category(ch) in ("Cc", "Cf")


def terminal_text(value: object) -> str:
    """``value`` as text safe for a terminal: control and format characters (ESC, CR, bidi overrides…) escaped."""
    return _SUSPECT.sub(lambda m: ascii(m[0])[1:-1] if _unsafe(m[0]) else m[0], str(value))


def _json_escape(ch: str) -> str:
    code = ord(ch)
    if code > 0xFFFF:  # as a UTF-16 surrogate pair, the way JSON spells characters beyond the BMP
        code -= 0x10000
        return f"\\u{0xD800 + (code >> 10):04x}\\u{0xDC00 + (code & 0x3FF):04x}"
    return f"\\u{code:04x}"


def terminal_json(value: Any) -> str:
    """Strict JSON with every control or format character inside strings written as a ``\\u`` escape."""
    return _SUSPECT.sub(lambda m: _json_escape(m[0]) if m[0] != "\n" and _unsafe(m[0]) else m[0], to_json(value))


def say(text: str) -> None:
    """Print lines we composed; any control character left in them is escaped (newlines separate lines)."""
    print("\n".join(terminal_text(line) for line in text.split("\n")))


def add_parser(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    parser = subparsers.add_parser("sessions", help="the session library: import, list, show, export, delete, ...")
    actions = parser.add_subparsers(dest="action", metavar="ACTION", parser_class=type(parser))
    db_help = f"the library's SQLite file (default: ${DB_ENV}, else {default_db_path()})"
    parser.add_argument("--db", metavar="PATH", default=None, help=db_help)
    # Also accepted after the action; SUPPRESS keeps a --db given before the action when none follows it.
    common = type(parser)(add_help=False)  # the CLI's parser class: an option given twice is refused
    common.add_argument("--db", metavar="PATH", default=argparse.SUPPRESS, help=db_help)
    common.add_argument(
        "--educator",
        metavar="NAME",
        default=None,
        help="act as this educator (an account: see 'accounts list'); default: the local install",
    )

    def action(name: str, text: str) -> argparse.ArgumentParser:
        return actions.add_parser(name, parents=[common], help=text)

    imp = action("import", "store stroke tables (CSV)")
    imp.add_argument("files", nargs="*", type=INPUT_FILE, metavar="FILE", help="stroke tables to store")
    imp.add_argument(
        "--log",
        action="append",
        default=[],
        metavar="RAW.csv",
        type=INPUT_FILE,
        help="instead of FILE: a raw simulator log (time, x, y, z, ...) to store as its strokes",
    )
    imp.add_argument("--trainee", help="trainee of files without a participant column")
    imp.add_argument("--date", metavar="YYYY-MM-DD", help="session date (default: a date in the file name)")
    imp.add_argument("--schema", metavar="SCHEMA.json", help="feature schema (default: next to each file)")
    imp.set_defaults(run=_import)

    lst = action("list", "list the stored sessions")
    lst.add_argument("--trainee", help="only this trainee's sessions")
    lst.add_argument("--deleted", action="store_true", help="list the deleted sessions (the bin) instead")
    lst.add_argument("--format", choices=("table", "json"), default="table")
    lst.set_defaults(run=_list)

    show = action("show", "one stored session and its feedback runs")
    show.add_argument("session_id", type=int, metavar="SESSION_ID")
    show.add_argument("--format", choices=("table", "json"), default="table")
    show.set_defaults(run=_show)

    exp = action("export", "write a stored session's stroke table as CSV")
    exp.add_argument("session_id", type=int, metavar="SESSION_ID")
    exp.add_argument("--out", required=True, metavar="FILE.csv", help="where to write the CSV")
    exp.set_defaults(run=_export)

    delete = action("delete", "move a stored session to the bin (needs --yes)")
    delete.add_argument("session_id", type=int, metavar="SESSION_ID")
    delete.add_argument("--yes", action="store_true", help="really delete (restorable within the retention period)")
    delete.set_defaults(run=_delete)

    restore = action("restore", "bring a deleted session back")
    restore.add_argument("session_id", type=int, metavar="SESSION_ID")
    restore.set_defaults(run=_restore)

    purge = action("purge", "remove deleted sessions for good")
    purge.add_argument(
        "session_ids",
        type=int,
        nargs="*",
        metavar="SESSION_ID",
        help="deleted sessions to remove now (administrators; needs --yes)",
    )
    purge.add_argument("--all-expired", action="store_true", help="remove every deleted session past the retention")
    purge.add_argument("--yes", action="store_true", help="really remove the given sessions now (no undo)")
    purge.set_defaults(run=_purge)

    erase = action("erase-trainee", "erase everything stored about one trainee (administrators; needs --yes)")
    erase.add_argument("code", metavar="CODE", help="the trainee's code, as 'sessions list' shows it")
    erase.add_argument("--yes", action="store_true", help="really erase (no undo)")
    erase.set_defaults(run=_erase)

    audit = action("audit", "the audit of every change, newest first")
    audit.add_argument("--action", dest="only", metavar="ACTION", help="only this kind (import, delete, ...)")
    audit.add_argument("--limit", type=int, default=1000, help="at most this many rows (default 1000)")
    audit.add_argument("--format", choices=("table", "json"), default="table")
    audit.add_argument("--out", metavar="FILE", help="write to this file instead of the terminal")
    audit.set_defaults(run=_audit)

    dec = action("decisions", "educators' decisions on a session's suggestions")
    dec.add_argument("session_id", type=int, metavar="SESSION_ID")
    dec.add_argument("--history", action="store_true", help="every decision, not only the current one per stroke")
    dec.add_argument("--format", choices=("csv", "json"), default="csv")
    dec.add_argument("--out", metavar="FILE", help="write to this file instead of the terminal")
    dec.set_defaults(run=_decisions)

    parser.set_defaults(run=_usage)


def _usage(args: argparse.Namespace) -> int:
    raise InputError(
        f"python -m nnfb sessions needs an action: {', '.join(ACTIONS)} (see 'python -m nnfb sessions --help')."
    )


def run(args: argparse.Namespace) -> int:
    """Dispatch to the chosen action (the parser sets ``args.run`` to it)."""
    return int(args.run(args))


def _store(args: argparse.Namespace) -> SessionStore:
    return SessionStore(args.db)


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


def _import(args: argparse.Namespace) -> int:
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


def _list(args: argparse.Namespace) -> int:
    store = _store(args)
    actor = acting(store, args.educator)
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
    say(_table(rows, columns))
    return 0


def _row(s: StoredSession) -> dict[str, str]:
    return {
        "id": str(s.id),
        "trainee": terminal_text(s.trainee or "–"),
        "session": terminal_text(s.session),
        "date": s.date or "–",
        "strokes": f"{s.n_strokes:,}",
        "novice": _share(s.novice_share),
        "runs": str(s.n_runs),
        "source": terminal_text(s.source_name),
        "imported": s.imported_at[:19].replace("T", " "),
    }


def _table(rows: list[dict[str, str]], columns: tuple[str, ...]) -> str:
    widths = {c: max(len(c), *(len(r[c]) for r in rows)) for c in columns}
    lines = ["  ".join(c.ljust(widths[c]) for c in columns)]
    lines += ["  ".join(r[c].ljust(widths[c]) for c in columns) for r in rows]
    return "\n".join(line.rstrip() for line in lines)


def _show(args: argparse.Namespace) -> int:
    store = _store(args)
    actor = acting(store, args.educator)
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
    t = terminal_text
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


def _export(args: argparse.Namespace) -> int:
    store = _store(args)
    check_output(args.out, library=store.path)  # before any work: never over the library or a bundle
    actor = acting(store, args.educator)
    frame = store.session_frame(args.session_id, actor=actor)
    write_text_atomic(args.out, frame_to_csv(frame))
    say(f"Wrote session {args.session_id} ({len(frame):,} strokes) to {args.out}")
    return 0


def _delete(args: argparse.Namespace) -> int:
    store = _store(args)
    actor = acting(store, args.educator)
    session = store.get_session(args.session_id, actor=actor)
    days = store.retention.days
    if not args.yes:
        raise InputError(
            f"Not deleted: session {session.id} ({terminal_text(session.session)} of "
            f"{terminal_text(session.trainee or 'no trainee')}, {session.n_strokes:,} strokes) would move to the "
            f"bin with its feedback runs (restorable for {days} days); add --yes to delete it."
        )
    store.delete_session(session.id, actor=actor)
    say(
        f"Deleted session {session.id} ({session.session}, {session.n_strokes:,} strokes) from {store.path}; "
        f"'sessions restore {session.id}' brings it back within {days} days."
    )
    return 0


def _restore(args: argparse.Namespace) -> int:
    store = _store(args)
    session = store.restore_session(args.session_id, actor=acting(store, args.educator))
    say(f"Restored session {session.id} ({session.session}, {session.n_strokes:,} strokes).")
    return 0


def _purge(args: argparse.Namespace) -> int:
    store = _store(args)
    actor = acting(store, args.educator)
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
    say(f"Purged {len(purged)} session(s){': ' + ', '.join(map(str, purged)) if purged else ''}.")
    return 0


def _erase(args: argparse.Namespace) -> int:
    store = _store(args)
    actor = acting(store, args.educator)
    if not args.yes:
        raise InputError(
            f"Not erased: every session, run and decision of trainee {quote(args.code)}, their strokes "
            "in stored training tables and the models trained on them would be removed for good; "
            "add --yes to erase them."
        )
    report = store.erase_trainee(args.code, actor=actor)
    say(
        f"Erased trainee {terminal_text(args.code)}: {report.sessions} session(s), {report.runs} feedback run(s), "
        f"{report.decisions} decision(s); {report.tables_rewritten} training table(s) rewritten without them, "
        f"{report.tables_removed} removed; {report.models_deleted} model(s) trained on their data deleted "
        f"({report.sessions_unlinked} other session(s) were reviewed with them and must be reviewed with another "
        "model)."
    )
    return 0


def _audit(args: argparse.Namespace) -> int:
    store = _store(args)
    if args.out is not None:
        check_output(args.out, library=store.path)
    actor = acting(store, args.educator)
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
            "educator": terminal_text(e.educator or "local"),
            "action": e.action,
            "object": terminal_text(e.object or ""),
            "detail": terminal_text(json.dumps(e.detail, sort_keys=True, ensure_ascii=True)),
        }
        for e in entries
    ]
    _output(args, _table(rows, ("id", "at", "educator", "action", "object", "detail")) + "\n", "the audit")
    return 0


def _decisions(args: argparse.Namespace) -> int:
    store = _store(args)
    if args.out is not None:
        check_output(args.out, library=store.path)
    actor = acting(store, args.educator)
    found = store.decisions(args.session_id, history=args.history, actor=actor)
    text = decisions_csv(found) if args.format == "csv" else terminal_json([d.to_dict() for d in found]) + "\n"
    if args.out is None and args.format == "csv":
        text = "\n".join(terminal_text(line) for line in text.split("\n"))
    _output(args, text, f"{len(found)} decision(s) of session {args.session_id}")
    return 0
