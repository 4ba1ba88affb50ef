"""ridax inside a user's own program: make_run and the per-vehicle step nest in the caller's
jit, vmap and scan, and ridax.jit keeps every seed's results independent of the batch."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import ridax
from ridax.runner import engine
from helpers import assert_trees_bitwise_equal

STEPS = 60


def _user_loop(config, steps):
    """A user's own training loop: the vehicle's init/step in a plain scan over time."""
    init, step = engine.make_vehicle(config)

    def one(seed, params):
        state = init(seed, params)
        state, records = jax.lax.scan(lambda s, _: step(s, params), state, None, length=steps)
        return state, records

    return ridax.jit(jax.vmap(one, in_axes=(0, None)))


@pytest.mark.parametrize("n", [1, 64])
def test_the_vehicle_in_a_users_scan_equals_ridax_run(n):
    config = ridax.tasks.task1()
    seeds = (np.arange(n, dtype=np.uint32) * 7919 + 3).astype(np.uint32)
    final, records = _user_loop(config, STEPS)(jnp.asarray(seeds), config.params())
    result = ridax.run(config, seeds=seeds, steps=STEPS)
    np.testing.assert_array_equal(records.collided, result.collisions)
    np.testing.assert_array_equal(records.winner, result.winner)
    np.testing.assert_array_equal(records.reinforcement, result.reinforcement)
    np.testing.assert_array_equal(records.pose, result.poses[:, 1:])
    assert_trees_bitwise_equal(final.learner, result.final.learner)


def test_make_run_nests_in_a_users_jit_and_vmap():
    config = ridax.tasks.task1()
    run_fn = ridax.make_run(config, STEPS, record="bins")
    seeds = jnp.arange(8, dtype=jnp.uint32)

    @ridax.jit
    def users_program(seeds, rates):
        grid = jax.tree.map(lambda x: jnp.broadcast_to(x, rates.shape + jnp.shape(x)), config.params())
        grid = grid.replace(learner=grid.learner.replace(action_rate=rates))
        return jax.vmap(run_fn, in_axes=(None, 0))(seeds, grid).total_collisions.mean(-1)

    means = users_program(seeds, jnp.array([0.1, 0.5], jnp.float32))
    assert means.shape == (2,)
    slow = ridax.run(
        config,
        seeds=8,
        steps=STEPS,
        record="bins",
        params=config.params().replace(learner=config.params().learner.replace(action_rate=jnp.float32(0.1))),
    )
    np.testing.assert_allclose(means[0], np.asarray(slow.total_collisions).mean(), rtol=0, atol=1e-6)


def test_a_seeds_result_does_not_depend_on_the_batch_through_ridax_jit():
    config = ridax.tasks.task1()
    run_fn = ridax.jit(ridax.make_run(config, STEPS))
    seeds = np.arange(256, dtype=np.uint32)
    big = run_fn(jnp.asarray(seeds), config.params())
    for i in (0, 77, 255):
        one = run_fn(jnp.asarray(seeds[i : i + 1]), config.params())
        assert_trees_bitwise_equal(jax.tree.map(lambda a: a[i : i + 1], big), one)


def test_make_run_defaults_to_the_tasks_protocol_length():
    """ridax.run(tasks.task2()) runs the whole 5-leg protocol, not 100 steps."""
    config = ridax.tasks.task2(leg_steps=20)
    assert config.protocol_steps == 100
    result = ridax.run(config, seeds=2)
    assert result.collisions.shape == (2, 100)
    assert (np.asarray(result.steps_to_light) >= 0).all()  # every leg ended
    assert ridax.tasks.task1().protocol_steps == 100


@pytest.mark.parametrize("n", [256, 1024])
def test_the_public_per_vehicle_run_in_a_users_vmap_is_batch_independent(n):
    """make_run_one (one vehicle) under the user's own ridax.jit(jax.vmap(...)), the params
    passed as an argument: a seed's results at batch n are bit for bit those at batch 1
    (ridax.jit applies ridax.engine.BATCH_INVARIANT_OPTIONS)."""
    config = ridax.tasks.task1()
    run_one = engine.make_run_one(config, 30)
    users = ridax.jit(jax.vmap(lambda seed, params: run_one(seed, params, None, None), in_axes=(0, None)))
    seeds = (np.arange(n, dtype=np.uint32) * 2654435761).astype(np.uint32)
    big = users(jnp.asarray(seeds), config.params())
    for i in (0, n // 3, n - 1):
        one = users(jnp.asarray(seeds[i : i + 1]), config.params())
        assert_trees_bitwise_equal(jax.tree.map(lambda a: a[i : i + 1], big), one)
