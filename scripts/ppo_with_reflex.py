"""PPO with and without a reflex (RI) in front of it: CartPole-v1 (a balance RI) or the grid arena
(the thesis's collision RI).

    python scripts/ppo_with_reflex.py [--env cartpole] [--seeds 64] [--timesteps 200000]
                                      [--out scripts/results] [--threshold 0.15]
    python scripts/ppo_with_reflex.py --env arena [--seeds 32] [--timesteps 131072] [--reward replace]

A PureJaxRL-shaped PPO (flax.linen actor-critic MLP, optax Adam, GAE, clipped surrogate):
``make_train(config)`` returns an un-jitted, pure ``train(rng)``; the caller runs every seed
in one program with ``jax.jit(jax.vmap(train))(rngs)``. The script trains two variants over
the same seeds, "ppo+RI" (the reflex in front) and "ppo" (no reflex: the same
:class:`ridax.ReflexWrapper` with an empty reflex tuple, which is exactly the bare env). What is
specific to an environment (which env and reflex, what counts as a failure, extra counters,
the evaluation's measures, the texts) is an :class:`EnvSpec` in :data:`ENVS`, picked by the
config's ``ENV_NAME``; the PPO and the statistics are shared.

CartPole (``--env cartpole``, the default): the reflex ("balance", made with
:func:`ridax.reflexes.from_function`): when the pole angle ``|theta|`` (``obs[2]``) exceeds
``threshold`` (a traced numeric parameter of the reflex, 0.15 rad by default; CartPole fails at
0.2095 rad) it pushes the cart toward the side the pole leans (action 1 if theta > 0, else 0)
and sends reinforcement -1. The -1 is sent on every step the reflex is active (it wins the
arbitration), whether or not the DA's own action agreed with it, i.e. it is a penalty on the
state ``|theta| > threshold``. ``ReflexWrapper(env, (ri,), reward="add")``: the PPO's reward is
the env reward plus the winning RI's reinforcement, so a step the reflex takes over pays
1 - 1 = 0 instead of 1. A failure is a fall (``terminated``: the pole past 12 degrees or the cart
past 2.4, both counted; ``cart_out_per_bin`` says how many were the cart).

Arena (``--env arena``, ``ENV_NAME`` "Arena-thesis"): ``ridax.make("Arena-thesis")`` (task 1's
map, 15 sonar units, Discrete(5), a random free start each episode, 100-step episodes, reward -1
for a collision), behind gymnax's ``LogWrapper(FlattenObservationWrapper(ReflexWrapper(arena,
(CollisionReflex(),), reward="replace")))``. The RI fires when the policy's move would touch a
wall (its whiskers test phi_DA), replaces it with a quarter turn away and sends -1. A failure is
a collision, ``info["collided"]``, counted as the vehicle in ``ridax.run`` counts it (the
policy's touch that the RI replaced is one). ``reward="replace"`` is the thesis's eq. 3-13 (and
``ridax.core.reinforce``): the DA's reinforcement is the winning RI's R_k, else the world's
reward. "add" would count the contact twice: on an RI-won step the env's reward is already -1
for the touch the RI replaced, so the PPO would get -2 for a move the bare arena pays -1 for.
With "replace" (and the RI's -1 equal to the arena's collision reward) the reward of a
(state, proposed move) is the same with and without the RI (-1 iff the move would be blocked:
the whiskers and the blocked test agree on every cell, heading and move of the map), so the two
variants differ only in what happens after a contact (the RI's quarter turn away and move
against the arena's turn in place). ``--reward add`` runs the double-counting alternative.

Both: the PPO stores the action it *sampled* (phi_DA, the DA's tentative action) and that
action's log-prob, not the arbitrated action the environment applied (``info["action"]``).
The learner is thus told "what you proposed here earned R", and the PPO ratio stays a ratio of
its own policy's probabilities; the cost is that on override steps the next state was produced
by the reflex's action, not the stored one. gymnax 1.1's ``step`` gives ``(obs, state, reward,
terminated, truncated, info)`` and auto-resets; the value target bootstraps from
``V(info["final_observation"])`` on a time-limit truncation and from 0 on a termination.

Measured per seed: failures per bin of ``bin_steps`` env steps (summed over the seed's parallel
envs), the reflex's overrides (the applied action differs from the sampled one) and wins per
bin, and, after training, the greedy policy (argmax of the logits) on the *bare* env, no reflex,
over ``eval_envs`` starts of ``eval_steps`` steps each (auto-reset): the first episode's return
and the failures. The evaluation tells whether the learner itself learned, not just the reflex
covering for it. The arena also evaluates two references on the same protocol: a uniform-random
policy and each seed's untrained network, greedy.

Outputs (``--out``, default ``scripts/results``; ``ppo_with_reflex.*`` for CartPole,
``ppo_arena.*`` for the arena): ``.json`` (config, machine, compile and run seconds per variant,
the :func:`ridax.compare.compare_variants` report on failures per bin, early/late failures,
final evaluation with 95 % CIs and the probability of improvement), ``.png`` (learning curves)
and ``.md`` (the printed summary). Bad arguments: one error line, exit status 2.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from pathlib import Path
from typing import Callable, NamedTuple

import flax.linen as nn
import gymnax
import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax.linen.initializers import constant
from flax.training.train_state import TrainState
from gymnax.wrappers.purerl import FlattenObservationWrapper, LogWrapper

import ridax
from ridax.experiments import stats
from ridax.core import Proposal
from ridax.worlds.grid.reflexes import CollisionReflex, from_function

#: PureJaxRL's CartPole settings (``purejaxrl/ppo.py``) plus this script's own.
DEFAULTS = {
    "ENV_NAME": "CartPole-v1",
    "LR": 2.5e-4,
    "NUM_ENVS": 4,
    "NUM_STEPS": 128,
    "TOTAL_TIMESTEPS": 200_000,  # env steps per seed (over its NUM_ENVS envs): ~4 min for both on 2 CPU cores
    "UPDATE_EPOCHS": 4,
    "NUM_MINIBATCHES": 4,
    "GAMMA": 0.99,
    "GAE_LAMBDA": 0.95,
    "CLIP_EPS": 0.2,
    "ENT_COEF": 0.01,
    "VF_COEF": 0.5,
    "MAX_GRAD_NORM": 0.5,
    "HIDDEN": 64,
    "ACTIVATION": "tanh",
    "ANNEAL_LR": True,
    # the reflex
    "REFLEX": True,
    "THRESHOLD": 0.15,  # rad
    "REINFORCEMENT": -1.0,
    # measurement
    "BIN_STEPS": 1024,  # env steps per bin (a multiple of NUM_ENVS)
    "EVAL_ENVS": 8,
    "EVAL_STEPS": 500,
}

#: The arena's: the same PPO settings (PureJaxRL's CartPole ones, not tuned here), the arena's
#: reflex and measurement. TOTAL_TIMESTEPS: both variants of 32 seeds in ~5 min on 2 CPU cores.
ARENA_DEFAULTS = {
    **{k: v for k, v in DEFAULTS.items() if k != "THRESHOLD"},
    "ENV_NAME": "Arena-thesis",
    "TOTAL_TIMESTEPS": 131_072,  # 256 updates of 4 x 128
    "REWARD": "replace",  # the thesis's eq. 3-13; see the module docstring
    "EVAL_STEPS": 200,  # 2 episodes of 100 steps per start
}


# ---------------------------------------------------------------------------- the reflex
def balance_reflex(threshold: float = 0.15, reinforcement: float = -1.0, rank: int = 1):
    """The balancing RI: past ``|theta| > threshold`` push the cart under the pole, send R."""

    def fn(params, senses, below, u):
        theta = senses["obs"][2]
        return Proposal(
            active=jnp.abs(theta) > params["threshold"],
            action=jnp.where(theta > 0, 1, 0).astype(jnp.int32),
            reinforcement=jnp.asarray(params["reinforcement"], jnp.float32),
        )

    return from_function("balance", rank=rank, fn=fn, threshold=threshold, reinforcement=reinforcement)


# ---------------------------------------------------------------------------- the PPO
def orthogonal(scale: float = 1.0):
    """flax's orthogonal initializer without LAPACK: the Q of a Gaussian matrix's QR (R's
    diagonal positive, so Haar-distributed, as ``jax.nn.initializers.orthogonal``), by
    classical Gram-Schmidt with one re-orthogonalisation, in plain jnp.

    Why not flax's: under ``jit(vmap(train))`` its batched ``geqrf`` custom calls run side by
    side on XLA's CPU thread pool and, on a 2-core machine (jax 0.10), each waits for pool
    work that the other's thread would run: the program hangs forever at 0 % CPU, depending on
    scheduling (seen with 64 seeds; ``jit(vmap(4 x orthogonal(64x64)))`` over 64 keys hangs too).
    """

    def init(key, shape, dtype=jnp.float32):
        rows, cols = math.prod(shape[:-1]), shape[-1]
        m, k = max(rows, cols), min(rows, cols)
        a = jax.random.normal(key, (m, k), jnp.float32)

        def column(j, q):
            v, before = a[:, j], jnp.arange(k) < j
            for _ in range(2):
                v = v - q @ jnp.where(before, q.T @ v, 0.0)
            return q.at[:, j].set(v / jnp.linalg.norm(v))

        q = jax.lax.fori_loop(0, k, column, jnp.zeros((m, k), jnp.float32))
        q = q if rows >= cols else q.T
        return (scale * q).reshape(shape).astype(dtype)

    return init


class ActorCritic(nn.Module):
    action_dim: int
    hidden: int = 64
    activation: str = "tanh"

    @nn.compact
    def __call__(self, x):
        act = nn.relu if self.activation == "relu" else nn.tanh
        a = act(nn.Dense(self.hidden, kernel_init=orthogonal(np.sqrt(2)), bias_init=constant(0.0))(x))
        a = act(nn.Dense(self.hidden, kernel_init=orthogonal(np.sqrt(2)), bias_init=constant(0.0))(a))
        logits = nn.Dense(self.action_dim, kernel_init=orthogonal(0.01), bias_init=constant(0.0))(a)
        c = act(nn.Dense(self.hidden, kernel_init=orthogonal(np.sqrt(2)), bias_init=constant(0.0))(x))
        c = act(nn.Dense(self.hidden, kernel_init=orthogonal(np.sqrt(2)), bias_init=constant(0.0))(c))
        value = nn.Dense(1, kernel_init=orthogonal(1.0), bias_init=constant(0.0))(c)
        return logits, jnp.squeeze(value, axis=-1)


# ---------------------------------------------------------------------------- the environments
class EnvSpec(NamedTuple):
    """What the shared PPO and statistics need to know about one environment.

    ``make_env(c) -> (training env, bare env, bare env params)``; ``failed(terminated, truncated,
    info) -> bool`` a failure on this step (training and evaluation); ``extra(terminated,
    truncated, info, base_params) -> {name: per-env count}`` counted per bin beside failures,
    overrides, RI wins and episodes; ``tune(env_params, value)`` puts ``train``'s second argument
    into the reflex's params (None: ``train`` takes none); ``check(c)`` raises ValueError.
    """

    cli: str  # --env
    defaults: dict  # every config key this env takes, with its default
    failure: str  # the failure's name: "<failure>_per_bin", "eval_<failure>"
    make_env: Callable
    failed: Callable
    extra: Callable
    tune: Callable | None
    check: Callable
    out: str  # output file stem
    title: str  # the markdown heading
    solved: tuple  # (JSON key, summary text, fn(eval_return, eval_failures, c) -> bool per seed)
    plot_eval: str  # "return" or "failures": the evaluation panel's measure
    reference: bool  # also evaluate a uniform-random policy and the untrained network, greedy


def _cartpole_env(c: dict):
    base, base_params = gymnax.make(c["ENV_NAME"])
    reflexes = (balance_reflex(c["THRESHOLD"], c["REINFORCEMENT"]),) if c["REFLEX"] else ()
    return ridax.ReflexWrapper(base, reflexes, reward="add"), base, base_params


def _cartpole_extra(terminated, truncated, info, base_params) -> dict:
    return {"cart_out": terminated & (jnp.abs(info["final_observation"][:, 0]) > base_params.x_threshold)}


def _cartpole_tune(env_params, threshold):
    ri = env_params.reflexes[0]
    return env_params.replace(reflexes=({**ri, "threshold": jnp.asarray(threshold, jnp.float32)},))


def _cartpole_check(c: dict) -> None:
    if not (isinstance(c["THRESHOLD"], (int, float)) and math.isfinite(c["THRESHOLD"]) and c["THRESHOLD"] >= 0):
        raise ValueError(f"threshold: expected a finite number >= 0 (rad), got {c['THRESHOLD']!r}")


def _arena_env(c: dict):
    """gymnax's LogWrapper and FlattenObservationWrapper around the (reflex-wrapped) arena."""
    base, base_params = ridax.make(c["ENV_NAME"])  # random free starts, 100-step episodes
    reflexes = (CollisionReflex(reinforcement=c["REINFORCEMENT"]),) if c["REFLEX"] else ()
    env = LogWrapper(FlattenObservationWrapper(ridax.ReflexWrapper(base, reflexes, reward=c["REWARD"])))
    return env, base, base_params


