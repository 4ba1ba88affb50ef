"""The walker through the grid's runner: ``ridax.run``, ``ridax.sweep`` and the statistics take a
RIDA walker (``ridax.tasks.walker``) as they take a grid vehicle.

One small world (static pylons, blocks of 2 walkers), one length and one batch (3 seeds, two
blocks) keep the compiled programs to three: the run, a sweep's grid, and a faulted vehicle."""

from __future__ import annotations

import re

import jax
import numpy as np
import pytest

import ridax
from ridax.experiments import tasks
from ridax.runner import engine

STEPS = 40


@pytest.fixture(scope="module")
def config():
    return tasks.walker(pylons="static", block=2)


@pytest.fixture(scope="module")
def three(config):
    return jax.device_get(ridax.run(config, seeds=np.array([4, 9, 2], np.uint32), steps=STEPS, record="full"))


def _leaves(tree):
    return {jax.tree_util.keystr(p): np.asarray(x) for p, x in jax.tree_util.tree_flatten_with_path(tree)[0]}


def test_a_walker_seed_runs_the_same_alone_as_in_any_block(config, three):
    # seed 2 first in the first block, then first in the second (padded) block of `three`
    alone = jax.device_get(ridax.run(config, seeds=np.array([2, 7, 8], np.uint32), steps=STEPS, record="full"))
    alone = jax.tree.map(lambda a: np.asarray(a)[:1], alone)
    mine = jax.tree.map(lambda a: np.asarray(a)[2:3], three)
    a, b = _leaves(mine), _leaves(alone)
    assert a.keys() == b.keys()
    differ = [k for k in a if not np.array_equal(a[k], b[k])]
    assert not differ, differ[:5]
    # and seeds differ: the start's jitter and the gait's phase are the seed's
    assert not np.array_equal(three.poses[0], three.poses[1])


def test_the_walker_run_counts_its_steps_and_components(config, three):
    assert three.collisions_per_bin.shape == (3, STEPS // config.bin_steps)
    assert three.control_per_bin.shape == (3, STEPS // config.bin_steps, 3)  # DA, light, whiskers
    assert config.components == ("DA", "light", "whiskers")
    np.testing.assert_array_equal(three.control_per_bin.sum((1, 2)), STEPS)  # nobody finished in 0.8 s
    assert three.poses.shape == (3, STEPS + 1, 3) and three.poses.dtype == np.float32
    np.testing.assert_array_equal(three.final.world.steps, STEPS)
    assert (three.final.world.end_step == -1).all()
    # the bins' collisions are the steps that began one; the world counts every obstacle
    assert (three.collisions_per_bin.sum(1) <= three.final.world.collisions).all()
    assert three.healthy.all()
    # the DA learned: its weights moved from a fresh DA's, and a frozen DA (rates 0) drives otherwise
    frozen = config.params()
    frozen = frozen.replace(learner=tasks.frozen(config.learner.learner).params())
    still = jax.device_get(
        ridax.run(config, seeds=np.array([4, 9, 2], np.uint32), steps=STEPS, params=frozen, record="full")
    )
    assert not np.array_equal(still.poses, three.poses)
    fresh = engine.init_learner(config, np.uint32(4), config.params().learner)
    moved = [
        not np.array_equal(np.asarray(x)[0], np.asarray(y))
        for x, y in zip(jax.tree.leaves(three.final.learner), jax.tree.leaves(fresh))
    ]
    assert any(moved)


def test_the_whisker_ri_takes_control_when_a_whisker_touches(config):
    # A walker started against a pylon: its whiskers touch and the whisker RI (rank 2) wins.
    pylon = config.world.env.course.pylon_xy()[0]
    params = config.params()
    params = params.replace(world=params.world.replace(pose=np.asarray((pylon[0] - 0.15, pylon[1], 0.0), np.float32)))
    out = jax.device_get(
        ridax.run(config, seeds=np.array([1, 3, 5], np.uint32), steps=STEPS, params=params, record="full")
    )
    assert (out.control_per_bin[..., 2].sum(1) > 0).all()
    assert (out.overrides_per_bin[..., 2].sum(1) > 0).all()


def test_a_walker_sweep_stores_what_the_run_returns(config, three, tmp_path):
    def sweep():
        grid = {"world.progress_reward": [0.1, 0.0]}
        return ridax.sweep(config, seeds=3, steps=STEPS, grid=grid, out=tmp_path / "walker", progress=False)

    arrays = sweep().load()
    assert arrays["collisions_per_bin"].shape == (2, 3, STEPS // config.bin_steps)
    base = jax.device_get(ridax.run(config, seeds=3, steps=STEPS, record="full"))  # the program of `three`
    np.testing.assert_array_equal(arrays["collisions_per_bin"][0], base.collisions_per_bin)
    np.testing.assert_array_equal(arrays["control_per_bin"][0], base.control_per_bin)
    # rerunning the same sweep resumes from the store and changes nothing
    for key, value in sweep().load().items():
        np.testing.assert_array_equal(value, arrays[key], err_msg=key)


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda c: c.replace(learner=ridax.learners.RRNN()), "ridax.learners.Tabled"),
        (lambda c: c.replace(da_inputs=("sonar",)), "da_inputs: 'sonar'; each must be one of"),
        (
            lambda c: c.replace(protocol=ridax.protocols.Legs(starts=((2, 2, 0),), leg_steps=10)),
            "protocol: the walker's run is its course",
        ),
    ],
)
def test_a_walker_vehicle_the_world_cannot_run_is_refused_naming_why(config, change, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(".", r"\.")):
        change(config)


