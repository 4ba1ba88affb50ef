"""ridax.engine: results, determinism, batch independence, sharding, grids, and validation."""

from __future__ import annotations

import dataclasses
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import ridax
from ridax.runner import engine
from ridax.runner.engine import Agent
from ridax.worlds.grid.world import GridWorld
from ridax.experiments import tasks
from ridax.learners import RRNN
from ridax.worlds.grid.reflexes import CollisionReflex

from helpers import (
    BIN_LENGTHS,
    N_BINS,
    N_SEEDS,
    STEPS,
    arena_from,
    arena_from_walls,
    assert_physical_trajectory,
    assert_trees_bitwise_equal,
    run_small,
    seed_slice,
)

REPO = Path(__file__).resolve().parents[1]
BIN_FIELDS = ("collisions_per_bin", "control_per_bin", "positive_per_bin", "negative_per_bin")
STEP_FIELDS = ("collisions", "winner", "reinforcement", "poses")


def bin_sums(per_step):
    """[S, T] -> [S, B] sums over the (last, possibly short) bins."""
    edges = np.cumsum((0,) + BIN_LENGTHS)
    return np.stack([per_step[:, a:b].sum(1) for a, b in zip(edges[:-1], edges[1:])], 1)


# --- results ------------------------------------------------------------------------------


def test_full_record_shapes_and_dtypes(task1_full, task1_config):
    r = task1_full
    expected = {
        "seeds": ((N_SEEDS,), np.uint32),
        "collisions_per_bin": ((N_SEEDS, N_BINS), np.int32),
        "control_per_bin": ((N_SEEDS, N_BINS, 2), np.int32),
        "positive_per_bin": ((N_SEEDS, N_BINS), np.int32),
        "negative_per_bin": ((N_SEEDS, N_BINS), np.int32),
        "collisions": ((N_SEEDS, STEPS), np.bool_),
        "winner": ((N_SEEDS, STEPS), np.int8),
        "reinforcement": ((N_SEEDS, STEPS), np.float32),
        "poses": ((N_SEEDS, STEPS + 1, 3), np.int8),
    }
    for name, (shape, dtype) in expected.items():
        value = np.asarray(getattr(r, name))
        assert value.shape == shape and value.dtype == dtype, name
    np.testing.assert_array_equal(r.seeds, np.arange(N_SEEDS))
    np.testing.assert_array_equal(r.poses[:, 0], [task1_config.start] * N_SEEDS)
    np.testing.assert_array_equal(r.final.t, STEPS)
    np.testing.assert_array_equal(r.poses[:, -1], np.stack([r.final.row, r.final.col, r.final.heading], -1))
    assert task1_config.components == ("DA", "collision")


def test_bins_record_keeps_only_bins(task1_bins):
    for name in STEP_FIELDS:
        assert getattr(task1_bins, name) is None
    assert task1_bins.collisions_per_bin.shape == (N_SEEDS, N_BINS)
    assert task1_bins.control_per_bin.shape == (N_SEEDS, N_BINS, 2)


def test_bins_are_the_per_step_records_summed(task1_full):
    r = task1_full
    collisions, winner, reward = (np.asarray(a) for a in (r.collisions, r.winner, r.reinforcement))
    np.testing.assert_array_equal(r.collisions_per_bin, bin_sums(collisions))
    np.testing.assert_array_equal(r.total_collisions, collisions.sum(1))
    for k in range(2):
        np.testing.assert_array_equal(r.control_per_bin[..., k], bin_sums(winner == k))
    np.testing.assert_array_equal(np.asarray(r.control_per_bin).sum(-1), [BIN_LENGTHS] * N_SEEDS)
    np.testing.assert_array_equal(r.positive_per_bin, bin_sums(reward > 0))
    np.testing.assert_array_equal(r.negative_per_bin, bin_sums(reward < 0))


