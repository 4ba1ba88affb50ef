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
  ``action`` is the int32 index into ``ridax.arena.ACTIONS`` the DA proposes.
- ``act(state, x)``: the greedy action (a trained DA used as an RI); ``end_phase(params,
  state)``: the state at the end of a training phase.

The interface is :class:`ridax.core.Learner`.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
from flax import struct

from ridax.worlds.grid.arena import FORWARD


@struct.dataclass
class NoParams:
    pass


@dataclasses.dataclass(frozen=True)
class Forward:
    """A DA that always proposes F and never learns: the task-0 vehicle (7.3.2)."""

    name = "forward"

    def n_init(self, n_inputs: int) -> int:
        return 0

    n_noise = 0

    def params(self) -> NoParams:
        return NoParams()

    def init(self, params, n_inputs, u_init):
        return jnp.zeros((), jnp.int32)

    def step(self, params, state, x, reinforcement, u, teacher=None):
        return jnp.int32(FORWARD), state

    def act(self, state, x):
        return jnp.int32(FORWARD)

    def end_phase(self, params, state):
        return state
