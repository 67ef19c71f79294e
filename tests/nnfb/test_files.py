"""nnfb.files: a file is written to a temporary name and renamed into place, whole or piece by piece."""

from __future__ import annotations

import errno
import os
import stat

import pytest

import nnfb.files
from nnfb.files import atomic_text_writer, write_text_atomic


def test_pieces_give_the_bytes_of_the_whole_text_and_appear_only_at_the_end(tmp_path):
    target = tmp_path / "out.csv"
    target.write_text("old\n")
    pieces = ["a,b\n", "1,é\n", "", "2,∑\n"]
    with atomic_text_writer(target) as write:
        for piece in pieces:
            write(piece)
            assert target.read_text() == "old\n"  # a reader sees the old file until the rename
    assert target.read_bytes() == "".join(pieces).encode("utf-8")
    write_text_atomic(tmp_path / "whole.csv", "".join(pieces))
    assert target.read_bytes() == (tmp_path / "whole.csv").read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.csv", "whole.csv"]


@pytest.mark.parametrize("where", ["body", "fsync"])
def test_a_failure_leaves_the_old_file_and_no_temporary_file(tmp_path, monkeypatch, where):
    target = tmp_path / "out.json"
    target.write_text("old")

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    if where == "fsync":
        monkeypatch.setattr(nnfb.files.os, "fsync", full)
    with pytest.raises(OSError, match="No space left"):
        with atomic_text_writer(target) as write:
            write("new")
            if where == "body":
                raise OSError(errno.ENOSPC, "No space left on device")
    assert target.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.json"]


@pytest.mark.parametrize("umask", [0o022, 0o077])
def test_a_written_file_has_an_ordinary_new_files_mode(tmp_path, umask):
    """What the umask gives any new file (0644 under the usual 022), as a session export and a model bundle get:
    reports, feedback, stroke tables and benchmark tables were 0600 (mkstemp's private mode), unreadable by the
    colleague or web server they were written for."""
    old = os.umask(umask)
    try:
        write_text_atomic(tmp_path / "whole.csv", "a\n")
        with atomic_text_writer(tmp_path / "pieces.csv") as write:
            write("a\n")
    finally:
        os.umask(old)
    for name in ("whole.csv", "pieces.csv"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o666 & ~umask
