"""ridax.ArenaEnv is a gymnax Environment: gymnax's own wrappers and registry take it, a
PureJaxRL-style loop drives it, it traps no policy, and the collision RI protects in front of a
policy exactly as it does in ridax.run."""

from __future__ import annotations

import dataclasses

import gymnax
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from gymnax.environments import environment, spaces
from gymnax.wrappers.purerl import FlattenObservationWrapper, LogWrapper
from scipy import stats as sps

import ridax
from ridax.learners.base import NoParams
from ridax.worlds.grid.reflexes import CollisionReflex
from ridax.worlds.grid.arena import ACTIONS, N_ACTIONS, TURNS


@pytest.fixture(scope="module")
def env():
    return ridax.ArenaEnv(ridax.tasks.task1())


def _rollout(env, params, n_envs, steps, seed, policy=None):
    """jit(vmap(scan)): a random (or given) policy, the shape of a PureJaxRL rollout."""
    policy = policy or (lambda key: env.action_space(params).sample(key))

    def one(key):
        key_reset, key_run = jax.random.split(key)
        obs, state = env.reset(key_reset, params)

        def body(state, key):
            key_act, key_step = jax.random.split(key)
            obs, state, reward, terminated, truncated, info = env.step(key_step, state, policy(key_act), params)
            pose = (state.env_state if hasattr(state, "env_state") else state).pose.as_array()
            return state, (obs, reward, terminated, truncated, info, pose)

        return jax.lax.scan(body, state, jax.random.split(key_run, steps))[1]

    return jax.jit(jax.vmap(one))(jax.random.split(jax.random.key(seed), n_envs))


def test_it_is_a_gymnax_environment_with_gymnax_spaces(env):
    params = env.default_params
    assert isinstance(env, environment.Environment)
    assert isinstance(params, environment.EnvParams) and isinstance(env.action_space(params), spaces.Discrete)
    assert isinstance(env.observation_space(params), spaces.Box)
    assert env.num_actions == len(ACTIONS) == env.action_space(params).n == 5
    assert env.observation_space(params).shape == (15,)
    obs, state = env.reset(jax.random.key(0), params)
    assert isinstance(state, environment.EnvState) and int(state.time) == 0
    assert obs.shape == (15,) and obs.dtype == jnp.float32 and bool(env.observation_space(params).contains(obs))
    obs, state, reward, terminated, truncated, info = env.step(jax.random.key(1), state, jnp.int32(2), params)
    assert reward.dtype == jnp.float32 and terminated.dtype == jnp.bool_ and truncated.dtype == jnp.bool_
    assert {"collided", "final_observation", "terminated", "truncated"} <= set(info)


def test_make_and_gymnax_make_build_the_registered_ids():
    env, params = ridax.make("Arena-thesis")
    same, same_params = gymnax.make("Arena-thesis")
    assert env == same and jax.tree.all(jax.tree.map(np.array_equal, params, same_params))
    light, light_params = ridax.make("ArenaLight-thesis", fixed_start=True)
    assert light.observation_space(light_params).shape == (30,) and bool(light_params.fixed_start)
    assert set(ridax.wrappers.arena_env.ENV_IDS) <= set(gymnax.registered_envs)
    with pytest.raises(ValueError, match="env_id: 'Arena-mars'"):
        ridax.make("Arena-mars")


def test_truncation_final_observation_and_no_termination(env):
    params = env.default_params.replace(max_steps_in_episode=30)
    obs, reward, terminated, truncated, info, poses = _rollout(env, params, n_envs=16, steps=90, seed=0)
    np.testing.assert_array_equal(np.asarray(reward), np.where(np.asarray(info["collided"]), -1.0, 0.0))
    assert not np.asarray(terminated).any()  # the arena has no terminal state
    np.testing.assert_array_equal(np.asarray(truncated), np.broadcast_to(np.arange(90) % 30 == 29, (16, 90)))
    # Off the episode's end the observation is the new episode's; final_observation the old one's.
    ends = np.asarray(truncated)
    final, fresh = np.asarray(info["final_observation"]), np.asarray(obs)
    np.testing.assert_array_equal(final[~ends], fresh[~ends])
    assert (final[ends] != fresh[ends]).any(axis=-1).mean() > 0.5
    free = ~ridax.arena.thesis().walls
    assert free[np.asarray(poses)[..., 0], np.asarray(poses)[..., 1]].all()  # a move never enters a wall


def test_gymnax_log_and_flatten_wrappers_run_it_unchanged(env):
    params = env.default_params.replace(max_steps_in_episode=20)
    wrapped = FlattenObservationWrapper(LogWrapper(env))
    assert wrapped.observation_space(params).shape == (15,)
    obs, reward, terminated, truncated, info, _ = _rollout(
        wrapped, params, n_envs=8, steps=60, seed=1, policy=lambda k: jax.random.randint(k, (), 0, 5)
    )
    done = np.asarray(info["returned_episode"])
    np.testing.assert_array_equal(done, np.asarray(truncated))
    returns = np.asarray(info["returned_episode_returns"])[done]
    # each finished episode's logged return is its own 20 rewards' sum
    np.testing.assert_allclose(returns, np.asarray(reward).reshape(8, 3, 20).sum(-1).reshape(-1))
    np.testing.assert_array_equal(np.asarray(info["returned_episode_lengths"])[done], 20)


def test_rollouts_are_deterministic_and_batch_independent(env):
    params = env.default_params
    a = _rollout(env, params, n_envs=8, steps=40, seed=3)
    b = _rollout(env, params, n_envs=8, steps=40, seed=3)
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
        np.testing.assert_array_equal(x, y)
    keys = jax.random.split(jax.random.key(3), 8)
    one = jax.jit(lambda k: env.reset(k, params)[1].pose.as_array())
    batch = jax.jit(jax.vmap(lambda k: env.reset(k, params)[1].pose.as_array()))(keys)
    for i in (0, 5):
        np.testing.assert_array_equal(one(keys[i]), batch[i])


def test_reset_draws_the_start_from_the_key_unless_params_fix_it(env):
    keys = jax.random.split(jax.random.key(0), 64)
    drawn = np.asarray(jax.vmap(lambda k: env.reset(k, env.default_params)[1].pose.as_array())(keys))
    assert len({tuple(s) for s in drawn}) > 40
    assert (~ridax.arena.thesis().walls)[drawn[:, 0], drawn[:, 1]].all()
    fixed = env.default_params.replace(fixed_start=True)
    starts = np.asarray(jax.vmap(lambda k: env.reset(k, fixed)[1].pose.as_array())(keys))
    np.testing.assert_array_equal(starts, np.broadcast_to(np.array(ridax.tasks.task1().start, np.int8), (64, 3)))
    thesis_env, thesis_params = ridax.make("Arena-thesis", fixed_start=True)
    np.testing.assert_array_equal(thesis_env.reset(keys[0], thesis_params)[1].pose.as_array(), starts[0])


def _fully_blocked(arena) -> np.ndarray:
    """bool [H, W, 8]: every one of the five moves from this pose enters a wall."""
    blocked = arena.tables.blocked
    headings = (np.arange(8)[:, None] + TURNS[None]) % 8  # [8, 5]
    return blocked[:, :, headings].all(-1)


@pytest.fixture(scope="module")
def random_policy_blocked_share(env):
    """The share of its 100 steps each of 1024 random-policy episodes spends fully blocked,
    under each rule for a policy's blocked move."""
    trapped = _fully_blocked(ridax.arena.thesis())
    out = {}
    for rule, turn in (("turn", True), ("stay", False)):  # one program: the rule is a traced param
        *_, poses = _rollout(env, env.default_params.replace(turn_if_blocked=turn), n_envs=1024, steps=100, seed=7)
        poses = np.asarray(poses, np.int64)
        out[rule] = trapped[poses[..., 0], poses[..., 1], poses[..., 2]]  # bool [episodes, steps]
    return out


def _longest_run(flags) -> np.ndarray:
    """int [episodes]: the longest stretch of consecutive True steps."""
    run, longest = np.zeros(flags.shape[0], int), np.zeros(flags.shape[0], int)
    for column in flags.T:
        run = np.where(column, run + 1, 0)
        longest = np.maximum(longest, run)
    return longest


def test_no_policy_is_trapped_for_good(random_policy_blocked_share):
    assert _fully_blocked(ridax.arena.thesis()).any()  # the arena has such corners
    blocked = random_policy_blocked_share["turn"]
    share = blocked.mean(axis=1)
    # A blocked move turns in place, so a turn leaves the fully blocked pose within a few steps
    # (measured: at most 0.18 of an episode, 0.03 on average, 6 steps in a row; under "stay",
    # 1.0, 0.27 and 100).
    assert share.max() <= 0.25 and share.mean() <= 0.06, (share.max(), share.mean())
    assert _longest_run(blocked).max() <= 8


def test_the_stay_rule_traps_random_policies_as_documented(random_policy_blocked_share):
    """The control: with blocked moves keeping the heading, the same test fails."""
    blocked = random_policy_blocked_share["stay"]
    share = blocked.mean(axis=1)
    assert share.max() > 0.5 and (share > 0.5).mean() > 0.1
    assert _longest_run(blocked).max() > 50


@dataclasses.dataclass(frozen=True)
class UniformDA:
    """A DA that proposes a uniform random move and never learns: a random policy in ridax.run."""

    name = "uniform"
    n_noise = 1

    def n_init(self, n_inputs):
        return 0

    def params(self):
        return NoParams()

    def init(self, params, n_inputs, u_init):
        return jnp.zeros((), jnp.int32)

    def step(self, params, state, x, reinforcement, u, teacher=None):
        return jnp.minimum((u[0] * N_ACTIONS).astype(jnp.int32), N_ACTIONS - 1), state

    def act(self, state, x):
        return jnp.int32(2)

    def end_phase(self, params, state):
        return state


N_PARITY = 256


def _wrapped_collisions(policy, reflexes=(CollisionReflex(),)):
    arena_env = ridax.ArenaEnv(ridax.tasks.task0(), fixed_start=True)
    wrapped = ridax.ReflexWrapper(arena_env, reflexes)
    out = _rollout(wrapped, wrapped.default_params, n_envs=N_PARITY, steps=100, seed=11, policy=policy)
    return np.asarray(out[4]["collided"]).sum(axis=1)


@pytest.mark.parametrize(
    "policy, learner",
    [(lambda k: jnp.int32(2), None), (lambda k: jax.random.randint(k, (), 0, N_ACTIONS), UniformDA())],
    ids=["forward", "random"],
)
def test_the_collision_ri_protects_under_the_wrapper_as_in_the_engine(policy, learner):
    """The same policy behind the same RI collides as often in front of ArenaEnv as the
    vehicle of ridax.run(task0) does (Welch's t and Mann-Whitney, both not rejecting), and
    the RI halves the bare random policy's collisions or better."""
    wrapped = _wrapped_collisions(policy)
    config = ridax.tasks.task0() if learner is None else ridax.tasks.task0().replace(learner=learner)
    engine = np.asarray(ridax.run(config, seeds=N_PARITY, steps=100).collisions).sum(axis=1)
    if np.ptp(wrapped) == 0 and np.ptp(engine) == 0:  # a deterministic forward DA from the fixed start
        assert wrapped[0] == engine[0], (wrapped[0], engine[0])  # the same count, every seed (31 here)
    else:
        assert sps.ttest_ind(wrapped, engine, equal_var=False).pvalue > 0.01, (wrapped.mean(), engine.mean())
        assert sps.mannwhitneyu(wrapped, engine).pvalue > 0.01
    assert abs(wrapped.mean() - engine.mean()) < 1.5  # per 100 steps
    if learner is not None:
        bare = _wrapped_collisions(policy, reflexes=())
        assert wrapped.mean() < 0.7 * bare.mean()


