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

from nnfb.cli.options import INPUT_FILE, OUTPUT_FILE, add_library_actions, add_shared_option
from nnfb.cli.session_actions import (
    delete_session,
    erase_trainee,
    export_session,
    import_files,
    list_sessions,
    purge_sessions,
    restore_session,
    show_audit,
    show_decisions,
    show_session,
)
from nnfb.errors import InputError

ACTIONS = ("import", "list", "show", "export", "delete", "restore", "purge", "erase-trainee", "audit", "decisions")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    actions, common = add_library_actions(parser)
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
    add_shared_option(imp, "--schema", "feature schema (default: next to each file)")
    imp.set_defaults(run=import_files)

    lst = action("list", "list the stored sessions")
    lst.add_argument("--trainee", help="only this trainee's sessions")
    lst.add_argument("--deleted", action="store_true", help="list the deleted sessions (the bin) instead")
    lst.add_argument("--format", choices=("table", "json"), default="table")
    lst.set_defaults(run=list_sessions)

    show = action("show", "one stored session and its feedback runs")
    show.add_argument("session_id", type=int, metavar="SESSION_ID")
    show.add_argument("--format", choices=("table", "json"), default="table")
    show.set_defaults(run=show_session)

    exp = action("export", "write a stored session's stroke table as CSV")
    exp.add_argument("session_id", type=int, metavar="SESSION_ID")
    exp.add_argument("--out", required=True, type=OUTPUT_FILE, metavar="FILE.csv", help="where to write the CSV")
    exp.set_defaults(run=export_session)

    delete = action("delete", "move a stored session to the bin (needs --yes)")
    delete.add_argument("session_id", type=int, metavar="SESSION_ID")
    delete.add_argument("--yes", action="store_true", help="really delete (restorable within the retention period)")
    delete.set_defaults(run=delete_session)

    restore = action("restore", "bring a deleted session back")
    restore.add_argument("session_id", type=int, metavar="SESSION_ID")
    restore.set_defaults(run=restore_session)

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
    purge.set_defaults(run=purge_sessions)

    erase = action("erase-trainee", "erase everything stored about one trainee (administrators; needs --yes)")
    erase.add_argument("code", metavar="CODE", help="the trainee's code, as 'sessions list' shows it")
    erase.add_argument("--yes", action="store_true", help="really erase (no undo)")
    erase.set_defaults(run=erase_trainee)

    audit = action("audit", "the audit of every change, newest first")
    audit.add_argument("--action", dest="only", metavar="ACTION", help="only this kind (import, delete, ...)")
    audit.add_argument("--limit", type=int, default=1000, help="at most this many rows (default 1000)")
    audit.add_argument("--format", choices=("table", "json"), default="table")
    audit.add_argument("--out", type=OUTPUT_FILE, metavar="FILE", help="write to this file instead of the terminal")
    audit.set_defaults(run=show_audit)

    dec = action("decisions", "educators' decisions on a session's suggestions")
    dec.add_argument("session_id", type=int, metavar="SESSION_ID")
    dec.add_argument("--history", action="store_true", help="every decision, not only the current one per stroke")
    dec.add_argument("--format", choices=("csv", "json"), default="csv")
    dec.add_argument("--out", type=OUTPUT_FILE, metavar="FILE", help="write to this file instead of the terminal")
    dec.set_defaults(run=show_decisions)


def run(args: argparse.Namespace) -> int:
    """``sessions`` without an action (an action's parser sets ``args.run`` to that action instead)."""
    raise InputError(
        f"python -m nnfb sessions needs an action: {', '.join(ACTIONS)} (see 'python -m nnfb sessions --help')."
    )