def test_bins_mode_counts_equal_full_mode(task1_full, task1_bins):
    for name in BIN_FIELDS + ("seeds",):
        np.testing.assert_array_equal(getattr(task1_bins, name), getattr(task1_full, name), err_msg=name)
    assert_trees_bitwise_equal(task1_bins.final, task1_full.final)


def test_rida_vehicle_trajectory_is_physical(task1_full, task1_config):
    assert set(np.unique(task1_full.winner)) <= {0, 1}
    assert_physical_trajectory(task1_config.arena, task1_full.poses, task1_full.winner)
    # the RI acts exactly when it punishes (sustain 1): reward -1 on its steps, 0 otherwise
    np.testing.assert_array_equal(task1_full.reinforcement, np.where(np.asarray(task1_full.winner) == 1, -1.0, 0.0))


def test_da_only_vehicle_never_hands_over_control():
    config = ridax.tasks.task1(ri=False)
    r = run_small(config)
    assert config.components == ("DA",)
    assert r.control_per_bin.shape == (N_SEEDS, N_BINS, 1)
    np.testing.assert_array_equal(r.winner, 0)
    collided = np.asarray(r.collisions)
    assert collided.dtype == np.bool_  # was int32 without reflexes, so ~collisions gave -1/-2
    assert collided.any()
    # its collisions are punished by collision_reinforcement and leave the pose unchanged
    np.testing.assert_array_equal(r.reinforcement, np.where(collided, -1.0, 0.0))
    poses = np.asarray(r.poses)
    np.testing.assert_array_equal(poses[:, 1:][collided], poses[:, :-1][collided])
    assert_physical_trajectory(config.arena, poses, r.winner)


# --- reproducibility -----------------------------------------------------------------------


def test_same_seeds_twice_give_identical_results(task1_config, task1_full):
    assert_trees_bitwise_equal(run_small(task1_config), task1_full)


def test_a_seed_alone_equals_the_seed_inside_a_large_batch(task1_config):
    alone = ridax.run(task1_config, seeds=np.array([7]), steps=STEPS)
    seeds = np.arange(1000, 1300, dtype=np.uint32)
    seeds[150] = 7
    batch = ridax.run(task1_config, seeds=seeds, steps=STEPS)
    assert_trees_bitwise_equal(seed_slice(batch, 150), alone)
    # and the batch has real variety around it
    assert len({tuple(p) for p in np.asarray(batch.poses)[:, -1]}) > 10


def test_explicit_seed_arrays_in_any_order_match_the_count_form(task1_config, task1_full):
    order = np.array([3, 0, 2, 1])
    shuffled = ridax.run(task1_config, seeds=order, steps=STEPS)
    np.testing.assert_array_equal(shuffled.seeds, order)
    assert_trees_bitwise_equal(shuffled, jax.tree.map(lambda a: a[order], task1_full))
    as_list = ridax.run(task1_config, seeds=[int(s) for s in order], steps=STEPS)
    assert_trees_bitwise_equal(as_list, shuffled)


def test_seeds_give_different_vehicles(task1_full):
    assert len({np.asarray(task1_full.final.learner.v)[i].tobytes() for i in range(N_SEEDS)}) == N_SEEDS


def test_threefry_generator_runs_and_is_deterministic(task1_config, task1_full):
    config = task1_config.replace(rng="threefry")
    a, b = run_small(config), run_small(config)
    assert_trees_bitwise_equal(a, b)
    assert not np.array_equal(np.asarray(a.final.learner.v), np.asarray(task1_full.final.learner.v))
    assert_physical_trajectory(config.arena, a.poses, a.winner)


def test_params_grid_vmaps_into_one_call(task1_config):
    run_fn = ridax.jit(ridax.make_run(task1_config, STEPS))
    base = task1_config.params()
    slow = base.replace(learner=base.learner.replace(action_rate=jnp.float32(0.05)))
    fast = base.replace(learner=base.learner.replace(action_rate=jnp.float32(0.9)))
    grid = jax.tree.map(lambda a, b: jnp.stack([a, b]), slow, fast)
    seeds = jnp.arange(N_SEEDS, dtype=jnp.uint32)
    both = jax.vmap(run_fn, in_axes=(None, 0))(seeds, grid)
    for i, params in enumerate((slow, fast)):
        assert_trees_bitwise_equal(jax.tree.map(lambda a: a[i], both), run_fn(seeds, params))
    assert not np.array_equal(np.asarray(both.final.learner.w[0]), np.asarray(both.final.learner.w[1]))