def _arena_extra(terminated, truncated, info, base_params) -> dict:
    # LogWrapper's return of each episode that ended on this step (float): a recount of the rewards
    return {"logged_return": jnp.where(info["returned_episode"], info["returned_episode_returns"], 0.0)}


def _arena_check(c: dict) -> None:
    if c["REWARD"] not in ridax.wrappers.REWARDS:
        raise ValueError(f"reward: {c['REWARD']!r}; expected one of {', '.join(ridax.wrappers.REWARDS)}")
    r = c["REINFORCEMENT"]
    if isinstance(r, bool) or not isinstance(r, (int, float)) or not math.isfinite(r):
        raise ValueError(f"config REINFORCEMENT: expected a finite number, got {r!r}")


ENVS = {
    "CartPole-v1": EnvSpec(
        cli="cartpole",
        defaults=DEFAULTS,
        failure="falls",
        make_env=_cartpole_env,
        failed=lambda terminated, truncated, info: terminated,
        extra=_cartpole_extra,
        tune=_cartpole_tune,
        check=_cartpole_check,
        out="ppo_with_reflex",
        title="PPO on CartPole-v1 with and without the balance reflex",
        solved=("solved_fraction", "solved (500)", lambda ret, fails, c: ret >= c["EVAL_STEPS"]),
        plot_eval="return",
        reference=False,
    ),
    "Arena-thesis": EnvSpec(
        cli="arena",
        defaults=ARENA_DEFAULTS,
        failure="collisions",
        make_env=_arena_env,
        failed=lambda terminated, truncated, info: info["collided"],
        extra=_arena_extra,
        tune=None,
        check=_arena_check,
        out="ppo_arena",
        title="PPO on the grid arena (task 1, random starts) with and without the collision RI",
        solved=("collision_free_fraction", "collision-free", lambda ret, fails, c: fails == 0),
        plot_eval="failures",
        reference=True,
    ),
}
BY_CLI = {spec.cli: name for name, spec in ENVS.items()}


