"""Tests for ridax.sweep and `ridax sweep`: one compile for a whole grid, bit-identity with
ridax.run, kill -9 / Ctrl-C and resume, refusal of bad input and of damaged directories (exit
2, nothing changed), bounded memory, two host devices and two jax.distributed processes."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import os
import shutil
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import jax
import numpy as np
import pytest

import ridax
from ridax.cli import app as cli
from ridax.experiments import tasks
from ridax.experiments import sweep as sweep_lib
from ridax.experiments.sweep import manifest as sweep_manifest
from ridax.runner import params as sweep_grid
from ridax.io.store import StoreError

REPO = Path(__file__).resolve().parents[1]
STEPS = 25
N_SEEDS = 10
CHUNK = 4  # 3 chunks, the last one padded from 2 seeds to 4
GRID = {"learner.action_rate": [0.3, 0.5], "collision.sustain": [1, 3]}
CLI_ARGS = [
    "sweep",
    "task1",
    "--seeds",
    str(N_SEEDS),
    "--steps",
    str(STEPS),
    "--chunk-seeds",
    str(CHUNK),
    "--grid",
    "learner.action_rate=0.3,0.5",
    "--grid",
    "collision.sustain=1,3",
    "--no-progress",
]
SWEEP_CODE = f"""
def run(out, **kw):
    import ridax  # imported late: jax.distributed.initialize() must come before the backend starts
    kw.setdefault("chunk_seeds", {CHUNK})
    return ridax.sweep("task1", seeds={N_SEEDS}, steps={STEPS}, grid={GRID!r}, out=out, progress=False, **kw)
