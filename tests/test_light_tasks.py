"""Tasks 2, 3 and 4 at modest sizes: the thesis's claims as significance tests, and trained DAs
that persist (7.5, 7.7; issue: light, learned goal seeking and cascading instructors)."""

import subprocess
import sys

import jax
import numpy as np
import pytest
from scipy import stats

import ridax
from ridax.io import checkpoint
from ridax.runner import engine
from ridax.experiments import reports
from ridax.experiments import tasks

SEEDS = 64


@pytest.fixture(scope="module")
def task2_results():
    steps = len(tasks.TABLE_7_1_STARTS) * tasks.LEG_STEPS
    return {ri: ridax.run(tasks.task2(ri=ri), seeds=SEEDS, steps=steps, record="bins") for ri in (True, False)}


def test_rida_finds_the_light_in_fewer_steps_than_no_ri(task2_results):
    rida = np.asarray(task2_results[True].steps_to_light).sum(1)
    no_ri = np.asarray(task2_results[False].steps_to_light).sum(1)
    assert stats.mannwhitneyu(rida, no_ri, alternative="less").pvalue < 0.01


def test_rida_collides_less_per_step(task2_results):
    rate = {
        ri: np.asarray(r.leg_collisions).sum(1) / np.asarray(r.steps_to_light).sum(1) for ri, r in task2_results.items()
    }
    assert stats.mannwhitneyu(rate[True], rate[False], alternative="less").pvalue < 0.01


def _jog_shares_of_legs_2_to_5(config):
    """Each seed's share of the light RI's engagements that needed a jog over legs 2-5
    (``reports.light_ri_legs``), NaN where it was never engaged."""
    result = ridax.run(config, seeds=SEEDS, record="full")
    engagements, jogs = reports.light_ri_legs(result)
    engaged = engagements[:, 1:].sum(1)
    return np.where(engaged > 0, jogs[:, 1:].sum(1) / np.maximum(engaged, 1), np.nan)


def _jogs_less_than_a_frozen_da(learner):
    """Fig. 7-12's mechanism ("the DA quickly learns to move towards the light"): with ``learner``
    the light RI jogs in a smaller share of its engagements than with the same DA frozen (every
    learning rate 0) on the same seeds; one-sided Mann-Whitney p."""
    learning = _jog_shares_of_legs_2_to_5(tasks.task2(learner=learner))
    frozen = _jog_shares_of_legs_2_to_5(tasks.task2(learner=tasks.frozen(learner)))
    learning, frozen = learning[np.isfinite(learning)], frozen[np.isfinite(frozen)]
    return stats.mannwhitneyu(learning, frozen, alternative="less").pvalue, learning.mean(), frozen.mean()


def test_learning_lowers_the_light_ris_jog_share_and_a_frozen_da_does_not():
    """Fig. 7-12 tested for what it claims: the share of light-RI engagements that needed a jog,
    against a frozen DA on the same seeds. Learning lowers it (the thesis's "approached zero"
    does not reproduce: ``ridax reproduce``'s claims table); a frozen DA, set against its own
    frozen twin, does not pass (the control)."""
    learner = tasks.task2().learner
    p, learning, frozen = _jogs_less_than_a_frozen_da(learner)
    assert p < 0.05 and learning < frozen  # 0.004 at 64 seeds under the defaults (0.40 vs 0.58)
    p_control, _, _ = _jogs_less_than_a_frozen_da(tasks.frozen(learner))
    assert p_control > 0.1


def test_the_light_ris_engagements_and_jogs_are_its_steps_in_control_and_its_punishments():
    result = ridax.run(tasks.task2(), seeds=4, steps=300, record="full")
    engagements, jogs = reports.light_ri_legs(result)
    winner, reinforcement = np.asarray(result.winner), np.asarray(result.reinforcement)
    ended = np.asarray(result.steps_to_light) >= 0
    assert np.all(jogs <= engagements) and np.all(engagements[~ended] == 0)
    in_legs = np.asarray(result.steps_to_light).clip(0).sum(1)  # the steps the legs that ended took
    for s in range(4):
        control = winner[s, : in_legs[s]] == 1
        assert engagements[s, ended[s]].sum() == control.sum()
        assert jogs[s, ended[s]].sum() == (control & (reinforcement[s, : in_legs[s]] < 0)).sum()
    with pytest.raises(ValueError, match="record='full'"):
        reports.light_ri_legs(ridax.run(tasks.task2(), seeds=2, steps=20, record="bins"))


def test_task3_rida_earns_positive_reinforcement_more_often_than_no_ri():
    """7.6.3: the RIDA vehicle's positive-reinforcement rate exceeds the simple-reinforcement
    vehicle's (thesis: about twice; here about 1.4 times, README "Tasks 2, 3 and 4")."""
    positive = {
        ri: np.asarray(ridax.run(tasks.task3(ri=ri), seeds=1024, steps=100, record="bins").positive_per_bin).sum(1)
        for ri in (True, False)
    }
    assert stats.mannwhitneyu(positive[True], positive[False], alternative="greater").pvalue < 0.01


