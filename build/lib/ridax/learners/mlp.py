"""The multi-layer perceptron DA of 3.3.3.1.3, trained by the generalized delta rule with momentum.

Feed forward, for inputs x [n], ``hidden`` logistic units [H] (eq. 3-5) and A = 5 action values:

    y = 1 / (1 + exp(-(x V + b)))      q = tanh(y W + c)      action = argmax_j (q_j + zeta)

(zeta: uniform noise, +-action_noise). Every unit has a nonlinearity at its output (3.3.3.1.3);
the output units' is the logistic rescaled to (-1, 1), tanh(v) = 2 / (1 + exp(-2v)) - 1, so that
q spans the reinforcements' range. The thesis gives no error signal for a DA that only hears a
reinforcement; here q_j is the reinforcement the DA expects for action j in this state, and the
update for step t (made at step t + 1, when R_t has arrived) moves the value of the action it
chose toward R_t (clipped to [-1, 1]):

    E = 1/2 (R_t - q_{a_t}(x_t))^2,     delta the back-propagated error of E
    dw(n) = alpha dw(n-1) + eta delta y      (eq. 3-6, on every weight and bias)

Only the chosen action's output has an error, so an RI's punishment lands on the move the DA
proposed (the RIDA signal), whatever the RI then did. A regression on R rather than a
REINFORCE-like policy gradient because it needs no baseline, learns from every step (R = 0,
"this move was safe here", is a target too) and keeps the RRNN's deterministic winner-take-all
choice with its small exploration noise. It is myopic (no discount): the RIs reinforce the move
itself. (Logistic outputs with the target (R + 1) / 2 learned far slower on task 1, their delta
carrying y (1 - y) <= 1/4; linear outputs learned as tanh ones did.)

``optax.sgd(eta, momentum=alpha)`` is eq. 3-6 exactly: its trace t(n) = g(n) + alpha t(n-1)
and step -eta t(n) give dw(n) = alpha dw(n-1) - eta g(n), with g = -delta y. The optimizer
is built inside :meth:`MLP.step` from the traced hyperparameters, so every value of eta and
alpha runs through one compiled program.
"""

from __future__ import annotations

import dataclasses

import flax.linen as nn
import jax
import jax.numpy as jnp
import optax
from flax import struct

from ridax import _validate
from ridax.learners.base import check_n_actions, n_actions_of, signed

NUMERIC_FIELDS = ("learning_rate", "momentum", "action_noise", "init_scale")


@struct.dataclass
class MLPParams:
    """Numeric hyperparameters (float32 scalars, or arrays with leading grid axes under vmap)."""

    learning_rate: jnp.ndarray  # eta
    momentum: jnp.ndarray  # alpha
    action_noise: jnp.ndarray  # scale of zeta
    init_scale: jnp.ndarray  # initial weights uniform in +-init_scale


@struct.dataclass
class MLPState:
    """One DA's state. Shapes for n inputs, H hidden units and A actions."""

    net: dict  # {"params": {"hidden": {"kernel": [n, H], "bias": [H]}, "out": {"kernel": [H, A], "bias": [A]}}}
    opt: optax.OptState  # optax.sgd's momentum trace: the previous dw of every weight, as ``net``
    last_x: jnp.ndarray  # [n] input of the step awaiting its update
    last_action: jnp.ndarray  # int32 []
    pending: jnp.ndarray  # bool [], a step awaits its update


class _Network(nn.Module):
    hidden: int
    n_actions: int

    @nn.compact
    def __call__(self, x):
        y = nn.sigmoid(nn.Dense(self.hidden, name="hidden")(x))  # eq. 3-5
        return jnp.tanh(nn.Dense(n_actions_of(self), name="out")(y))


def _optimizer(params: MLPParams) -> optax.GradientTransformation:
    return optax.sgd(params.learning_rate, momentum=params.momentum)  # eq. 3-6


@dataclasses.dataclass(frozen=True)
class MLP:
    """MLP DA spec. ``hidden`` and ``n_actions`` are static; the rest are traced (``params()``)."""

    hidden: int = 16
    n_actions: int | None = None
    learning_rate: float = 0.3
    momentum: float = 0.5
    action_noise: float = 0.05
    init_scale: float = 0.3

    name = "mlp"

    def __post_init__(self):
        _validate.integer("learner.hidden", self.hidden, lo=1, hi=4096)
        check_n_actions(self.n_actions)
        _validate.number("learner.learning_rate", self.learning_rate, 0.0, 10.0)
        _validate.number("learner.momentum", self.momentum, 0.0, 1.0, hi_open=True)
        _validate.number("learner.action_noise", self.action_noise, 0.0, 1e3)
        _validate.number("learner.init_scale", self.init_scale, 0.0, 1e3)

    @property
    def action_spec(self) -> jax.ShapeDtypeStruct:
        """One action: an int32 scalar in 0 .. n_actions - 1."""
        return jax.ShapeDtypeStruct((), jnp.int32)

    @property
    def n_noise(self) -> int:
        return n_actions_of(self)

    @property
    def network(self) -> _Network:
        return _Network(self.hidden, n_actions_of(self))

    def n_init(self, n_inputs: int) -> int:
        return (n_inputs + 1) * self.hidden + (self.hidden + 1) * n_actions_of(self)

    def params(self) -> MLPParams:
        return MLPParams(**{name: jnp.float32(getattr(self, name)) for name in NUMERIC_FIELDS})

    def init(self, params: MLPParams, n_inputs: int, u_init) -> MLPState:
        """Every weight and bias uniform in +-init_scale, momentum zero. u_init: [n_init(n_inputs)]."""
        n, h, a = n_inputs, self.hidden, n_actions_of(self)
        weights = signed(u_init, params.init_scale)
        cuts = (n * h, n * h + h, n * h + h + h * a)
        kernel_v, bias_v, kernel_w, bias_w = jnp.split(weights, cuts)
        net = {
            "params": {
                "hidden": {"kernel": kernel_v.reshape(n, h), "bias": bias_v},
                "out": {"kernel": kernel_w.reshape(h, a), "bias": bias_w},
            }
        }
        return MLPState(
            net=net,
            opt=_optimizer(params).init(net),
            last_x=jnp.zeros(n, jnp.float32),
            last_action=jnp.int32(0),
            pending=jnp.bool_(False),
        )

    def values(self, state: MLPState, x):
        """q [A]: the action values for input x [n]."""
        return self.network.apply(state.net, x)

    def act(self, state: MLPState, x):
        """The greedy action for x (no noise, no learning): a trained DA used as an RI."""
        return jnp.argmax(self.values(state, x)).astype(jnp.int32)

    def end_phase(self, params: MLPParams, state: MLPState) -> MLPState:
        return state

    def step(self, params: MLPParams, state: MLPState, x, reinforcement, u, teacher=None):
        """Update for the previous step (its action's value toward R), then act on x. u: [A]."""
        target = jnp.clip(reinforcement, -1.0, 1.0)

        def loss(net):
            q = self.network.apply(net, state.last_x)
            return 0.5 * jnp.square(target - q[state.last_action])

        grads = jax.grad(loss)(state.net)
        grads = jax.tree.map(lambda g: jnp.where(state.pending, g, 0.0), grads)
        updates, opt = _optimizer(params).update(grads, state.opt, state.net)
        net = optax.apply_updates(state.net, updates)
        q = self.network.apply(net, x)
        action = jnp.argmax(q + signed(u, params.action_noise)).astype(jnp.int32)
        return action, MLPState(
            net=net, opt=opt, last_x=jnp.asarray(x, jnp.float32), last_action=action, pending=jnp.bool_(True)
        )