SHARDING_SCRIPT = textwrap.dedent("""
    import jax, numpy as np, ridax
    assert len(jax.local_devices()) == 2, jax.local_devices()
    config = ridax.tasks.task1()
    seeds = np.array([5, 1, 9, 2, 7], dtype=np.uint32)
    two = ridax.run(config, seeds=seeds, steps=25)
    one = ridax.run(config, seeds=seeds, steps=25, devices=jax.local_devices()[:1])
    counted = ridax.run(config, seeds=seeds, steps=25, devices=1)  # a count, as ridax.sweep takes
    for a, b in zip(jax.tree.leaves(counted), jax.tree.leaves(one)):
        assert np.asarray(a).tobytes() == np.asarray(b).tobytes()
    ridax.run(config, seeds=seeds, steps=25, devices=2)
    assert two.collisions.shape == (5, 25), two.collisions.shape
    for (path, a), b in zip(jax.tree_util.tree_flatten_with_path(two)[0], jax.tree.leaves(one)):
        a, b = np.asarray(a), np.asarray(b)
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), jax.tree_util.keystr(path)
    np.testing.assert_array_equal(two.seeds, seeds)
    print("SHARDED-OK")
""")


def test_sharding_over_two_devices_is_bit_identical_to_one():
    env = dict(
        os.environ,
        JAX_PLATFORMS="cpu",
        XLA_FLAGS=(os.environ.get("XLA_FLAGS", "") + " --xla_force_host_platform_device_count=2").strip(),
    )
    proc = subprocess.run(
        [sys.executable, "-c", SHARDING_SCRIPT], cwd=REPO, env=env, capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr[-4000:]
    assert "SHARDED-OK" in proc.stdout


# --- validation ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"seeds": 0}, "seeds"),
        ({"seeds": -3}, "seeds"),
        ({"seeds": 2.5}, "seeds"),
        ({"seeds": True}, "seeds"),
        ({"seeds": [1.5, 2.0]}, "seeds"),
        ({"seeds": []}, "seeds"),
        ({"seeds": [[1, 2]]}, "seeds"),
        ({"seeds": [-1, 2]}, "seeds"),
        ({"seeds": [2**32]}, "seeds"),
        ({"seeds": 2**32 + 1}, "seeds"),
        ({"steps": 0}, "steps"),
        ({"steps": -5}, "steps"),
        ({"steps": 2.5}, "steps"),
        ({"record": "everything"}, "record"),
    ],
)
def test_bad_run_arguments_raise_before_compiling(task1_config, no_compiling, kwargs, field):
    kwargs = {"seeds": 2, "steps": 5, **kwargs}
    with pytest.raises(ValueError, match=f"^{field}"):
        ridax.run(task1_config, **kwargs)


def test_largest_seed_is_accepted():
    np.testing.assert_array_equal(engine.seeds_array([0, 2**32 - 1]), [0, 2**32 - 1])
    assert engine.seeds_array(np.array([3, 1], dtype=np.int64)).dtype == np.uint32


@pytest.mark.parametrize("field", ["feature_rate", "discount"])
def test_nan_hyperparameter_in_params_raises_naming_it(task1_config, no_compiling, field):
    base = task1_config.params()
    params = base.replace(learner=base.learner.replace(**{field: jnp.float32(math.nan)}))
    with pytest.raises(ValueError, match=f"^params.*{field}.*finite"):
        ridax.run(task1_config, seeds=2, steps=5, params=params)


