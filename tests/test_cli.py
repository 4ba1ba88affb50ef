"""`ridax run` for tasks 0 and 1: outputs, trained-DA files and bad input (README, "Command line")."""

import json
import re
import subprocess
import sys

import numpy as np
import pytest

from ridax.cli import app as cli
from ridax.cli.app import main

ARGS = ["run", "task1", "--seeds", "3", "--steps", "30"]


def run_cli(argv, capsys):
    code = main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_out_holds_the_summary_arrays_gifs_and_curves(tmp_path, capsys):
    out = tmp_path / "out"
    code, _, err = run_cli(ARGS + ["--out", str(out)], capsys)
    assert code == 0, err
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(
        ["summary.json", "collisions_per_10.png"]
        + [f"{v}{ext}" for v in ("RIDA", "RI-only", "DA-only") for ext in (".npz", "_seed0.gif")]
    )
    summary = json.loads((out / "summary.json").read_text())
    assert summary["seeds"] == 3 and set(summary["variants"]) == {"RIDA", "RI-only", "DA-only"}
    with np.load(out / "RIDA.npz") as arrays:
        assert arrays["collisions"].shape == (3, 30) and arrays["poses"].shape == (3, 31, 3)


def test_a_saved_da_starts_the_next_run(tmp_path, capsys):
    path = tmp_path / "da.npz"
    assert run_cli(ARGS + ["--save-da", str(path)], capsys)[0] == 0
    fresh = tmp_path / "fresh"
    loaded = tmp_path / "loaded"
    assert run_cli(ARGS + ["--out", str(fresh)], capsys)[0] == 0
    assert run_cli(ARGS + ["--load-da", str(path), "--out", str(loaded)], capsys)[0] == 0
    with np.load(fresh / "DA-only.npz") as a, np.load(loaded / "DA-only.npz") as b:
        assert not np.array_equal(a["poses"], b["poses"])  # the loaded DAs act otherwise
    with np.load(fresh / "RI-only.npz") as a, np.load(loaded / "RI-only.npz") as b:
        assert np.array_equal(a["poses"], b["poses"])  # no DA to load


