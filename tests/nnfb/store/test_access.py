"""Per-educator access: educator B cannot list, open, export, delete, decide on or learn about educator A's
sessions through any method of the store; administrators and the local install see everything."""

from __future__ import annotations

import inspect

import pytest

from nnfb import FeedbackSettings, InputError, generate_feedback
from nnfb.store import Actor, SessionStore
from nnfb.store.access import AccessDenied
from tests.nnfb.store.conftest import NOVICE_FILES, session_csv

ALICE, BOB, ADMIN = Actor("alice"), Actor("Bob"), Actor("root", "admin")


@pytest.fixture
def library(db, small_bundle):
    """Alice holds two sessions (one with a run, a decision and a stored model); Bob one; the local install one."""
    store = SessionStore(db)
    a = store.import_bytes(session_csv(1, participants=("A1", "A2"), n=8), "alice.csv", actor=ALICE).session_ids
    b = store.import_bytes(session_csv(2, participants=("B1",), n=8), "bob.csv", actor=BOB).session_ids
    local = store.import_file(NOVICE_FILES[0]).session_ids
    run = generate_feedback(
        small_bundle,
        store.session_table(a[0], actor=ALICE),
        methods=["nnfb"],
        settings=FeedbackSettings.create(),
        random_state=0,
    )
    run_id = store.save_run(a[0], run, actor=ALICE)
    store.record_decision(a[0], 0, "accept", method="nnfb", note="good", actor=ALICE)
    return store, a, b, local, run_id


def test_an_actor_is_an_educator_or_an_admin_with_a_username_in_lower_case():
    assert Actor("Bob").username == "bob" and not Actor("bob").is_admin and ADMIN.is_admin
    with pytest.raises(InputError, match="Role"):
        Actor("eve", "superuser")
    with pytest.raises(InputError, match="Username"):
        Actor("eve\x1b[31m")


def test_every_listing_shows_only_what_the_actor_owns(library):
    store, a, b, local, _ = library
    assert [s.id for s in store.list_sessions(actor=ALICE)] == list(a)
    assert [s.id for s in store.list_sessions(actor=BOB)] == list(b)
    assert {s.id for s in store.list_sessions(actor=ADMIN)} == {*a, *b, *local}
    assert {s.id for s in store.list_sessions()} == {*a, *b, *local}  # the local install, as before v3
    assert store.trainees(actor=BOB) == ["B1"] and store.trainees(actor=ALICE) == ["A1", "A2"]
    assert store.list_sessions(trainee="A1", actor=BOB) == []
    assert {s.owner for s in store.list_sessions(actor=ADMIN)} == {"alice", "bob", None}
    assert set(store.feature_values([*a, *b], ["drill_force"], actor=BOB)) == set(b)


def test_bob_cannot_open_change_or_learn_about_alices_sessions(library):
    store, a, b, _, run_id = library
    target = a[0]
    missing = 10_000  # Alice's session must look exactly like one that does not exist
    calls = {
        "get_session": lambda sid: store.get_session(sid, actor=BOB),
        "session_frame": lambda sid: store.session_frame(sid, actor=BOB),
        "session_table": lambda sid: store.session_table(sid, actor=BOB),
        "runs": lambda sid: store.runs(sid, actor=BOB),
        "find_run": lambda sid: store.find_run(sid, {}, actor=BOB),
        "delete_session": lambda sid: store.delete_session(sid, actor=BOB),
        "record_decision": lambda sid: store.record_decision(sid, 0, "reject", method="nnfb", actor=BOB),
        "decisions": lambda sid: store.decisions(sid, actor=BOB),
        "session_model": lambda sid: store.session_model(sid, actor=BOB),
        "set_session_model": lambda sid: store.set_session_model(sid, None, actor=BOB),
    }
    for name, call in calls.items():
        with pytest.raises(InputError) as theirs:
            call(target)
        with pytest.raises(InputError) as absent:
            call(missing)
        assert str(theirs.value).replace(f"session {target} ", "session N ") == str(absent.value).replace(
            f"session {missing} ", "session N "
        ), name
    with pytest.raises(InputError, match="no stored feedback run"):
        store.load_run(run_id, actor=BOB)
    assert store.load_run(run_id, actor=ALICE).results and store.load_run(run_id, actor=ADMIN).results
    # Nothing Bob tried changed Alice's session.
    assert store.get_session(target, actor=ALICE).deleted_at is None
    assert [d.educator for d in store.decisions(target, actor=ALICE)] == ["alice"]


def test_deleted_sessions_restore_and_the_bin_are_per_owner_too(library):
    store, a, b, _, _ = library
    store.delete_session(a[1], actor=ALICE)
    assert store.deleted_sessions(actor=BOB) == []
    with pytest.raises(InputError, match="no deleted session"):
        store.restore_session(a[1], actor=BOB)
    with pytest.raises(AccessDenied, match="administrator"):
        store.purge_sessions([a[1]], actor=BOB)
    assert store.purge_expired(actor=BOB) == []
    assert [s.id for s in store.deleted_sessions(actor=ALICE)] == [a[1]]
    assert store.restore_session(a[1], actor=ADMIN).id == a[1]


def test_the_audit_shows_an_educator_only_their_own_rows(library):
    store, *_ = library
    assert {e.educator for e in store.audit_log(actor=BOB)} == {"bob"}
    assert {e.educator for e in store.audit_log(actor=ALICE)} == {"alice"}
    assert {e.educator for e in store.audit_log(actor=ADMIN)} == {"alice", "bob", None}


def test_admin_only_operations_are_refused_to_educators(library, fast_hashing):
    store, *_ = library
    for call in (
        lambda: store.erase_trainee("A1", actor=ALICE),
        lambda: store.list_accounts(actor=ALICE),
        lambda: store.create_account("eve", "long enough pw", actor=ALICE),
        lambda: store.remove_account("alice", actor=ALICE),
        lambda: store.set_password("bob", "long enough pw", actor=ALICE),
    ):
        with pytest.raises(AccessDenied, match="Only an administrator"):
            call()
    assert store.list_sessions(trainee="A1", actor=ADMIN)  # nothing was erased


# Methods that need no actor: they touch no session, model, table, decision or audit row of anyone (the sign-in
# methods are how an actor comes to be: issue_login_token takes the actor verify_login just returned).
NO_ACTOR = {
    "schema_version",
    "purge_date",
    "verify_login",
    "actor_for",
    "issue_login_token",
    "actor_for_token",
    "revoke_login_token",
}


def test_every_method_that_reads_or_changes_the_library_takes_the_actor():
    public = {name: fn for name, fn in inspect.getmembers(SessionStore, inspect.isfunction) if not name.startswith("_")}
    assert len(public) > 25
    for name, fn in public.items():
        if name in NO_ACTOR:
            continue
        param = inspect.signature(fn).parameters.get("actor")
        assert param is not None and param.kind is inspect.Parameter.KEYWORD_ONLY and param.default is None, name