def test_the_control_without_the_wrappers_marking_fails_parity():
    """Stepped with the bare arbitrated action (no applied_action), the wrapped arena neither
    turns a blocked reflex move in place nor counts the replaced touch: the rates part."""

    class Unmarked(ridax.ArenaEnv):
        @property
        def applied_action(self):  # hasattr() is False: the wrapper sends the bare action
            raise AttributeError("applied_action")

    arena_env = Unmarked(ridax.tasks.task0(), fixed_start=True, blocked_da_move="stay")
    wrapped = ridax.ReflexWrapper(arena_env, (CollisionReflex(),))
    out = _rollout(wrapped, wrapped.default_params, n_envs=N_PARITY, steps=100, seed=11, policy=lambda k: jnp.int32(2))
    unmarked = np.asarray(out[4]["collided"]).sum(axis=1)
    engine = np.asarray(ridax.run(ridax.tasks.task0(), seeds=N_PARITY, steps=100).collisions).sum(axis=1)
    assert sps.mannwhitneyu(unmarked, engine).pvalue < 1e-6


def test_bad_input_names_the_argument(env):
    params = env.default_params
    key = jax.random.key(0)
    _, state = env.reset(key, params)
    for action, match in [(9, "action: 9"), (-1, "action: -1"), (2.7, "action: expected an integer")]:
        with pytest.raises(ValueError, match=match):
            env.step(key, state, action, params)
    with pytest.raises(ValueError, match="action: expected an integer"):
        env.step(key, state, jnp.float32(2.0), params)
    with pytest.raises(ValueError, match=r"action: expected one move, shape \(\)"):
        env.step(key, state, jnp.array([1, 2]), params)
    with pytest.raises(ValueError, match="params: expected"):
        env.step(key, state, 2, {"max_steps_in_episode": 3})
    with pytest.raises(ValueError, match="params: expected"):
        env.reset(key, gymnax.make("CartPole-v1")[1])
    with pytest.raises(ValueError, match="key: expected a PRNG key"):
        env.reset(5, params)
    with pytest.raises(ValueError, match="key: expected a PRNG key"):
        env.step(jnp.zeros(3), state, 2, params)
    row, col = np.argwhere(ridax.arena.thesis().walls)[0]
    with pytest.raises(ValueError, match=rf"params.start: \({row}, {col}, 0\) is not a free cell"):
        env.reset(key, params.replace(fixed_start=True, start=jnp.array([row, col, 0])))
    with pytest.raises(ValueError, match=r"params.start: \(2, 2, 8\)"):
        env.reset(key, params.replace(fixed_start=True, start=jnp.array([2, 2, 8])))
    env.reset(jax.random.PRNGKey(0), params)  # a raw key is a key
    env.step(key, state, jnp.int32(4), params)  # the largest move is fine


def test_bad_construction_names_the_argument():
    with pytest.raises(ValueError, match="inputs"):
        ridax.ArenaEnv(ridax.tasks.task1(), inputs=("radar",))
    dark = ridax.tasks.task1(arena=ridax.arena.from_ascii("\n".join(["....."] * 5), name="dark"))
    with pytest.raises(ValueError, match="light"):
        ridax.ArenaEnv(dark, inputs=("light",))
    with pytest.raises(ValueError, match="VehicleConfig"):
        ridax.ArenaEnv("task1")
    with pytest.raises(ValueError, match="blocked_da_move"):
        ridax.ArenaEnv(blocked_da_move="bounce")
    with pytest.raises(ValueError, match="fixed_start"):
        ridax.ArenaEnv(fixed_start="yes")
    with pytest.raises(ValueError, match="max_steps_in_episode"):
        ridax.ArenaEnv(max_steps_in_episode=0)
