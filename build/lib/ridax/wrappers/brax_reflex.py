"""A reflex layer in front of a brax policy: the brax twin of :class:`ridax.ReflexWrapper`.

    env = ridax.BraxReflexWrapper(WalkerEnv(), (WhiskerReflex(dt=0.02),), reward="add")
    state = env.reset(jax.random.PRNGKey(0))
    state = env.step(state, policy_action)         # brax's Env: reset(rng), step(state, action)
    make_policy, params, metrics = brax.training.agents.ppo.train.train(env, ...)

The policy's action is the DA's tentative action phi_DA; the RIs (:class:`ridax.core.Reflex`
components, the ones ``ridax.ReflexWrapper`` takes) cascade over it in rank order, and
precedence masking (:func:`ridax.core.decide`) picks the one action the wrapped env receives.

Reflexes see ``{"obs": state.obs}``, merged with the wrapped env's ``senses(state)`` where it
has one (:class:`ridax.worlds.walker.WalkerEnv` gives its whiskers, light, rangefinders and
course position). Their states ride in ``state.info["ri_states"]`` and start afresh with each
episode, so a held sustain does not carry into the next one: on ``reset``, on a step whose env
ends the episode (``state.done``), and on the first step of each episode under brax's
``EpisodeWrapper`` (its step count ``info["steps"]`` is 0 there: ``AutoResetWrapper`` zeroes it
as it resets, which is how an episode cut short at ``episode_length`` shows inside it).

``state.info`` and ``state.metrics`` gain, from ``reset`` on, ``winner`` (0 the policy, k RI_k), ``overrode``
(the applied action differs from the policy's) and ``ri_reinforcement`` (the winning RI's
R_k, 0 when the policy acted): int32, bool and float32 [] in ``info``, float32 [] in
``metrics`` (brax's ``EpisodeWrapper`` sums metrics over an episode: with one RI the
``winner`` sum counts its steps). ``info["action"]`` is the action applied. The reward is
per ``reward``, as ``ridax.ReflexWrapper``'s (:data:`ridax.wrappers.REWARDS`).

Wrap the unbatched env: brax's trainers add ``VmapWrapper``, ``EpisodeWrapper`` and
``AutoResetWrapper`` outside it. A reflex that consumes noise (``n_noise > 0``) draws it
from a key carried in ``state.info["ri_rng"]``, split each step.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from ridax import _brax_compat as brax_compat  # noqa: F401  (before brax: jax's missing names, mjx's quiet import)

from brax.envs.base import Env, State, Wrapper  # noqa: E402
from brax.envs.wrappers.training import DomainRandomizationVmapWrapper, VmapWrapper  # noqa: E402

from ridax import core  # noqa: E402
from ridax.wrappers.reflex import REWARDS  # noqa: E402

_STREAM = 0x52490000  # + rank: each reflex's noise, folded into the step's key
#: What ``state.metrics`` gains (float32 [] each).
METRICS = ("winner", "overrode", "ri_reinforcement")


class BraxReflexWrapper(Wrapper):
    """RIs with a precedence in front of a brax policy, on a brax ``Env``.

    Args:
      env: a brax ``Env`` (``reset(rng)``, ``step(state, action)``) for one agent, with
        float actions [action_size]; ``senses(state)`` (a dict of arrays) where it has one.
      reflexes: :class:`ridax.core.Reflex` components; their ``rank`` fields give the
        precedence, higher wins.
      reward: one of :data:`ridax.wrappers.REWARDS`: "env" the env's reward, "add" plus the
        winning RI's reinforcement, "replace" the RI's reinforcement on the steps an RI won.

    With no reflexes it steps ``env`` with the policy's action unchanged. ValueError, naming
    the problem, for an env that is not a brax ``Env`` (a gymnax one: use
    ``ridax.ReflexWrapper``), a batched one, an unknown ``reward``, clashing ranks, or a
    reflex whose actions do not match the env's.
    """

    def __init__(self, env, reflexes=(), reward: str = "env"):
        check_env(env)
        if reward not in REWARDS:
            raise ValueError(f"reward: {reward!r}; expected one of {', '.join(REWARDS)}")
        super().__init__(env)
        self.reward = reward
        action = jax.ShapeDtypeStruct((env.action_size,), jnp.float32)
        reflexes = tuple(reflexes) if isinstance(reflexes, (tuple, list)) else reflexes
        spec = jax.eval_shape(lambda rng: self._senses(env.reset(rng)), jax.random.PRNGKey(0))
        self.reflexes = core.check_reflexes(reflexes, spec, action, where="reflexes")
        self.params = tuple(r.params() for r in self.reflexes)

    def reset(self, rng: jax.Array) -> State:
        state = self.env.reset(rng)
        zero = jnp.float32(0.0)
        info = {
            **state.info,
            "ri_states": tuple(r.init() for r in self.reflexes),
            "ri_rng": jax.random.fold_in(rng, _STREAM),
            "winner": jnp.int32(0),
            "overrode": jnp.bool_(False),
            "ri_reinforcement": zero,
            "action": jnp.zeros((self.env.action_size,), jnp.float32),
        }
        return state.replace(info=info, metrics={**state.metrics, **{name: zero for name in METRICS}})

    def step(self, state: State, action: jax.Array) -> State:
        action = jnp.asarray(action, jnp.float32)
        rng, key = jax.random.split(state.info["ri_rng"])
        fresh = tuple(r.init() for r in self.reflexes)
        reflex_states = state.info["ri_states"]
        if "steps" in state.info:  # under brax's EpisodeWrapper: 0 on an episode's first step
            reflex_states = _where(state.info["steps"] == 0, fresh, reflex_states)
        noise = [jax.random.uniform(jax.random.fold_in(key, _STREAM + r.rank), (r.n_noise,)) for r in self.reflexes]
        decision, reflex_states = core.decide(
            self.reflexes, self.params, reflex_states, self._senses(state), action, noise
        )
        state = self.env.step(state, decision.action)
        # An episode's end starts the reflexes afresh (a held sustain does not carry over).
        reflex_states = _where(state.done > 0, fresh, reflex_states)
        info = {
            **state.info,
            "ri_states": reflex_states,
            "ri_rng": rng,
            "winner": decision.winner.astype(jnp.int32),
            "overrode": decision.overrode,
            "ri_reinforcement": decision.reinforcement.astype(jnp.float32),
            "action": decision.action.astype(jnp.float32),
        }
        metrics = {name: info[name].astype(jnp.float32) for name in METRICS}
        return state.replace(
            reward=shaped_reward(self.reward, state.reward, decision),
            info=info,
            metrics={**state.metrics, **metrics},
        )

    def _senses(self, state: State) -> dict:
        senses = {"obs": state.obs}
        if hasattr(self.env, "senses"):
            senses.update(self.env.senses(state))
        return senses


def _where(condition, if_true, if_false):
    return jax.tree.map(lambda a, b: jnp.where(condition, a, b), if_true, if_false)


def shaped_reward(mode: str, reward, decision: core.Decision):
    """The reward per ``mode`` (:data:`ridax.wrappers.REWARDS`): the env's ``reward``, plus
    the winning RI's reinforcement ("add"), or that reinforcement on the steps an RI won
    ("replace")."""
    won = decision.winner > 0
    if mode == "add":
        return reward + jnp.where(won, decision.reinforcement, 0.0)
    if mode == "replace":
        return jnp.where(won, decision.reinforcement, reward)
    return reward


def check_env(env) -> None:
    """ValueError unless ``env`` is an unbatched brax ``Env``."""
    if not isinstance(env, Env):
        raise ValueError(
            f"env: {type(env).__name__} is not a brax Env (reset(rng), step(state, action)); "
            "for a gymnax environment (reset(key, params), step(key, state, action, params)) use ridax.ReflexWrapper"
        )
    inner = env
    while isinstance(inner, Wrapper):
        if isinstance(inner, (VmapWrapper, DomainRandomizationVmapWrapper)):
            raise ValueError(
                f"env: {type(env).__name__} is batched (it contains a {type(inner).__name__}); wrap the "
                "unbatched env: brax's trainers and brax.envs.wrappers.training.wrap add the batching outside"
            )
        inner = inner.env
