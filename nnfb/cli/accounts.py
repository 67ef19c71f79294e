"""``python -m nnfb accounts add|list|remove|passwd --db PATH ...``: local accounts of the session library.

For a training centre without an identity provider: each educator (and administrator) signs in to the dashboard
with a username and password kept here (salted scrypt hash: see :mod:`nnfb.accounts`).

* ``add NAME [--role educator|admin] [--display-name TEXT]`` — a new account;
* ``list [--format table|json]`` — every educator known to the library (no password hashes);
* ``remove NAME --yes`` — remove an account (its sessions stay; administrators see them);
* ``passwd NAME`` — set a new password;
* ``role NAME educator|admin`` — change an account's role (recorded in the audit).

Passwords are never taken from the command line (it shows in the process list and the shell history): they are
asked for twice at the terminal, or read as the first line of standard input when it is not a terminal
(``printf '%s\\n' "$PASSWORD" | python -m nnfb accounts add alice``).
"""

from __future__ import annotations

import argparse
import getpass
import sys

from nnfb.accounts import ROLES, check_username
from nnfb.cli.library_text import cell_text, say, terminal_json
from nnfb.cli.options import add_library_actions
from nnfb.cli.outputs import require_stdout
from nnfb.errors import InputError
from nnfb.store import Account, SessionStore
from nnfb.text import quote


def add_arguments(parser: argparse.ArgumentParser) -> None:
    actions, common = add_library_actions(parser)

    add = actions.add_parser("add", parents=[common], help="add an account (the password is asked for)")
    add.add_argument("name", metavar="NAME", help="username: letters, digits, . _ @ + -")
    add.add_argument("--role", choices=ROLES, default="educator")
    add.add_argument("--display-name", metavar="TEXT", help="the name shown in the dashboard")
    add.set_defaults(run=_add)

    lst = actions.add_parser("list", parents=[common], help="list the accounts")
    lst.add_argument("--format", choices=("table", "json"), default="table")
    lst.set_defaults(run=_list)

    remove = actions.add_parser("remove", parents=[common], help="remove an account (needs --yes)")
    remove.add_argument("name", metavar="NAME")
    remove.add_argument("--yes", action="store_true", help="really remove it")
    remove.set_defaults(run=_remove)

    passwd = actions.add_parser("passwd", parents=[common], help="set a new password (asked for)")
    passwd.add_argument("name", metavar="NAME")
    passwd.set_defaults(run=_passwd)

    role = actions.add_parser("role", parents=[common], help="change an account's role")
    role.add_argument("name", metavar="NAME")
    role.add_argument("role", choices=ROLES, metavar="ROLE", help="educator or admin")
    role.set_defaults(run=_role)


def run(args: argparse.Namespace) -> int:
    """``accounts`` without an action (an action's parser sets ``args.run`` to that action instead)."""
    raise InputError(
        "python -m nnfb accounts needs an action: add, list, remove, passwd or role (see 'python -m nnfb accounts --help')."
    )


def read_password(name: str) -> str:
    """The new password: asked twice at a terminal, else the first line of standard input."""
    if sys.stdin is None:
        raise InputError("No password given: run this at a terminal, or pipe the password on standard input.")
    if sys.stdin.isatty():
        first = getpass.getpass(f"New password for {cell_text(name)}: ")
        if getpass.getpass("Repeat it: ") != first:
            raise InputError("The two passwords differ; nothing was changed. Run the command again.")
        return first
    line = sys.stdin.readline()
    if not line:
        raise InputError("No password on standard input; pipe it as the first line, or run this at a terminal.")
    return line.rstrip("\r\n")


def _add(args: argparse.Namespace) -> int:
    name = check_username(args.name)  # a bad name fails before the password is asked for
    require_stdout("accounts")
    store = SessionStore(args.db)
    if store.account(name) is not None:
        raise InputError(
            f"There is an account {quote(name)} already; choose another username, or change its "
            "password with 'python -m nnfb accounts passwd'."
        )
    account = store.create_account(name, read_password(name), role=args.role, display_name=args.display_name)
    say(f"Added {account.role} {account.username} to {store.path}.")
    return 0


def _list(args: argparse.Namespace) -> int:
    require_stdout("accounts")
    store = SessionStore(args.db)
    accounts = store.list_accounts()
    if args.format == "json":
        print(terminal_json([a.to_dict() for a in accounts]))
        return 0
    if not accounts:
        say(f"No accounts in {store.path}; add one with 'python -m nnfb accounts add NAME --role admin'.")
        return 0
    rows = [
        (
            a.username,
            a.role,
            "password" if a.local else "identity provider",
            a.display_name or "",
            (a.created_at or "")[:19].replace("T", " "),
        )
        for a in accounts
    ]
    header = ("username", "role", "sign-in", "display name", "created")
    widths = [max(len(h), *(len(cell_text(r[i])) for r in rows)) for i, h in enumerate(header)]
    lines = ["  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True))]
    lines += ["  ".join(cell_text(v).ljust(w) for v, w in zip(r, widths, strict=True)) for r in rows]
    say("\n".join(line.rstrip() for line in lines))
    return 0


def _existing_account(args: argparse.Namespace) -> tuple[SessionStore, Account]:
    """The library ``--db`` names and its account ``NAME``; remove, passwd and role all refuse a name it lacks
    with the same message."""
    require_stdout("accounts")
    store = SessionStore(args.db)
    name = check_username(args.name)
    account = store.account(name)
    if account is None:
        raise InputError(f"There is no account {quote(name)}; 'python -m nnfb accounts list' shows them.")
    return store, account


def _remove(args: argparse.Namespace) -> int:
    store, account = _existing_account(args)
    name = account.username
    if not args.yes:
        raise InputError(
            f"Not removed: account {quote(name)} could no longer sign in (its sessions stay); add --yes to remove it."
        )
    account = store.remove_account(name)
    say(f"Removed {account.role} {account.username} from {store.path}.")
    return 0


def _passwd(args: argparse.Namespace) -> int:
    store, account = _existing_account(args)
    name = account.username
    store.set_password(name, read_password(name))
    say(f"Changed the password of {name}.")
    return 0


def _role(args: argparse.Namespace) -> int:
    store, before = _existing_account(args)
    account = store.set_role(before.username, args.role)
    if before.role == account.role:
        say(f"{account.username} is already {_a(account.role)}; nothing changed.")
    else:
        say(f"{account.username} is now {_a(account.role)} (was {_a(before.role)}).")
    return 0


def _a(role: str) -> str:
    return "an administrator" if role == "admin" else "an educator"
