"""ridax.ReflexWrapper: RIs with a precedence in front of any policy on a gymnax-style environment."""

from __future__ import annotations

import gymnax
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import ridax
from ridax.core import Proposal
from ridax.worlds.grid.reflexes import CollisionReflex, from_function


@pytest.fixture(scope="module")
def cartpole():
    return gymnax.make("CartPole-v1")


def _balance(threshold=0.05):
    def fn(params, senses, below, u):
        theta = senses["obs"][2]
        return Proposal(
            active=jnp.abs(theta) > params["threshold"],
            action=jnp.where(theta > 0, 1, 0).astype(jnp.int32),
            reinforcement=jnp.float32(-1.0),
        )

    return from_function("balance", rank=1, fn=fn, threshold=threshold)


def _rollout(env, params, policy_action, steps=200, n=8, seed=0):
    def one(key):
        obs, state = env.reset(key, params)

        def body(state, key):
            out = env.step(key, state, policy_action, params)
            return out[1], (out[2], out[-1])

        return jax.lax.scan(body, state, jax.random.split(jax.random.fold_in(key, 1), steps))[1]

    return jax.jit(jax.vmap(one))(jax.random.split(jax.random.key(seed), n))


def test_no_reflexes_is_exactly_the_base_environment(cartpole):
    env, params = cartpole
    wrapped = ridax.ReflexWrapper(env, ())
    base_rewards, base_info = _rollout(env, params, 0)
    rewards, info = _rollout(wrapped, wrapped.default_params, 0)
    np.testing.assert_array_equal(rewards, base_rewards)
    for key in base_info:
        np.testing.assert_array_equal(info[key], base_info[key])
    assert not np.asarray(info["overrode"]).any() and (np.asarray(info["winner"]) == 0).all()


def test_the_reflex_overrides_and_keeps_the_pole_up_longer(cartpole):
    env, params = cartpole
    wrapped = ridax.ReflexWrapper(env, (_balance(),))
    base_rewards, base_info = _rollout(env, params, 0, steps=300, n=16)
    rewards, info = _rollout(wrapped, wrapped.default_params, 0, steps=300, n=16)
    overrode, winner, action = (np.asarray(info[k]) for k in ("overrode", "winner", "action"))
    assert overrode.any()
    np.testing.assert_array_equal(overrode, (winner == 1) & (action != 0))
    np.testing.assert_array_equal(info["ri_reinforcement"], np.where(winner == 1, -1.0, 0.0))
    episodes = lambda i: np.asarray(i["terminated"]).sum()  # noqa: E731
    assert episodes(info) < episodes(base_info)  # always-left falls fast; the reflex rescues it


@pytest.mark.parametrize("mode", ["env", "add", "replace"])
def test_reward_modes(cartpole, mode):
    env, params = cartpole
    wrapped = ridax.ReflexWrapper(env, (_balance(),), reward=mode)
    rewards, info = _rollout(wrapped, wrapped.default_params, 0, steps=60)
    won, ri = np.asarray(info["winner"]) > 0, np.asarray(info["ri_reinforcement"])
    base = 1.0  # CartPole pays 1 per step
    want = {"env": np.full(won.shape, base), "add": base + np.where(won, ri, 0.0), "replace": np.where(won, ri, base)}[
        mode
    ]
    np.testing.assert_allclose(rewards, want)


def test_reflex_params_are_traced_and_swept(cartpole):
    env, _ = cartpole
    wrapped = ridax.ReflexWrapper(env, (_balance(),))
    params = wrapped.default_params
    loose = params.replace(reflexes=({"threshold": jnp.float32(10.0)},))  # never fires
    _, info = _rollout(wrapped, loose, 0, steps=50)
    assert not np.asarray(info["overrode"]).any()


def test_grid_reflexes_use_the_arena_senses_and_whisker_probe():
    env = ridax.ArenaEnv(ridax.tasks.task1())
    wrapped = ridax.ReflexWrapper(env, (CollisionReflex(),))
    forward = jnp.int32(2)
    base_rewards, base_info = _rollout(env, env.default_params, forward, steps=100)
    rewards, info = _rollout(wrapped, wrapped.default_params, forward, steps=100)
    assert np.asarray(base_info["collided"]).sum() > 0
    assert np.asarray(info["collided"]).sum() < np.asarray(base_info["collided"]).sum()
    assert set(np.unique(np.asarray(info["action"])[np.asarray(info["overrode"])])) <= {0, 4}  # L or R


def test_bad_input_is_refused_naming_it(cartpole):
    env, _ = cartpole
    with pytest.raises(ValueError, match="lacks the gymnax methods"):
        ridax.ReflexWrapper(object(), ())
    with pytest.raises(ValueError, match="reward"):
        ridax.ReflexWrapper(env, (), reward="bonus")
    vector = from_function("vector", 1, lambda p, s, b, u: Proposal(jnp.bool_(True), jnp.zeros(2), jnp.float32(0)))
    with pytest.raises(ValueError, match="reflex 'vector' proposes actions"):
        ridax.ReflexWrapper(env, (vector,))
    with pytest.raises(ValueError, match="two components are named 'balance'"):
        ridax.ReflexWrapper(env, (_balance(), _balance()))
    other = from_function("other", rank=1, fn=lambda p, s, b, u: Proposal(jnp.bool_(False), jnp.int32(0), 0.0))
    with pytest.raises(ValueError, match="share rank"):
        ridax.ReflexWrapper(env, (_balance(), other))
    floaty = from_function("floaty", rank=2, fn=lambda p, s, b, u: Proposal(jnp.float32(0.2), jnp.int32(0), 0.0))
    with pytest.raises(ValueError, match=r"reflex 'floaty' failed.*active: expected a bool, got float"):
        ridax.ReflexWrapper(env, (floaty,))
    vector_r = from_function("vr", rank=2, fn=lambda p, s, b, u: Proposal(jnp.bool_(True), jnp.int32(0), jnp.zeros(3)))
    with pytest.raises(ValueError, match=r"reinforcement: expected shape \[\]"):
        ridax.ReflexWrapper(env, (vector_r,))
    with pytest.raises(ValueError, match="reflex 'collision' failed"):
        ridax.ReflexWrapper(env, (CollisionReflex(),))  # CartPole has no whiskers


def _pump(params, senses, below, u):
    """MountainCar (obs: position, velocity; actions: 0 left, 1 none, 2 right): push along the
    velocity, pumping energy into the swing."""
    v = senses["obs"][1]
    return Proposal(
        active=jnp.abs(v) > params["min_speed"], action=jnp.where(v > 0, 2, 0).astype(jnp.int32), reinforcement=-1.0
    )


def _swing(params, senses, below, u):
    """Acrobot (obs[5]: the second joint's angular velocity; actions: torque -1, 0, +1): torque
    along that velocity."""
    w2 = senses["obs"][5]
    return Proposal(
        active=jnp.abs(w2) > params["min_speed"], action=jnp.where(w2 > 0, 2, 0).astype(jnp.int32), reinforcement=-1.0
    )


@pytest.mark.parametrize("env_id, fn", [("MountainCar-v0", _pump), ("Acrobot-v1", _swing)])
def test_reflexes_in_front_of_other_gymnax_envs_reach_their_goals(env_id, fn):
    """A do-nothing policy never reaches either goal in 600 steps; behind an energy-pumping RI
    written from the envs' docstrings it reaches it several times, and the wrapped env stays
    a gymnax env that LogWrapper takes."""
    from gymnax.wrappers.purerl import LogWrapper

    env, params = gymnax.make(env_id)
    wrapped = LogWrapper(ridax.ReflexWrapper(env, (from_function("pump", rank=1, fn=fn, min_speed=0.0),), reward="add"))

    def goals(e, p):
        def one(key):
            _, state = e.reset(key, p)

            def body(state, k):
                out = e.step(k, state, jnp.int32(1), p)
                return out[1], (out[3], out[-1].get("winner", jnp.int32(0)), out[2])

            return jax.lax.scan(body, state, jax.random.split(jax.random.fold_in(key, 1), 600))[1]

        return jax.jit(jax.vmap(one))(jax.random.split(jax.random.key(0), 8))

    bare, _, _ = goals(env, params)
    reached, winner, reward = goals(wrapped, wrapped.default_params)
    assert np.asarray(bare).sum() == 0
    assert (np.asarray(reached).sum(axis=1) >= 3).all()
    going = ~np.asarray(reached)  # both pay -1 per step until the goal
    want = -1.0 + np.where(np.asarray(winner) == 1, -1.0, 0.0)  # reward="add": plus the RI's -1 when it won
    np.testing.assert_allclose(np.asarray(reward)[going], want[going])


def test_a_brax_env_is_refused_in_one_line():
    from brax import envs

    with pytest.raises(ValueError, match="is a brax Env .*wraps gymnax-protocol envs"):
        ridax.ReflexWrapper(envs.get_environment("fast"), ())


class _DuckBrax:
    """A brax-shaped env that is not brax's class: sizes, and no gymnax default_params."""

    observation_size, action_size = 3, 1

    def reset(self, rng):
        return None

    def step(self, state, action):
        return state


def test_a_brax_shaped_env_is_refused_by_shape_and_a_gymnax_one_with_sizes_is_taken(cartpole):
    with pytest.raises(ValueError, match=r"env: _DuckBrax is a brax Env .* use ridax.BraxReflexWrapper"):
        ridax.ReflexWrapper(_DuckBrax(), ())
    env, _ = cartpole

    class Sized(type(env)):  # a gymnax env that also has brax-like sizes: still gymnax
        observation_size, action_size = 4, 1

    ridax.ReflexWrapper(Sized(), (_balance(),))


def test_the_wrapper_copies_and_pickles_without_recursing(cartpole):
    import copy
    import pickle

    env, _ = cartpole
    wrapped = ridax.ReflexWrapper(env, ())
    assert copy.deepcopy(wrapped).reward == "env"
    assert pickle.loads(pickle.dumps(wrapped)).reward == "env"
    assert not hasattr(wrapped, "__array_priority__")  # a dunder is never looked up on the base env
    assert wrapped.num_actions == env.num_actions and wrapped.name == env.name  # the rest is the base env's


class _Ends:
    """A gymnax-1.1-shaped env that terminates or truncates at step ``at`` (its state counts steps)."""

    def __init__(self, how: str, at: int = 3):
        self.how, self.at = how, at

    default_params = None

    def action_space(self, params=None):
        return gymnax.environments.spaces.Discrete(2)

    def reset(self, key, params=None):
        return jnp.zeros(1), jnp.int32(0)

    def step(self, key, state, action, params=None):
        t = state + 1
        end = t == self.at
        terminated, truncated = (end, jnp.bool_(False)) if self.how == "terminated" else (jnp.bool_(False), end)
        return jnp.zeros(1), jnp.where(end, 0, t), jnp.float32(0.0), terminated, truncated, {}


@pytest.mark.parametrize("how", ["terminated", "truncated"])
def test_either_end_of_an_episode_restarts_the_reflexes(how):
    """Terminated or truncated, the reflexes' states restart with the episode (gymnax 1.1's two flags)."""

    class Counter:
        name, rank, n_noise = "counter", 1, 0

        def params(self):
            return {}

        def init(self):
            return jnp.int32(0)

        def propose(self, params, state, senses, below, u):
            return Proposal(jnp.bool_(False), below, jnp.float32(0.0)), state + 1

    wrapped = ridax.ReflexWrapper(_Ends(how), (Counter(),))
    obs, state = wrapped.reset(jax.random.key(0))
    counts = []
    for _ in range(5):
        obs, state, *_ = wrapped.step(jax.random.key(1), state, jnp.int32(0))
        counts.append(int(state.reflexes[0]))
    assert counts == [1, 2, 0, 1, 2]  # the episode ended at its third step