def test_task3_light_ri_activations_dwindle_and_a_frozen_da_s_dwindle_as_much():
    """Fig. 7-14: the light-avoiding RI jogs less and less "as the DA learns". Over 256 seeds its
    jogs do fall from the first 30 steps to the last 30, but so do those of the same task-2 DA
    frozen in task 3 (the control, every rate 0 after its pretraining), and the learning DA's last
    30 steps are not below the frozen DA's: the fall is not learning's, and ``ridax reproduce``
    states the claim as not reproduced."""
    config = tasks.task3()
    jogs = {
        name: np.asarray(ridax.run(c, seeds=256, steps=100, record="bins").overrides_per_bin)[:, :, 1]
        for name, c in (("learning", config), ("frozen", config.replace(learner=tasks.frozen(config.learner))))
    }
    for name, j in jogs.items():
        assert stats.wilcoxon(j[:, -3:].sum(1), j[:, :3].sum(1), alternative="less").pvalue < 0.01, name
    late = {name: j[:, -3:].sum(1) for name, j in jogs.items()}
    assert stats.wilcoxon(late["learning"], late["frozen"], alternative="less").pvalue > 0.05


def test_steps_to_light_is_the_cap_where_the_light_was_not_found(task2_results):
    result = task2_results[False]
    taken, found = np.asarray(result.steps_to_light), np.asarray(result.light_found)
    assert taken.min() >= 1  # every leg ended in 5 x leg_steps
    assert np.all(taken[~found] == tasks.LEG_STEPS) and (~found).any()
    assert np.all(taken[found] <= tasks.LEG_STEPS) and found.any()


def test_the_taught_perceptron_collides_less_than_an_untaught_one():
    taught = ridax.run(tasks.task4(), seeds=SEEDS, steps=tasks.TASK4_PERFORMANCE_STEPS, record="bins")
    untaught = ridax.run(tasks.task4(taught=False), seeds=SEEDS, steps=tasks.TASK4_PERFORMANCE_STEPS, record="bins")
    a, b = np.asarray(taught.total_collisions), np.asarray(untaught.total_collisions)
    assert stats.mannwhitneyu(a, b, alternative="less").pvalue < 0.01


def test_a_given_trained_da_teaches_as_well():
    """Item 6: any trained DA can be the instructor, here task 1's DAs from an earlier run (the
    teacher reading names the instructor's inputs: task 1's sonar)."""
    from ridax.experiments.readings import Readings

    teacher = ridax.run(tasks.task1(), seeds=SEEDS, steps=tasks.TASK4_TEACHER_STEPS, record="bins").final.learner
    taught = ridax.run(
        tasks.task4(teacher_steps=0, readings=Readings(teacher="task1")),
        seeds=SEEDS,
        steps=tasks.TASK4_PERFORMANCE_STEPS,
        record="bins",
        policy_states={"teacher": teacher},
    )
    untaught = ridax.run(tasks.task4(taught=False), seeds=SEEDS, steps=tasks.TASK4_PERFORMANCE_STEPS, record="bins")
    a, b = np.asarray(taught.total_collisions), np.asarray(untaught.total_collisions)
    assert stats.mannwhitneyu(a, b, alternative="less").pvalue < 0.01


def test_a_teacher_without_training_must_be_given_with_the_right_shape(no_compiling):
    config = tasks.task4_training(teacher_steps=0)
    with pytest.raises(ValueError, match="policy_states"):
        ridax.run(config, seeds=2, steps=10)
    with pytest.raises(ValueError, match="'nobody' is not a trained-DA RI"):
        ridax.run(config, seeds=2, steps=10, policy_states={"nobody": {}})
    small = engine.learner_template(tasks.task1(learner=ridax.learners.RRNN(features=8)))
    wrong = jax.tree.map(lambda t: np.zeros((2,) + t.shape, t.dtype), small)
    with pytest.raises(ValueError, match=r"policy_states\['teacher'\]"):
        ridax.run(config, seeds=2, steps=10, policy_states={"teacher": wrong})


def test_teachers_of_the_same_default_name_in_two_phases_still_train_themselves():
    from ridax.worlds.grid.reflexes import CollisionReflex, from_policy

    outer = from_policy(((tasks.task1(), 30),), rank=1)
    config = tasks.task4_training().replace(
        reflexes=(outer, CollisionReflex(rank=2)), pretrain=((tasks.task4_training(teacher_steps=20), 10),)
    )
    result = ridax.run(config, seeds=2, steps=10, record="bins")
    assert np.asarray(result.collisions_per_bin).shape == (2, 1)