def test_nan_in_reflex_params_and_wrong_structure_raise(task1_config, no_compiling):
    base = task1_config.params()
    bad = base.replace(reflexes=(base.reflexes[0].replace(reinforcement=jnp.float32(math.inf)),))
    with pytest.raises(ValueError, match="^params.*reinforcement"):
        ridax.run(task1_config, seeds=2, steps=5, params=bad)
    with pytest.raises(ValueError, match="^params: structure"):
        ridax.run(task1_config, seeds=2, steps=5, params=ridax.tasks.task0().params())


def test_config_errors_name_the_field(task1_config):
    with pytest.raises(ValueError, match="^reflexes: .*share rank 2"):
        task1_config.replace(reflexes=(CollisionReflex(), CollisionReflex(name="other")))
    with pytest.raises(ValueError, match="^start: .*inside a wall"):
        task1_config.replace(start=(3, 5, 0))
    with pytest.raises(ValueError, match="^start: .*outside"):
        task1_config.replace(start=(10, 2, 0))
    with pytest.raises(ValueError, match="^start: heading"):
        task1_config.replace(start=(2, 2, 9))
    with pytest.raises(ValueError, match="^rng: 'mersenne'"):
        task1_config.replace(rng="mersenne")
    with pytest.raises(ValueError, match="^arena"):
        task1_config.replace(arena="thesis")
    with pytest.raises(ValueError, match="^config"):
        ridax.run("task1", seeds=1, steps=1)


# --- arenas --------------------------------------------------------------------------------

ROOM = arena_from(
    "......",
    ".##...",
    "......",
    "...#..",
)


def test_replace_arena_runs_in_the_new_map(task1_config, task1_full):
    config = task1_config.replace(arena=ROOM)  # the start (2, 2, 0) is free here too
    r = run_small(config)
    assert_physical_trajectory(ROOM, r.poses, r.winner)
    assert np.asarray(r.collisions).any()
    assert not np.array_equal(np.asarray(r.poses), np.asarray(task1_full.poses))
    # a start that the new map walls in is refused
    with pytest.raises(ValueError, match="^start: .*inside a wall"):
        task1_config.replace(arena=arena_from("....", "....", "..#."))


def test_random_starts_are_free_and_vary(task1_config):
    config = task1_config.replace(arena=ROOM, start=None)
    r = ridax.run(config, seeds=16, steps=5)
    starts = np.asarray(r.poses)[:, 0]
    assert not ROOM.walls[starts[:, 0], starts[:, 1]].any()
    assert len({tuple(s) for s in starts}) > 8
    assert_physical_trajectory(ROOM, r.poses, r.winner)


@settings(max_examples=4, deadline=None)
@given(st.lists(st.booleans(), min_size=20, max_size=20))
def test_recorded_poses_never_enter_a_wall_in_random_arenas(flat_walls):
    walls = np.array(flat_walls).reshape(4, 5)
    walls[0, 0] = False  # at least one free cell
    arena = arena_from_walls(walls)
    config = ridax.VehicleConfig(
        name="random", world=GridWorld(arena), agent=Agent(learner=RRNN(features=6), reflexes=(CollisionReflex(),))
    )
    r = ridax.run(config, seeds=N_SEEDS, steps=STEPS)
    assert_physical_trajectory(arena, r.poses, r.winner)


@pytest.mark.parametrize("devices, match", [(0, "devices"), (99, "devices"), ([], "empty"), ("cpu", "devices")])
def test_bad_devices_are_refused_before_compiling(task1_config, no_compiling, devices, match):
    with pytest.raises(ValueError, match=match):
        ridax.run(task1_config, seeds=2, steps=5, devices=devices)


def test_a_start_beside_a_legs_protocol_is_refused_not_dropped():
    config = ridax.tasks.task2()
    assert config.start == ridax.readings.Readings().pose(ridax.tasks.TABLE_7_1_STARTS[0])
    with pytest.raises(ValueError, match="start"):
        config.replace(start=(2, 2, 0))
    with pytest.raises(ValueError, match="start"):
        ridax.tasks.task1().replace(start=(2, 2, 0), protocol=config.protocol)
    assert ridax.tasks.task1().replace(start=(3, 3, 1)).start == (3, 3, 1)


