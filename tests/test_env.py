"""ridax.ArenaEnv: the grid arena speaks gymnax's protocol, so a PureJaxRL-style loop drives it."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import ridax
from ridax.worlds.grid.arena import ACTIONS


@pytest.fixture(scope="module")
def env():
    return ridax.ArenaEnv(ridax.tasks.task1())


def _rollout(env, params, n_envs, steps, seed):
    """jit(vmap(scan)): a random policy, the shape of a PureJaxRL rollout."""

    def one(key):
        key_reset, key_run = jax.random.split(key)
        obs, state = env.reset(key_reset, params)

        def body(carry, key):
            state = carry
            key_act, key_step = jax.random.split(key)
            action = env.action_space(params).sample(key_act)
            obs, state, reward, done, info = env.step(key_step, state, action, params)
            return state, (obs, reward, done, info["collided"], state.pose.as_array())

        return jax.lax.scan(body, state, jax.random.split(key_run, steps))[1]

    return jax.jit(jax.vmap(one))(jax.random.split(jax.random.key(seed), n_envs))


def test_protocol_members(env):
    params = env.default_params
    assert env.num_actions == len(ACTIONS) == 5
    assert env.action_space(params).n == 5
    assert env.observation_space(params).shape == (15,)
    obs, state = env.reset(jax.random.key(0), params)
    assert obs.shape == (15,) and obs.dtype == jnp.float32
    assert bool(env.observation_space(params).contains(obs))
    obs, state, reward, done, info = env.step(jax.random.key(1), state, jnp.int32(2), params)
    assert reward.dtype == jnp.float32 and done.dtype == jnp.bool_ and "collided" in info


def test_rollout_rewards_are_the_collision_punishment_and_episodes_reset(env):
    params = env.default_params.replace(max_steps_in_episode=30)
    obs, reward, done, collided, poses = _rollout(env, params, n_envs=16, steps=90, seed=0)
    np.testing.assert_array_equal(np.asarray(reward), np.where(np.asarray(collided), -1.0, 0.0))
    assert np.asarray(collided).any() and not np.asarray(collided).all()
    np.testing.assert_array_equal(np.asarray(done)[:, 29::30], True)  # every 30th step ends the episode
    assert np.asarray(done).sum() == 16 * 3
    start = np.array(ridax.tasks.task1().start, np.int8)
    np.testing.assert_array_equal(np.asarray(poses)[:, 29], np.broadcast_to(start, (16, 3)))  # reset to the start
    free = ~ridax.arena.thesis().walls
    rows, cols = np.asarray(poses)[..., 0], np.asarray(poses)[..., 1]
    assert free[rows, cols].all()  # a move never enters a wall


def test_rollouts_are_deterministic_and_batch_independent(env):
    params = env.default_params
    a = _rollout(env, params, n_envs=8, steps=40, seed=3)
    b = _rollout(env, params, n_envs=8, steps=40, seed=3)
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
        np.testing.assert_array_equal(x, y)


def test_random_starts_come_from_the_key():
    env = ridax.ArenaEnv(ridax.tasks.task1().replace(start=None))
    starts = jax.vmap(lambda k: env.reset(k, env.default_params)[1].pose.as_array())(
        jax.random.split(jax.random.key(0), 64)
    )
    assert len({tuple(s) for s in np.asarray(starts)}) > 20
    free = ~ridax.arena.thesis().walls
    assert free[np.asarray(starts)[:, 0], np.asarray(starts)[:, 1]].all()


def test_light_inputs_and_bad_inputs():
    env = ridax.ArenaEnv(ridax.tasks.task2())
    assert env.observation_space(env.default_params).shape == (30,)
    assert env.default_params.max_steps_in_episode == 5 * ridax.tasks.LEG_STEPS
    with pytest.raises(ValueError, match="inputs"):
        ridax.ArenaEnv(ridax.tasks.task1(), inputs=("radar",))
    dark = ridax.tasks.task1(arena=ridax.arena.from_ascii("\n".join(["....."] * 5), name="dark"))
    with pytest.raises(ValueError, match="light"):
        ridax.ArenaEnv(dark, inputs=("light",))
    with pytest.raises(ValueError, match="VehicleConfig"):
        ridax.ArenaEnv("task1")
