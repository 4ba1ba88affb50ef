"""The Deliberate Apprentice interface: a small init/step pair with no hidden state.

A learner is a frozen dataclass (hashable, static) whose numeric hyperparameters come out
of ``params()`` as a pytree of arrays, so a grid of settings is vmapped, not recompiled:

- ``n_init`` / ``n_noise``: how many uniform [0, 1) numbers ``init`` / ``step`` consume.
- ``init(params, n_inputs, u_init) -> state``
- ``step(params, state, x, reinforcement, u, teacher) -> (action, state)``: ``x`` float32
  [n_inputs] is this step's DA input, ``reinforcement`` the scalar the DA received for its
  previous step (the learning update for step t is made at step t + 1, when x_{t+1} is
  known), ``teacher`` a :class:`ridax.core.Teacher`: the action the winning RI took at the
  previous step, if one did, the "richer reinforcement" a supervised DA learns from (7.7.2).
  ``action`` is the int32 index of the world's action the DA proposes (0 .. n_actions - 1).
- ``act(state, x)``: the greedy action (a trained DA used as an RI); ``end_phase(params,
  state)``: the state at the end of a training phase.

The interface is :class:`ridax.core.Learner`. A learner knows no world: its ``n_actions`` is
None until the runner sizes it from the world's actions (:func:`sized`; the grid world's five
moves in a :class:`ridax.VehicleConfig`), or the user gives it (``RRNN(n_actions=5)``).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax.numpy as jnp
from flax import struct

from ridax import _validate


def signed(u, scale):
    """Map uniform [0, 1) to uniform [-scale, scale)."""
    return (2.0 * u - 1.0) * scale


def check_n_actions(n_actions) -> None:
    """``n_actions``: None (sized by the runner) or a count of actions."""
    if n_actions is not None:
        _validate.integer("learner.n_actions", n_actions, lo=1, hi=4096)


def n_actions_of(learner) -> int:
    """The learner's action count; ValueError when it has not been sized."""
    if learner.n_actions is None:
        raise ValueError(
            f"learner.n_actions: {learner.name} has not been sized to a world; give n_actions (e.g. "
            f"{type(learner).__name__}(n_actions=5) for the grid world's five moves), or run it in a "
            "ridax.VehicleConfig, which sizes it"
        )
    return learner.n_actions


def sized(learner, n_actions: int):
    """`learner` with ``n_actions`` actions where it has the field and it is unset (None);
    any other learner as it is."""
    if dataclasses.is_dataclass(learner) and getattr(learner, "n_actions", 0) is None:
        return dataclasses.replace(learner, n_actions=n_actions)
    return learner


@struct.dataclass
class NoParams:
    pass


@dataclasses.dataclass(frozen=True)
class Forward:
    """A DA that always proposes ``action`` and never learns: the task-0 vehicle (7.3.2). The
    default, 2, is the middle of five moves: the grid world's F (``ridax.arena.FORWARD``)."""

    action: int = 2

    name = "forward"

    def __post_init__(self):
        _validate.integer("learner.action", self.action, lo=0)

    def n_init(self, n_inputs: int) -> int:
        return 0

    n_noise = 0

    def params(self) -> NoParams:
        return NoParams()

    def init(self, params, n_inputs, u_init):
        return jnp.zeros((), jnp.int32)

    def step(self, params, state, x, reinforcement, u, teacher=None):
        return jnp.int32(self.action), state

    def act(self, state, x):
        return jnp.int32(self.action)

    def end_phase(self, params, state):
        return state


@dataclasses.dataclass(frozen=True)
class Tabled:
    """A discrete learner whose action index picks a row of ``table``: a DA with
    ``len(table)`` actions for a world whose actions are vectors (the walker's drive commands,
    float32 [2]). Everything but the action passes through to ``learner``, which is sized to
    the table (:func:`sized`)."""

    learner: Any
    table: tuple

    def __post_init__(self):
        if not self.table:
            raise ValueError("table: expected at least one action row")
        object.__setattr__(self, "learner", sized(self.learner, len(self.table)))
        if n_actions_of(self.learner) != len(self.table):
            raise ValueError(
                f"learner.n_actions: {self.learner.n_actions}, but the table has {len(self.table)} actions"
            )

    @property
    def name(self) -> str:
        return self.learner.name

    @property
    def n_noise(self) -> int:
        return self.learner.n_noise

    def n_init(self, n_inputs: int) -> int:
        return self.learner.n_init(n_inputs)

    def params(self):
        return self.learner.params()

    def init(self, params, n_inputs: int, u_init):
        return self.learner.init(params, n_inputs, u_init)

    def _row(self, index):
        return jnp.asarray(self.table, jnp.float32)[index]

    def step(self, params, state, x, reinforcement, u, teacher=None):
        index, state = self.learner.step(params, state, x, reinforcement, u, teacher)
        return self._row(index), state

    def act(self, state, x):
        return self._row(self.learner.act(state, x))

    def end_phase(self, params, state):
        return self.learner.end_phase(params, state)
