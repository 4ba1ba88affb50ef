"""Output files: a set of files lands whole or not at all (ridax._io)."""

import pytest

from ridax import _io


def test_a_staged_directory_lands_whole(tmp_path):
    out = tmp_path / "out"
    with _io.staged_directory(out) as stage:
        _io.atomic_write(stage / "a.json", lambda f: f.write(b"{}"))
        (stage / "b.txt").write_text("b")
        assert [p for p in out.iterdir() if not p.name.startswith(".")] == []  # nothing visible yet
    assert sorted(p.name for p in out.iterdir()) == ["a.json", "b.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_a_failure_keeps_what_was_there(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "old.txt").write_text("old")
    with pytest.raises(RuntimeError):
        with _io.staged_directory(out) as stage:
            (stage / "new.txt").write_text("new")
            raise RuntimeError("boom")
    assert [p.name for p in out.iterdir()] == ["old.txt"]


def test_a_failure_removes_the_folders_it_made(tmp_path):
    out = tmp_path / "a" / "b" / "out"
    with pytest.raises(RuntimeError):
        with _io.staged_directory(out) as stage:
            (stage / "new.txt").write_text("new")
            raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []
