"""Brax's own clients on the walker: ``ppo.train`` and ``sac.train`` train :class:`WalkerEnv`
(through :mod:`ridax._brax_compat`), the walker runs under brax's training wrappers (the reward
right after an auto-reset, the metrics, clipping, the cheap sizes), and
:class:`ridax.BraxReflexWrapper` puts the whisker RI in front of a brax policy.

Compiling MJX's walker programs sets these tests' time (some 20-40 s each on 2 idle cores, the
same for any number of walkers, pylons or solver iterations), so each test compiles as few as it
can: PPO (its reset, its evaluator's reset, its training epoch) and SAC (its reset, prefill,
training epoch and evaluation) run tiny networks for a few hundred steps and share the walker, so
the evaluator's reset comes from the persistent cache the second time; each wrapper test is one
``jax.jit`` of a reset and a ``lax.scan``.
"""

from __future__ import annotations

import functools
import math
import time

import gymnax
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from brax.envs.wrappers import training
from brax.training.agents.ppo import networks as ppo_networks
from brax.training.agents.ppo import train as ppo
from brax.training.agents.sac import networks as sac_networks
from brax.training.agents.sac import train as sac

import ridax
from ridax import _brax_compat as brax_compat
from ridax.worlds.walker import Course, WalkerEnv
from ridax.worlds.walker.env import METRICS, N_OBS
from ridax.worlds.walker.reflexes import WhiskerReflex

EPISODE = 3  # steps per episode in the wrapper runs: two auto-resets in 2 EPISODE + 1 steps
ACTIONS = ((1.0, 1.0), (3.0, 4.0), (-1.0, 0.7), (-5.0, 0.7))  # walkers 1 and 3 start as 0 and 2 do


#: One pylon just left of the path (the whiskers touch it from steps 12-18 on at a drive of 0.6):
#: every test's programs step this one walker, so MJX's physics is traced once for them all.
COURSE = Course(pylons=((0.15, 0.045),))


@pytest.fixture(scope="module")
def env():
    return WalkerEnv(course=COURSE)


@pytest.fixture(scope="module")
def wrapped_run(env):
    """Four walkers under brax's VmapWrapper, EpisodeWrapper and AutoResetWrapper (episodes of
    EPISODE steps) for 2 EPISODE + 1 steps, each under its own constant action; walkers 0 and 1
    start alike, and so do 2 and 3. Returns (the reset's metrics, the steps' reward, done, obs and metrics) [T, 4]."""
    wrapped = training.wrap(env, episode_length=EPISODE)
    keys = jax.random.split(jax.random.PRNGKey(0), len(ACTIONS))
    keys = keys.at[1].set(keys[0]).at[3].set(keys[2])
    actions = jnp.asarray(ACTIONS, jnp.float32)

    def run(keys):
        state = wrapped.reset(keys)

        def step(state, _):
            state = wrapped.step(state, actions)
            return state, (state.reward, state.done, state.obs, state.metrics)

        return state.metrics, jax.lax.scan(step, state, None, length=2 * EPISODE + 1)[1]

    return jax.device_get(jax.jit(run)(keys))


def test_the_sizes_are_cheap_constants_through_the_wrappers(env):
    envs = (env, training.wrap(env, episode_length=10), training.wrap(ridax.BraxReflexWrapper(env), episode_length=10))
    start = time.perf_counter()
    sizes = [(e.observation_size, e.action_size) for e in envs]
    assert time.perf_counter() - start < 0.1  # brax's default runs reset eagerly (~400 s on 2 cores)
    assert sizes == [(N_OBS, 2)] * 3
    assert jax.eval_shape(env.reset, jax.random.PRNGKey(0)).obs.shape == (env.observation_size,)


def test_the_first_reward_after_an_auto_reset_is_a_fresh_first_step(wrapped_run):
    _, (reward, done, obs, _) = wrapped_run
    ends = np.flatnonzero(done[:, 0])
    np.testing.assert_array_equal(ends, [EPISODE - 1, 2 * EPISODE - 1])
    assert (done[ends] == 1).all() and done.sum() == 2 * len(ACTIONS)
    for first in (EPISODE, 2 * EPISODE):  # brax swapped the reset's pipeline state back in: the same step again
        np.testing.assert_array_equal(reward[first], reward[0])
        np.testing.assert_array_equal(obs[first], obs[0])
    # within the range of the walk's own steps (it was minus the last episode's progress)
    assert np.abs(reward).max() < 0.01, reward
    assert (reward[:EPISODE] != 0).all()


def test_the_metrics_are_float32_scalars_from_reset_on(wrapped_run):
    reset_metrics, (reward, _, _, metrics) = wrapped_run
    assert set(reset_metrics) == set(metrics) == set(METRICS)
    for name in METRICS:
        assert reset_metrics[name].dtype == np.float32 and reset_metrics[name].shape == (len(ACTIONS),)
        assert metrics[name].dtype == np.float32 and metrics[name].shape == (2 * EPISODE + 1, len(ACTIONS))
    np.testing.assert_array_equal(reset_metrics["progress"], 0.0)
    np.testing.assert_array_equal(metrics["progress"], reward)
    assert (metrics["whisker_touches"] == 0).all() and (metrics["collisions"] == 0).all()  # the start is clear


def test_actions_are_clipped_to_the_action_space(env, wrapped_run):
    _, (reward, _, obs, _) = wrapped_run
    for clipped, inside in ((1, 0), (3, 2)):  # (3, 4) drives as (1, 1), (-5, 0.7) as (-1, 0.7)
        np.testing.assert_array_equal(reward[:, clipped], reward[:, inside])
        np.testing.assert_array_equal(obs[:, clipped], obs[:, inside])
    assert not np.array_equal(obs[:, 2], obs[:, 0])
    state = jax.eval_shape(env.reset, jax.random.PRNGKey(0))
    for bad in (jnp.zeros(3), jnp.zeros((4, 2)), jnp.float32(1.0)):
        with pytest.raises(ValueError, match="action: shape"):
            jax.eval_shape(env.step, state, bad)


# -- brax's trainers ------------------------------------------------------------------------------
def _finite_losses(metrics) -> dict:
    losses = {k: float(v) for k, v in metrics.items() if k.startswith("training/") and k.endswith("_loss")}
    assert losses and all(math.isfinite(v) for v in losses.values()), losses
    return losses


def test_brax_ppo_trains_the_walker(env):
    seen = []
    network = functools.partial(
        ppo_networks.make_ppo_networks, policy_hidden_layer_sizes=(8,), value_hidden_layer_sizes=(8,)
    )
    make_policy, params, metrics = ppo.train(
        env,
        num_timesteps=320,  # 8 training steps of 4 walkers x 5 steps x 2 minibatches
        num_envs=4,
        episode_length=20,
        unroll_length=5,
        batch_size=4,
        num_minibatches=2,
        num_updates_per_batch=1,
        num_evals=1,
        num_eval_envs=4,
        run_evals=False,  # one program fewer: the evaluator's unroll (SAC's test runs brax's evaluator)
        network_factory=network,
        progress_fn=lambda step, m: seen.append((step, m)),
        seed=0,
    )
    assert [step for step, _ in seen] == [320]
    losses = _finite_losses(seen[-1][1])
    assert {"training/policy_loss", "training/v_loss", "training/entropy_loss"} <= set(losses)
    assert isinstance(metrics, dict) and set(losses) <= set(metrics)
    action, _ = make_policy(params, deterministic=True)(jnp.zeros((1, N_OBS)), jax.random.PRNGKey(1))
    assert action.shape == (1, 2) and bool(jnp.all(jnp.abs(action) <= 1.0))


