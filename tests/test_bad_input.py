"""Bad input in Python and on the command line: one clear error naming what is wrong, raised
before anything is compiled, allocated or written."""

from __future__ import annotations

import json
import re

import jax.numpy as jnp
import pytest

import ridax
from ridax import core, learners
from ridax.cli import app as cli
from ridax.experiments import tasks


@pytest.mark.parametrize("start", [(2.7, 2, 0), (True, 2, 0), ("2", 2, 0), (2, 2), (2, 2, 0, 1)])
def test_a_start_that_would_be_truncated_or_is_not_a_number_is_refused(start):
    with pytest.raises(ValueError, match="start: a pose is"):
        tasks.get("task1").replace(start=start)


def test_whole_float_starts_are_taken():
    assert tasks.get("task1").replace(start=(2.0, 2.0, 0.0)).start == (2, 2, 0)


def test_a_fractional_light_is_refused():
    with pytest.raises(ValueError, match="light: expected \\(row, col\\) integers"):
        tasks.get("task2").replace(light=(2.5, 2.5))


@pytest.mark.parametrize("learner", [None, "rrnn", object()])
def test_a_learner_that_is_not_one_is_refused(learner):
    with pytest.raises(ValueError, match="learner: .* is not a learner"):
        tasks.get("task1").replace(learner=learner)
    tasks.get("task1").replace(learner=learners.Perceptron())  # a real one is fine


def test_a_reflex_that_is_not_one_and_an_empty_device_list_are_refused():
    with pytest.raises(ValueError, match="'x' is not a reflex"):
        tasks.get("task1").replace(reflexes=("x",))
    with pytest.raises(ValueError, match="devices: empty list"):
        ridax.run(tasks.get("task1"), seeds=2, steps=3, devices=[])


def test_arbitrate_with_no_reflexes_returns_the_das_action():
    out = core.arbitrate(jnp.int32(3), [])
    assert int(out.action) == 3 and int(out.winner) == 0 and float(out.reinforcement) == 0.0