"""


def child_env(**extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    return dict(env, PYTHONPATH=str(REPO), JAX_PLATFORMS="cpu", **extra)


def point_config(point: dict):
    """The grid point as a static config, built independently of ridax.sweep."""
    config = tasks.task1()
    return config.replace(
        learner=dataclasses.replace(config.learner, action_rate=point["learner.action_rate"]),
        reflexes=(dataclasses.replace(config.reflexes[0], sustain=point["collision.sustain"]),),
    )


def digest(directory: Path) -> dict[str, str]:
    """SHA-256 of every file under `directory`."""
    return {
        str(p.relative_to(directory)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(directory.rglob("*"))
        if p.is_file()
    }


def assert_same_arrays(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        assert a[k].dtype == b[k].dtype and a[k].shape == b[k].shape and np.array_equal(a[k], b[k]), k


class _Compiles(logging.Handler):
    def __init__(self):
        super().__init__(logging.DEBUG)
        self.messages: list[str] = []

    def emit(self, record):
        message = record.getMessage()
        if message.startswith("Compiling "):
            self.messages.append(message)


@pytest.fixture(scope="module")
def grid_sweep(tmp_path_factory):
    """The 2 x 2 grid over N_SEEDS seeds, with the compile log of the sweep."""
    out = tmp_path_factory.mktemp("sweep") / "grid"
    handler, logger = _Compiles(), logging.getLogger("jax")
    logger.addHandler(handler)
    jax.config.update("jax_log_compiles", True)
    try:
        result = ridax.sweep("task1", seeds=N_SEEDS, steps=STEPS, grid=GRID, out=out, chunk_seeds=CHUNK, progress=True)
    finally:
        jax.config.update("jax_log_compiles", False)
        logger.removeHandler(handler)
    return result, handler.messages


_COMPILES: list[float] = []


def _listen(event, duration, **kwargs):
    if event == "/jax/core/compile/backend_compile_duration":
        _COMPILES.append(duration)


jax.monitoring.register_event_duration_secs_listener(_listen)  # once per test session


def count_compiles(fn):
    before = len(_COMPILES)
    value = fn()
    return value, len(_COMPILES) - before


# ---------------------------------------------------------------------------- grid, compile, identity
def test_param_names_and_set_param():
    config = tasks.task1()
    names = sweep_lib.param_names(config)
    assert {
        "learner.action_rate",
        "learner.feature_trace",
        "collision.sustain",
        "collision.reinforcement",
        "collision_reinforcement",
    } <= set(names)
    params = sweep_lib.set_param(config, config.params(), "collision.sustain", 4)
    assert params.reflexes[0].sustain.dtype == np.int32 and int(params.reflexes[0].sustain) == 4
    assert sweep_lib.param_names(tasks.task0()) == [
        "collision.reinforcement",
        "collision.sustain",
        "collision_reinforcement",
    ]


def test_function_reflex_parameters_are_sweepable():
    import jax.numpy as jnp

    from ridax.worlds.grid.reflexes import Proposal, from_function

    def forward(params, senses, da_action, u):
        return Proposal(active=senses["sonar"][8] > 0, action=jnp.int32(2), reinforcement=jnp.float32(params["reward"]))

    config = tasks.task1()
    config = config.replace(reflexes=config.reflexes + (from_function("forward", rank=1, fn=forward, reward=0.5),))
    assert "forward.reward" in sweep_lib.param_names(config)
    grid = sweep_grid._normalise_grid(config, {"forward.reward": ["0.25", 2]})
    assert grid == {"forward.reward": [0.25, 2.0]}
    stacked = sweep_grid._grid_params(config, sweep_lib.grid_points(grid))
    assert np.array_equal(stacked.reflexes[0]["reward"], np.float32([0.25, 2.0]))  # rank 1 comes first
    with pytest.raises(ValueError, match="forward.reward: expected a number"):
        sweep_grid._normalise_grid(config, {"forward.reward": [True]})


def test_grid_is_one_compile_and_matches_separate_runs(grid_sweep):
    result, compiles = grid_sweep
    program = [m for m in compiles if f"uint32[{CHUNK}]" in m and "float32[4]" in m]
    assert len(program) == 1, compiles  # three chunks (one padded), four grid points: one program
    assert result.points == [{"learner.action_rate": a, "collision.sustain": s} for a in (0.3, 0.5) for s in (1, 3)]
    arrays = result.load()
    assert arrays["collisions_per_bin"].shape == (4, N_SEEDS, 3) and arrays["collisions_per_bin"].dtype == np.int8
    assert np.array_equal(arrays["seeds"], np.arange(N_SEEDS))
    for g, point in [(0, result.points[0]), (3, result.points[3])]:  # both hyperparameters differ
        reference = ridax.run(point_config(point), seeds=N_SEEDS, steps=STEPS, record="bins")
        for field in sweep_lib.BIN_FIELDS:
            assert np.array_equal(arrays[field][g], np.asarray(getattr(reference, field))), (point, field)
    # the grid points differ (the sweep did not run one point four times)
    assert len({arrays["control_per_bin"][g].tobytes() for g in range(4)}) == 4


def test_overrides_per_bin_are_stored(grid_sweep):
    """The RI activations (steps an RI changed the DA's action) are stored like control_per_bin."""
    result, _ = grid_sweep
    p = len(tasks.task1().reflexes)
    assert "overrides_per_bin" in sweep_lib.BIN_FIELDS and "overrides_per_bin" in result.fields
    manifest = json.loads((result.directory / "manifest.json").read_text())
    assert manifest["config"]["arrays"]["overrides_per_bin"] == {"dtype": "int8", "shape": [3, p + 1]}
    arrays = result.load(["overrides_per_bin", "control_per_bin"])
    assert arrays["overrides_per_bin"].shape == (4, N_SEEDS, 3, p + 1) == arrays["control_per_bin"].shape
    assert arrays["overrides_per_bin"].dtype == np.int8
    for g, point in enumerate(result.points):
        reference = ridax.run(point_config(point), seeds=N_SEEDS, steps=STEPS, record="bins")
        assert np.array_equal(arrays["overrides_per_bin"][g], np.asarray(reference.overrides_per_bin)), point
    overrides = arrays["overrides_per_bin"].astype(np.int32)
    assert overrides[..., 1].sum() > 0  # the collision RI acted, so the figure has something to draw
    assert (overrides <= arrays["control_per_bin"]).all() and overrides[..., 0].sum() == 0


def test_store_read_all_matches_load(grid_sweep):
    """SweepStore.read_all lays a sweep's chunks out on [grid points, seeds, ...], as load does."""
    result, _ = grid_sweep
    arrays = result.store.read_all()
    loaded = result.load()
    assert np.array_equal(arrays.pop("points"), np.arange(len(result.points)))
    assert_same_arrays(arrays, loaded)
    assert list(result.store.read_all(keys=["collisions_per_bin"])) == ["collisions_per_bin"]


def test_new_values_and_explicit_seeds_reuse_the_program(grid_sweep, tmp_path):
    other = {"learner.action_rate": [0.1, 0.9], "collision.sustain": [2, 5]}
    _, n = count_compiles(
        lambda: ridax.sweep(
            "task1", seeds=N_SEEDS, steps=STEPS, grid=other, out=tmp_path / "v", chunk_seeds=CHUNK, progress=False
        )
    )
    assert n == 0  # traced hyperparameters: other values, no compile
    seeds = [7, 3, 9, 2, 5]  # not a range: stored in seeds.npz; each seed's results as in the full sweep
    result, n = count_compiles(
        lambda: ridax.sweep(
            "task1", seeds=seeds, steps=STEPS, grid=GRID, out=tmp_path / "s", chunk_seeds=CHUNK, progress=False
        )
    )
    assert n == 0 and (tmp_path / "s" / "seeds.npz").is_file() and result.record["seeds"]["range"] is None
    arrays, full = sweep_lib.open_sweep(tmp_path / "s").load(), grid_sweep[0].load()
    assert np.array_equal(arrays["seeds"], seeds)
    for field in sweep_lib.BIN_FIELDS:
        assert np.array_equal(arrays[field], full[field][:, seeds]), field


def test_manifest_records_config_versions_and_seeds(grid_sweep):
    result, _ = grid_sweep
    manifest = json.loads((result.directory / "manifest.json").read_text())
    config = manifest["config"]
    assert config["task"] == "task1" and config["steps"] == STEPS
    assert config["grid"] == [[k, v] for k, v in GRID.items()]
    assert config["seeds"]["range"] == [0, N_SEEDS] and len(config["seeds"]["sha256"]) == 64
    assert config["chunks"]["chunk_seeds"] == CHUNK and config["chunks"]["n_chunks"] == 3
    assert config["vehicle"]["agent"]["learner"]["action_rate"] == tasks.task1().learner.action_rate
    assert manifest["versions"]["ridax"] == ridax.__version__ and manifest["versions"]["jax"] == jax.__version__


def test_rerun_of_a_complete_sweep_changes_nothing(grid_sweep):
    result, _ = grid_sweep
    before = digest(result.directory)
    again, n = count_compiles(
        lambda: ridax.sweep("task1", seeds=N_SEEDS, steps=STEPS, grid=GRID, out=result.directory, progress=False)
    )  # chunking from the store
    assert n == 0 and digest(result.directory) == before and again.points == result.points


# ---------------------------------------------------------------------------- functions in the manifest
IDENTITY_SOURCE = """
import jax.numpy as jnp
def forward(params, senses, da_action, u, scale=SCALE):
    return jnp.{op}(senses["sonar"][8] * scale + LIMIT)
"""


def _exec_forward(op="sin", scale=1.0, limit=0.5):
    namespace = {"SCALE": scale, "LIMIT": limit}
    exec(compile(IDENTITY_SOURCE.format(op=op), "<forward>", "exec"), namespace)
    return namespace["forward"]


def test_function_identity_is_name_and_code_hash():
    identity = sweep_manifest._function_identity
    base = identity(_exec_forward())
    assert base["function"].endswith(".forward") and len(base["code_sha256"]) == 64
    assert identity(_exec_forward()) == base  # another function object of the same code: same identity
    assert identity(_exec_forward(op="cos")) != base  # another call (co_names)
    assert identity(_exec_forward(scale=2.0)) != base  # another default argument
    assert identity(_exec_forward(limit=0.7)) != base  # another plain module global it reads

    def closure(k, text):
        def inner(x):
            return x * k + len(text)

        return inner

    assert identity(closure(2, "a")) == identity(closure(2, "a"))
    assert len({identity(closure(k, text))["code_sha256"] for k, text in [(2, "a"), (3, "a"), (2, "b")]}) == 3

    def nested(x):
        return (lambda y: y + 1)(x)

    def nested_edited(x):
        return (lambda y: y + 2)(x)

    nested_edited.__qualname__ = nested.__qualname__
    assert identity(nested)["function"] == identity(nested_edited)["function"]
    assert identity(nested) != identity(nested_edited)  # a constant of a nested code object
    described = sweep_manifest._describe({"fn": nested})
    assert described == {"fn": identity(nested)}  # what the manifest records for a function


def test_edited_function_reflex_is_refused_on_resume(tmp_path):
    import jax.numpy as jnp

    from ridax.worlds.grid.reflexes import Proposal, from_function

    def forward(params, senses, da_action, u):
        return Proposal(active=senses["sonar"][8] > 0, action=jnp.int32(2), reinforcement=jnp.float32(params["reward"]))

    original = forward

    def forward(params, senses, da_action, u):  # noqa: F811 -- edited: same qualified name, another action
        return Proposal(active=senses["sonar"][8] > 0, action=jnp.int32(1), reinforcement=jnp.float32(params["reward"]))

    assert original.__qualname__ == forward.__qualname__ and original.__module__ == forward.__module__
    base = tasks.task1()

    def config(fn):
        return base.replace(reflexes=base.reflexes + (from_function("forward", rank=1, fn=fn, reward=0.5),))

    out = tmp_path / "fn"
    kwargs = dict(seeds=4, steps=5, out=out, progress=False)
    first = ridax.sweep(config(original), **kwargs)
    stored = json.loads((out / "manifest.json").read_text())["config"]["vehicle"]["agent"]["reflexes"][1]["fn"]
    assert stored["function"].endswith("test_edited_function_reflex_is_refused_on_resume.<locals>.forward")
    before = digest(out)
    with pytest.raises(StoreError, match=r"different config.*vehicle\.agent\.reflexes\.1\.fn\.code_sha256") as error:
        ridax.sweep(config(forward), **kwargs)
    assert "nothing was changed" in str(error.value) and digest(out) == before
    again = ridax.sweep(config(original), **kwargs)  # the same function resumes
    assert digest(out) == before and again.points == first.points


# ---------------------------------------------------------------------------- bad input: exit 2, nothing damaged
@pytest.mark.parametrize(
    "argv, words",
    [
        (["sweep", "task9", "--seeds", "4", "--steps", "5"], "unknown task 'task9'"),
        (
            ["sweep", "task1", "--seeds", "4", "--steps", "5", "--grid", "learner.nope=1"],
            "unknown hyperparameter 'learner.nope'",
        ),
        (
            ["sweep", "task1", "--seeds", "4", "--steps", "5", "--grid", "collision.sustain=1,2.5"],
            "expected an integer, got '2.5'",
        ),
        (["sweep", "task1", "--seeds", "4", "--steps", "5", "--grid", "learner.action_rate=fast"], "expected a number"),
        (
            ["sweep", "task1", "--seeds", "4", "--steps", "5", "--grid", "learner.action_rate=0.5,1.5"],
            "1.5 is above the allowed range",
        ),
        (
            ["sweep", "task1", "--seeds", "4", "--steps", "5", "--grid", "collision.sustain=0"],
            "below the allowed minimum 1",
        ),
        (["sweep", "task1", "--seeds", "0", "--steps", "5"], "--seeds: must be at least 1"),
        (["sweep", "task1", "--seeds", "4", "--steps", "many"], "--steps: expected an integer"),
        (["sweep", "task1", "--seeds", "4", "--steps", "5", "--grid", "learner.action_rate"], "expected NAME=V1,V2"),
        (["sweep", "task1", "--steps", "5"], "required: --seeds"),
        (["sweep", "task1", "--seeds", "4", "--steps", "5", "--coordinator", "localhost:1"], "go together"),
        # in this process JAX has long started: jax.distributed.initialize() can no longer run first
        (
            ["sweep", "task1", "--seeds", "4", "--steps", "5", "--distributed"],
            "jax.distributed.initialize() must come first",
        ),
    ],
)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys, argv, words):
    out = tmp_path / "never"
    argv = argv + ["--out", str(out)] if "--out" not in argv else argv
    try:
        code = cli.main(argv)
    except SystemExit as exit_:  # argparse's own errors
        code = exit_.code
    err = capsys.readouterr().err
    assert code == 2 and words in err and len(err.strip().splitlines()) == 1, err
    assert not out.exists()


