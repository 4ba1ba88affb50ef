"""Tests for ridax.store: create/reopen/refuse, kill -9 resumption, corruption detection."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from ridax.io.store import CorruptChunkError, LockedError, StoreError, SweepStore, VersionChangeError, config_hash

REPO = Path(__file__).resolve().parents[1]

# Shared by the tests and the killed child process, so both compute identical chunks.
CHUNK_CODE = """
import numpy as np
ROWS = 2048
def make_chunk(i):
    rng = np.random.default_rng(1000 + i)
    return {"seed": np.arange(i * ROWS, (i + 1) * ROWS, dtype=np.int64),
            "returns": rng.standard_normal((ROWS, 64)).astype(np.float32),
            "solved": rng.random(ROWS) < 0.5}
"""
_chunk_namespace: dict = {}
exec(CHUNK_CODE, _chunk_namespace)
ROWS, make_chunk = _chunk_namespace["ROWS"], _chunk_namespace["make_chunk"]

CONFIG = {"env": {"name": "arena", "size": 9}, "lr": 0.01, "seeds_per_chunk": ROWS}
VERSIONS = {"ridax": "0.1.0", "numpy": np.__version__}
N = 8


def new_store(d: Path, config=CONFIG, n=N, versions=VERSIONS) -> SweepStore:
    return SweepStore.create_or_open(d, config, n, versions)


def reference() -> dict[str, np.ndarray]:
    parts = [make_chunk(i) for i in range(N)]
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def assert_same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        assert a[k].dtype == b[k].dtype and np.array_equal(a[k], b[k]), k


def visible(d: Path) -> list[str]:
    return sorted(p.name for p in (d / "chunks").iterdir())


# ---------------------------------------------------------------------------- create / reopen / refuse
def test_create_writes_manifest(tmp_path):
    d = tmp_path / "sweep"
    s = new_store(d)
    m = json.loads((d / "manifest.json").read_text())
    assert m["format"] == "ridax-sweep" and m["n_chunks"] == N and m["config"] == CONFIG
    assert m["config_hash"] == config_hash(CONFIG) == s.config_hash
    assert m["versions"] == VERSIONS
    assert s.completed() == [] and s.missing() == list(range(N)) and not s.is_complete()


def test_reopen_same_config(tmp_path):
    s = new_store(tmp_path)  # an existing empty directory is fine
    s.write_chunk(0, make_chunk(0))
    s.write_chunk(3, make_chunk(3))
    # key order and tuple-vs-list do not change the config's identity
    cfg = {"seeds_per_chunk": ROWS, "lr": 0.01, "env": {"size": 9, "name": "arena"}}
    s2 = new_store(tmp_path, config=cfg)
    assert s2.completed() == [0, 3] and s2.missing() == [1, 2, 4, 5, 6, 7]
    assert_same(s2.read_chunk(3), make_chunk(3))
    assert SweepStore.open(tmp_path).config == CONFIG


def test_refuse_other_config(tmp_path):
    new_store(tmp_path)
    other = {**CONFIG, "lr": 0.02, "env": {"name": "arena", "size": 11}, "extra": True}
    with pytest.raises(StoreError) as ei:
        new_store(tmp_path, config=other)
    msg = str(ei.value)
    assert str(tmp_path) in msg and "different config" in msg
    assert "lr (stored 0.01, given 0.02)" in msg and "env.size (stored 9, given 11)" in msg
    assert "extra (stored <absent>, given True)" in msg and "env.name" not in msg


def test_refuse_other_config_names_list_items(tmp_path):
    config = {
        **CONFIG,
        "parts": [{"name": "a", "fn": {"code": "111"}}, {"name": "b", "fn": {"code": "222"}}],
        "grid": [1, 2],
    }
    new_store(tmp_path, config=config)
    other = {**config, "parts": [config["parts"][0], {"name": "b", "fn": {"code": "333"}}], "grid": [1, 2, 3]}
    with pytest.raises(StoreError) as ei:
        new_store(tmp_path, config=other)
    msg = str(ei.value)
    assert "parts.1.fn.code (stored '222', given '333')" in msg and "parts.0" not in msg
    assert "grid (stored [1, 2], given [1, 2, 3])" in msg  # lists of other lengths: shown whole


def test_refuse_other_n_chunks(tmp_path):
    new_store(tmp_path)
    with pytest.raises(StoreError, match="n_chunks=8, asked for n_chunks=9"):
        new_store(tmp_path, n=9)


def test_a_resume_across_versions_is_refused_unless_allowed(tmp_path):
    new_store(tmp_path)
    with pytest.raises(VersionChangeError, match="other versions .*ridax.*--allow-version-change"):
        new_store(tmp_path, versions={**VERSIONS, "ridax": "0.2.0+abc"})
    with pytest.warns(UserWarning, match="different versions.*ridax"):
        SweepStore.create_or_open(tmp_path, CONFIG, N, {**VERSIONS, "ridax": "0.2.0+abc"}, allow_version_change=True)


def test_the_version_is_the_release_and_a_hash_of_the_sources(tmp_path, monkeypatch):
    import ridax
    from ridax import _version

    release, local = ridax.__version__.split("+")
    assert release == _version.RELEASE and local == _version.source_hash() and len(local) == 10
    assert all(c in "0123456789abcdef" for c in local)


def test_a_second_writer_is_refused_naming_the_first(tmp_path):
    store = new_store(tmp_path)
    with store.lock():
        assert json.loads((tmp_path / ".lock").read_text())["pid"] == os.getpid()
        with pytest.raises(LockedError, match=rf"being written by process {os.getpid()} on "):
            with new_store(tmp_path).lock():
                pass
    assert not (tmp_path / ".lock").exists()  # released
    with new_store(tmp_path).lock():  # and free again
        pass


def test_a_lock_left_by_a_killed_process_is_taken_over(tmp_path):
    store = new_store(tmp_path)
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    import socket

    (tmp_path / ".lock").write_text(json.dumps({"pid": child.pid, "host": socket.gethostname(), "started": "x"}))
    with pytest.raises(LockedError, match=f"process {child.pid}"):  # alive: refused
        with store.lock():
            pass
    child.kill()
    child.wait()
    with store.lock():  # dead: taken over
        assert json.loads((tmp_path / ".lock").read_text())["pid"] == os.getpid()
    assert not (tmp_path / ".lock").exists()


def test_refuse_unrelated_directory(tmp_path):
    (tmp_path / "results.csv").write_text("a,b\n1,2\n")
    with pytest.raises(StoreError, match=r"not empty but holds no manifest\.json \(found: results\.csv\)") as ei:
        new_store(tmp_path)
    assert str(tmp_path) in str(ei.value)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.csv"]


def test_refuse_foreign_manifest(tmp_path):
    (tmp_path / "manifest.json").write_text(json.dumps({"name": "some other tool"}))
    with pytest.raises(StoreError, match="not a ridax sweep manifest"):
        new_store(tmp_path)


def test_refuse_path_that_is_a_file(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(StoreError, match="not a directory"):
        new_store(tmp_path / "f")


def test_manifest_truncated(tmp_path):
    new_store(tmp_path)
    m = tmp_path / "manifest.json"
    m.write_bytes(m.read_bytes()[:40])
    with pytest.raises(StoreError, match=r"manifest .*manifest\.json is truncated or corrupted"):
        new_store(tmp_path)


def test_manifest_flipped_bytes(tmp_path):
    new_store(tmp_path)
    m = tmp_path / "manifest.json"
    text = m.read_text()
    assert '"size": 9' in text
    m.write_text(text.replace('"size": 9', '"size": 8'))  # still valid JSON
    with pytest.raises(StoreError, match="corrupted \\(checksum mismatch\\)"):
        new_store(tmp_path)
    data = bytearray(text.encode())
    data[len(data) // 2] ^= 0xFF  # arbitrary garbage
    m.write_bytes(bytes(data))
    with pytest.raises(StoreError, match="corrupted"):
        new_store(tmp_path)


def test_leftover_manifest_temp_is_not_unrelated(tmp_path):
    (tmp_path / ".manifest.json.abc123.tmp").write_bytes(b'{"format": "ridax-sw')  # creation killed
    s = new_store(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["chunks", "manifest.json"]
    assert s.completed() == []


# ---------------------------------------------------------------------------- chunks
def test_write_read_all(tmp_path):
    s = new_store(tmp_path)
    for i in reversed(range(N)):  # write order does not matter, read order does
        with pytest.raises(StoreError, match="incomplete"):
            s.read_all()
        s.write_chunk(i, make_chunk(i))
    assert s.is_complete(verify=True) and s.completed() == list(range(N))
    assert_same(s.read_all(), reference())
    sub = s.read_all(keys=["returns"])
    assert list(sub) == ["returns"] and np.array_equal(sub["returns"], reference()["returns"])
    with pytest.raises(StoreError, match=r"chunk 0 .* has arrays \['returns', 'seed', 'solved'\], expected \['nope'\]"):
        s.read_all(keys=["nope"])


def test_read_all_reports_missing_and_bad_keys(tmp_path):
    s = new_store(tmp_path, n=3)
    s.write_chunk(0, make_chunk(0))
    s.write_chunk(2, make_chunk(2))
    with pytest.raises(StoreError, match=r"incomplete: 1 of 3 chunks missing \(1\)"):
        s.read_all()
    with pytest.raises(StoreError, match=r"chunk 1 of sweep .* is missing"):
        s.read_chunk(1)
    s.write_chunk(1, {"seed": np.zeros(3)})
    with pytest.raises(StoreError, match=r"chunk 1 .* has arrays \['seed'\]"):
        s.read_all()
    with pytest.raises(StoreError, match="index must be an int in \\[0, 3\\)"):
        s.write_chunk(3, make_chunk(0))


def grid_sweep_store(d: Path, n_seeds: int, chunk_seeds: int, n_points: int, chunk_points: int):
    """A store laid out as ridax.sweep lays one out (chunk i: the seeds of part i % n_seed_chunks
    for the grid points of block i // n_seed_chunks, arrays [g, n, ...]), and the full arrays."""
    rng = np.random.default_rng(7)
    seeds = (np.arange(n_seeds, dtype=np.uint32) * 7 + 3).astype(np.uint32)  # not a range
    full = {
        "collisions_per_bin": rng.integers(0, 10, (n_points, n_seeds, 5)).astype(np.int8),
        "control_per_bin": rng.integers(0, 10, (n_points, n_seeds, 5, 3)).astype(np.int8),
        "steps_to_light": rng.integers(0, 400, (n_points, n_seeds, 2)).astype(np.int32),
    }
    n_seed_chunks, n_point_chunks = -(-n_seeds // chunk_seeds), -(-n_points // chunk_points)
    layout = {
        "chunk_seeds": chunk_seeds,
        "chunk_points": chunk_points,
        "n_seed_chunks": n_seed_chunks,
        "n_point_chunks": n_point_chunks,
        "n_chunks": n_seed_chunks * n_point_chunks,
    }
    config = {"kind": "ridax.sweep", "n_points": n_points, "chunks": layout, "seeds": {"count": n_seeds, "range": None}}
    store = SweepStore.create_or_open(d, config, layout["n_chunks"], VERSIONS)
    for i in reversed(range(layout["n_chunks"])):
        block, part = divmod(i, n_seed_chunks)
        s = slice(part * chunk_seeds, (part + 1) * chunk_seeds)
        points = np.arange(block * chunk_points, min((block + 1) * chunk_points, n_points), dtype=np.int32)
        store.write_chunk(i, {"seeds": seeds[s], "points": points, **{k: v[points, s] for k, v in full.items()}})
    return store, {"seeds": seeds, "points": np.arange(n_points, dtype=np.int32), **full}


@pytest.mark.parametrize(
    "n_seeds, chunk_seeds, n_points, chunk_points",
    [
        (8, 4, 2, 2),  # equal chunks: concatenating on axis 0 gave [4, 4, ...] instead of [2, 8, ...]
        (10, 4, 3, 2),  # a short last seed part and a short last point block
        (5, 5, 3, 1),  # one seed part, one point per chunk
    ],
)
def test_read_all_lays_sweep_chunks_on_the_grid(tmp_path, n_seeds, chunk_seeds, n_points, chunk_points):
    from ridax.experiments.sweep import SWEEP_KIND

    assert SWEEP_KIND == "ridax.sweep"
    store, want = grid_sweep_store(tmp_path, n_seeds, chunk_seeds, n_points, chunk_points)
    got = store.read_all()
    assert got["collisions_per_bin"].shape == (n_points, n_seeds, 5)
    assert_same(got, want)
    sub = SweepStore.open(tmp_path).read_all(keys=["control_per_bin"])
    assert list(sub) == ["control_per_bin"] and np.array_equal(sub["control_per_bin"], want["control_per_bin"])


def test_read_all_refuses_sweep_chunks_off_the_layout(tmp_path):
    store, want = grid_sweep_store(tmp_path, 8, 4, 2, 2)
    store.write_chunk(
        1,
        {
            "seeds": want["seeds"][4:],
            "points": np.int32([0, 2]),
            **{k: v[:, 4:] for k, v in want.items() if k not in ("seeds", "points")},
        },
    )
    with pytest.raises(StoreError, match="chunk 1 of .* does not fit the sweep's layout"):
        store.read_all()
    store.write_chunk(
        1,
        {
            "seeds": want["seeds"][4:],
            "points": np.int32([0, 1]),
            **{k: v[:, :3] for k, v in want.items() if k not in ("seeds", "points")},
        },
    )
    with pytest.raises(StoreError, match=r"array 'collisions_per_bin' has shape \(2, 3, 5\)"):
        store.read_all()


def test_truncated_chunk_detected(tmp_path):
    s = new_store(tmp_path)
    for i in range(3):
        s.write_chunk(i, make_chunk(i))
    p = s.chunk_path(1)
    p.write_bytes(p.read_bytes()[: p.stat().st_size // 2])
    assert s.completed(verify=False) == [0, 1, 2]
    with pytest.raises(CorruptChunkError, match=r"chunk_00001\.npz") as ei:
        s.completed(verify=True)
    assert ei.value.indices == [1] and ei.value.paths == [p]
    with pytest.raises(CorruptChunkError, match="truncated or corrupted"):
        s.read_chunk(1)
    s.remove_chunk(1)  # the caller's decision: recompute it
    assert s.completed() == [0, 2]


def test_flipped_byte_in_chunk_detected(tmp_path):
    s = new_store(tmp_path)
    s.write_chunk(0, make_chunk(0))
    p = s.chunk_path(0)
    data = bytearray(p.read_bytes())
    at = data.find(make_chunk(0)["returns"].tobytes())
    data[at + 1000] ^= 0x01
    p.write_bytes(bytes(data))
    with pytest.raises(CorruptChunkError, match=r"chunk_00000\.npz"):
        s.completed()


def test_foreign_chunk_detected(tmp_path):
    a, b = new_store(tmp_path / "a"), new_store(tmp_path / "b", config={**CONFIG, "lr": 0.5})
    a.write_chunk(0, make_chunk(0))
    os.replace(a.chunk_path(0), b.chunk_path(0))
    with pytest.raises(CorruptChunkError, match="belongs to another chunk or sweep"):
        b.read_chunk(0)


def test_leftover_chunk_temp_ignored_and_cleaned(tmp_path):
    s = new_store(tmp_path)
    s.write_chunk(0, make_chunk(0))
    junk = s.chunk_dir / ".chunk_00001.npz.deadbeef.tmp"
    junk.write_bytes(b"PK\x03\x04half a chunk")
    assert s.completed() == [0]
    assert not junk.exists()


def test_write_chunk_atomic_on_crash(tmp_path, monkeypatch):
    s = new_store(tmp_path)
    s.write_chunk(0, make_chunk(0))
    real = np.lib.format.write_array
    calls = {"n": 0}

    def flaky(*a, **k):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt
        return real(*a, **k)

    monkeypatch.setattr(np.lib.format, "write_array", flaky)
    with pytest.raises(KeyboardInterrupt):
        s.write_chunk(1, make_chunk(1))
    with pytest.raises(KeyboardInterrupt):  # a failed overwrite keeps the old chunk
        calls["n"] = 0
        s.write_chunk(0, make_chunk(5))
    assert visible(tmp_path) == ["chunk_00000.npz"]
    assert_same(s.read_chunk(0), make_chunk(0))


# ---------------------------------------------------------------------------- kill -9
CHILD = (
    CHUNK_CODE
    + """
import sys, time
from ridax.io.store import SweepStore
import numpy as np
d, slow_at = sys.argv[1], int(sys.argv[2])
store = SweepStore.create_or_open(d, CONFIG, N, VERSIONS)
real = np.lib.format.write_array
def slow(*a, **k):  # stall inside the temp-file write of chunk `slow_at`
    real(*a, **k)
    time.sleep(60)
for i in store.missing():
    if i == slow_at:
        np.lib.format.write_array = slow
    store.write_chunk(i, make_chunk(i))
    print(i, flush=True)
    time.sleep(0.02)
"""
)


def run_child(d: Path, slow_at: int) -> subprocess.Popen:
    code = f"CONFIG = {CONFIG!r}\nVERSIONS = {VERSIONS!r}\nN = {N}\n" + CHILD
    env = {**os.environ, "PYTHONPATH": str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", "")}
    return subprocess.Popen(
        [sys.executable, "-c", code, str(d), str(slow_at)],
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def wait_for(cond, timeout=20.0) -> None:
    end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > end:
            raise AssertionError("timed out waiting for the child process")
        time.sleep(0.005)


@pytest.mark.skipif(not hasattr(signal, "SIGKILL"), reason="needs SIGKILL")
@pytest.mark.parametrize("mode", ["mid-write", "free-running"])
def test_kill9_and_resume(tmp_path, mode):
    d = tmp_path / "sweep"
    proc = run_child(d, slow_at=3 if mode == "mid-write" else -1)
    try:
        if mode == "mid-write":  # deterministic: killed while chunk 3's temp file is half written
            wait_for(
                lambda: (
                    (d / "chunks").is_dir() and any(p.name.startswith(".chunk_00003") for p in (d / "chunks").iterdir())
                )
            )
            time.sleep(0.05)
        else:  # killed wherever it happens to be after a few chunks
            for _ in range(3):
                line = proc.stdout.readline()
                assert line, proc.stderr.read()
            time.sleep(0.007)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stdout.close()
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL

    chunk_files = [n for n in visible(d) if not n.startswith(".")]
    if mode == "mid-write":
        assert chunk_files == ["chunk_00000.npz", "chunk_00001.npz", "chunk_00002.npz"]
        assert any(n.startswith(".chunk_00003") for n in visible(d))  # the killed write's temp file

    store = new_store(d)  # reopen, as a resumed run would
    done = store.completed(verify=True)  # every visible chunk is complete and valid
    assert len(done) >= 3 and done == list(range(len(done)))  # written in order, no gaps
    assert [n for n in visible(d)] == [f"chunk_{i:05d}.npz" for i in done]  # temp files gone
    for i in done:
        assert_same(store.read_chunk(i), make_chunk(i))
    for i in store.missing():
        store.write_chunk(i, make_chunk(i))
    assert store.is_complete(verify=True)

    uninterrupted = new_store(tmp_path / "ref")
    for i in range(N):
        uninterrupted.write_chunk(i, make_chunk(i))
    assert_same(store.read_all(), uninterrupted.read_all())
    assert_same(store.read_all(), reference())