def test_the_instructor_teaches_during_training():
    result = ridax.run(tasks.task4_training(), seeds=16, steps=tasks.TASK4_TRAINING_STEPS, record="bins")
    overrides = np.asarray(result.overrides_per_bin)
    assert overrides[:, :, 1].sum() > 0  # the trained RRNN corrects the perceptron
    assert overrides[:, :3, 1].sum() > overrides[:, -3:, 1].sum()  # less and less as it learns


def test_a_saved_and_reloaded_da_continues_exactly_as_the_original(tmp_path):
    config = tasks.task1()
    trained = ridax.run(config, seeds=8, steps=60)
    path = tmp_path / "da.npz"
    reports.save_da(path, config, trained, [{"task": "task1", "steps": 60}])
    loaded, metadata = reports.load_da(path, config, np.arange(8))
    assert metadata["history"] == [{"task": "task1", "steps": 60}]
    original = ridax.run(config, seeds=8, steps=40, learner=trained.final.learner)
    reloaded = ridax.run(config, seeds=8, steps=40, learner=loaded)
    for a, b in zip(jax_leaves(original), jax_leaves(reloaded)):
        np.testing.assert_array_equal(a, b)


def test_task3_from_a_loaded_task2_da_matches_its_own_pretraining(tmp_path):
    """Item 5: task-2 DAs trained inside the task-3 program, or saved by a task-2 run and loaded,
    are the same DAs. The two are different compiled programs, so XLA may round the last bits
    differently (README); the weights agree to float precision after 20 steps of task 2."""
    seeds, pretrain_steps = np.arange(6), 20
    pretrained = ridax.run(tasks.task2(), seeds=seeds, steps=pretrain_steps, record="bins")
    path = tmp_path / "task2.npz"
    reports.save_da(path, tasks.task2(), pretrained, [{"task": "task2", "steps": pretrain_steps}])
    config = tasks.task3(pretrain_steps=0)
    loaded, _ = reports.load_da(path, config, seeds)
    from_file = ridax.run(config, seeds=seeds, steps=1, learner=loaded)
    in_run = ridax.run(tasks.task3(pretrain_steps=pretrain_steps), seeds=seeds, steps=1)
    np.testing.assert_array_equal(from_file.winner, in_run.winner)
    for a, b in zip(jax_leaves(from_file.final.learner), jax_leaves(in_run.final.learner)):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-5)


def jax_leaves(result):
    import jax

    return [np.asarray(x) for x in jax.tree.leaves(result)]


def _saved_task1_da(path, learner=None):
    config = tasks.task1(learner=learner)
    reports.save_da(path, config, ridax.run(config, seeds=4, steps=5), [{"task": "task1", "steps": 5}])


def test_a_da_checkpoint_of_another_input_layout_is_refused(tmp_path):
    _saved_task1_da(tmp_path / "da1.npz")
    with pytest.raises(ValueError, match="da_inputs"):
        reports.load_da(tmp_path / "da1.npz", tasks.task2(), np.arange(4))  # 30 inputs, not 15


@pytest.mark.filterwarnings("ignore::ridax.runner.engine.DivergenceWarning")  # the printed form, on purpose
def test_a_da_checkpoint_of_another_learner_is_refused(tmp_path):
    from ridax.learners.rrnn import RRNN

    _saved_task1_da(tmp_path / "printed.npz", learner=RRNN(critic="printed"))
    with pytest.raises(ValueError, match="learner_static"):
        reports.load_da(tmp_path / "printed.npz", tasks.task1(), np.arange(4))
    _saved_task1_da(tmp_path / "fast.npz", learner=RRNN(action_rate=0.9))  # numeric: goes on with the run's
    reports.load_da(tmp_path / "fast.npz", tasks.task1(), np.arange(4))


def test_a_ridax_checkpoint_that_holds_no_das_is_refused(tmp_path):
    path = tmp_path / "other.npz"
    checkpoint.save(path, {"x": np.zeros(3, np.float32)}, {"kind": "something-else"})
    with pytest.raises(ValueError, match="not of trained DAs"):
        reports.load_da(path, tasks.task1(), np.arange(4))


def test_legs_a_run_did_not_finish_are_marked_unfinished():
    result = ridax.run(tasks.task2(), seeds=3, steps=30, record="bins")
    taken, found = np.asarray(result.steps_to_light), np.asarray(result.light_found)
    assert np.all(taken[:, 2:] == -1) and not found[:, 2:].any()
    assert np.all((taken[:, 0] == -1) | found[:, 0])  # 30 steps < the cap: leg 0 ended only on the light


def test_pretrain_phases_must_share_the_da():
    with pytest.raises(ValueError, match="pretrain"):
        tasks.task3().replace(pretrain=((tasks.task1(), 10),))