def copy_sweep(result, tmp_path) -> Path:
    d = tmp_path / "copy"
    shutil.copytree(result.directory, d)
    return d


def run_cli(argv, capsys):
    code = cli.main(argv)
    return code, capsys.readouterr()


def test_resume_with_a_different_config_is_refused(grid_sweep, tmp_path, capsys):
    d = copy_sweep(grid_sweep[0], tmp_path)
    before = digest(d)
    argv = [a if a != str(STEPS) else "30" for a in CLI_ARGS] + ["--out", str(d)]
    code, captured = run_cli(argv, capsys)
    assert code == 2 and "different config" in captured.err and "steps (stored 25, given 30)" in captured.err
    assert len(captured.err.strip().splitlines()) == 1 and digest(d) == before
    # a directory of something else entirely
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    code, captured = run_cli(CLI_ARGS + ["--out", str(tmp_path / "other")], capsys)
    assert code == 2 and "holds no manifest.json" in captured.err
    assert (tmp_path / "other" / "notes.txt").read_text() == "mine" and len(list((tmp_path / "other").iterdir())) == 1


def test_a_second_writer_is_refused_in_one_line_naming_the_first(grid_sweep, tmp_path, capsys, no_compiling):
    """A live process holds the directory's lock: `ridax sweep` on it refuses, naming it, and
    changes nothing."""
    d = copy_sweep(grid_sweep[0], tmp_path)
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            f"from ridax.io.store import SweepStore; import time\nwith SweepStore.open({str(d)!r}).lock():\n"
            "    print('held', flush=True); time.sleep(60)",
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "held"
        before = digest(d)
        code, captured = run_cli(CLI_ARGS + ["--out", str(d)], capsys)
        assert code == 2 and f"being written by process {holder.pid}" in captured.err
        assert len(captured.err.strip().splitlines()) == 1 and digest(d) == before
    finally:
        holder.kill()
        holder.wait()