def spec_of(config: dict | None) -> EnvSpec:
    """The :class:`EnvSpec` of ``config["ENV_NAME"]`` (default CartPole-v1); ValueError if unknown."""
    name = (config or {}).get("ENV_NAME", DEFAULTS["ENV_NAME"])
    if name not in ENVS:
        raise ValueError(f"config ENV_NAME: {name!r}; expected one of {sorted(ENVS)}")
    return ENVS[name]


class Transition(NamedTuple):
    done: jnp.ndarray  # terminated | truncated: the GAE recursion stops here
    bootstrap: jnp.ndarray  # V(final obs) on a truncation that is not a fall, else 0
    action: jnp.ndarray  # the DA's sampled action phi_DA (not the applied one)
    value: jnp.ndarray
    reward: jnp.ndarray  # the wrapped env's reward (CartPole "add", the arena "replace")
    log_prob: jnp.ndarray  # log pi(phi_DA | obs)
    obs: jnp.ndarray


def config_of(config: dict | None = None) -> dict:
    """The env's defaults (``ENV_NAME``'s :class:`EnvSpec`; CartPole's are :data:`DEFAULTS`)
    updated with ``config``; ValueError for unknown keys or unusable sizes."""
    config = dict(config or {})
    spec = spec_of(config)
    unknown = sorted(set(config) - set(spec.defaults))
    if unknown:
        raise ValueError(f"config: unknown keys {unknown}")
    c = {**spec.defaults, **config}
    for key in (
        "NUM_ENVS",
        "NUM_STEPS",
        "UPDATE_EPOCHS",
        "NUM_MINIBATCHES",
        "HIDDEN",
        "BIN_STEPS",
        "EVAL_ENVS",
        "EVAL_STEPS",
    ):
        if isinstance(c[key], bool) or not isinstance(c[key], (int, np.integer)) or c[key] < 1:
            raise ValueError(f"config {key}: expected an integer >= 1, got {c[key]!r}")
    batch = c["NUM_ENVS"] * c["NUM_STEPS"]
    if batch % c["NUM_MINIBATCHES"]:
        raise ValueError(
            f"config: NUM_ENVS * NUM_STEPS = {batch} is not divisible by NUM_MINIBATCHES = {c['NUM_MINIBATCHES']}"
        )
    if int(c["TOTAL_TIMESTEPS"]) < batch:
        raise ValueError(
            f"timesteps: {int(c['TOTAL_TIMESTEPS'])} is fewer than one PPO update "
            f"(NUM_ENVS * NUM_STEPS = {batch} env steps)"
        )
    if c["BIN_STEPS"] % c["NUM_ENVS"]:
        raise ValueError(f"config BIN_STEPS: {c['BIN_STEPS']} is not a multiple of NUM_ENVS = {c['NUM_ENVS']}")
    if n_bins(c) < 1:
        raise ValueError(
            f"timesteps: {int(c['TOTAL_TIMESTEPS'])} gives {num_updates(c)} update(s) of {batch} "
            f"env steps, less than one bin of {c['BIN_STEPS']} env steps"
        )
    spec.check(c)
    return c


def num_updates(c: dict) -> int:
    return int(c["TOTAL_TIMESTEPS"]) // (c["NUM_ENVS"] * c["NUM_STEPS"])


def n_bins(c: dict) -> int:
    """Full bins of BIN_STEPS env steps in the run (a partial last bin is dropped)."""
    return num_updates(c) * c["NUM_STEPS"] * c["NUM_ENVS"] // c["BIN_STEPS"]


