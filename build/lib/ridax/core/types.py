"""The RIDA core's types: a reflex's proposal, the teacher signal, and the two interfaces.

Nothing here knows a world: an action is any pytree (an int, a float vector, a pair of drive
commands), and senses are whatever dict of arrays the world gives its components.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol, runtime_checkable


class Proposal(NamedTuple):
    """One RI's bid for control in one step (thesis 3.2).

    active: bool [], the RI's activation function fired (or it is holding control).
    action: its tentative control alpha_k: a pytree with the world's action structure.
    reinforcement: float32 [], R_k, sent to the DA if this RI wins.
    preempts: bool [], the RI took control without the action from below being tried (it
      holds control from an earlier step, or acts before moving); a world that counts
      contacts of tried moves (the grid's collisions) then counts only the RI's own move.
    """

    active: Any
    action: Any
    reinforcement: Any
    preempts: Any = False


class Teacher(NamedTuple):
    """The "richer reinforcement" of 7.7.2: the action the winning RI took at the previous
    step. taught: bool [], an RI won; action: the world's action pytree (meaningless when
    not taught). A supervised DA (the perceptron) learns from it; others ignore it."""

    taught: Any
    action: Any


@runtime_checkable
class Reflex(Protocol):
    """A Reflexive Instructor: a frozen (hashable, static) spec with a rank and pure methods.

    rank: unique positive int; higher ranks are trusted more and win (RI_p the highest).
    n_noise: uniform [0, 1) numbers ``propose`` consumes per step.
    """

    name: str
    rank: int
    n_noise: int

    def params(self) -> Any:
        """Its numeric parameters as a pytree of arrays (traced, so they can be swept)."""

    def init(self) -> Any:
        """Its per-vehicle state pytree."""

    def propose(self, params, state, senses: dict, below, u) -> tuple[Proposal, Any]:
        """(Proposal, new state). ``below`` is the action that would reach the actuators
        without this RI: phi_DA for RI_1, else what the RIs beneath it left (the cascade)."""


@runtime_checkable
class Learner(Protocol):
    """A Deliberate Apprentice: a frozen spec with an init/step pair and no hidden state.

    n_noise: uniform numbers ``step`` consumes; ``n_init(n_inputs)`` those ``init`` consumes.
    """

    name: str
    n_noise: int

    def n_init(self, n_inputs: int) -> int: ...

    def params(self) -> Any:
        """Numeric hyperparameters as a pytree of arrays (vmap it for a grid)."""

    def init(self, params, n_inputs: int, u_init) -> Any:
        """A fresh state; u_init: float32 [n_init(n_inputs)] uniforms."""

    def step(self, params, state, x, reinforcement, u, teacher: Teacher) -> tuple[Any, Any]:
        """(action, new state): learn from ``reinforcement`` (and ``teacher``), the signals
        for the previous step, then act on x float32 [n_inputs]."""

    def act(self, state, x) -> Any:
        """The greedy action for x: no noise, no learning (a trained DA used as an RI)."""

    def end_phase(self, params, state) -> Any:
        """The state at the end of a training phase (e.g. the perceptron's off-line pass)."""


@runtime_checkable
class KnownDivergence(Protocol):
    """A learner that knows settings measured to drive its state to NaN or inf."""

    def divergence(self, params) -> list[str]:
        """One message per known-divergent setting reached by ``params`` (grid axes allowed)."""