def test_brax_sac_trains_the_walker(env):
    seen = []
    network = functools.partial(sac_networks.make_sac_networks, hidden_layer_sizes=(8,))
    _, _, metrics = sac.train(
        env,
        num_timesteps=160,  # 40 actor steps of 4 walkers, one gradient step each
        episode_length=20,
        num_envs=4,
        num_eval_envs=4,
        batch_size=8,
        max_replay_size=1000,
        grad_updates_per_step=1,
        num_evals=1,
        network_factory=network,
        progress_fn=lambda step, m: seen.append((step, m)),
        seed=0,
    )
    assert [step for step, _ in seen] == [160]
    losses = _finite_losses(seen[-1][1])
    assert {"training/actor_loss", "training/critic_loss", "training/alpha_loss"} <= set(losses)
    # brax's evaluator ran four 20-step episodes and summed the walker's metrics over each
    for name in ("reward", *METRICS):
        assert math.isfinite(float(metrics[f"eval/episode_{name}"])), name
    assert float(metrics["eval/avg_episode_length"]) == 20.0
    progress, reward = float(metrics["eval/episode_progress"]), float(metrics["eval/episode_reward"])
    np.testing.assert_allclose(progress, reward, rtol=1e-5)


def test_one_solver_iteration_makes_the_step_differentiable_for_brax_apg(env):
    """brax's APG differentiates through ``step``. Reverse mode cannot go through MJX's solver
    loop (the MJCF's 4 iterations, a ``while_loop``); with ``solver_iterations=1`` it can (traced
    only: compiling the gradient would take minutes)."""

    def action_grad(walker):
        state = jax.eval_shape(walker.reset, jax.random.PRNGKey(0))
        return jax.eval_shape(jax.grad(lambda a, s: walker.step(s, a).reward), jnp.zeros(2), state)

    one = WalkerEnv(course=COURSE, solver_iterations=1)
    assert one.sys.opt.iterations == 1 and env.sys.opt.iterations == 4
    assert action_grad(one).shape == (2,)
    # and the rangefinders' gradients are finite where rays miss (sqrt(0) made every one NaN)
    pylons = jnp.asarray(env.scene.pylon_xy, jnp.float32)
    facing = jnp.asarray(env.course.pylon_xy()[0], jnp.float32) - jnp.asarray([0.3, 0.0])  # 21 cm behind pylon 0
    ranges = jax.jit(jax.jacobian(lambda xy: env._ranges(xy, jnp.float32(0.0), pylons)))
    jacobian = np.asarray(ranges(facing))  # [3 rays, 2]
    assert np.isfinite(jacobian).all(), jacobian
    np.testing.assert_allclose(jacobian[1], [-1.0, 0.0], atol=1e-5)  # the ray ahead shortens as the walker advances
    with pytest.raises(ValueError, match="solver_iterations"):
        WalkerEnv(solver_iterations=0)


# -- BraxReflexWrapper -------------------------------------------------------------------------
RI_EPISODE = 30  # steps per episode: the whiskers touch from steps 12-18 on, and the RI holds past step 30


@pytest.fixture(scope="module")
def reflex_run(env):
    """The whisker RI (cross-connected, 0.5 s) over a policy that walks ahead at 0.6 toward a
    pylon just left of the path, two walkers, two episodes under brax's training wrappers."""
    walker = env
    env = ridax.BraxReflexWrapper(walker, (WhiskerReflex(sustain=0.5, dt=walker.control_dt),), reward="add")
    wrapped = training.wrap(env, episode_length=RI_EPISODE)
    policy = jnp.full((2, 2), 0.6, jnp.float32)

    def run(keys):
        state = wrapped.reset(keys)

        def step(state, _):
            state = wrapped.step(state, policy)
            info = {k: state.info[k] for k in ("winner", "overrode", "ri_reinforcement", "action")}
            return state, (state.reward, state.done, state.metrics, info, state.info["ri_states"][0].hold)

        return state, jax.lax.scan(step, state, None, length=2 * RI_EPISODE)[1]

    first, trace = jax.jit(run)(jax.random.split(jax.random.PRNGKey(0), 2))
    return env, jax.device_get(first), jax.device_get(trace)


