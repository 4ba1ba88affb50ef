"""Reflexive Instructors (thesis 3.2, 5.3, App. D).

An RI is a frozen dataclass (static, hashable) with a rank and four members, in the style of
optax's init/update pairs:

- ``n_noise``: how many uniform [0, 1) numbers ``propose`` consumes per step;
- ``params() -> pytree`` of its numeric parameters (traced, so they can be swept);
- ``init() -> state``: its per-vehicle state pytree;
- ``propose(params, state, senses, da_action, u) -> (Proposal, state)``: a pure function of
  arrays. ``senses`` maps sensor names ("whiskers", "sonar", ...) to this step's readings,
  ``da_action`` is the DA's tentative action phi_DA (the whiskers test it).

A stateless RI can be written as a plain function and wrapped with :func:`from_function`;
adding it to a vehicle is ``config.replace(reflexes=config.reflexes + (my_ri,))``.
Ranks are unique positive integers; the DA is rank 0 and a higher rank wins.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, NamedTuple

import jax.numpy as jnp
from flax import struct

from ridax import _validate
from ridax.arena import ACTIONS


class Proposal(NamedTuple):
    """One RI's bid for control in one step.

    active: bool [], the RI's activation function fired (or it is holding control).
    action: int32 [], its tentative control alpha_k (an index into ``ACTIONS``).
    reinforcement: float32 [], R_k, sent to the DA if this RI wins.
    preempts: bool [], the RI took control without the DA's move being tried (it holds
      control from an earlier step, or acts before moving); a collision is then counted only
      if the RI's own move is blocked. False when the RI reacts to the DA's attempted move.
    """

    active: Any
    action: Any
    reinforcement: Any
    preempts: Any = False


@struct.dataclass
class CollisionParams:
    sustain: jnp.ndarray  # int32 [], steps the RI keeps control once it fires
    reinforcement: jnp.ndarray  # float32 [], R sent on contact


@struct.dataclass
class CollisionState:
    hold: jnp.ndarray  # int32 [], further steps the RI keeps control
    held_action: jnp.ndarray  # int32 [], the action it repeats while holding


_LEFT, _RIGHT = ACTIONS.index("L"), ACTIONS.index("R")


@dataclasses.dataclass(frozen=True)
class CollisionReflex:
    """The collision RI of vehicle 1 (App. D; 5.3 for the sustain).

    On whisker contact it overrides the DA with a quarter turn away from the touched side
    (head-on: left or right with probability 1/2) and sends ``reinforcement`` (-1.0). It keeps
    control, repeating that turn, for ``sustain - 1`` further steps, sending 0 while it holds.
    """

    rank: int = 2
    sustain: int = 1
    reinforcement: float = -1.0
    name: str = "collision"
    n_noise = 1

    def __post_init__(self):
        _validate.integer(f"reflex {self.name}.rank", self.rank, lo=1)
        _validate.integer(f"reflex {self.name}.sustain", self.sustain, lo=1, hi=10_000)
        _validate.number(f"reflex {self.name}.reinforcement", self.reinforcement, -1e6, 1e6)

    def params(self) -> CollisionParams:
        return CollisionParams(sustain=jnp.int32(self.sustain), reinforcement=jnp.float32(self.reinforcement))

    def init(self) -> CollisionState:
        return CollisionState(hold=jnp.int32(0), held_action=jnp.int32(_LEFT))

    def propose(self, params: CollisionParams, state: CollisionState, senses, da_action, u):
        left, right = senses["whiskers"][0], senses["whiskers"][1]
        contact = left | right
        turn_right = jnp.where(left & right, u[0] < 0.5, left)
        reflex_action = jnp.where(turn_right, _RIGHT, _LEFT).astype(jnp.int32)
        holding = state.hold > 0
        fire = contact & ~holding
        proposal = Proposal(
            active=fire | holding,
            action=jnp.where(holding, state.held_action, reflex_action),
            reinforcement=jnp.where(fire, params.reinforcement, 0.0).astype(jnp.float32),
            preempts=holding,
        )
        new_state = CollisionState(
            hold=jnp.where(fire, params.sustain - 1, jnp.maximum(state.hold - 1, 0)).astype(jnp.int32),
            held_action=jnp.where(fire, reflex_action, state.held_action),
        )
        return proposal, new_state


@struct.dataclass
class _Empty:
    pass


@dataclasses.dataclass(frozen=True)
class FunctionReflex:
    """A stateless RI made from a pure function; see :func:`from_function`."""

    name: str
    rank: int
    fn: Callable
    n_noise: int = 0
    numeric: tuple[tuple[str, float], ...] = ()

    def __post_init__(self):
        _validate.integer(f"reflex {self.name}.rank", self.rank, lo=1)
        _validate.integer(f"reflex {self.name}.n_noise", self.n_noise, lo=0)
        if not callable(self.fn):
            raise ValueError(f"reflex {self.name}.fn: expected a function, got {self.fn!r}")

    def params(self):
        return {k: jnp.float32(v) for k, v in self.numeric}

    def init(self):
        return _Empty()

    def propose(self, params, state, senses, da_action, u):
        proposal = self.fn(params, senses, da_action, u)
        if not isinstance(proposal, Proposal):
            proposal = Proposal(*proposal)
        return proposal, state


def from_function(name: str, rank: int, fn: Callable, n_noise: int = 0, **numeric: float) -> FunctionReflex:
    """Wrap ``fn(params, senses, da_action, u) -> Proposal`` as a stateless RI.

    ``numeric`` keyword arguments become its traced parameters (``params[name]``).
    """
    for key, value in numeric.items():
        _validate.number(f"reflex {name}.{key}", value)
    return FunctionReflex(name=name, rank=rank, fn=fn, n_noise=n_noise, numeric=tuple(sorted(numeric.items())))
