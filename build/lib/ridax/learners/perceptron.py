"""The perceptron DA of vehicle 4 (3.3.3.1.2, 7.7, App. D), taught by the actions of an RI.

    a = W^T [x, 1] + zeta,   action = argmax_j a_j
    W <- W + eta [x, 1] (t - y)^T    (the delta rule)

t is one-hot on the action the winning RI took (the engine's ``teacher`` signal), y one-hot on
the perceptron's own action; nothing is learned in a step where no RI took control (t = y).

``mode="online"`` (default, fig. 7-16) updates once per step, at the next step as for every
ridax learner. ``mode="offline"`` (App. D: "the training set was used in an off-line training
session") only collects the taught steps (up to ``buffer`` of them) while it trains, and
``end_phase`` then runs ``epochs`` passes of the delta rule over them; the engine calls it at
the end of each pretrain phase.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
from flax import struct

from ridax import _validate
from ridax.core.types import Teacher
from ridax.learners.base import check_n_actions, n_actions_of, signed


@struct.dataclass
class PerceptronParams:
    rate: jnp.ndarray  # eta
    action_noise: jnp.ndarray  # scale of zeta
    init_scale: jnp.ndarray  # initial weights uniform in +-init_scale


@struct.dataclass
class PerceptronState:
    w: jnp.ndarray  # [n + 1, 5], the last row the bias
    last_x: jnp.ndarray  # [n + 1] input of the step awaiting its update
    last_action: jnp.ndarray  # int32 []
    examples: jnp.ndarray  # [buffer, n + 1] offline mode: taught inputs (zeros online)
    targets: jnp.ndarray  # int32 [buffer], the teacher's actions, -1 where empty
    count: jnp.ndarray  # int32 [], examples collected


@dataclasses.dataclass(frozen=True)
class Perceptron:
    rate: float = 0.5
    action_noise: float = 0.01
    init_scale: float = 0.1
    mode: str = "online"
    buffer: int = 256
    epochs: int = 10
    n_actions: int | None = None

    name = "perceptron"

    def __post_init__(self):
        check_n_actions(self.n_actions)
        _validate.choice("learner.mode", self.mode, ("online", "offline"))
        _validate.integer("learner.buffer", self.buffer, lo=1, hi=1_000_000)
        _validate.integer("learner.epochs", self.epochs, lo=1, hi=10_000)
        _validate.number("learner.rate", self.rate, 0.0, 10.0)
        _validate.number("learner.action_noise", self.action_noise, 0.0, 1e3)
        _validate.number("learner.init_scale", self.init_scale, 0.0, 1e3)

    @property
    def n_noise(self) -> int:
        return n_actions_of(self)

    def n_init(self, n_inputs: int) -> int:
        return (n_inputs + 1) * n_actions_of(self)

    def params(self) -> PerceptronParams:
        return PerceptronParams(
            rate=jnp.float32(self.rate),
            action_noise=jnp.float32(self.action_noise),
            init_scale=jnp.float32(self.init_scale),
        )

    def init(self, params: PerceptronParams, n_inputs: int, u_init) -> PerceptronState:
        w = signed(u_init, params.init_scale).reshape(n_inputs + 1, n_actions_of(self))
        size = self.buffer if self.mode == "offline" else 1
        return PerceptronState(
            w=w,
            last_x=jnp.zeros(n_inputs + 1, jnp.float32),
            last_action=jnp.int32(-1),
            examples=jnp.zeros((size, n_inputs + 1), jnp.float32),
            targets=jnp.full(size, -1, jnp.int32),
            count=jnp.int32(0),
        )

    @staticmethod
    def _delta(params, w, x, target, own):
        """One delta-rule step, W + eta x (t - y)^T: t, y one-hot (zero rows when untaught)."""
        return w + params.rate * (x[:, None] * (target - own)[None, :])

    def end_phase(self, params: PerceptronParams, state: PerceptronState) -> PerceptronState:
        """Offline mode: train on the collected examples, ``epochs`` passes in order."""
        if self.mode != "offline":
            return state
        eye = jnp.eye(n_actions_of(self))

        def example(w, i):
            x, t = state.examples[i], state.targets[i]
            own = eye[jnp.argmax(x @ w)]
            target = jnp.where(t >= 0, eye[jnp.maximum(t, 0)], own)
            return self._delta(params, w, x, target, own), None

        def epoch(w, _):
            return jax.lax.scan(example, w, jnp.arange(self.buffer))[0], None

        w = jax.lax.scan(epoch, state.w, None, length=self.epochs)[0]
        return state.replace(w=w)

    def act(self, state: PerceptronState, x):
        return jnp.argmax(jnp.append(x, 1.0) @ state.w).astype(jnp.int32)

    def step(self, params: PerceptronParams, state: PerceptronState, x, reinforcement, u, teacher: Teacher):
        taught = teacher.taught & (state.last_action >= 0)
        teacher = teacher.action
        examples, targets, count, w = state.examples, state.targets, state.count, state.w
        if self.mode == "offline":
            slot = jnp.minimum(count, self.buffer - 1)
            keep = taught & (count < self.buffer)
            examples = jnp.where(keep, examples.at[slot].set(state.last_x), examples)
            targets = jnp.where(keep, targets.at[slot].set(teacher), targets)
            count = count + keep
        else:
            target = jnp.where(taught, jnp.eye(n_actions_of(self))[jnp.maximum(teacher, 0)], 0.0)
            own = jnp.where(taught, jnp.eye(n_actions_of(self))[jnp.maximum(state.last_action, 0)], 0.0)
            w = self._delta(params, w, state.last_x, target, own)
        inputs = jnp.append(x, 1.0)
        action = jnp.argmax(inputs @ w + signed(u, params.action_noise)).astype(jnp.int32)
        return action, PerceptronState(
            w=w, last_x=inputs, last_action=action, examples=examples, targets=targets, count=count
        )
