"""A reflex layer in front of any policy, on any gymnax-protocol environment.

    env = ridax.ReflexWrapper(base_env, (my_reflex,), reward="add")
    obs, state = env.reset(key, env.default_params)
    obs, state, reward, done, info = env.step(key, state, policy_action, env.default_params)

The policy's action is the DA's tentative action phi_DA; the RIs cascade over it in rank order
and precedence masking (:mod:`ridax.core`) picks the one action the base environment receives.
``info`` gains ``ri_reinforcement`` (the winning RI's R_k, 0 when none won), ``winner`` (0 the
policy, k RI_k), ``overrode`` (the applied action differs from the policy's) and ``action``
(the action applied), so a learner can use the override as its reinforcement or as a
supervised target.

Reflexes see ``senses``: ``{"obs": the last observation}``, merged with the base
environment's own ``senses(state, params)`` where it has one (``ridax.ArenaEnv`` gives its
sonar and light), and with ``probe(state, params)(action)`` where it has one (the arena's
whiskers test the action from below). Where the base environment has
``applied_action(decision)``, it is stepped with what that returns for the
:class:`ridax.core.Decision` instead of the bare action (``ArenaEnv`` marks a reflex's move,
so that a blocked reflex turn turns in place and the policy's touch before it counts as a
collision, as in ``ridax.run``). The base environment's step tuple is passed through as it is
(gymnax's ``(obs, state, reward, terminated, truncated, info)``, or the older
``(obs, state, reward, done, info)``), with the reward per ``reward``.

A brax ``Env`` (``reset(rng)``, ``step(state, action)``) is refused in one line: it speaks
another protocol.
"""

from __future__ import annotations

from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

from ridax import core
from ridax.worlds.spaces import action_spec

#: What the wrapped reward is: "env" the base reward unchanged (the intervention only in
#: ``info``), "add" the base reward plus the winning RI's reinforcement, "replace" the RI's
#: reinforcement on the steps an RI won and the base reward otherwise.
REWARDS = ("env", "add", "replace")
_REQUIRED = ("reset", "step", "default_params", "action_space")
_STREAM = 0x52490000  # + rank: each reflex's noise key, folded into the step's key


@struct.dataclass
class ReflexState:
    env_state: Any
    obs: Any  # the last observation, which the reflexes see
    reflexes: tuple


@struct.dataclass
class ReflexParams:
    env: Any
    reflexes: tuple


