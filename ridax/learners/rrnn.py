"""The Rapid Reinforcement Neural Network with its TD linear critic (thesis App. C).

Feed forward, for inputs s [n], feature detectors [p] and action units [q = 5]:

    f_i = sum_h s_h v_hi + xi                      (xi: uniform noise, +-feature_noise)
    Winner_i = 1 iff f_i = max f_k, i-N <= k <= i+N (local winner-take-all)
    g_i = Winner_i * f_i
    a_j = sum_i g_i w_ij + zeta                    (zeta: uniform noise, +-action_noise)
    action = argmax_j a_j

The TD linear critic (eq. 3-10) P(x) and the internal reinforcement
R' = R + lambda P(x_{t+1}) - P(x_t) drive both layers:

    dv_hi = alpha R' e_hi,    dw_ij = alpha' R' e'_ij

Two readings of the traces and the critic's error, chosen by ``critic`` (static):

- ``"printed"``, App. C as printed: P(x) = sign(sum_i c_i g_i + Theta) in {+1, -1},
  e_hi <- delta e_hi + (1-delta) s_h g_i v_hi, e'_ij <- delta' e'_ij + (1-delta') g_i A_j w_ij,
  critic error d = R - R'.
- ``"conventional"`` (default): P(x) = tanh(sum_i c_i g_i + Theta), the smooth form of the
  printed sign, so R' stays bounded, trained on the TD error d = R'; and the traces
  without the weight factor (s_h g_i and g_i A_j).

In grids over the hyperparameters (256 seeds x 100 steps of task 1 per point), the printed
form never learned to avoid walls (RIDA ~24 collisions per 100 steps, no better than the
RI alone), nor did a sign-valued critic trained on R'; an unbounded linear critic diverged
to NaN. The conventional form learns: the defaults below are the grid point with the
fewest RIDA collisions whose collision rate falls over the trial (README, "Reproducing
the thesis").

Either way dTheta = critic_rate d and dc_i = critic_rate g_i(x_t) d. A is one-hot on the
action the DA itself chose, so an RI's punishment lands on the move the DA proposed.
The update for step t is made at step t + 1, when g(x_{t+1}) is computed anyway for acting,
so each step runs the feature layer once.

The lean layout: with the conventional traces and delta = 0 (the default), e_hi = s_h g_i is
the outer product of the last input and the last features, so the state keeps ``last_x`` [n]
instead of ``trace_v`` [n, p] and rebuilds the trace when it is used, with the same floats
(``feature_trace_store="auto"``). A sweep over ``feature_trace`` compiles the stored trace
(:meth:`RRNN.general`); params that give a lean spec another delta turn its v to NaN, so the
vehicle is flagged non-finite rather than silently wrong.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
from flax import struct

from ridax import _validate
from ridax.learners.base import check_n_actions, n_actions_of, signed

CRITICS = ("printed", "conventional")
#: How trace_v is kept: "auto" rebuilds it from the last input and features where it is their
#: outer product (conventional critic, feature_trace = 0), else stores it; "dense" always stores it.
TRACE_STORES = ("auto", "dense")
#: The conventional form's feature rate from which seeds were measured to go non-finite.
DIVERGENT_FEATURE_RATE = 0.5


@struct.dataclass
class RRNNParams:
    """Numeric hyperparameters (float32 scalars, or arrays with leading grid axes under vmap)."""

    feature_rate: jnp.ndarray  # alpha
    action_rate: jnp.ndarray  # alpha'
    feature_trace: jnp.ndarray  # delta
    action_trace: jnp.ndarray  # delta'
    discount: jnp.ndarray  # lambda
    critic_rate: jnp.ndarray
    feature_noise: jnp.ndarray  # scale of xi
    action_noise: jnp.ndarray  # scale of zeta


@struct.dataclass
class RRNNState:
    """One DA's learner state. Shapes for n inputs and p features; the lean layout keeps
    ``last_x`` and no ``trace_v`` (None), the stored one ``trace_v`` and no ``last_x``."""

    v: jnp.ndarray  # [n, p] input -> feature weights
    w: jnp.ndarray  # [p, 5] feature -> action weights
    trace_v: jnp.ndarray | None  # [n, p], stored layout
    trace_w: jnp.ndarray  # [p, 5]
    critic_w: jnp.ndarray  # [p]
    critic_b: jnp.ndarray  # [] Theta
    last_g: jnp.ndarray  # [p] g(x_t) of the step awaiting its update
    last_p: jnp.ndarray  # [] P(x_t)
    pending: jnp.ndarray  # [] bool, a step awaits its update
    last_x: jnp.ndarray | None = None  # [n] x_t of the step awaiting its update, lean layout


NUMERIC_FIELDS = tuple(f.name for f in dataclasses.fields(RRNNParams))


def _contract(x, m):
    """x @ m for x [k] and m [k, j] as a product and a sum over k: the same floats as the dot
    here, but vmapped it fuses into the elementwise loops instead of a batched dot per vehicle
    (with the lean layout, 1.5-1.8x the task-1 step on the CPU: README, Speed)."""
    return jnp.sum(x[:, None] * m, axis=0)


def _argmax(a):
    """int32 []: ``jnp.argmax(a)`` of a short vector a [k] as a chain of compares (the first
    largest, or the first NaN, as argmax), which fuses into the step's elementwise loops."""
    best, index = a[0], jnp.int32(0)
    for k in range(1, a.shape[0]):
        better = (a[k] > best) | (jnp.isnan(a[k]) & ~jnp.isnan(best))
        best, index = jnp.where(better, a[k], best), jnp.where(better, jnp.int32(k), index)
    return index


