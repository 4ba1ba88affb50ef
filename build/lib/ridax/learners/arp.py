"""The associative reward-penalty (A_R-P) DA of 3.3.3.1.4 (Barto and Anandan 1985).

One stochastic unit per action (A = 5: L, LF, F, RF, R), each a spin s_j in {+1, -1} fired by
the Ising / Glauber probability of eq. 3-7 on its net input h = [x, 1] W:

    Prob(s_j = +1) = 1 / (1 + exp(-2 beta h_j)),     E[s_j] = tanh(beta h_j)

The thesis prints exp(+-2 T h) with T "the pseudo-temperature": the sign makes s = +1 less
likely as h grows, and T multiplies h, so the reading here is the standard form (Hertz, Krogh
and Palmer 1991, whom 3.3.3.1.4 follows) with ``beta`` = the printed T, an inverse temperature.

The action is the firing unit (s_j = +1) with the largest h, or a uniform choice when none
fires. The chosen unit is the one whose output reached the world (its y = +1), and it alone
is reinforced; the update for step t, made at step t + 1 with the weights it acted on, is the
reward-penalty rule with the target y on a reward and -y on a penalty (the "constructed
target pattern"):

    reward:   dW[:, a] = rho          [x, 1] (+1 - E[s_a])
    penalty:  dW[:, a] = lambda rho   [x, 1] (-1 - E[s_a])

The reinforcement is binary, as the thesis assigns it (r = +1 reward, r = -1 penalty): R < 0
(an RI's punishment of the move the DA proposed, or a collision) is a penalty, and every other
step a reward, including R = 0: no RI objected to the move and nothing collided, the A_R-P's
"success". Two other readings learned less on task 1 (256 seeds x 200 steps, 8 settings each):
with R = 0 teaching nothing the DA hears only penalties, and the vehicle without an RI collided
more as the trial went on (about 45 then 70 collisions per 100 steps); reinforcing all five
spins with the one global r (targets +-s_j), with a uniform choice among the firing units, it
went from about 35 to 55. On +-1 outputs the rule is Barto and Anandan's for {0, 1} units,
y = (s + 1) / 2, with their rate 2 rho.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
from flax import struct

from ridax import _validate
from ridax.learners.base import check_n_actions, n_actions_of, signed

NUMERIC_FIELDS = ("rate", "penalty", "beta", "init_scale")


@struct.dataclass
class ARPParams:
    """Numeric hyperparameters (float32 scalars, or arrays with leading grid axes under vmap)."""

    rate: jnp.ndarray  # rho, the reward rate
    penalty: jnp.ndarray  # lambda: the penalty rate is lambda * rho
    beta: jnp.ndarray  # eq. 3-7's T, multiplying h
    init_scale: jnp.ndarray  # initial weights uniform in +-init_scale


@struct.dataclass
class ARPState:
    """One DA's state. Shapes for n inputs and A actions."""

    w: jnp.ndarray  # [n + 1, A], the last row the bias
    last_x: jnp.ndarray  # [n + 1] input of the step awaiting its update
    last_action: jnp.ndarray  # int32 [], the unit chosen at that step
    pending: jnp.ndarray  # bool [], a step awaits its update


def reward_penalty(params: ARPParams, w, x, action, reinforcement):
    """dW [n + 1, A]: the A_R-P update of unit ``action`` for input x [n + 1] (its bias 1) and R []."""
    r = jnp.where(reinforcement < 0, -1.0, 1.0)
    rate = jnp.where(r > 0, params.rate, params.penalty * params.rate)
    expected = jnp.tanh(params.beta * (x @ w[:, action]))
    return jnp.zeros_like(w).at[:, action].set(rate * (r - expected) * x)


def firing_probability(params: ARPParams, h):
    """Prob(s_j = +1) [A] for net inputs h [A] (eq. 3-7)."""
    return jax.nn.sigmoid(2.0 * params.beta * h)


def choose(h, fire, u):
    """int32 []: the firing unit (fire: bool [A]) with the largest h [A]; with none firing, a
    uniform choice by u in [0, 1)."""
    n = h.shape[-1]
    uniform = jnp.minimum(jnp.floor(u * n), n - 1).astype(jnp.int32)
    return jnp.where(fire.any(), jnp.argmax(jnp.where(fire, h, -jnp.inf)), uniform).astype(jnp.int32)


@dataclasses.dataclass(frozen=True)
class ARP:
    """A_R-P DA spec. ``n_actions`` is static; the rest are traced (``params()``)."""

    n_actions: int | None = None
    rate: float = 0.5
    penalty: float = 1.0
    beta: float = 3.0
    init_scale: float = 0.1

    name = "arp"

    def __post_init__(self):
        check_n_actions(self.n_actions)
        _validate.number("learner.rate", self.rate, 0.0, 10.0)
        _validate.number("learner.penalty", self.penalty, 0.0, 10.0)
        _validate.number("learner.beta", self.beta, 0.0, 1e3, lo_open=True)
        _validate.number("learner.init_scale", self.init_scale, 0.0, 1e3)

    @property
    def action_spec(self) -> jax.ShapeDtypeStruct:
        """One action: an int32 scalar in 0 .. n_actions - 1."""
        return jax.ShapeDtypeStruct((), jnp.int32)

    @property
    def n_noise(self) -> int:
        return n_actions_of(self) + 1  # one per spin, one for the choice when none fires

    def n_init(self, n_inputs: int) -> int:
        return (n_inputs + 1) * n_actions_of(self)

    def params(self) -> ARPParams:
        return ARPParams(**{name: jnp.float32(getattr(self, name)) for name in NUMERIC_FIELDS})

    def init(self, params: ARPParams, n_inputs: int, u_init) -> ARPState:
        """Weights uniform in +-init_scale. u_init: [n_init(n_inputs)]."""
        return ARPState(
            w=signed(u_init, params.init_scale).reshape(n_inputs + 1, n_actions_of(self)),
            last_x=jnp.zeros(n_inputs + 1, jnp.float32),
            last_action=jnp.int32(0),
            pending=jnp.bool_(False),
        )

    def probabilities(self, params: ARPParams, state: ARPState, x):
        """Prob(s_j = +1) [A] for input x [n] (eq. 3-7)."""
        return firing_probability(params, jnp.append(x, 1.0) @ state.w)

    def act(self, state: ARPState, x):
        """The greedy action for x (the unit most likely to fire; no noise, no learning)."""
        return jnp.argmax(jnp.append(x, 1.0) @ state.w).astype(jnp.int32)

    def end_phase(self, params: ARPParams, state: ARPState) -> ARPState:
        return state

    def step(self, params: ARPParams, state: ARPState, x, reinforcement, u, teacher=None):
        """Update for the previous step, then draw the spins and act on x. u: [A + 1]."""
        dw = reward_penalty(params, state.w, state.last_x, state.last_action, reinforcement)
        w = state.w + jnp.where(state.pending, dw, 0.0)
        inputs = jnp.append(jnp.asarray(x, jnp.float32), 1.0)
        h = inputs @ w
        fire = u[: n_actions_of(self)] < firing_probability(params, h)
        action = choose(h, fire, u[n_actions_of(self)])
        return action, ARPState(w=w, last_x=inputs, last_action=action, pending=jnp.bool_(True))