def test_too_many_seeds_for_this_machine_is_one_line_before_allocating(capsys):
    with pytest.raises(ValueError, match="seeds: 4294967296 seeds x 10 steps need about .* GiB"):
        ridax.run(tasks.get("task1"), seeds=2**32, steps=10)
    assert cli.main(["run", "task1", "--seeds", str(2**32), "--steps", "10"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""  # nothing printed before the refusal
    assert captured.err.count("\n") == 1 and "GiB" in captured.err


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "task1", "--seeds", "abc"],
        ["compare", "task1", "task0", "--steps", "x"],
        ["run", "task9"],
        ["walker", "trial", "--bogus"],
        [],
    ],
)
def test_argument_errors_are_one_line_not_a_usage_dump(argv, capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.main(argv)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error:" in err and "usage:" not in err, err


def test_a_maps_s_is_the_start(tmp_path, capsys):
    from ridax.worlds.grid import arena as arena_lib

    path = tmp_path / "s.txt"
    path.write_text("#######\n#.....#\n#...S.#\n#.....#\n#######\n")
    arena = arena_lib.load(str(path))
    from ridax.experiments.readings import Readings

    heading = Readings().pose((0, 0, 0))[2]  # the thesis's orientation 0, by the heading convention
    # a map without a light: task 4's instructor learns task 1; it starts on S under task4_start=task1
    readings = Readings(teacher="task1", task4_start="task1")
    for name in ("task0", "task1", "task4"):
        assert tasks.task(name).config(arena=arena, readings=readings).start == (2, 4, heading), name
    assert tasks.task("task4").config(arena=arena, readings=Readings(teacher="task1")).start is None  # random
    with pytest.raises(ValueError, match="needs a light"):
        tasks.task4(arena=arena)
    assert tasks.get("task1").start == (2, 2, heading)  # the thesis's map has no S: the thesis's start
    result = ridax.run(tasks.task("task1").config(arena=arena), seeds=2, steps=3, record="full")
    assert [tuple(p) for p in result.poses[:, 0].tolist()] == [(2, 4, heading), (2, 4, heading)]


def test_a_sweep_grid_with_a_repeated_value_is_refused(tmp_path, capsys):
    with pytest.raises(ValueError, match="given twice"):
        ridax.sweep("task1", 2, 5, grid={"learner.action_rate": [0.3, 0.5, 0.3]}, out=str(tmp_path / "s"))
    argv = ["sweep", "task1", "--seeds", "2", "--steps", "5", "--grid", "collision.sustain=1,2,01", "--out"]
    assert cli.main([*argv, str(tmp_path / "t")]) == 2
    assert "given twice" in capsys.readouterr().err
    assert not (tmp_path / "s").exists() and not (tmp_path / "t").exists()


def test_a_map_that_is_not_utf8_is_refused_naming_the_file(tmp_path, capsys):
    path = tmp_path / "latin.txt"
    path.write_bytes(b"#####\n#.\xff.#\n#####\n")
    assert cli.main(["run", "task1", "--arena", str(path), "--seeds", "2", "--steps", "3"]) == 2
    err = capsys.readouterr().err
    assert "latin.txt" in err and "UTF-8" in err and err.count("\n") == 1


@pytest.mark.parametrize(("name", "value"), [("learner.action_rate", -5.0), ("collision.sustain", -3)])
def test_traced_params_given_to_run_get_the_sweeps_range_checks(name, value):
    from ridax.runner.params import set_param

    config = tasks.get("task1")
    params = set_param(config, config.params(), name, value)
    with pytest.raises(ValueError, match=f"params {name}="):
        ridax.run(config, seeds=2, steps=3, params=params)
    grid = set_param(config, config.params(), "learner.action_rate", jnp.asarray([0.3, 2.0]))
    with pytest.raises(ValueError, match="2.0 is above"):  # a leaf with a grid axis: its extremes
        ridax.engine.check_params(config, grid)


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "task1", "--seeds", "2", "--steps", "3"],
        ["compare", "task1", "task0", "--seeds", "2", "--steps", "3"],
        ["sweep", "task1", "--seeds", "2", "--steps", "3"],
        ["walker", "trial", "--seeds", "1", "--drivers", "1"],
    ],
)
def test_an_out_that_cannot_be_a_directory_is_one_line_before_computing(argv, tmp_path, capsys, monkeypatch):
    blocker = tmp_path / "a_file"
    blocker.write_text("x")
    for out in (blocker, blocker / "sub"):
        assert cli.main([*argv, "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert "--out" in err and err.count("\n") == 1, err
    import os

    real = os.access
    monkeypatch.setattr(os, "access", lambda p, mode: False if str(p) == str(tmp_path) else real(p, mode))
    assert cli.main([*argv, "--out", str(tmp_path / "new")]) == 2  # an unwritable parent (root ignores modes)
    assert "is not writable" in capsys.readouterr().err
    assert blocker.read_text() == "x" and not (tmp_path / "new").exists()


def test_ctrl_c_a_full_disk_and_out_of_memory_are_one_line_and_leave_nothing(tmp_path, capsys, monkeypatch):
    import errno

    import ridax.views.plots

    out = tmp_path / "out"
    argv = ["run", "task0", "--seeds", "2", "--steps", "10", "--no-progress", "--out", str(out)]

    def full_disk(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", "collisions_per_10.png")

    monkeypatch.setattr(ridax.plots, "plot_learning_curves", full_disk)
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert "No space left on device (collisions_per_10.png); no output was written" in err and err.count("\n") == 1
    assert not out.exists()  # the staged outputs were removed, and the folder the run made
    for error, status, words in ((KeyboardInterrupt(), 130, "interrupted"), (MemoryError(), 2, "out of memory")):

        def fail(*args, error=error, **kwargs):
            raise error

        monkeypatch.setattr(ridax, "run", fail)
        assert cli.main(argv) == status
        err = capsys.readouterr().err
        assert words in err and err.count("\n") == 1, err
        assert not out.exists()


def test_out_holding_another_tasks_outputs_is_refused_and_the_same_task_rewrites(tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(["run", "task0", "--seeds", "2", "--steps", "10", "--out", str(out)]) == 0
    before = sorted(p.name for p in out.iterdir())
    capsys.readouterr()
    for argv in (["run", "task1"], ["run", "task0", "--no-ri"], ["run", "task2", "--steps", "10"]):
        assert cli.main([*argv, "--seeds", "2", "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert "holds the outputs of task 'task0'" in err and err.count("\n") == 1, err
    assert sorted(p.name for p in out.iterdir()) == before
    assert cli.main(["run", "task0", "--seeds", "3", "--steps", "10", "--out", str(out)]) == 0  # the same task
    assert json.loads((out / "summary.json").read_text())["seeds"] == 3


def test_replacing_the_arena_moves_the_start_to_the_new_maps_S():
    """task1().replace(arena=...) starts on the new map's S, as task1(arena=...) does."""
    from ridax.experiments.readings import Readings

    heading = Readings().pose((0, 0, 0))[2]
    my_map = ridax.arena.from_ascii("#.....\n..S...\n......\n......\n")
    assert tasks.task1().replace(arena=my_map).start == tasks.task1(arena=my_map).start == (1, 2, heading)
    plain = ridax.arena.from_ascii("......\n......\n......\n......\n")
    assert tasks.task1(arena=my_map).replace(arena=plain).start == (2, 2, heading)  # no S: the thesis's cell
    moved = tasks.task1().replace(start=(3, 3, 4))
    assert moved.replace(arena=plain).start == (3, 3, 4)  # a start the user chose stays


# --- faults and learners (the general claims) ---------------------------------------------


def test_a_learner_whose_actions_do_not_match_the_world_is_refused():
    with pytest.raises(ValueError, match="learner: mlp proposes one of 4 actions, but the grid world has 5"):
        tasks.task1(learner=learners.MLP(n_actions=4))


@pytest.mark.parametrize(
    "argv,message",
    [
        (["--fault", "remove:collision@100"], "faults\\[0\\].at: step 100 is not before the run's end \\(100 steps\\)"),
        (["--fault", "remove:bumper@10"], "faults\\[0\\].target: 'bumper' is not a component"),
        (["--fault", "stuck:compass@10"], "faults\\[0\\].target: 'compass' is not a sensor"),
        (["--fault", "explode:collision@10"], "kind 'explode' is not one of"),
    ],
)
def test_bad_faults_are_one_line_exit_2_before_running(capsys, argv, message):
    """A fault after the run ends, on a component or sensor the vehicle lacks, or of an unknown
    kind: a ValueError in Python, exit 2 and one line on the command line, nothing run."""
    assert cli.main(["run", "task1", "--seeds", "2", "--no-progress"] + argv) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1
    assert re.search(message, captured.err), captured.err
    with pytest.raises(ValueError, match=message):
        fault = ridax.faults.parse_fault(argv[1])
        ridax.run(tasks.task1().replace(faults=(fault,)), seeds=2, steps=100)


# ---------------------------------------------------------------------------- round two
def test_repeated_seeds_are_refused_naming_one(no_compiling):
    with pytest.raises(ValueError, match=r"seeds: 5 appears 3 times .*give each seed once"):
        ridax.run(tasks.task1(), seeds=[5, 5, 5], steps=5)
    with pytest.raises(ValueError, match=r"seeds: 2 appears 2 times \(2 seeds repeat\)"):
        ridax.run(tasks.task1(), seeds=[2, 7, 2, 7, 1], steps=5)


@pytest.mark.parametrize("seeds, steps", [(1, 10**10), (4, 99999999999999), (1, 2**31 - 1)])
def test_steps_past_the_step_counter_are_refused_naming_the_limit(no_compiling, seeds, steps):
    with pytest.raises(ValueError, match=r"steps: \d+ is above the allowed maximum 2147483646"):
        ridax.run(tasks.task1(), seeds=seeds, steps=steps)


def test_memory_is_checked_for_seeds_times_steps_before_anything_is_allocated(no_compiling):
    """A few seeds with many steps are refused as many seeds with few steps are."""
    with pytest.raises(ValueError, match=r"4 seeds x 1000000000 steps need about .* GiB"):
        ridax.run(tasks.task1(), seeds=4, steps=10**9)
    with pytest.raises(ValueError, match=r"seeds: 3 seeds x 2000000000 steps .* record='bins'"):
        ridax.run(tasks.task1(), seeds=[0, 1, 2], steps=2 * 10**9, record="bins")


def test_the_command_line_refuses_huge_steps_in_one_line_before_compiling(capsys, no_compiling):
    code = cli.main(["run", "task1", "--seeds", "4", "--steps", "99999999999999"])
    err = capsys.readouterr().err
    assert code == 2 and err.strip().splitlines() == [
        "ridax: error: steps: 99999999999999 is above the allowed maximum 2147483646"
    ]


def test_make_run_refuses_a_list_and_negative_seeds():
    run_fn = ridax.make_run(tasks.task1(), 5)
    params = tasks.task1().params()
    with pytest.raises(ValueError, match=r"seeds: expected a uint32 array \[S\].*got list"):
        run_fn([1, 2], params)
    with pytest.raises(ValueError, match=r"seeds: every seed must be in 0..4294967295; got -1"):
        run_fn(jnp.array([-1, 2]), params)
    with pytest.raises(ValueError, match=r"seeds: expected an integer array \[S\]"):
        run_fn(jnp.zeros((2, 2), jnp.uint32), params)


def test_grid_values_equal_in_float32_are_one_point(tmp_path, no_compiling):
    with pytest.raises(ValueError, match=r"0.3 and 0.30000001 are equal as float32"):
        ridax.sweep("task1", seeds=4, steps=5, grid={"learner.action_rate": [0.3, 0.30000001]}, out=tmp_path / "s")
    assert not (tmp_path / "s").exists()


def test_two_reflexes_of_one_name_are_refused():
    config = tasks.task1()
    with pytest.raises(ValueError, match="two components are named 'collision'"):
        config.replace(reflexes=(ridax.reflexes.CollisionReflex(rank=2), ridax.reflexes.CollisionReflex(rank=3)))


@pytest.mark.parametrize(
    "make_target, words",
    [
        (lambda d: "/proc/ridax-out", "cannot make the folder /proc/ridax-out"),
        (lambda d: _loop(d), "symbolic link that leads nowhere"),
        (lambda d: _file(d) / "below", "is not a directory"),
    ],
    ids=["proc", "symlink-loop", "under-a-file"],
)
def test_output_folders_are_tried_before_computing(tmp_path, capsys, no_compiling, make_target, words):
    target = make_target(tmp_path)
    code = cli.main(["run", "task1", "--seeds", "2", "--steps", "5", "--out", str(target)])
    err = capsys.readouterr().err
    assert code == 2 and words in err and len(err.strip().splitlines()) == 1, err
    assert not list(tmp_path.glob(".ridax-probe-*"))  # the probe is gone


def test_an_out_holding_a_corrupt_summary_is_refused_naming_it(tmp_path, capsys, no_compiling):
    (tmp_path / "summary.json").write_text("{not json")
    code = cli.main(["run", "task1", "--seeds", "2", "--steps", "5", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and "summary.json is unreadable" in err and (tmp_path / "summary.json").read_text() == "{not json"


@pytest.mark.parametrize("where", ["/proc/da.npz", "under-a-file"])
def test_save_da_and_checkpoint_save_are_tried_before_computing(tmp_path, capsys, no_compiling, where):
    from ridax.io import checkpoint

    path = "/proc/da.npz" if where.startswith("/") else str(_file(tmp_path) / "da.npz")
    code = cli.main(["run", "task1", "--seeds", "2", "--steps", "5", "--save-da", path])
    err = capsys.readouterr().err
    assert code == 2 and "--save-da" in err and len(err.strip().splitlines()) == 1, err
    with pytest.raises(checkpoint.CheckpointError, match="path: "):
        checkpoint.save(path, {"w": jnp.zeros(2)}, {})


def test_a_checkpoint_of_a_text_leaf_is_refused_naming_the_leaf(tmp_path):
    from ridax.io import checkpoint

    with pytest.raises(checkpoint.CheckpointError, match=r"tree leaf \['name'\]: a str of dtype <U3"):
        checkpoint.save(tmp_path / "c.npz", {"name": "rrn", "w": jnp.zeros(2)}, {})
    assert not (tmp_path / "c.npz").exists()


def _loop(d):
    import os

    os.symlink(d / "loop", d / "loop")
    return d / "loop"


def _file(d):
    (d / "file").write_text("x")
    return d / "file"


@pytest.mark.parametrize(
    "env, words",
    [
        ({"XLA_FLAGS": "--xla_bogus_flag=1"}, "XLA_FLAGS='--xla_bogus_flag=1' would not start JAX: Unknown flag"),
        ({"XLA_FLAGS": "--xla_force_host_platform_device_count=abc"}, "device_count=abc is not a device count"),
        ({"XLA_FLAGS": "--xla_force_host_platform_device_count=99999"}, "a whole number 1..1024"),
        ({"JAX_PLATFORMS": "gpu"}, "JAX_PLATFORMS='gpu' would not start JAX"),
    ],
    ids=["unknown-flag", "count-not-a-number", "count-too-big", "no-gpu"],
)
def test_an_environment_jax_cannot_start_in_is_one_line(env, words):
    """XLA aborts the process on a bad flag; the command line says so in one line, exit 2."""
    import os
    import subprocess
    import sys

    child = subprocess.run(
        [sys.executable, "-m", "ridax.cli", "run", "task1", "--seeds", "2", "--steps", "5"],
        env={**{k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", "JAX_PLATFORMS")}, **env},
        capture_output=True,
        text=True,
        timeout=300,
    )
    lines = child.stderr.strip().splitlines()
    assert child.returncode == 2 and len(lines) == 1 and words in lines[0], child.stderr[-2000:]


@pytest.mark.parametrize(
    "build, kwargs, field",
    [
        (tasks.task0, {"ri": "no"}, "ri"),
        (tasks.task1, {"ri": "no"}, "ri"),  # a truthy string built a vehicle with the RI
        (tasks.task2, {"ri": 0}, "ri"),
        (tasks.task3, {"pretrained_with_ri": None}, "pretrained_with_ri"),
        (tasks.task4, {"taught": "yes"}, "taught"),
        (tasks.task4_training, {"taught": 1.0}, "taught"),
        (tasks.task1, {"arena": "thesis"}, "arena"),
        (tasks.task2, {"readings": {"jog": "nudge"}}, "readings"),
    ],
)
def test_a_task_refuses_a_flag_that_is_not_a_bool_and_foreign_arena_or_readings(build, kwargs, field):
    with pytest.raises(ValueError, match=f"^{field}: expected"):
        build(**kwargs)


def test_a_numpy_bool_is_a_flag():
    import numpy as np

    assert tasks.task1(ri=np.bool_(False)).reflexes == ()


# ------------------------------------------------------------------- round two, continued
# A reflex's action outside the world's range (issue 25): refused at config time where it is a
# constant of the trace, recorded as ``invalid_action_at`` (and the vehicle stopped) where traced.
import dataclasses  # noqa: E402

import numpy as np  # noqa: E402

from ridax.core import Proposal  # noqa: E402


@dataclasses.dataclass(frozen=True)
class _Always:
    """A reflex that always takes control with one constant action."""

    action: int = 9
    name: str = "always"
    rank: int = 9
    n_noise: int = 0

    def params(self):
        return ()

    def init(self):
        return jnp.int32(0)

    def propose(self, params, state, senses, below, u):
        return Proposal(jnp.bool_(True), jnp.int32(self.action), jnp.float32(0.0)), state


@dataclasses.dataclass(frozen=True)
class _AtStep:
    """A reflex that takes control at its ``at``-th step only, with the action in its params
    (traced: one compiled program for every action)."""

    at: int = 4
    name: str = "at_step"
    rank: int = 9
    n_noise: int = 0

    def params(self):
        return {"action": jnp.int32(2)}

    def init(self):
        return jnp.int32(0)

    def propose(self, params, state, senses, below, u):
        t = state + 1
        fire = t == self.at
        return Proposal(fire, jnp.where(fire, params["action"], below).astype(jnp.int32), jnp.float32(0.0)), t


@pytest.mark.parametrize("action", [9, -1, 7, 2**31 - 1])
def test_a_reflex_that_always_proposes_an_action_outside_the_world_is_refused(action):
    config = tasks.task1()
    with pytest.raises(
        ValueError, match=rf"reflexes: reflex 'always' always proposes action {action}, outside .* 0..6"
    ):
        config.replace(reflexes=config.reflexes + (_Always(action),))
    for fine in (0, 4, 5, 6):  # the five moves, STAY and FLASH
        config.replace(reflexes=config.reflexes + (_Always(fine),))
    config.replace(shaping=(_Always(9, rank=3),))  # a shaping reflex's action is never taken


@pytest.fixture(scope="module")
def at_step_runs():
    """task 1 with an RI that wins step 4 with action 9, -1 or 2 (one compiled program)."""
    config = tasks.task1()
    config = config.replace(reflexes=config.reflexes + (_AtStep(at=4),))
    out = {}
    for action in (9, -1, 2):
        params = config.params()
        params = params.replace(reflexes=params.reflexes[:-1] + ({"action": jnp.int32(action)},))
        out[action] = ridax.run(config, seeds=4, steps=8, params=params, record="full")
    return out


@pytest.mark.parametrize("action", [9, -1])
def test_invalid_action_at_is_the_first_step_an_out_of_range_action_won(at_step_runs, action):
    """Never wrapped (-1 would be R) nor taken as STAY (9): the vehicle sits out from that step
    on, as for a non-finite DA; a valid action at the same step is the control."""
    bad, good = at_step_runs[action], at_step_runs[2]
    assert np.asarray(bad.invalid_action_at).tolist() == [4] * 4
    assert np.asarray(good.invalid_action_at).tolist() == [-1] * 4
    assert np.asarray(bad.nonfinite_at).tolist() == [-1] * 4 and bool(np.asarray(bad.finite).all())
    assert not np.asarray(bad.healthy).any() and np.asarray(good.healthy).all()
    winner = np.asarray(bad.winner)
    assert (winner[:, 3:] == -1).all() and (winner[:, :3] >= 0).all()  # step k is record index k - 1
    assert (np.asarray(good.winner)[:, 3] == 2).all()  # the RI (rank 2 of 2) won step 4
    poses = np.asarray(bad.poses)
    assert (poses[:, 4:] == poses[:, 3:4]).all()  # it stopped where step 3 left it
    np.testing.assert_array_equal(poses[:, :4], np.asarray(good.poses)[:, :4])
    assert int(np.asarray(bad.collisions)[:, 3:].sum()) == 0


def test_the_reports_health_lines_name_out_of_range_actions(at_step_runs):
    from ridax.experiments import reports

    good = at_step_runs[2]
    some = good.replace(invalid_action_at=jnp.asarray([-1, 4, -1, -1], jnp.int32))
    sliced, counts, notes = reports.finite_seeds({"RIDA": some, "other": good})
    assert counts == {"RIDA": 0, "other": 0} and np.asarray(sliced["RIDA"].seeds).tolist() == [0, 2, 3]
    assert notes == [
        "actions outside the world's range (the vehicle stopped): RIDA 1 of 4 seeds (first at step 4), "
        "other 0 of 4 seeds; the figures above use the 3 seeds healthy in every vehicle"
    ]
    assert reports.finite_seeds({"RIDA": good})[2] == []  # the control: no line
    summary = cli._summary(some, 8)
    assert summary["invalid_action_seeds"] == 1 and summary["nonfinite_seeds"] == 0
    with pytest.raises(ValueError, match="or an action out of range"):
        reports.finite_seeds({"RIDA": at_step_runs[9]})
    variants = ridax.compare.Variants()
    variants.add("RIDA", np.asarray(some.collisions_per_bin), np.asarray(some.finite), np.asarray(some.valid_actions))
    assert variants["RIDA"].shape[0] == 3 and variants.invalid == {"RIDA": 1} and variants.nonfinite == {"RIDA": 0}


def test_a_sweep_stores_invalid_action_at_and_compare_leaves_those_seeds_out(tmp_path, capsys):
    """A sweep keeps ``invalid_action_at`` beside ``nonfinite_at``; ``compare --sweeps`` and the
    sweep's summary leave such seeds out, as the runs do (the control: a valid action)."""
    config = tasks.task1()
    config = config.replace(reflexes=config.reflexes + (_AtStep(at=4),))
    grid = {"at_step.action": [9, 2]}
    swept = ridax.sweep(config, seeds=4, steps=8, grid=grid, out=tmp_path / "s", progress=False)
    stored = swept.load(["invalid_action_at"])["invalid_action_at"]
    assert stored.tolist() == [[4] * 4, [-1] * 4]
    variants = ridax.compare.variants_from_sweeps([tmp_path / "s"])
    assert variants.invalid == {"task1[at_step.action=9]": 4, "task1[at_step.action=2]": 0}


# The public API's bad input by kind: each refused in plain Python, before anything compiles.
def _T1():
    return tasks.task1()


_MAKE_RUN = ridax.engine.make_run  # as imported: no_compiling replaces it, and make_run itself compiles nothing


def _sweep(tmp_path, **kwargs):
    kwargs = {"grid": None, "out": tmp_path / "s", "progress": False, **kwargs}
    return ridax.sweep("task1", 2, 5, **kwargs)


def _params_with(name, value):
    from ridax.runner.params import set_param

    return set_param(_T1(), _T1().params(), name, value)


def _key():
    import jax

    return jax.random.PRNGKey(0)


WRONG_TYPE = {
    "make_run-config": (lambda t: _MAKE_RUN("task1", 5), r"config: expected a VehicleConfig, got str"),
    "run_fn-params": (
        lambda t: _MAKE_RUN(_T1(), 5)(jnp.arange(2, dtype=jnp.uint32), None),
        r"params: expected config.params\(\)'s structure",
    ),
    "run-progress": (lambda t: ridax.run(_T1(), seeds=2, steps=3, progress="no"), r"progress: expected True or False"),
    "sweep-repair": (lambda t: _sweep(t, repair="yes"), r"repair: expected True or False, got 'yes'"),
    "sweep-out": (lambda t: _sweep(t, out=3), r"out: expected a sweep directory path, got 3"),
    "config-name": (lambda t: _T1().replace(name=3), r"name: expected a non-empty str"),
    "config-unknown-field": (lambda t: _T1().replace(bogus=1), r"bogus: not a field of VehicleConfig"),
    "arena-name": (lambda t: ridax.arena.from_ascii("....\n....\n", name=3), r"arena name: expected a non-empty str"),
    "arena-load": (lambda t: ridax.arena.load(3), r"arena: expected a map file path .* got 3"),
    "arbitrate-reinforcement": (
        lambda t: core.arbitrate(jnp.int32(0), [core.Proposal(True, jnp.int32(1), "x")]),
        r"proposals\[0\].reinforcement: expected a number",
    ),
    "arbitrate-preempts": (
        lambda t: core.arbitrate(jnp.int32(0), [core.Proposal(True, jnp.int32(1), 0.0, "x")]),
        r"proposals\[0\].preempts: expected a bool",
    ),
    "env-step-state": (lambda t: ridax.ArenaEnv().step(_key(), None, 2), r"state: expected the EnvState"),
    "checkpoint-load": (lambda t: ridax.checkpoint.load(3, {}), r"path: expected a checkpoint file path, got 3"),
    "checkpoint-save": (lambda t: ridax.checkpoint.save(3, {"w": jnp.zeros(2)}, {}), r"path: expected a file path"),
    "stats-adjust_p": (lambda t: ridax.stats.adjust_p(["a"]), r"p_values must be a numeric array"),
    "stats-proportion": (lambda t: ridax.stats.proportion_summary(["x"]), r"successes must be bools"),
}


@pytest.mark.parametrize("call, words", list(WRONG_TYPE.values()), ids=list(WRONG_TYPE))
def test_a_wrong_type_is_refused_naming_the_field(tmp_path, no_compiling, call, words):
    with pytest.raises(ValueError, match=words):
        call(tmp_path)
    assert not (tmp_path / "s").exists()


WRONG_SHAPE = {
    "run-params-leaf": (
        lambda: ridax.run(_T1(), seeds=2, steps=3, params=_params_with("learner.action_rate", jnp.full((2, 2), 0.3))),
        r"params\.learner\.action_rate: shape \(2, 2\), expected \(\) \(run shares one value",
    ),
    "stats-adjust_p-2d": (lambda: ridax.stats.adjust_p(np.full((2, 2), 0.5)), r"p_values must be 1-D"),
    "stats-mean_summary-2d": (lambda: ridax.stats.mean_summary(np.ones((3, 3))), r"x must be 1-D, got shape \(3, 3\)"),
}


@pytest.mark.parametrize("call, words", list(WRONG_SHAPE.values()), ids=list(WRONG_SHAPE))
def test_a_wrong_shape_is_refused_naming_the_field(no_compiling, call, words):
    with pytest.raises(ValueError, match=words):
        call()


DUPLICATE = {
    "da_inputs": (lambda: _T1().replace(da_inputs=("sonar", "sonar")), r"da_inputs: 'sonar' is given twice"),
}


@pytest.mark.parametrize("call, words", list(DUPLICATE.values()), ids=list(DUPLICATE))
def test_a_duplicate_is_refused_naming_it(call, words):
    with pytest.raises(ValueError, match=words):
        call()


OUT_OF_RANGE = {
    "sweep-int-overflow": (
        lambda t: _sweep(t, grid={"collision.sustain": [10**12]}),
        r"grid collision.sustain: 1000000000000 does not fit the leaf's int32",
    ),
    "sweep-float32-overflow": (
        lambda t: _sweep(t, grid={"collision_reinforcement": [1e300]}),
        r"grid collision_reinforcement: 1e\+300 overflows the leaf's float32",
    ),
    "compare-reps": (
        lambda t: ridax.compare.compare_variants({"a": np.ones((3, 4), int), "b": np.zeros((3, 4), int)}, reps=10**20),
        r"reps: 100000000000000000000 is above the allowed maximum 10000000",
    ),
    "stats-proportion-not-0-1": (lambda t: ridax.stats.proportion_summary([0, 2, 1]), r"values other than 0 and 1"),
}


@pytest.mark.parametrize("call, words", list(OUT_OF_RANGE.values()), ids=list(OUT_OF_RANGE))
def test_an_out_of_range_or_huge_value_is_refused_naming_the_field(tmp_path, no_compiling, call, words):
    with pytest.raises(ValueError, match=words):
        call(tmp_path)
    assert not (tmp_path / "s").exists()


NAN = {
    "run-params": (
        lambda: ridax.run(_T1(), seeds=2, steps=3, params=_params_with("learner.action_rate", float("nan"))),
        r"params.learner.action_rate: must be finite",
    ),
    "stats-proportion": (lambda: ridax.stats.proportion_summary([float("nan")] * 3), r"successes must be bools"),
    "stats-mean_summary": (lambda: ridax.stats.mean_summary([1.0, float("inf")]), r"x contains NaN or inf"),
    "checkpoint-metadata": (
        lambda: ridax.checkpoint.save("never.npz", {"w": jnp.zeros(2)}, {"loss": [1.0, float("nan")]}),
        r"metadata\['loss'\]\[1\]: nan is not JSON; store None or a string",
    ),
}


@pytest.mark.parametrize("call, words", list(NAN.values()), ids=list(NAN))
def test_nan_and_inf_are_refused_naming_the_field(no_compiling, call, words, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ValueError, match=words):
        call()
    assert not list(tmp_path.iterdir())  # nothing written


@pytest.mark.parametrize(
    "args, words",
    [
        (("a", (1, 2)), r"format_ci: point must be a number or None, got str 'a'"),
        (([1, 2], (0, 1)), r"format_ci: point must be a number or None, got list"),
        ((True, (0, 1)), r"format_ci: point must be a number or None, got bool"),
        ((1.0, "ab"), r"format_ci: ci must be a \(lo, hi\) pair or None, got 'ab'"),
        ((1.0, (0, 1, 2)), r"format_ci: ci must be a \(lo, hi\) pair or None"),
        ((1.0, (0, "x")), r"format_ci: ci\[1\] must be a number or None"),
    ],
)
def test_format_ci_names_what_is_not_a_number(args, words):
    with pytest.raises(TypeError, match=words):
        ridax.stats.format_ci(*args)
    assert ridax.stats.format_ci(jnp.float32(1.5), (np.float32(0.5), None)) == "1.50 [0.50, -]"  # the control


EMPTY = {
    "sweep-out": (lambda t: _sweep(t, out=""), r"out: expected a sweep directory path, got ''"),
    "arena-load": (lambda t: ridax.arena.load(""), r"arena: expected a map file path"),
    "checkpoint-save": (lambda t: ridax.checkpoint.save("", {"w": jnp.zeros(2)}, {}), r"path: expected a file path"),
    "stats-adjust_p-none": (
        lambda t: ridax.stats.adjust_p(None),
        r"p_values must be a 1-D array of p-values, got None",
    ),
}


@pytest.mark.parametrize("call, words", list(EMPTY.values()), ids=list(EMPTY))
def test_an_empty_value_is_refused_naming_the_field(tmp_path, no_compiling, call, words):
    with pytest.raises(ValueError, match=words):
        call(tmp_path)


@pytest.mark.parametrize(
    "argv, words",
    [
        (["run", "task1", "--out", ""], "--out: an empty path"),
        (["run", "task1", "--arena", ""], "--arena: an empty path"),
        (["run", "task1", "--save-da", ""], "--save-da: an empty path"),
        (["compare", "task1", "task0", "--out", ""], "--out: an empty path"),
        (["reproduce", "--seeds", "8", "--out", ""], "--out: an empty path"),
        (["run", "task1", "--out", "{tmp}", "--record", "1,1"], "--record: seed 1 is given twice"),
        (["compare", "task1", "task0", "--reps", "1" * 20], "--reps: at most 10000000 bootstrap resamples"),
        (["compare", "task1", "task0", "--steps", "30", "--window-bins", "999"], "--window-bins: 999 bins .* run's 3"),
    ],
    ids=["run-out", "arena", "save-da", "compare-out", "reproduce-out", "record-twice", "reps-huge", "window-bins"],
)
def test_command_line_empty_duplicate_and_huge_values_are_one_line_before_compiling(
    tmp_path, capsys, no_compiling, argv, words
):
    argv = [a.replace("{tmp}", str(tmp_path / "o")) for a in argv]
    assert cli.main([*argv, "--seeds", "2", "--no-progress"] if argv[0] != "reproduce" else argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and re.search(words, err), err
    assert not (tmp_path / "o").exists()