@dataclasses.dataclass(frozen=True)
class RRNN:
    """RRNN DA spec. ``features``, ``neighbourhood`` (N), ``critic`` and ``feature_trace_store``
    (:data:`TRACE_STORES`) are static."""

    features: int = 20
    neighbourhood: int = 1
    critic: str = "conventional"
    feature_rate: float = 0.01
    action_rate: float = 0.5
    feature_trace: float = 0.0
    action_trace: float = 0.5
    discount: float = 0.2
    critic_rate: float = 0.2
    feature_noise: float = 0.1
    action_noise: float = 0.05
    feature_trace_store: str = "auto"
    n_actions: int | None = None

    name = "rrnn"

    def __post_init__(self):
        check_n_actions(self.n_actions)
        _validate.integer("learner.features", self.features, lo=1, hi=4096)
        _validate.integer("learner.neighbourhood", self.neighbourhood, lo=0, hi=self.features)
        _validate.choice("learner.critic", self.critic, CRITICS)
        _validate.choice("learner.feature_trace_store", self.feature_trace_store, TRACE_STORES)
        for name in ("feature_rate", "action_rate", "critic_rate"):
            _validate.number(f"learner.{name}", getattr(self, name), 0.0, 1.0)
        for name in ("feature_trace", "action_trace"):
            _validate.number(f"learner.{name}", getattr(self, name), 0.0, 1.0, hi_open=True)
        _validate.number("learner.discount", self.discount, 0.0, 1.0)
        for name in ("feature_noise", "action_noise"):
            _validate.number(f"learner.{name}", getattr(self, name), 0.0, 1e3)

    @property
    def rebuilds_feature_trace(self) -> bool:
        """The lean layout: trace_v is the outer product of the last input and features."""
        return self.feature_trace_store == "auto" and self.feature_trace == 0.0 and self.critic == "conventional"

    def general(self, varying) -> "RRNN":
        """The spec to compile when the numeric fields named in ``varying`` take values other
        than this spec's (a grid): the stored trace when ``feature_trace`` varies."""
        if "feature_trace" in varying and self.rebuilds_feature_trace:
            return dataclasses.replace(self, feature_trace_store="dense")
        return self

    @property
    def n_noise(self) -> int:
        return self.features + n_actions_of(self)

    def n_init(self, n_inputs: int) -> int:
        return n_inputs * self.features + self.features * n_actions_of(self) + self.features + 1

    def params(self) -> RRNNParams:
        return RRNNParams(**{name: jnp.float32(getattr(self, name)) for name in NUMERIC_FIELDS})

    def init(self, params: RRNNParams, n_inputs: int, u_init) -> RRNNState:
        """Weights uniform in [-1, 1] (App. C); traces zero. u_init: [n_init(n_inputs)]."""
        n, p = n_inputs, self.features
        weights = signed(u_init, 1.0)
        v = weights[: n * p].reshape(n, p)
        w = weights[n * p : n * p + p * n_actions_of(self)].reshape(p, n_actions_of(self))
        critic_w = weights[n * p + p * n_actions_of(self) : -1]
        lean = self.rebuilds_feature_trace
        return RRNNState(
            v=v,
            w=w,
            trace_v=None if lean else jnp.zeros_like(v),
            trace_w=jnp.zeros_like(w),
            critic_w=critic_w,
            critic_b=weights[-1],
            last_g=jnp.zeros(p, jnp.float32),
            last_p=jnp.float32(0.0),
            pending=jnp.bool_(False),
            last_x=jnp.zeros(n, jnp.float32) if lean else None,
        )

    def features_of(self, params: RRNNParams, v, x, u_features):
        """g [p]: the winner-take-all feature layer for input x [n]."""
        f = _contract(x, v) + signed(u_features, params.feature_noise)
        n_hood = self.neighbourhood
        if n_hood == 0:
            return f
        padded = jnp.pad(f, n_hood, constant_values=-jnp.inf)
        hood_max = padded[: self.features]
        for shift in range(1, 2 * n_hood + 1):
            hood_max = jnp.maximum(hood_max, padded[shift : shift + self.features])
        return jnp.where(f >= hood_max, f, 0.0)

    def end_phase(self, params: RRNNParams, state: RRNNState) -> RRNNState:
        return state

    def divergence(self, params: RRNNParams) -> list[str]:
        """Warnings for settings measured to drive the weights to NaN or inf (``scripts/health.py``:
        task 1, 1000 steps, 2048 seeds per setting). ``params`` may carry grid axes."""
        if self.critic == "printed":
            return [
                "learner.critic='printed': App. C as printed went non-finite in 22-100% of seeds within 1000 "
                "task-1 steps at every rate measured (60% at the defaults): its traces multiply by the "
                "weights they update, so the updates feed back on themselves"
            ]
        rate = float(jnp.max(jnp.asarray(params.feature_rate)))
        if rate >= DIVERGENT_FEATURE_RATE:
            return [
                f"learner.feature_rate={rate:g}: at 0.5 0.2% of seeds went non-finite within 1000 task-1 "
                "steps, at 0.7 99.7%, at 1.0 100%"
            ]
        return []

    def act(self, state: RRNNState, x):
        """The greedy action for x (no noise, no learning): a trained DA used as an RI."""
        zero = RRNNParams(**{name: jnp.float32(0.0) for name in NUMERIC_FIELDS})
        g = self.features_of(zero, state.v, x, jnp.full(self.features, 0.5, jnp.float32))
        return jnp.argmax(_contract(g, state.w)).astype(jnp.int32)

    def step(self, params: RRNNParams, state: RRNNState, x, reinforcement, u, teacher=None):
        """Update for the previous step, then act on x. u: [features + 5] uniforms."""
        g = self.features_of(params, state.v, x, u[: self.features])
        value = g @ state.critic_w + state.critic_b
        p_now = jnp.where(value > 0, 1.0, -1.0) if self.critic == "printed" else jnp.tanh(value)

        internal = reinforcement + params.discount * p_now - state.last_p  # R'
        internal = jnp.where(state.pending, internal, 0.0)
        critic_error = reinforcement - internal if self.critic == "printed" else internal
        critic_error = jnp.where(state.pending, critic_error, 0.0)
        critic_w = state.critic_w + params.critic_rate * critic_error * state.last_g
        critic_b = state.critic_b + params.critic_rate * critic_error
        lean = self.rebuilds_feature_trace
        if lean:  # e_hi = s_h g_i of the last step; a delta the layout cannot honour gives NaN
            rate = jnp.where(params.feature_trace == 0.0, params.feature_rate, jnp.nan)
            v = state.v + rate * internal * (state.last_x[:, None] * state.last_g[None, :])
        else:
            v = state.v + params.feature_rate * internal * state.trace_v
        w = state.w + params.action_rate * internal * state.trace_w

        a = _contract(g, w) + signed(u[self.features :], params.action_noise)
        action = _argmax(a)

        chosen = (jnp.arange(n_actions_of(self)) == action).astype(jnp.float32)
        eligibility_w = g[:, None] * chosen[None, :]
        if self.critic == "printed":
            eligibility_w = eligibility_w * w
        trace_v = None
        if not lean:
            eligibility_v = x[:, None] * g[None, :]
            if self.critic == "printed":
                eligibility_v = eligibility_v * v
            trace_v = params.feature_trace * state.trace_v + (1.0 - params.feature_trace) * eligibility_v
        trace_w = params.action_trace * state.trace_w + (1.0 - params.action_trace) * eligibility_w
        new_state = RRNNState(
            v=v,
            w=w,
            trace_v=trace_v,
            trace_w=trace_w,
            critic_w=critic_w,
            critic_b=critic_b,
            last_g=g,
            last_p=p_now,
            pending=jnp.bool_(True),
            last_x=x if lean else None,
        )
        return action, new_state