@pytest.mark.parametrize(
    "extra,field",
    [
        (["--seeds", "0"], "--seeds"),
        (["--steps", "0"], "--steps"),
        (["--sustain", "0"], "sustain"),
        (["--load-da", "missing.npz"], "missing.npz"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys, extra, field):
    out = tmp_path / "out"
    code, _, err = run_cli(ARGS + extra + ["--out", str(out)], capsys)
    assert code == 2 and field in err and len(err.strip().splitlines()) == 1
    assert not out.exists() and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "argv,field",
    [
        (["run", "task1", "--no-ri", "--sustain", "3"], "--sustain"),
        (["run", "task1", "--save-da", "same", "--out", "same"], "--save-da"),
        (["run", "task2", "--learner", "mlp"], "--learner"),
    ],
)
def test_contradictory_flags_are_refused(tmp_path, capsys, monkeypatch, argv, field):
    monkeypatch.chdir(tmp_path)
    code, _, err = run_cli(argv + ["--seeds", "2"], capsys)
    assert code == 2 and field in err
    assert list(tmp_path.iterdir()) == []


def test_task0_has_no_da_to_save(tmp_path, capsys):
    code, _, err = run_cli(["run", "task0", "--seeds", "2", "--save-da", str(tmp_path / "da.npz")], capsys)
    assert code == 2 and "--save-da" in err
    assert list(tmp_path.iterdir()) == []


def test_a_ragged_map_is_refused(tmp_path, capsys):
    bad = tmp_path / "bad.txt"
    bad.write_text("....\n..\n....\n")
    code, _, err = run_cli(ARGS + ["--arena", str(bad)], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("where", ["save-da", "out"])
def test_an_output_path_that_cannot_be_written_is_refused_before_running(tmp_path, capsys, where):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    flag = ["--save-da", str(tmp_path / "no_dir" / "da.npz")] if where == "save-da" else ["--out", str(blocker / "sub")]
    code, out, err = run_cli(ARGS + flag, capsys)
    assert code == 2 and f"--{where}" in err and len(err.strip().splitlines()) == 1
    assert "RIDA" not in out  # nothing ran
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


def test_a_200_step_task2_da_starts_task3(tmp_path, capsys):
    path = tmp_path / "task2.npz"
    code, out, err = run_cli(["run", "task2", "--seeds", "3", "--steps", "200", "--save-da", str(path)], capsys)
    assert code == 0, err
    assert "task2 200 steps" in out
    code, out, err = run_cli(
        [
            "run",
            "task3",
            "--seeds",
            "3",
            "--steps",
            "20",
            "--load-da",
            str(path),
            "--save-da",
            str(tmp_path / "task3.npz"),
        ],
        capsys,
    )
    assert code == 0, err
    assert "(task2 200 steps)" in out and "task2 200 steps, then task3 20 steps" in out


def test_import_ridax_exposes_the_public_modules():
    import subprocess
    import sys

    code = (
        "import ridax\n"
        "for name in ('checkpoint', 'compare', 'core', 'devices', 'engine', 'learners', 'playback', 'plots', "
        "'protocols', 'reflexes', 'stats', 'sweep', 'tasks', 'wrappers', 'arena', 'sensors'):\n"
        "    assert hasattr(ridax, name), name\n"
        "import jax._src.xla_bridge as xb\n"
        "assert not xb._backends, 'import ridax started a backend'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_help_shows_percent_signs_once(capsys):
    for command in ("run", "compare"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        out = capsys.readouterr().out
        assert "95%" in out and "%%" not in out


def test_the_task_table_states_its_units_names_its_vehicles_and_gives_the_thirds_as_rates(tmp_path, capsys):
    out = tmp_path / "t1"
    assert main(["run", "task1", "--seeds", "3", "--steps", "30", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "collisions per 100 steps" in printed
    for name in ("RIDA", "RI-only", "DA-only"):
        assert f"{name}: " in printed  # the legend defines each row's name
    summary = json.loads((out / "summary.json").read_text())["variants"]["RIDA"]
    collisions = np.load(out / "RIDA.npz")["collisions"]
    np.testing.assert_allclose(summary["first_third_per_100"]["mean"], collisions[:, :10].sum(1).mean() * 10.0)
    np.testing.assert_allclose(summary["last_third_per_100"]["mean"], collisions[:, 20:].sum(1).mean() * 10.0)


def test_run_announces_its_memory_and_shows_progress_unless_asked_not_to(capsys):
    code, out, err = run_cli(["run", "task0", "--seeds", "3", "--steps", "10"], capsys)
    assert code == 0 and "of results)" in out.splitlines()[0]
    assert "3/3" in err  # the progress bar, on stderr
    code, out, err = run_cli(["run", "task0", "--seeds", "3", "--steps", "10", "--no-progress"], capsys)
    assert code == 0 and err == ""


def test_compare_runs_the_tasks_own_length_and_refuses_mixed_lengths(capsys):
    code, out, err = run_cli(["compare", "task0", "task1", "--seeds", "3", "--reps", "10", "--no-progress"], capsys)
    assert code == 0 and "3 seeds x 100 steps" in out and "of results)" in out
    code, out, err = run_cli(["compare", "task1", "task2", "--seeds", "3"], capsys)
    assert code == 2 and "task1 100, task2 2000" in err and len(err.strip().splitlines()) == 1


def test_a_sweep_runs_the_tasks_own_length_by_default(tmp_path):
    import ridax

    result = ridax.sweep("task2", seeds=2, out=tmp_path / "s", progress=False, grid=None)
    assert result.steps == 2000


def test_another_learner_drives_the_task1_vehicles(capsys):
    """--learner swaps every learning DA (RIDA's, DA-only's); the RI-only vehicle keeps going straight."""
    code, out, _ = run_cli(
        ["run", "task1", "--learner", "arp", "--seeds", "4", "--steps", "20", "--no-progress"], capsys
    )
    assert code == 0
    assert "RIDA: the ARP DA with the collision RI" in out and "RRNN" not in out


def test_a_fault_and_its_step_sweep_from_the_command_line(tmp_path, capsys):
    def argv(steps, out):
        return ["sweep", "task1", "--seeds", "4", "--steps", "40", "--fault", "remove:collision@10", "--grid"] + [
            f"faults.remove-collision.at={steps}",
            "--out",
            str(tmp_path / out),
            "--no-progress",
        ]

    code, _, err = run_cli(argv("10,20", "s"), capsys)
    assert code == 0, err
    code, _, err = run_cli(argv("10,40", "t"), capsys)  # a grid point past the run's end
    assert code == 2 and "is not before the run's end" in err and not (tmp_path / "t").exists()


@pytest.mark.parametrize("signame, status", [("SIGTERM", 143), ("SIGHUP", 129)])
def test_sigterm_and_sighup_end_a_run_like_ctrl_c(tmp_path, capsys, monkeypatch, signame, status):
    """The signal lands after the run's first variant has run and before anything is written:
    one line, the conventional status (128 + the signal), and no output directory left."""
    import os
    import signal

    import ridax

    real_run = ridax.engine.run

    def run_then_signal(*args, **kwargs):
        result = real_run(*args, **kwargs)
        os.kill(os.getpid(), getattr(signal, signame))  # handled at the next bytecode, inside the command
        return result

    monkeypatch.setattr(ridax.engine, "run", run_then_signal)
    monkeypatch.setattr(ridax, "run", run_then_signal, raising=False)
    before = {s: signal.getsignal(s) for s in (signal.SIGTERM, signal.SIGHUP)}
    try:
        code, out, err = run_cli(
            ["run", "task1", "--seeds", "4", "--steps", "20", "--out", str(tmp_path / "run")], capsys
        )
    finally:
        for s, handler in before.items():
            signal.signal(s, handler)
    assert code == status, err
    assert err.strip().splitlines()[-1] == "ridax run: interrupted; no output was written", err
    assert "Traceback" not in err
    assert not (tmp_path / "run").exists() or not any((tmp_path / "run").iterdir())


def test_help_imports_no_jax_brax_or_mujoco():
    """``ridax --help`` (and every subcommand's) builds the whole parser: it stays quick."""
    code = (
        "import sys\nfrom ridax import cli\ntry:\n    cli.main(['--help'])\nexcept SystemExit:\n    pass\n"
        "print(sorted({m.split('.')[0] for m in sys.modules} & {'jax', 'brax', 'mujoco', 'matplotlib', 'flax'}))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip().splitlines()[-1] == "[]", out.stdout[-300:]


def test_the_learner_choices_are_the_registrys():
    from ridax.learners import LEARNERS

    assert cli.LEARNER_CHOICES == tuple(sorted(name for name in LEARNERS if name != "forward"))


_BLOCKED = """
import importlib.abc, sys

class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in ("brax", "mujoco"):
            raise ImportError(f"blocked: {name}")

sys.meta_path.insert(0, Block())
import ridax.experiments.stats
from ridax import cli
try:
    code = cli.main(sys.argv[1:])
except SystemExit as stop:
    code = stop.code
print("exit", code)
"""


@pytest.mark.parametrize("argv", [["--help"], ["run", "task1", "--seeds", "2", "--steps", "10"]])
def test_the_grid_runs_with_brax_and_mujoco_blocked(argv, tmp_path):
    """``ridax --help``, ``ridax run task1`` and ``import ridax.experiments.stats`` never import brax or
    MuJoCo: the walker is imported when it is used."""
    out = subprocess.run([sys.executable, "-c", _BLOCKED, *argv], capture_output=True, text=True, cwd=tmp_path)
    assert out.stdout.strip().splitlines()[-1] == "exit 0", out.stderr[-2000:]


def test_a_leg_still_being_searched_counts_against_the_share_found(capsys):
    """task 2 stopped mid-leg: the share that found the light is over every seed that began
    the leg, and the seeds still searching are named (it gave 'found 100 %' over those that
    had finished)."""
    code, out, _ = run_cli(["run", "task2", "--seeds", "8", "--steps", "5", "--no-progress"], capsys)
    assert code == 0
    line = next(x for x in out.splitlines() if x.strip().startswith("(3, 2, 7)"))
    ended, searching = (
        int(n) for n in re.search(r"over the (\d+) seeds that ended it, (\d+) still searching", line).groups()
    )
    assert ended + searching == 8 and searching > 0
    share = int(re.search(r"found +(\d+)% \[", line).group(1))
    assert share <= round(100 * ended / 8) and " of 8 " in line