def test_progress_runs_in_chunks_with_the_same_results(capsys):
    """progress=True (or chunk_seeds) runs the seeds chunk by chunk, the last one padded, through
    one program; every array, the final DA states included, equals the one-batch run."""
    config = tasks.task2(leg_steps=8)
    trained = ridax.run(config, seeds=7, steps=12).final.learner
    whole = ridax.run(config, seeds=7, steps=30, learner=trained)
    chunked = ridax.run(config, seeds=7, steps=30, learner=trained, progress=True, chunk_seeds=3)
    assert "7/7" in capsys.readouterr().err  # the bar reached every seed
    for a, b in zip(jax.tree.leaves(whole), jax.tree.leaves(chunked)):
        assert a.shape == b.shape and np.array_equal(np.asarray(a), np.asarray(b))
    with pytest.raises(ValueError, match="chunk_seeds"):
        ridax.run(config, seeds=7, steps=30, chunk_seeds=0)


def test_many_seeds_run_in_cache_sized_chunks_by_default(monkeypatch):
    """Beyond twice a chunk's arenas per device, run() cuts the seeds into chunks of about that
    many (so a chunk's state stays in a CPU core's cache); the results stay the same."""

    config = tasks.task1()
    whole = ridax.run(config, seeds=9, steps=20)
    compiled, batches = ridax.engine._compiled, []

    def counting(*key):
        run_fn = compiled(*key)
        return lambda seeds, *rest: batches.append(len(seeds)) or run_fn(seeds, *rest)

    monkeypatch.setattr(ridax.engine, "arenas_per_chunk", lambda platform, n: 2)
    monkeypatch.setattr(ridax.engine, "_compiled", counting)
    chunked = ridax.run(config, seeds=9, steps=20)
    assert len(batches) == 5 and set(batches) == {2}  # ceil(9 / 2) chunks of 2, the last padded
    for a, b in zip(jax.tree.leaves(whole), jax.tree.leaves(chunked)):
        assert a.shape == b.shape and np.array_equal(np.asarray(a), np.asarray(b))


def test_params_with_numpy_leaves_reuse_the_compiled_program():
    """A params pytree of NumPy leaves (as ``ridax.runner.params.set_param`` gives) runs through the
    program compiled for ``config.params()``'s jax arrays, not a second one."""
    from ridax.runner.params import set_param

    config = tasks.task1()
    ridax.run(config, seeds=3, steps=20, record="bins")
    compiled = ridax.engine._compiled(config, 20, "bins")
    before = compiled._cache_size()
    params = set_param(config, config.params(), "learner.action_rate", 0.3)
    assert isinstance(jax.tree.leaves(params)[1], np.ndarray)
    ridax.run(config, seeds=3, steps=20, record="bins", params=params)
    assert compiled._cache_size() == before


def test_a_pretraining_phase_may_differ_from_the_vehicle_only_in_its_traced_rates():
    """Each phase runs with its own hyperparameters: a task-2 DA frozen in task 3 (the control of
    fig. 7-14) is the pretrained DA, while a DA of another shape is still refused."""
    config = ridax.tasks.task3(pretrain_steps=30)
    frozen = config.replace(learner=ridax.tasks.frozen(config.learner))
    assert frozen.pretrain[0][0].learner == config.learner and frozen.learner.feature_rate == 0.0
    a = ridax.run(config, seeds=4, steps=5, record="full")
    b = ridax.run(frozen, seeds=4, steps=5, record="full")
    assert np.array_equal(np.asarray(a.winner)[:, 0], np.asarray(b.winner)[:, 0])  # the same pretrained DA acts first
    with pytest.raises(ValueError, match="differs from this vehicle's"):
        config.replace(learner=dataclasses.replace(config.learner, features=config.learner.features + 1))
