"""Content-level idempotency: a session is recognised by the fingerprint of its strokes, whatever the file's line
endings, quoting or trailing whitespace, within the importing educator's own library only."""

from __future__ import annotations

import pandas as pd
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from nnfb.data import load_strokes, validate_frame
from nnfb.store import Actor, SessionStore
from tests.nnfb.store.conftest import NOVICE_FILES, counts, session_csv


def variant(raw: bytes, ending: str, trailing: str, quote_ids: bool, spaces: bool, bom: bool) -> bytes:
    """The same table written another way: line endings, trailing blank lines, quoted ids, spaces around
    numbers and at line ends, a BOM. (A space before a quote would change a CSV value, so ids get none.)"""
    lines = raw.decode().splitlines()
    out = []
    for i, line in enumerate(lines):
        cells = line.split(",")
        if quote_ids:
            cells = [f'"{c}"' if j < 3 else c for j, c in enumerate(cells)]
        if spaces and i:
            cells = [f" {c}" if j >= 3 else c for j, c in enumerate(cells)]
        out.append(",".join(cells) + ("  " if spaces else ""))
    body = ending.join(out) + trailing
    return (("\ufeff" if bom else "") + body).encode()


def test_crlf_and_trailing_newline_copies_of_a_session_are_recognised(db):
    # Reported: the same 320 strokes with CRLF endings or a trailing newline were stored as new sessions.
    store = SessionStore(db)
    raw = NOVICE_FILES[0].read_bytes()
    first = store.import_bytes(raw, NOVICE_FILES[0].name)
    before = counts(db)
    for copy in (raw.replace(b"\n", b"\r\n"), raw + b"\n", raw + b"\n\n", raw.replace(b"\n", b"\r")):
        again = store.import_bytes(copy, "copy.csv")
        assert not again.created and again.session_ids == first.session_ids
    assert counts(db) == before


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    ending=st.sampled_from(["\n", "\r\n", "\r"]),
    trailing=st.sampled_from(["", "\n", "\r\n\r\n", "\n\n\n"]),
    quote_ids=st.booleans(),
    spaces=st.booleans(),
    bom=st.booleans(),
    seed=st.integers(0, 5),
)
def test_any_rewriting_of_the_same_strokes_is_recognised(
    tmp_path_factory, ending, trailing, quote_ids, spaces, bom, seed
):
    db = tmp_path_factory.mktemp("idem") / "s.db"
    store = SessionStore(db)
    raw = session_csv(seed, participants=("P1", "P2"), n=6)
    first = store.import_bytes(raw, "a.csv")
    again = store.import_bytes(variant(raw, ending, trailing, quote_ids, spaces, bom), "b.csv")
    assert not again.created and again.session_ids == first.session_ids


ids = st.text(alphabet="ab1 -", min_size=0, max_size=4)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    participants=st.lists(ids, min_size=1, max_size=4),
    sessions=st.lists(ids, min_size=1, max_size=4),
    with_participant=st.booleans(),
    with_session=st.booleans(),
    labels=st.booleans(),
    trainee=ids,
)
def test_the_stored_fingerprint_is_that_of_the_table_read_back(
    tmp_path_factory, participants, sessions, with_participant, with_session, labels, trainee
):
    # The fingerprint computed at import (without a round trip) is the one session_table gives, also for blank
    # participants and sessions (stored as no trainee / the file's name).
    n = max(len(participants), len(sessions))
    frame = pd.DataFrame(
        {
            "stroke": range(1, n + 1),
            "drill_force": [0.1 * (i + 1) for i in range(n)],
            "duration": [0.5 + i for i in range(n)],
        }
    )
    if with_participant:
        frame.insert(0, "participant", [participants[i % len(participants)] for i in range(n)])
    if with_session:
        frame.insert(0, "session", [sessions[i % len(sessions)] for i in range(n)])
    if labels:
        frame["label"] = ["expert" if i % 2 else "novice" for i in range(n)]
    table = validate_frame(frame.astype(str), name="t.csv")
    store = SessionStore(tmp_path_factory.mktemp("fp") / "s.db")
    result = store.import_table(table, "t.csv", trainee=trainee)
    for s in result.sessions:
        assert s.fingerprint == store.session_table(s.id).fingerprint
    assert not store.import_table(table, "t.csv", trainee=trainee).created


def test_recognition_is_per_owner_and_says_nothing_about_other_owners(db):
    store = SessionStore(db)
    alice, bob = Actor("alice"), Actor("bob")
    raw = NOVICE_FILES[1].read_bytes()
    mine = store.import_bytes(raw, "n.csv", actor=alice)
    theirs = store.import_bytes(raw, "n.csv", actor=bob)  # Bob is not told Alice stored it: he gets his own copy
    assert mine.created and theirs.created and set(mine.session_ids).isdisjoint(theirs.session_ids)
    assert "already" not in theirs.message
    local = store.import_bytes(raw, "n.csv")  # the local install is an owner of its own
    assert local.created
    assert not store.import_bytes(raw + b"\n", "n.csv", actor=bob).created


def test_a_file_holding_a_stored_session_and_new_ones_adds_only_the_new_ones(db):
    store = SessionStore(db)
    one = session_csv(9, participants=("A1",), sessions=("S1",), n=5)
    first = store.import_bytes(one, "one.csv")
    both = pd.concat(
        [
            pd.read_csv(pd.io.common.BytesIO(one)),
            pd.read_csv(pd.io.common.BytesIO(session_csv(10, participants=("B2",), n=5))),
        ]
    )
    result = store.import_bytes(both.to_csv(index=False).encode(), "both.csv")
    assert result.session_ids[0] == first.session_ids[0] and len(result.created_ids) == 1
    assert "held the same strokes already" in result.message


def test_a_deleted_session_does_not_block_a_new_import_of_its_strokes(db):
    store = SessionStore(db)
    first = store.import_file(NOVICE_FILES[2])
    store.delete_session(first.session_ids[0])
    again = store.import_file(NOVICE_FILES[2])
    assert again.created and again.session_ids != first.session_ids
    assert load_strokes(NOVICE_FILES[2]).fingerprint == store.session_table(again.session_ids[0]).fingerprint