def test_cli_refuses_a_bad_checkpoint_with_exit_2(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_text("not a checkpoint")
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "ridax", "run", "task3", "--seeds", "4", "--load-da", str(bad), "--out", str(out)],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
    assert not out.exists()


def test_cli_writes_a_light_tasks_arrays_gifs_and_figures(tmp_path):
    from PIL import Image

    out = tmp_path / "out"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "ridax",
            "run",
            "task4",
            "--seeds",
            "3",
            "--steps",
            "150",
            "--performance-steps",
            "50",
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(
        ["summary.json", "fig_7_16.png", "fig_7_17.png"]
        + [f"{v}{ext}" for v in ("training", "performance", "untaught") for ext in (".npz", "_seed0.gif")]
    )
    with np.load(out / "performance.npz") as arrays:
        assert arrays["collisions_per_bin"].shape == (3, 5)
        assert arrays["poses"].shape == (3, 51, 3)
    with Image.open(out / "training_seed0.gif") as gif:
        assert gif.n_frames == 101
    assert (out / "fig_7_17.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


@pytest.mark.parametrize(
    "args,flag",
    [
        (["task1", "--reinforce", "own-move"], "--reinforce"),
        (["task4", "--jog", "nudge"], "--jog"),
        (["task2", "--own-history"], "--own-history"),
        (["task2", "--steps", "0"], "--steps"),
        (["task3", "--no-ri"], "--no-ri"),
        (["task4", "--sustain", "2"], "--sustain"),
        (["task4", "--steps", "100", "--performance-steps", "100"], "--performance-steps"),
        (["task3", "--leg-steps", "10"], "--leg-steps"),
    ],
)
def test_cli_refuses_a_flag_that_does_not_fit_the_task(tmp_path, args, flag):
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "ridax", "run", *args, "--seeds", "4", "--out", str(out)], capture_output=True, text=True
    )
    assert proc.returncode == 2 and flag in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and not out.exists()


def test_offline_training_teaches_the_perceptron_too():
    """App. D's off-line mode: collect the training set, learn from it after the phase."""
    offline = ridax.run(tasks.task4(mode="offline"), seeds=SEEDS, steps=tasks.TASK4_PERFORMANCE_STEPS, record="bins")
    untaught = ridax.run(tasks.task4(taught=False), seeds=SEEDS, steps=tasks.TASK4_PERFORMANCE_STEPS, record="bins")
    a, b = np.asarray(offline.total_collisions), np.asarray(untaught.total_collisions)
    assert stats.mannwhitneyu(a, b, alternative="less").pvalue < 0.01


@pytest.mark.parametrize("name,steps", [("task2", 120), ("task3", 30), ("task4", 30)])
def test_a_light_task_seed_does_not_depend_on_its_batch(name, steps):
    config = tasks.get(name)
    alone = ridax.run(config, seeds=[5], steps=steps)
    batch = ridax.run(config, seeds=[9, 5, 2, 11], steps=steps)
    for a, b in zip(jax_leaves(alone), jax_leaves(batch)):
        np.testing.assert_array_equal(a[0], b[1])


def test_task2_takes_another_light_position():
    moved = tasks.task2().replace(light=(8, 8))
    result = ridax.run(moved, seeds=8, steps=400, record="bins")
    assert np.asarray(result.steps_to_light).shape == (8, 5)
    assert engine.make_vehicle(moved) is not None
    default = ridax.run(tasks.task2(), seeds=8, steps=400, record="bins")
    assert not np.array_equal(np.asarray(result.steps_to_light), np.asarray(default.steps_to_light))


def test_cli_task4_loads_its_instructor_from_a_saved_da(tmp_path, capsys):
    """--load-teacher takes the DA the teacher reading names (task 2's by default), and refuses
    a DA of the other inputs with one line."""
    from ridax.cli.app import main

    t2, t1 = tmp_path / "t2.ckpt", tmp_path / "t1.ckpt"
    assert main(["run", "task2", "--seeds", "4", "--steps", "30", "--save-da", str(t2), "--no-progress"]) == 0
    assert main(["run", "task1", "--seeds", "4", "--steps", "30", "--save-da", str(t1), "--no-progress"]) == 0
    capsys.readouterr()
    base = ["run", "task4", "--seeds", "4", "--steps", "40", "--performance-steps", "20", "--no-progress"]
    assert main([*base, "--load-teacher", str(t2)]) == 0
    assert "instructor from" in capsys.readouterr().out
    assert main([*base, "--load-teacher", str(t1), "--reading", "teacher=task1"]) == 0
    capsys.readouterr()
    assert main([*base, "--load-teacher", str(t1)]) == 2
    err = capsys.readouterr().err
    assert "da_inputs" in err and len(err.strip().splitlines()) == 1
