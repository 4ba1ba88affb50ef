"""Output files: a set of files lands whole or not at all (ridax._io)."""

import pytest

from ridax.io import files as _io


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


def test_read_checks_only_the_arrays_it_reads_each_against_its_own_checksum(tmp_path):
    """A chunk's arrays carry their own SHA-256, so a loader of one field reads and checks that
    field alone; damage in another field is found when that one (or everything) is read."""
    import zipfile

    import numpy as np

    from ridax.io.files import NpzReader, write_npz

    good = tmp_path / "good.npz"
    a, b = np.arange(12, dtype=np.int32).reshape(3, 4), np.linspace(0, 1, 5)
    write_npz(good, {"a": a, "b": b}, {"format": "test", "version": 1})
    bad = tmp_path / "bad.npz"
    with zipfile.ZipFile(good) as src, zipfile.ZipFile(bad, "w", zipfile.ZIP_STORED) as dst:
        for name in src.namelist():
            data = src.read(name)
            if name == "b.npy":
                data = data[:-8] + np.float64(7.0).tobytes()  # the last element changed
            dst.writestr(name, data)
    with NpzReader(bad, ValueError, "test", (1,)) as r:
        np.testing.assert_array_equal(r.read(["a"])["a"], a)
        with pytest.raises(ValueError, match="checksum mismatch in array 'b'"):
            r.read(["b"])
        with pytest.raises(ValueError, match="checksum mismatch"):
            r.read_all()
        with pytest.raises(ValueError, match=r"holds no arrays \['c'\]"):
            r.read(["c"])