class ReflexWrapper:
    """RIs with a precedence in front of any policy on a gymnax-style environment.

    Args:
      env: an object with gymnax's ``reset(key, params)``, ``step(key, state, action, params)``,
        ``default_params`` and ``action_space(params)``.
      reflexes: :class:`ridax.core.Reflex` components (e.g. ``ridax.reflexes.from_function``);
        their ``rank`` fields give the precedence, higher wins.
      reward: one of :data:`REWARDS`.

    With no reflexes the wrapped environment behaves exactly as ``env``. Raises ValueError,
    naming the problem, for an environment without the gymnax methods, clashing ranks, or a
    reflex whose actions do not match the environment's action space.
    """

    def __init__(self, env, reflexes=(), reward: str = "env"):
        if _is_brax_env(env):
            raise ValueError(
                f"env: {type(env).__name__} is a brax Env (reset(rng), step(state, action)); ridax.ReflexWrapper "
                "wraps gymnax-protocol envs (reset(key, params), step(key, state, action, params)); use "
                "ridax.BraxReflexWrapper for a brax env"
            )
        missing = [name for name in _REQUIRED if not hasattr(env, name)]
        if missing:
            raise ValueError(f"env: {type(env).__name__} lacks the gymnax methods {missing}")
        if reward not in REWARDS:
            raise ValueError(f"reward: {reward!r}; expected one of {', '.join(REWARDS)}")
        self._env, self.reward = env, reward
        params = env.default_params
        self._action = action_spec(env.action_space(params))
        reflexes = tuple(reflexes) if isinstance(reflexes, (tuple, list)) else reflexes
        self.reflexes = core.check_reflexes(reflexes, self._senses_spec(params), self._action, where="reflexes")

    def __getattr__(self, name):  # everything else (num_actions, observation_space, name, ...) is the base env's
        if name.startswith("__") or name == "_env":
            raise AttributeError(name)
        return getattr(self._env, name)

    @property
    def default_params(self) -> ReflexParams:
        return ReflexParams(env=self._env.default_params, reflexes=tuple(r.params() for r in self.reflexes))

    def _split(self, params):
        if params is None:
            return self._env.default_params, tuple(r.params() for r in self.reflexes)
        if isinstance(params, ReflexParams):
            return params.env, params.reflexes
        return params, tuple(r.params() for r in self.reflexes)  # the base env's own params

    def _senses(self, env_state, obs, env_params) -> dict:
        senses = {"obs": obs}
        if hasattr(self._env, "senses"):
            senses.update(self._env.senses(env_state, env_params))
        return senses

    def _probe(self, env_state, env_params):
        return self._env.probe(env_state, env_params) if hasattr(self._env, "probe") else None

    def _senses_spec(self, env_params) -> dict:
        def spec(key):
            obs, env_state = self._env.reset(key, env_params)
            senses = self._senses(env_state, obs, env_params)
            probe = self._probe(env_state, env_params)
            if probe is not None:
                senses.update(probe(jax.tree.map(lambda s: jnp.zeros(s.shape, s.dtype), self._action)))
            return senses

        return jax.eval_shape(spec, jax.random.key(0))

    def reset(self, key, params=None):
        env_params, _ = self._split(params)
        obs, env_state = self._env.reset(key, env_params)
        return obs, ReflexState(env_state=env_state, obs=obs, reflexes=tuple(r.init() for r in self.reflexes))

    def step(self, key, state: ReflexState, action, params=None):
        env_params, reflex_params = self._split(params)
        if not self.reflexes:
            out = self._env.step(key, state.env_state, action, env_params)
            decision = core.Decision(
                action=action,
                da_action=action,
                reinforcement=jnp.float32(0.0),
                winner=jnp.int32(0),
                overrode=jnp.bool_(False),
                proposals=(),
                probes=(),
            )
            reflex_states = ()
        else:
            noise = [jax.random.uniform(jax.random.fold_in(key, _STREAM + r.rank), (r.n_noise,)) for r in self.reflexes]
            decision, reflex_states = core.decide(
                self.reflexes,
                reflex_params,
                state.reflexes,
                self._senses(state.env_state, state.obs, env_params),
                action,
                noise,
                self._probe(state.env_state, env_params),
            )
            applied = self._env.applied_action(decision) if hasattr(self._env, "applied_action") else decision.action
            out = self._env.step(key, state.env_state, applied, env_params)
        obs, env_state, reward, *flags, info = out
        done = jnp.asarray(flags[0], bool)
        for flag in flags[1:]:  # gymnax >= 1.1: (terminated, truncated)
            done = done | jnp.asarray(flag, bool)
        # An episode's end resets the reflexes too (a held sustain does not carry over).
        fresh = tuple(r.init() for r in self.reflexes)
        reflex_states = jax.tree.map(lambda a, b: jnp.where(done, a, b), fresh, reflex_states)
        won = decision.winner > 0
        if self.reward == "add":
            reward = reward + jnp.where(won, decision.reinforcement, 0.0)
        elif self.reward == "replace":
            reward = jnp.where(won, decision.reinforcement, reward)
        info = {
            **info,
            "ri_reinforcement": decision.reinforcement,
            "winner": decision.winner,
            "overrode": decision.overrode,
            "action": decision.action,
        }
        return (obs, ReflexState(env_state=env_state, obs=obs, reflexes=reflex_states), reward, *flags, info)


def _is_brax_env(env) -> bool:
    """A brax ``Env`` (or a wrapper of one), told apart without importing brax."""
    return any(cls.__module__.split(".")[0] == "brax" for cls in type(env).__mro__) or (
        hasattr(env, "observation_size") and hasattr(env, "action_size") and not hasattr(env, "default_params")
    )