@pytest.mark.parametrize(
    "options, message",
    [
        (dict(ri="no"), "ri: expected True or False"),
        (dict(strategy=9), "strategy: 9; expected 1 to 5"),
        (dict(pylons="loose"), "pylons: 'loose' is not one of"),
        (dict(max_time=-1), "max_time: -1.0 is below"),
        (dict(block=0), "block: 0 is below"),
        (dict(separation=float("nan")), "separation: must be finite"),
        (dict(progress_reward=float("inf")), "progress_reward: must be finite"),
        (dict(course="thesis"), "course: expected None or a ridax.worlds.walker.Course"),
        (dict(bogus=1), "bogus: not an option of the walker task"),
    ],
)
def test_bad_walker_options_are_refused_naming_the_option(options, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        tasks.walker(**options)


def test_a_world_without_the_protocol_is_refused_naming_what_it_lacks():
    class Flat:
        name = "flat"

    with pytest.raises(ValueError, match="world: a Flat is not a world the runner can run .it lacks init, sense"):
        engine.VehicleConfig("flat", world=Flat())


def test_a_walker_s_removed_da_learns_nothing_and_drives_straight_on():
    """Faults cover the walker: a DA removed at step 0 keeps its first state, and proposes the
    world's forward action (full ahead) to a vehicle without RIs."""
    config = tasks.walker(ri=False, pylons="static", block=2).replace(
        faults=(ridax.faults.Fault("remove", "DA", at=0),)
    )
    out = jax.device_get(ridax.run(config, seeds=np.array([1, 2], np.uint32), steps=STEPS, record="full"))
    for i, seed in enumerate((1, 2)):
        fresh = engine.init_learner(config, np.uint32(seed), config.params().learner)
        for got, want in zip(jax.tree.leaves(out.final.learner), jax.tree.leaves(fresh)):
            np.testing.assert_array_equal(np.asarray(got)[i], np.asarray(want))
    heading = np.unwrap(out.poses[..., 2], axis=1)
    assert (np.abs(heading[:, -1] - heading[:, 0]) < 0.3).all()  # straight on, give or take the gait's drift
    assert (out.poses[:, -1, 0] > out.poses[:, 0, 0] + 0.05).all()  # and forward along the first lane (+x)