def test_a_resume_across_versions_is_refused_in_one_line_unless_allowed(grid_sweep, tmp_path, capsys, monkeypatch):
    d = copy_sweep(grid_sweep[0], tmp_path)
    before = digest(d)
    other = {**sweep_manifest._versions(), "ridax": "0.2.0+0000000000"}
    monkeypatch.setattr(sweep_manifest, "_versions", lambda: other)
    monkeypatch.setattr(sys.modules["ridax.experiments.sweep.run"], "_versions", lambda: other)
    code, captured = run_cli(CLI_ARGS + ["--out", str(d)], capsys)
    assert code == 2 and "other versions" in captured.err and "--allow-version-change" in captured.err
    assert len(captured.err.strip().splitlines()) == 1 and digest(d) == before
    code, captured = run_cli(CLI_ARGS + ["--out", str(d), "--allow-version-change"], capsys)
    assert code == 0 and "different versions" in captured.err  # resumed, with one warning line


@pytest.mark.parametrize("damage", ["flip", "truncate"])
def test_corrupted_chunk_is_refused_then_repaired(grid_sweep, tmp_path, capsys, damage):
    result = grid_sweep[0]
    d = copy_sweep(result, tmp_path)
    chunk = d / "chunks" / "chunk_00001.npz"
    data = bytearray(chunk.read_bytes())
    if damage == "flip":
        data[len(data) // 2] ^= 0xFF
    else:
        data = data[: len(data) // 3]
    chunk.write_bytes(bytes(data))
    before = digest(d)
    code, captured = run_cli(CLI_ARGS + ["--out", str(d)], capsys)
    assert code == 2 and "chunk_00001.npz" in captured.err and "--repair" in captured.err
    assert len(captured.err.strip().splitlines()) == 1 and digest(d) == before
    with pytest.raises(StoreError, match="chunk_00001"):
        sweep_lib.open_sweep(d).load()
    code, captured = run_cli(CLI_ARGS + ["--out", str(d), "--repair"], capsys)
    assert code == 0 and "collisions/100 steps" in captured.out
    assert_same_arrays(sweep_lib.open_sweep(d).load(), result.load())


def test_corrupted_manifest_is_refused(grid_sweep, tmp_path, capsys):
    d = copy_sweep(grid_sweep[0], tmp_path)
    manifest = d / "manifest.json"
    manifest.write_text(manifest.read_text()[:-40])
    before = digest(d)
    code, captured = run_cli(CLI_ARGS + ["--out", str(d)], capsys)
    assert code == 2 and "manifest" in captured.err and "truncated or corrupted" in captured.err
    assert digest(d) == before


def test_help(capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main(["sweep", "--help"])
    assert exit_.value.code == 0
    out = capsys.readouterr().out
    assert "--grid NAME=V1,V2,..." in out and "--chunk-seeds" in out and "resume" in out


# ---------------------------------------------------------------------------- kill -9, Ctrl-C, resume
KILL_ARGS = [
    "task1",
    "--seeds",
    "4096",
    "--steps",
    "100",
    "--chunk-seeds",
    "256",
    "--grid",
    "collision.sustain=1,2",
    "--no-progress",
]


def start_cli(out: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "ridax", "sweep", *KILL_ARGS, "--out", str(out)],
        cwd=REPO,
        env=child_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def chunk_files(out: Path) -> list[str]:
    d = out / "chunks"
    return sorted(p.name for p in d.glob("chunk_*.npz")) if d.is_dir() else []


def wait_for_chunks(proc, out: Path, n: int, timeout: float = 120.0) -> list[str]:
    start = time.monotonic()
    while len(chunk_files(out)) < n:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - start < timeout, "no chunk appeared"
        time.sleep(0.005)
    return chunk_files(out)


def test_kill_9_ctrl_c_and_sigterm_then_resume_give_identical_results(tmp_path):
    out = tmp_path / "killed"
    proc = start_cli(out)
    seen = wait_for_chunks(proc, out, 1)
    proc.send_signal(signal.SIGKILL)
    proc.communicate()
    assert proc.returncode == -signal.SIGKILL
    stored = chunk_files(out)
    assert len(seen) <= len(stored) < 16  # killed mid-sweep
    proc = start_cli(out)  # resume, then Ctrl-C once it has stored another chunk
    wait_for_chunks(proc, out, len(stored) + 1)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    if proc.returncode != 0:  # it may have finished before the signal landed
        assert proc.returncode == 130 and "rerun the same command to resume" in err, err
    stored = chunk_files(out)
    if len(stored) < 16:  # resume, then SIGTERM (a scheduler, `timeout`, `docker stop`): as Ctrl-C, 143
        proc = start_cli(out)
        wait_for_chunks(proc, out, len(stored) + 1)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
        if proc.returncode != 0:
            assert proc.returncode == 143 and "rerun the same command to resume" in err, err
            assert len(err.strip().splitlines()) == 1, err
    assert not (out / ".lock").exists() or len(chunk_files(out)) < 16  # a clean exit releases the lock
    proc = start_cli(out)
    stdout, err = proc.communicate(timeout=120)
    assert proc.returncode == 0, err
    assert len(chunk_files(out)) == 16 and not [p for p in (out / "chunks").iterdir() if p.name.startswith(".")]

    reference = ridax.sweep(
        "task1",
        seeds=4096,
        steps=100,
        grid={"collision.sustain": [1, 2]},
        out=tmp_path / "uninterrupted",
        chunk_seeds=256,
        progress=False,
    )
    assert_same_arrays(sweep_lib.open_sweep(out).load(), reference.load())
    killed = json.loads((out / "manifest.json").read_text())
    clean = json.loads((tmp_path / "uninterrupted" / "manifest.json").read_text())
    assert killed["config_hash"] == clean["config_hash"]


# ---------------------------------------------------------------------------- memory
MEMORY_CODE = """
import resource, sys
import ridax
ridax.sweep("task1", seeds=int(sys.argv[1]), steps=20, out=sys.argv[2], chunk_seeds=1024, progress=False)
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
"""


def test_memory_is_bounded_in_the_number_of_seeds(tmp_path):
    peaks = {}
    for n in (10_000, 100_000):
        proc = subprocess.run(
            [sys.executable, "-c", MEMORY_CODE, str(n), str(tmp_path / str(n))],
            cwd=REPO,
            env=child_env(),
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert proc.returncode == 0, proc.stderr
        peaks[n] = int(proc.stdout.split()[-1]) * 1024  # ru_maxrss is in KiB on Linux
    # one arena carries ~3.4 KB of state: running 100k seeds at once would add ~340 MB
    print({n: f"{peak / 2**20:.0f} MiB" for n, peak in peaks.items()})
    assert peaks[100_000] - peaks[10_000] < 100e6 and peaks[100_000] < 1.5 * peaks[10_000], peaks


# ---------------------------------------------------------------------------- devices, processes
def test_two_host_devices_are_bit_identical_to_one(grid_sweep, tmp_path):
    code = SWEEP_CODE + textwrap.dedent("""
        import sys, jax
        assert len(jax.local_devices()) == 2, jax.local_devices()
        run(sys.argv[1])
        run(sys.argv[1] + "_odd", chunk_seeds=5)  # 5 seeds per chunk: padded to 6 for two shards
    """)
    proc = subprocess.run(
        [sys.executable, "-c", code, str(tmp_path / "two")],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
        env=child_env(XLA_FLAGS="--xla_force_host_platform_device_count=2"),
    )
    assert proc.returncode == 0, proc.stderr
    assert_same_arrays(sweep_lib.open_sweep(tmp_path / "two").load(), grid_sweep[0].load())
    assert_same_arrays(sweep_lib.open_sweep(tmp_path / "two_odd").load(), grid_sweep[0].load())


DISTRIBUTED_CODE = (
    SWEEP_CODE
    + """
import sys, jax
jax.distributed.initialize(coordinator_address=sys.argv[1], num_processes=2, process_id=int(sys.argv[2]))
assert jax.process_count() == 2
result = run(sys.argv[3])
print("process", jax.process_index(), "points", len(result.points))
"""
)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


def test_two_jax_distributed_processes_match_one(grid_sweep, tmp_path):
    out, address = tmp_path / "distributed", f"localhost:{free_port()}"
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", DISTRIBUTED_CODE, address, str(i), str(out)],
            cwd=REPO,
            env=child_env(),
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for i in range(2)
    ]
    try:
        outputs = [p.communicate(timeout=240) for p in procs]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
    for i, (p, (stdout, stderr)) in enumerate(zip(procs, outputs)):
        assert p.returncode == 0, f"process {i}: {stderr[-3000:]}"
        assert f"process {i} points 4" in stdout
    assert_same_arrays(sweep_lib.open_sweep(out).load(), grid_sweep[0].load())
    assert chunk_files(out) == ["chunk_00000.npz", "chunk_00001.npz", "chunk_00002.npz"]


def test_the_readmes_multi_host_command_runs_as_one_process(grid_sweep, tmp_path):
    """``ridax sweep ... --coordinator localhost:PORT --num-processes 1 --process-id 0``: the
    command starts jax.distributed before anything starts JAX's backend (building the task's
    config did, so it refused), and gives the one-process sweep's arrays."""
    out = tmp_path / "one-host"
    argv = [*CLI_ARGS, "--out", str(out), "--coordinator", f"localhost:{free_port()}"]
    child = subprocess.run(
        [sys.executable, "-m", "ridax", *argv, "--num-processes", "1", "--process-id", "0"],
        cwd=REPO,
        env=child_env(),
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert child.returncode == 0, child.stderr[-3000:]
    assert_same_arrays(sweep_lib.open_sweep(out).load(), grid_sweep[0].load())


def test_a_task2_sweep_stores_the_legs_outcomes_as_the_run_gives_them(tmp_path):
    """steps_to_light, light_found and leg_collisions are stored per seed, so a sweep's
    Table 7-1 never has to be guessed from the collision counts."""
    config = tasks.task2(leg_steps=20)
    result = ridax.sweep(config, seeds=6, steps=100, out=tmp_path / "s", progress=False)
    arrays = result.load()
    reference = ridax.run(config, seeds=6, steps=100, record="bins")
    for field in ("steps_to_light", "light_found", "leg_collisions"):
        assert field in result.fields
        assert np.array_equal(arrays[field][0], np.asarray(getattr(reference, field))), field
    assert (arrays["steps_to_light"][0] >= 0).all()  # 5 legs x 20 steps: every leg ended


def test_a_sweep_of_the_old_flat_format_is_refused_by_name_and_still_loads(tmp_path, monkeypatch):
    """A directory written before the world / agent split (format 1) is not resumed: the error
    names the change before anything runs, and its arrays still load."""
    out = tmp_path / "old"
    config = tasks.task1()
    with monkeypatch.context() as m:
        m.setattr(sweep_manifest, "SWEEP_FORMAT", 1)
        ridax.sweep(config, seeds=4, steps=5, out=out, progress=False)
    before = sorted((p.name, p.stat().st_mtime_ns) for p in out.rglob("*"))
    refused = r"format 1, and this ridax writes format 2: .*a world, an agent and a protocol"
    with pytest.raises(StoreError, match=refused):
        ridax.sweep(config, seeds=4, steps=5, out=out, progress=False)
    assert sorted((p.name, p.stat().st_mtime_ns) for p in out.rglob("*")) == before
    assert ridax.sweep.open_sweep(out).load(["collisions_per_bin"])["collisions_per_bin"].shape[1] == 4
