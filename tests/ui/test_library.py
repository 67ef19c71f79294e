"""ui.library: the dashboard's side of the session library."""

from __future__ import annotations

from nnfb import SessionStore
from tests.conftest import make_table


def test_the_first_open_of_a_library_empties_the_bin_of_expired_sessions(tmp_path, monkeypatch):
    import ui.library

    path = tmp_path / "lib.db"
    monkeypatch.setenv("NNFB_DB", str(path))
    store = SessionStore(path)
    deleted = store.import_table(make_table(40, seed=1, n_participants=1), "s1.csv").session_ids[0]
    store.delete_session(deleted)
    monkeypatch.setattr(ui.library, "_PURGED", set())
    ui.library.get_store()  # deleted just now: within the default 30 days, so it stays restorable
    assert [s.id for s in SessionStore(path).deleted_sessions()] == [deleted]
    monkeypatch.setenv("NNFB_RETENTION_DAYS", "0")
    ui.library.get_store()  # this process has already emptied this library's bin once: not again
    assert [s.id for s in SessionStore(path).deleted_sessions()] == [deleted]
    monkeypatch.setattr(ui.library, "_PURGED", set())  # a new server process
    ui.library.get_store()
    assert SessionStore(path).deleted_sessions() == []
    assert SessionStore(path).audit_log(action="purge")