def test_the_reflex_wrapper_overrides_a_brax_policy_near_a_pylon(reflex_run):
    env, first, (reward, done, metrics, info, hold) = reflex_run
    assert set(first.metrics) == {*METRICS, "winner", "overrode", "ri_reinforcement"}
    won = info["winner"] == 1
    assert won[:RI_EPISODE].any(axis=0).all(), info["winner"]  # each walker's whisker RI took over
    np.testing.assert_array_equal(info["overrode"], won)
    np.testing.assert_array_equal(info["action"][~won], np.float32(0.6))  # the policy's own action otherwise
    # cross-connected: the other train backs up at full power, whatever the policy commands
    assert (info["action"][won].min(axis=-1) == -1.0).all()
    # reward "add": the walker's progress plus the RI's -1 on the steps a whisker touches
    np.testing.assert_array_equal(reward, metrics["progress"] + metrics["ri_reinforcement"])
    # the RI senses the state it steps from: the last step's touches, or the reset's after an auto-reset
    touched = np.zeros_like(won)
    touched[1:] = metrics["whisker_touches"][:-1] > 0
    touched[RI_EPISODE] = False
    np.testing.assert_array_equal(metrics["ri_reinforcement"], np.where(touched, -1.0, 0.0))
    for name in ("winner", "overrode", "ri_reinforcement"):
        np.testing.assert_array_equal(metrics[name], info[name].astype(np.float32))


def test_the_reflex_state_starts_afresh_with_each_episode(reflex_run):
    _, _, (reward, done, metrics, info, hold) = reflex_run
    end = RI_EPISODE - 1
    assert (done[end] == 1).all() and done.sum() == 2 * 2
    assert (hold[end].max(axis=-1) > 0).all(), hold  # the RI still held control as the episode was cut short ...
    # ... and the next episode starts it afresh, so it repeats the first (brax restored the walker)
    np.testing.assert_array_equal(info["winner"][RI_EPISODE:], info["winner"][:RI_EPISODE])
    np.testing.assert_array_equal(hold[RI_EPISODE:], hold[:RI_EPISODE])
    np.testing.assert_array_equal(reward[RI_EPISODE:], reward[:RI_EPISODE])


def test_bad_input_to_the_reflex_wrapper(env):
    with pytest.raises(ValueError, match="not a brax Env .*use ridax.ReflexWrapper") as error:
        ridax.BraxReflexWrapper(gymnax.make("CartPole-v1")[0])
    assert "\n" not in str(error.value)
    with pytest.raises(ValueError, match="is a brax Env .*use ridax.BraxReflexWrapper") as error:
        ridax.ReflexWrapper(env)  # and the reverse
    assert "\n" not in str(error.value)
    with pytest.raises(ValueError, match="batched"):
        ridax.BraxReflexWrapper(training.wrap(env, episode_length=5))
    with pytest.raises(ValueError, match="reward"):
        ridax.BraxReflexWrapper(env, reward="sum")
    with pytest.raises(ValueError, match="share rank"):
        ridax.BraxReflexWrapper(env, (WhiskerReflex(), WhiskerReflex(name="again")))


def test_the_shim_gives_brax_what_jax_dropped():
    assert brax_compat.missing() == []  # installed by importing the walker
    x = {"a": jnp.arange(3.0), "b": jnp.int32(7)}
    out = jax.device_put_replicated(x, jax.local_devices()[:1])
    assert out["a"].shape == (1, 3) and out["b"].shape == (1,)
    np.testing.assert_array_equal(out["a"][0], x["a"])
    assert out["a"].sharding.device_set == {jax.local_devices()[0]}
    assert jax.pmap(lambda t: t["a"] * t["b"])(out).shape == (1, 3)
    with pytest.raises(ValueError, match="devices"):
        brax_compat.device_put_replicated(x, [])