def make_env(c: dict):
    """(wrapped env, bare env, bare env params): the reflex in front iff c["REFLEX"]."""
    return spec_of(c).make_env(c)


def make_train(config: dict | None = None):
    """A pure, un-jitted ``train(rng, threshold=None) -> dict`` for one seed.

    ``threshold`` (float32 [], optional; CartPole only) overrides the reflex's threshold as a
    traced value, so ``jax.vmap(train)(rngs, thresholds)`` sweeps it; with REFLEX False it is
    ignored. Returns (per seed, ``F`` the env's failure, "falls" for CartPole, "collisions" for
    the arena): ``F_per_bin``, ``overrides_per_bin``, ``ri_wins_per_bin``, ``episodes_per_bin``
    (int32 [bins]) and the env's extra counters (CartPole ``cart_out_per_bin``, int32; the arena
    ``logged_return_per_bin``, float32: the sum of LogWrapper's returns of the episodes that
    ended in the bin), ``loss`` (float32 [updates, 4]: total, value, actor, entropy, each the
    mean over epochs and minibatches), ``eval_return`` (float32 [], mean first-episode return of
    the greedy policy on the bare env over EVAL_ENVS starts), ``eval_F`` (int32 [], failures in
    EVAL_ENVS x EVAL_STEPS bare-env steps) and ``params`` (the trained network's).
    """
    c = config_of(config)
    spec = spec_of(c)
    env, base, base_params = make_env(c)
    n_envs, n_steps = c["NUM_ENVS"], c["NUM_STEPS"]
    updates, bins = num_updates(c), n_bins(c)
    batch = n_envs * n_steps
    minibatch = batch // c["NUM_MINIBATCHES"]
    per_bin = c["BIN_STEPS"] // n_envs  # rollout steps (of NUM_ENVS env steps each) per bin
    network = ActorCritic(base.action_space(base_params).n, hidden=c["HIDDEN"], activation=c["ACTIVATION"])
    obs_shape = base.observation_space(base_params).shape

    def schedule(count):
        frac = 1.0 - (count // (c["NUM_MINIBATCHES"] * c["UPDATE_EPOCHS"])) / updates
        return c["LR"] * frac

    tx = optax.chain(
        optax.clip_by_global_norm(c["MAX_GRAD_NORM"]), optax.adam(schedule if c["ANNEAL_LR"] else c["LR"], eps=1e-5)
    )
    env_step = jax.vmap(env.step, in_axes=(0, 0, 0, None))
    env_reset = jax.vmap(env.reset, in_axes=(0, None))

    def to_bins(per_step):  # [updates, steps] counts over envs -> [bins]
        flat = per_step.reshape(-1)[: bins * per_bin]
        summed = flat.reshape(bins, per_bin).sum(axis=1)
        return summed.astype(jnp.float32 if jnp.issubdtype(per_step.dtype, jnp.floating) else jnp.int32)

    def evaluate(params, rng):
        returns, failures = greedy_eval(network, params, base, base_params, spec, c, rng)
        return returns.mean(), failures.sum().astype(jnp.int32)

    def train(rng, threshold=None):
        env_params = env.default_params
        if threshold is not None and c["REFLEX"]:
            if spec.tune is None:
                raise ValueError(f"threshold: {c['ENV_NAME']}'s reflex has no threshold to set")
            env_params = spec.tune(env_params, threshold)
        rng, k_init, k_reset, k_eval = jax.random.split(rng, 4)
        state = TrainState.create(apply_fn=network.apply, params=network.init(k_init, jnp.zeros(obs_shape)), tx=tx)
        obs, env_state = env_reset(jax.random.split(k_reset, n_envs), env_params)

        def update(runner, _):
            def rollout_step(runner, _):
                state, env_state, last_obs, rng = runner
                rng, k_act, k_step = jax.random.split(rng, 3)
                logits, value = network.apply(state.params, last_obs)
                action = jax.random.categorical(k_act, logits).astype(jnp.int32)  # phi_DA
                log_prob = jnp.take_along_axis(jax.nn.log_softmax(logits), action[:, None], axis=1)[:, 0]
                obs, env_state, reward, terminated, truncated, info = env_step(
                    jax.random.split(k_step, n_envs), env_state, action, env_params
                )
                _, final_value = network.apply(state.params, info["final_observation"])
                boot = jnp.where(truncated & ~terminated, final_value, 0.0)
                t = Transition(
                    done=(terminated | truncated).astype(jnp.float32),
                    bootstrap=boot,
                    action=action,
                    value=value,
                    reward=reward.astype(jnp.float32),
                    log_prob=log_prob,
                    obs=last_obs,
                )
                per_env = {
                    spec.failure: spec.failed(terminated, truncated, info),
                    **spec.extra(terminated, truncated, info, base_params),
                    "overrides": info["overrode"],
                    "ri_wins": info["winner"] > 0,
                    "episodes": terminated | truncated,
                }
                counts = {
                    k: v.sum() if jnp.issubdtype(v.dtype, jnp.floating) else v.sum().astype(jnp.int32)
                    for k, v in per_env.items()
                }
                return (state, env_state, obs, rng), (t, counts)

            runner, (traj, counts) = jax.lax.scan(rollout_step, runner, None, n_steps)
            state, env_state, last_obs, rng = runner
            _, last_value = network.apply(state.params, last_obs)

            def gae_step(carry, t):
                gae, next_value = carry
                delta = t.reward + c["GAMMA"] * (next_value * (1.0 - t.done) + t.bootstrap) - t.value
                gae = delta + c["GAMMA"] * c["GAE_LAMBDA"] * (1.0 - t.done) * gae
                return (gae, t.value), gae

            _, advantages = jax.lax.scan(gae_step, (jnp.zeros_like(last_value), last_value), traj, reverse=True)
            targets = advantages + traj.value

            def epoch(carry, _):
                state, rng = carry
                rng, k_perm = jax.random.split(rng)
                perm = jax.random.permutation(k_perm, batch)
                data = jax.tree.map(lambda x: x.reshape((batch,) + x.shape[2:])[perm], (traj, advantages, targets))
                data = jax.tree.map(lambda x: x.reshape((c["NUM_MINIBATCHES"], minibatch) + x.shape[1:]), data)

                def minibatch_step(state, mb):
                    t, adv, tgt = mb

                    def loss_fn(params):
                        logits, value = network.apply(params, t.obs)
                        logp_all = jax.nn.log_softmax(logits)
                        log_prob = jnp.take_along_axis(logp_all, t.action[:, None], axis=1)[:, 0]
                        v_clipped = t.value + jnp.clip(value - t.value, -c["CLIP_EPS"], c["CLIP_EPS"])
                        v_loss = 0.5 * jnp.maximum((value - tgt) ** 2, (v_clipped - tgt) ** 2).mean()
                        ratio = jnp.exp(log_prob - t.log_prob)
                        a = (adv - adv.mean()) / (adv.std() + 1e-8)
                        clipped = jnp.clip(ratio, 1 - c["CLIP_EPS"], 1 + c["CLIP_EPS"])
                        actor = -jnp.minimum(ratio * a, clipped * a).mean()
                        entropy = -(jnp.exp(logp_all) * logp_all).sum(-1).mean()
                        total = actor + c["VF_COEF"] * v_loss - c["ENT_COEF"] * entropy
                        return total, jnp.stack([total, v_loss, actor, entropy])

                    grads, losses = jax.grad(loss_fn, has_aux=True)(state.params)
                    return state.apply_gradients(grads=grads), losses

                state, losses = jax.lax.scan(minibatch_step, state, data)
                return (state, rng), losses

            (state, rng), losses = jax.lax.scan(epoch, (state, rng), None, c["UPDATE_EPOCHS"])
            return (state, env_state, last_obs, rng), (counts, losses.mean(axis=(0, 1)))

        runner, (counts, losses) = jax.lax.scan(update, (state, env_state, obs, rng), None, updates)
        out = {f"{name}_per_bin": to_bins(per_step) for name, per_step in counts.items()}  # per_step: [updates, steps]
        eval_return, eval_failures = evaluate(runner[0].params, k_eval)
        return {
            **out,
            "loss": losses,
            "eval_return": eval_return,
            f"eval_{spec.failure}": eval_failures,
            "params": runner[0].params,
        }

    return train


def greedy_eval(network, params, base, base_params, spec: EnvSpec, c: dict, rng, policy=None):
    """The policy on the bare env over EVAL_ENVS starts (keys split from ``rng``) of EVAL_STEPS
    steps each (auto-reset): (float32 [EVAL_ENVS] the first episode's return, int32 [EVAL_ENVS]
    the failures). ``policy(key, obs) -> action`` replaces the greedy network's argmax."""

    def act(key, obs):
        if policy is not None:
            return policy(key, obs)
        logits, _ = network.apply(params, obs)
        return jnp.argmax(logits).astype(jnp.int32)

    def one(key):
        k_reset, k_steps = jax.random.split(key)
        obs, state = base.reset(k_reset, base_params)

        def body(carry, k):
            obs, state, alive, ret = carry
            k_act, k_env = jax.random.split(k) if policy is not None else (k, k)
            obs, state, reward, terminated, truncated, info = base.step(k_env, state, act(k_act, obs), base_params)
            ret = ret + jnp.where(alive, reward, 0.0)
            alive = alive & ~(terminated | truncated)
            return (obs, state, alive, ret), spec.failed(terminated, truncated, info)

        (_, _, _, ret), failures = jax.lax.scan(
            body, (obs, state, jnp.bool_(True), jnp.float32(0.0)), jax.random.split(k_steps, c["EVAL_STEPS"])
        )
        return ret, failures.sum().astype(jnp.int32)

    return jax.vmap(one)(jax.random.split(rng, c["EVAL_ENVS"]))


# ---------------------------------------------------------------------------- the experiment
def run_variant(label: str, config: dict, rngs, log=print) -> tuple[dict, dict]:
    """Compile and run ``jax.jit(jax.vmap(make_train(config)))(rngs)``, timing each phase."""
    fn = jax.jit(jax.vmap(make_train(config)))
    log(f"[{label}] compiling ({len(rngs)} seeds in one vmap) ...", flush=True)
    t0 = time.perf_counter()
    compiled = fn.lower(rngs).compile()
    compile_s = time.perf_counter() - t0
    log(f"[{label}] compiled in {compile_s:.1f} s; running ...", flush=True)
    t0 = time.perf_counter()
    out = jax.block_until_ready(compiled(rngs))
    run_s = time.perf_counter() - t0
    log(f"[{label}] ran in {run_s:.1f} s", flush=True)
    out = {k: np.asarray(v) for k, v in out.items() if k != "params"}
    return out, {"compile_s": compile_s, "run_s": run_s}


def make_references(config: dict | None = None):
    """A pure, un-jitted ``references(rng) -> dict`` for one seed (run as ``jit(vmap(...))``):
    two reference policies on the seed's evaluation starts (the keys ``train``'s greedy
    evaluation uses), on the bare env: int32 [] failures of a uniform-random policy
    ("random") and of the seed's untrained network, greedy ("initial_greedy")."""
    c = config_of(config)
    spec = spec_of(c)
    _, base, base_params = make_env(c)
    n = base.action_space(base_params).n
    network = ActorCritic(n, hidden=c["HIDDEN"], activation=c["ACTIVATION"])
    obs_shape = base.observation_space(base_params).shape

    def references(rng):
        _, k_init, _, k_eval = jax.random.split(rng, 4)  # train's split
        initial = network.init(k_init, jnp.zeros(obs_shape))
        uniform = lambda k, obs: jax.random.randint(k, (), 0, n)  # noqa: E731
        _, random_failures = greedy_eval(None, None, base, base_params, spec, c, k_eval, policy=uniform)
        _, greedy_failures = greedy_eval(network, initial, base, base_params, spec, c, k_eval)
        return {"random": random_failures.sum(), "initial_greedy": greedy_failures.sum()}

    return references


def _ci(x, lower_is_better=True) -> dict:
    m, lo, hi = stats.mean_ci(np.asarray(x, np.float64))
    return {"mean": float(m), "ci95": [float(lo), float(hi)]}


def early_late(per_bin: np.ndarray) -> dict:
    """Per-seed mean per bin over the first and the last tenth of the bins (at least one)."""
    k = max(1, per_bin.shape[1] // 10)
    return {"bins": k, "early": _ci(per_bin[:, :k].mean(axis=1)), "late": _ci(per_bin[:, -k:].mean(axis=1))}


def machine_info() -> dict:
    devs = jax.devices()
    return {
        "backend": jax.default_backend(),
        "devices": [str(d) for d in devs],
        "device_kind": devs[0].device_kind,
        "cpu_count": os.cpu_count(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "jax": jax.__version__,
        "gymnax": getattr(gymnax, "__version__", "?"),
        "xla_flags": os.environ.get("XLA_FLAGS", ""),
    }


def _texts(c: dict) -> dict:
    """The plot's and the summary's words for the env of ``c``."""
    spec = spec_of(c)
    if spec.cli == "cartpole":
        return {
            "train_title": f"training falls (RI at |theta| > {c['THRESHOLD']} rad)",
            "eval_ylabel": "greedy return on the bare env (max 500)",
        }
    return {
        "train_title": f"training collisions (collision RI, reward {c['REWARD']!r})",
        "eval_ylabel": f"greedy collisions per {c['EVAL_ENVS']} x {c['EVAL_STEPS']} bare-arena steps",
    }


def plot(
    path: Path, c: dict, failures: dict, evals: dict, overrides: dict, seeds: int, references: dict | None = None
) -> None:
    """Learning curves (failures and overrides per bin) and the evaluation per seed."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.ticker import FuncFormatter

    from ridax.io.files import atomic_write

    spec, words, bin_steps = spec_of(c), _texts(c), c["BIN_STEPS"]
    fig = Figure(figsize=(15.0, 4.4), dpi=110)
    FigureCanvasAgg(fig)
    ax, cx, bx = fig.add_subplot(1, 3, 1), fig.add_subplot(1, 3, 2), fig.add_subplot(1, 3, 3)
    kilo = FuncFormatter(lambda x, _: f"{x / 1000:g}k")
    for axis, curves, ylabel, title in (
        (ax, failures, f"{spec.failure} per {bin_steps} env steps", words["train_title"]),
        (cx, overrides, f"reflex overrides per {bin_steps} env steps", "overrides of the sampled action"),
    ):
        for i, (label, a) in enumerate(curves.items()):
            m, lo, hi = stats.mean_ci(a.astype(np.float64), axis=0)
            xs = (np.arange(m.size) + 1) * bin_steps
            axis.plot(xs, m, color=f"C{i}", lw=1.6, label=f"{label} (n={a.shape[0]})")
            axis.fill_between(xs, lo, hi, color=f"C{i}", alpha=0.25, lw=0)
        axis.set_xlabel("env steps per seed")
        axis.xaxis.set_major_formatter(kilo)
        axis.set_ylabel(ylabel)
        axis.set_title(title + ", mean and 95% CI", fontsize="medium")
        axis.set_ylim(bottom=0)
        if spec.cli == "arena":  # hundreds early, about one late: linear below 1, log above
            axis.set_yscale("symlog", linthresh=1.0)
        axis.grid(True, alpha=0.3)
        axis.legend(frameon=False, fontsize="small")
    labels = list(evals)
    rng = np.random.default_rng(0)
    for i, label in enumerate(labels):
        v = evals[label]
        bx.scatter(i + rng.uniform(-0.15, 0.15, v.size), v, s=10, color=f"C{i}", alpha=0.6)
        m, lo, hi = stats.mean_ci(v.astype(np.float64))
        bx.errorbar([i + 0.3], [m], yerr=[[m - lo], [hi - m]], fmt="o", color="k", capsize=4)
    if references:
        names = {"random": ("uniform-random policy", "--"), "initial_greedy": ("untrained network, greedy", ":")}
        for name, v in references.items():
            m = float(np.mean(v))
            bx.axhline(m, color="0.4", ls=names[name][1], lw=1, label=f"{names[name][0]} (mean {m:.1f})")
        bx.legend(frameon=False, fontsize="small", loc="center right")
        bx.set_yscale("symlog", linthresh=1.0)
        top = max([float(np.max(v)) for v in evals.values()] + [float(np.mean(v)) for v in references.values()])
        bx.set_ylim(0, 2.0 * max(top, 1.0))
    bx.set_xticks(range(len(labels)), labels)
    bx.set_xlim(-0.5, len(labels) - 0.3)
    bx.set_ylabel(words["eval_ylabel"])
    bx.set_title(f"greedy policy on the bare env after training, {seeds} seeds", fontsize="medium")
    bx.grid(True, alpha=0.3, axis="y")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, lambda fh: fig.savefig(fh, format="png"))


def experiment(seeds: int, config: dict, seed: int = 0, reps: int = 2000, log=print) -> dict:
    base = config_of(config)
    spec = spec_of(base)
    failure = spec.failure
    rngs = jax.random.split(jax.random.key(seed), seeds)
    variants = {"ppo+RI": {**config, "REFLEX": True}, "ppo": {**config, "REFLEX": False}}
    outs, timing = {}, {}
    for label, cfg in variants.items():
        outs[label], timing[label] = run_variant(label, cfg, rngs, log)
    falls = {label: o[f"{failure}_per_bin"].astype(np.int64) for label, o in outs.items()}
    log("statistics ...", flush=True)
    report = ridax.compare_variants(falls, bin_steps=base["BIN_STEPS"], reps=reps, seed=seed, baseline="ppo")
    ev_ret = {label: o["eval_return"].astype(np.float64) for label, o in outs.items()}
    ev_falls = {label: o[f"eval_{failure}"].astype(np.float64) for label, o in outs.items()}
    solved_key, _, solved = spec.solved
    if spec.cli == "cartpole":
        protocol = (
            f"greedy policy on the bare {base['ENV_NAME']} (no reflex), {base['EVAL_ENVS']} starts per seed: "
            f"return of the first episode (max {base['EVAL_STEPS']}) and falls in {base['EVAL_STEPS']} "
            "steps per start (auto-reset), summed over the starts"
        )
    else:
        protocol = (
            f"greedy policy (argmax) on the bare {base['ENV_NAME']} (no reflex), {base['EVAL_ENVS']} random starts "
            f"per seed (the same for both variants), {base['EVAL_STEPS']} steps each (auto-reset every 100): "
            f"collisions summed over the {base['EVAL_ENVS'] * base['EVAL_STEPS']} steps, and the return of the "
            "first episode (-1 per collision)"
        )
    evaluation = {
        "protocol": protocol,
        "return": {label: _ci(v) for label, v in ev_ret.items()},
        failure: {label: _ci(v) for label, v in ev_falls.items()},
        "return_vs_ppo": stats.compare(ev_ret["ppo+RI"], ev_ret["ppo"], lower_is_better=False, reps=reps, seed=seed),
        f"{failure}_vs_ppo": stats.compare(
            ev_falls["ppo+RI"], ev_falls["ppo"], lower_is_better=True, reps=reps, seed=seed
        ),
        solved_key: {label: float(np.mean(solved(ev_ret[label], ev_falls[label], base))) for label in ev_ret},
    }
    for key in ("return_vs_ppo", f"{failure}_vs_ppo"):
        evaluation[key].pop("x", None), evaluation[key].pop("y", None)
    refs = None
    if spec.reference:
        refs = {k: np.asarray(v) for k, v in jax.jit(jax.vmap(make_references(config)))(rngs).items()}
        evaluation["references"] = {
            "protocol": "on the same starts and steps: a uniform-random policy, and each seed's untrained "
            "network, greedy",
            **{name: {failure: _ci(v)} for name, v in refs.items()},
        }
    training = {
        label: {
            f"{failure}_per_bin": early_late(o[f"{failure}_per_bin"]),
            **_training_extra(spec, o),
            "overrides_per_bin": early_late(o["overrides_per_bin"]),
            "ri_wins_per_bin": early_late(o["ri_wins_per_bin"]),
            f"total_{failure}": _ci(o[f"{failure}_per_bin"].sum(axis=1)),
            "final_loss": dict(zip(("total", "value", "actor", "entropy"), map(float, o["loss"][:, -1].mean(axis=0)))),
            "all_finite": bool(np.isfinite(o["loss"]).all() and np.isfinite(o["eval_return"]).all()),
        }
        for label, o in outs.items()
    }
    if spec.cli != "cartpole":  # the failures late in training, per seed (the last tenth of the bins)
        k = max(1, n_bins(base) // 10)
        late = {label: o[f"{failure}_per_bin"][:, -k:].mean(axis=1) for label, o in outs.items()}
        late_vs_ppo = {"bins": k, **stats.compare(late["ppo+RI"], late["ppo"], reps=reps, seed=seed)}
        late_vs_ppo.pop("x", None), late_vs_ppo.pop("y", None)
        extra = {"training_late_vs_ppo": late_vs_ppo}
    else:
        extra = {}
    return {
        "script": "scripts/ppo_with_reflex.py",
        "argv": sys.argv,
        "config": {
            **base,
            "REFLEX": "per variant",
            "SEEDS": seeds,
            "SEED": seed,
            "NUM_UPDATES": num_updates(base),
            "BINS": n_bins(base),
        },
        "machine": machine_info(),
        "timing_s": timing,
        "training": training,
        **extra,
        "evaluation": evaluation,
        "compare": report,
        "per_seed": {
            label: {
                f"{failure}_per_bin": o[f"{failure}_per_bin"].tolist(),
                "overrides_per_bin": o["overrides_per_bin"].tolist(),
                "eval_return": o["eval_return"].tolist(),
                f"eval_{failure}": o[f"eval_{failure}"].tolist(),
            }
            for label, o in outs.items()
        },
        "_arrays": {
            "falls": falls,
            "eval": ev_ret if spec.plot_eval == "return" else ev_falls,
            "overrides": {label: o["overrides_per_bin"] for label, o in outs.items()},
            "references": refs,
        },
    }


def _training_extra(spec: EnvSpec, o: dict) -> dict:
    if spec.cli == "cartpole":
        return {"cart_out_share_of_falls": float(o["cart_out_per_bin"].sum() / max(1, o["falls_per_bin"].sum()))}
    per_seed = o["logged_return_per_bin"].sum(axis=1) / np.maximum(1, o["episodes_per_bin"].sum(axis=1))
    return {"logged_return_per_episode": _ci(per_seed)}  # LogWrapper's view of the training episodes


def _fmt(d: dict, digits: int = 2) -> str:
    return f"{d['mean']:.{digits}f} [{d['ci95'][0]:.{digits}f}, {d['ci95'][1]:.{digits}f}]"


def summary(res: dict) -> str:
    from ridax.experiments.compare import format_table

    spec = spec_of(res["config"])
    failure = spec.failure
    lines = [format_table(res["compare"]), ""]
    bin_steps = res["config"]["BIN_STEPS"]
    for label, t in res["training"].items():
        f, o = t[f"{failure}_per_bin"], t["overrides_per_bin"]
        if spec.cli == "cartpole":
            extra = f"; cart-out share of falls {t['cart_out_share_of_falls']:.1%}"
        else:
            extra = f"; total {_fmt(t[f'total_{failure}'], 1)}; LogWrapper return per episode "
            extra += _fmt(t["logged_return_per_episode"], 2)
        lines.append(
            f"{label:7s} {failure} per {bin_steps} env steps: first {f['bins']} bins {_fmt(f['early'])}, "
            f"last {f['bins']} bins {_fmt(f['late'])}; overrides per bin early {_fmt(o['early'], 1)}, "
            f"late {_fmt(o['late'], 1)}{extra}"
        )
    if "training_late_vs_ppo" in res:
        late = res["training_late_vs_ppo"]
        p = late["probability_of_improvement"]
        lines.append(
            f"P(ppo+RI fewer {failure} than ppo in the last {late['bins']} training bins) = {p['point']:.3f} "
            f"[{p['lo']:.3f}, {p['hi']:.3f}], Mann-Whitney p = {late['mann_whitney']['p_value']:.3g}"
        )
    ev = res["evaluation"]
    solved_key, solved_text, _ = spec.solved
    digits = 1 if spec.cli == "cartpole" else 2
    for label in ev["return"]:
        lines.append(
            f"{label:7s} final greedy eval WITHOUT reflex: return {_fmt(ev['return'][label], digits)}, "
            f"{failure} {_fmt(ev[failure][label], 2)}, {solved_text} {ev[solved_key][label]:.0%}"
        )
    if "references" in ev:
        r = ev["references"]
        lines.append(
            f"same protocol, references: uniform-random policy {failure} {_fmt(r['random'][failure], 2)}; "
            f"untrained network, greedy {_fmt(r['initial_greedy'][failure], 2)}"
        )
    for key, what in (("return_vs_ppo", "higher return"), (f"{failure}_vs_ppo", f"fewer eval {failure}")):
        p = ev[key]["probability_of_improvement"]
        lines.append(
            f"P(ppo+RI {what} than ppo) = {p['point']:.3f} [{p['lo']:.3f}, {p['hi']:.3f}], "
            f"Mann-Whitney p = {ev[key]['mann_whitney']['p_value']:.3g}"
        )
    for label, t in res["timing_s"].items():
        lines.append(f"{label:7s} compile {t['compile_s']:.1f} s, run {t['run_s']:.1f} s")
    return "\n".join(lines)


def _notes(res: dict) -> str:
    """The markdown's protocol paragraph (none for CartPole, whose report predates it)."""
    c, m = res["config"], res["machine"]
    if spec_of(c).cli == "cartpole":
        return ""
    return (
        f"{c['SEEDS']} seeds per variant (the same seeds), each one `jit(vmap(train))`; "
        f"{c['TOTAL_TIMESTEPS']} env steps per seed ({c['NUM_ENVS']} envs x {c['NUM_STEPS']} steps x "
        f"{c['NUM_UPDATES']} updates). Env: `LogWrapper(FlattenObservationWrapper(ReflexWrapper(ArenaEnv, "
        f"(CollisionReflex(),), reward={c['REWARD']!r})))`, random starts, 100-step episodes, -1 per collision; "
        "ppo: the same stack with no reflex. PPO settings: PureJaxRL's CartPole defaults, unchanged (not tuned "
        "here). A collision is `info['collided']` (the policy's touch that the RI replaced counts). Evaluation: "
        f"{res['evaluation']['protocol']}. Machine: {m['backend']}, {m['cpu_count']} cores, jax {m['jax']}; "
        f"total {res['total_s']:.0f} s.\n\n"
    )


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        sys.exit(2)


def main(argv=None) -> int:
    p = _Parser(prog="ppo_with_reflex.py", description=__doc__.splitlines()[0])
    p.add_argument("--env", choices=sorted(BY_CLI), default="cartpole", help="the environment (default cartpole)")
    p.add_argument("--seeds", type=int, default=None, help="seeds per variant, all in one vmap (>= 2; 64, arena 32)")
    p.add_argument("--timesteps", type=int, default=None, help="env steps per seed (default per env)")
    p.add_argument("--out", default=str(Path(__file__).resolve().parent / "results"), help="output directory")
    p.add_argument("--threshold", type=float, default=None, help="cartpole: the reflex's |theta| (rad)")
    p.add_argument("--reward", choices=ridax.wrappers.REWARDS, default=None, help="arena: the reward mode")
    p.add_argument("--bin-steps", type=int, default=None, help="env steps per bin")
    p.add_argument("--seed", type=int, default=0, help="master seed")
    p.add_argument("--reps", type=int, default=2000, help="bootstrap resamples")
    args = p.parse_args(argv)
    name = BY_CLI[args.env]
    spec = ENVS[name]
    seeds = args.seeds if args.seeds is not None else (64 if spec.cli == "cartpole" else 32)
    if seeds < 2:
        p.error(f"--seeds: need at least 2 seeds to compare, got {seeds}")
    if args.reps < 1 or args.seed < 0:
        p.error("--reps must be >= 1 and --seed >= 0")
    config = {
        "TOTAL_TIMESTEPS": args.timesteps if args.timesteps is not None else spec.defaults["TOTAL_TIMESTEPS"],
        "BIN_STEPS": args.bin_steps if args.bin_steps is not None else spec.defaults["BIN_STEPS"],
    }
    if spec.cli == "cartpole":
        if args.reward is not None:
            p.error("--reward: only for --env arena (CartPole's reflex adds its reinforcement)")
        config["THRESHOLD"] = args.threshold if args.threshold is not None else DEFAULTS["THRESHOLD"]
    else:
        if args.threshold is not None:
            p.error("--threshold: only for --env cartpole (the collision RI has none)")
        config = {"ENV_NAME": name, **config, "REWARD": args.reward or spec.defaults["REWARD"]}
    try:
        config_of(config)
    except ValueError as e:
        p.error(str(e))
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        p.error(f"--out: {out} exists and is not a directory")

    what = f"threshold {config['THRESHOLD']} rad" if spec.cli == "cartpole" else f"{name}, reward {config['REWARD']!r}"
    print(
        f"ppo_with_reflex: {seeds} seeds x {config['TOTAL_TIMESTEPS']} env steps, {what}, "
        f"{jax.default_backend()} ({len(jax.devices())} device(s))",
        flush=True,
    )
    t0 = time.perf_counter()
    res = experiment(seeds, config, seed=args.seed, reps=args.reps)
    arrays = res.pop("_arrays")
    res["total_s"] = time.perf_counter() - t0  # both variants and the statistics
    text_summary = summary(res)
    print(text_summary)
    out.mkdir(parents=True, exist_ok=True)
    from ridax.io.files import atomic_write

    from ridax.experiments.compare import _strict  # non-finite floats as null: strict JSON

    stem = spec.out
    text = json.dumps(_strict(json.loads(json.dumps(res, default=_np_default))), indent=1, allow_nan=False) + "\n"
    atomic_write(out / f"{stem}.json", lambda f: f.write(text.encode("utf-8")))
    md = (
        f"# {spec.title}\n\n`{' '.join(['python'] + sys.argv)}`\n\n{_notes(res)}"
        f"![learning curves]({stem}.png)\n\n```\n{text_summary}\n```\n"
    )
    atomic_write(out / f"{stem}.md", lambda f: f.write(md.encode("utf-8")))
    plot(
        out / f"{stem}.png",
        config_of(config),
        arrays["falls"],
        arrays["eval"],
        arrays["overrides"],
        seeds,
        arrays["references"],
    )
    print(f"wrote {out / f'{stem}.json'}, .md and .png (total {time.perf_counter() - t0:.1f} s)")
    return 0


def _np_default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, tuple):
        return list(o)
    raise TypeError(f"not JSON-able: {type(o).__name__}")


if __name__ == "__main__":
    sys.exit(main())
