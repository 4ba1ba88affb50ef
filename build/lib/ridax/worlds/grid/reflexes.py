"""Reflexive Instructors (thesis 3.2, 5.3, App. D).

An RI is a frozen dataclass (static, hashable) with a rank and four members, in the style of
optax's init/update pairs:

- ``n_noise``: how many uniform [0, 1) numbers ``propose`` consumes per step;
- ``params() -> pytree`` of its numeric parameters (traced, so they can be swept);
- ``init() -> state``: its per-vehicle state pytree;
- ``propose(params, state, senses, below, u) -> (Proposal, state)``: a pure function of
  arrays. ``senses`` maps sensor names ("whiskers", "sonar", ...) to this step's readings;
  ``below`` is the action that would reach the actuators without this RI (phi_DA for the
  lowest-ranked RI; the grid's whiskers test it).

That is the :class:`ridax.core.Reflex` interface; :class:`ridax.core.Proposal` is the bid.

A stateless RI can be written as a plain function and wrapped with :func:`from_function`;
adding it to a vehicle is ``config.replace(reflexes=config.reflexes + (my_ri,))``.
Ranks are unique positive integers; the DA is rank 0 and a higher rank wins.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable

import jax.numpy as jnp
import numpy as np
from flax import struct

from ridax import _validate
from ridax.core.types import Proposal
from ridax.worlds.grid.arena import ACTIONS
from ridax.worlds.grid.sensors import INPUT_SIZES, N_LEVELS, N_RING


@struct.dataclass
class CollisionParams:
    sustain: jnp.ndarray  # int32 [], steps the RI keeps control once it fires
    reinforcement: jnp.ndarray  # float32 [], R sent on contact


@struct.dataclass
class CollisionState:
    hold: jnp.ndarray  # int32 [], further steps the RI keeps control
    held_action: jnp.ndarray  # int32 [], the action it repeats while holding


_LEFT, _RIGHT = ACTIONS.index("L"), ACTIONS.index("R")
#: The collision RI's turn away (a reading, ``ridax.readings``): App. D's quarter turn (L / R),
#: or 7.3.1's "turn slightly away" (LF / RF).
COLLISION_TURNS = {"quarter": (_LEFT, _RIGHT), "slight": (ACTIONS.index("LF"), ACTIONS.index("RF"))}


@dataclasses.dataclass(frozen=True)
class CollisionReflex:
    """The collision RI of vehicle 1 (App. D; 5.3 for the sustain).

    On whisker contact it overrides the DA with a quarter turn away from the touched side
    (head-on: left or right with probability 1/2) and sends ``reinforcement`` (-1.0). It keeps
    control, repeating that turn, for ``sustain - 1`` further steps, sending 0 while it holds.
    ``turn="slight"`` turns one heading unit (LF / RF) instead (:data:`COLLISION_TURNS`).
    """

    rank: int = 2
    sustain: int = 1
    reinforcement: float = -1.0
    name: str = "collision"
    turn: str = "quarter"
    n_noise = 1

    def __post_init__(self):
        _validate.choice(f"reflex {self.name}.turn", self.turn, tuple(COLLISION_TURNS))
        _validate.integer(f"reflex {self.name}.rank", self.rank, lo=1)
        _validate.integer(f"reflex {self.name}.sustain", self.sustain, lo=1, hi=10_000)
        _validate.number(f"reflex {self.name}.reinforcement", self.reinforcement, -1e6, 1e6)

    def params(self) -> CollisionParams:
        return CollisionParams(sustain=jnp.int32(self.sustain), reinforcement=jnp.float32(self.reinforcement))

    def init(self) -> CollisionState:
        return CollisionState(hold=jnp.int32(0), held_action=jnp.int32(_LEFT))

    def propose(self, params: CollisionParams, state: CollisionState, senses, below, u):
        left, right = senses["whiskers"][0], senses["whiskers"][1]
        contact = left | right
        turn_right = jnp.where(left & right, u[0] < 0.5, left)
        left_turn, right_turn = COLLISION_TURNS[self.turn]
        reflex_action = jnp.where(turn_right, right_turn, left_turn).astype(jnp.int32)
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

    def propose(self, params, state, senses, below, u):
        proposal = self.fn(params, senses, below, u)
        if not isinstance(proposal, Proposal):
            proposal = Proposal(*proposal)
        return proposal, state


def from_function(name: str, rank: int, fn: Callable, n_noise: int = 0, **numeric: float) -> FunctionReflex:
    """Wrap ``fn(params, senses, below, u) -> Proposal`` as a stateless RI (``below``: the
    action that would reach the actuators without it).

    ``numeric`` keyword arguments become its traced parameters (``params[name]``).
    """
    for key, value in numeric.items():
        _validate.number(f"reflex {name}.{key}", value)
    return FunctionReflex(name=name, rank=rank, fn=fn, n_noise=n_noise, numeric=tuple(sorted(numeric.items())))


_LF, _RF = ACTIONS.index("LF"), ACTIONS.index("RF")
_TURN_SIGN = np.asarray([-1, -1, 0, 1, 1], np.int32)  # L, LF turn left; RF, R turn right (numpy: no backend at import)


@struct.dataclass
class LightParams:
    detect: jnp.ndarray  # float32 [], a peripheral sensor detects light above this intensity
    reward: jnp.ndarray  # float32 [], R when the DA already moved the right way
    punishment: jnp.ndarray  # float32 [], R when the RI had to move it


def _peripheral_side(senses, detect):
    """(seen, side): whether L0 or L4 detects light, and -1 for L0 (left), +1 for L4."""
    light = senses["light_intensity"]
    left, right = light[0] > detect, light[-1] > detect
    side = jnp.where(left & (~right | (light[0] >= light[-1])), -1, 1)
    return left | right, side


#: How a light RI moves the vehicle (static): "nudge" (default) the DA's own action one
#: heading unit toward or away from the light (7.5.2: "if the DA persists in attempting to
#: move away from the light it can since the RI only jogs the vehicle controls"), or
#: "replace" it with a quarter turn (LF or RF) that way.
JOGS = ("replace", "nudge")


@dataclasses.dataclass(frozen=True)
class _LightReflex:
    """What the light RIs share: they act on light seen by the peripheral sensors L0, L4."""

    rank: int = 1
    detect: float = 0.0
    reward: float = 1.0
    punishment: float = -1.0
    jog: str = "nudge"
    name: str = "light"
    n_noise = 0
    needs_light = True

    def __post_init__(self):
        _validate.integer(f"reflex {self.name}.rank", self.rank, lo=1)
        _validate.choice(f"reflex {self.name}.jog", self.jog, JOGS)
        _validate.number(f"reflex {self.name}.detect", self.detect, 0.0, 1.0)
        _validate.number(f"reflex {self.name}.reward", self.reward, -1e6, 1e6)
        _validate.number(f"reflex {self.name}.punishment", self.punishment, -1e6, 1e6)

    def params(self) -> LightParams:
        return LightParams(
            detect=jnp.float32(self.detect), reward=jnp.float32(self.reward), punishment=jnp.float32(self.punishment)
        )

    def _jogged(self, below, direction):
        """The action after a jog one heading unit in `direction` (-1 left, +1 right)."""
        if self.jog == "nudge":
            return jnp.clip(below + direction, 0, len(ACTIONS) - 1).astype(jnp.int32)
        return jnp.where(direction < 0, _LF, _RF).astype(jnp.int32)


@dataclasses.dataclass(frozen=True)
class LightSeekingReflex(_LightReflex):
    """The light-seeking RI of vehicle 2 (7.5.1, App. D).

    When a peripheral light sensor (L0 or L4) detects light it jogs the vehicle one heading
    unit toward it: by default it nudges the DA's action (F becomes LF, R becomes RF for a
    light on the left); ``jog="replace"`` turns LF or RF instead (``JOGS``). If the DA was
    already turning that way the RI changes nothing on the actuators and sends ``reward``
    (+1); otherwise it jogs the vehicle and sends ``punishment`` (-1). App. D's 2-step buffer
    holds the signal until the learner uses it; here the engine delivers every reinforcement
    at the next step, which is that buffer.
    """

    def init(self):
        return _Empty()

    def propose(self, params: LightParams, state, senses, below, u):
        seen, side = _peripheral_side(senses, params.detect)
        already = jnp.asarray(_TURN_SIGN)[below] == side
        jog = self._jogged(below, side)
        proposal = Proposal(
            active=seen,
            action=jnp.where(already, below, jog).astype(jnp.int32),
            reinforcement=jnp.where(already, params.reward, params.punishment).astype(jnp.float32),
            preempts=seen & ~already,
        )
        return proposal, state


@struct.dataclass
class AvoidState:
    history: jnp.ndarray  # float32 [2], total light intensity 2 steps and 1 step ago
    steps: jnp.ndarray  # int32 [], steps seen so far (the first two have no history)


#: What the light-avoiding RI reinforces (static). "own-move" (default; 7.6.2: the RI is "to
#: punish a DA which attempts to move towards it of its own accord. Positive reinforcement is
#: employed if the vehicle moves away from detected light on its own"): vehicle 2's policy
#: reversed, +1 when the DA was already turning away from peripheral light, -1 when it had to
#: be jogged. "light-change" (App. D, vehicle 3, read literally): the sign of the fall in the
#: light reading over 2 time steps, whoever moved, so a jog is rewarded two steps later.
AVOID_REINFORCEMENTS = ("own-move", "light-change")


@dataclasses.dataclass(frozen=True)
class LightAvoidingReflex(_LightReflex):
    """The light-avoiding RI of vehicle 3 (7.6.2, App. D).

    Jogs the vehicle away from light detected by L0 or L4 unless the DA is already turning
    away. With ``reinforce="own-move"`` (default) it reinforces the DA's own move as the
    light-seeking RI does, reversed: ``reward`` (+1) if the DA was already turning away,
    ``punishment`` (-1) if it had to be jogged. With ``"light-change"`` its reinforcement is
    measured over 2 time steps: ``reward`` if the light reading (the ring's total intensity)
    fell, ``punishment`` if it rose, nothing if it did not change.
    """

    name: str = "light-avoid"
    reinforce: str = "own-move"

    def __post_init__(self):
        super().__post_init__()
        _validate.choice(f"reflex {self.name}.reinforce", self.reinforce, AVOID_REINFORCEMENTS)

    def init(self) -> AvoidState:
        return AvoidState(history=jnp.zeros(2, jnp.float32), steps=jnp.int32(0))

    def propose(self, params: LightParams, state: AvoidState, senses, below, u):
        seen, side = _peripheral_side(senses, params.detect)
        already = jnp.asarray(_TURN_SIGN)[below] == -side
        jogging = seen & ~already
        total = senses["light_intensity"].sum()
        if self.reinforce == "own-move":
            active = seen
            reinforcement = jnp.where(already, params.reward, params.punishment)
        else:
            change = jnp.where(state.steps >= 2, total - state.history[0], 0.0)
            active = jogging | (change != 0)
            reinforcement = jnp.where(change < 0, params.reward, jnp.where(change > 0, params.punishment, 0.0))
        proposal = Proposal(
            active=active,
            action=jnp.where(jogging, self._jogged(below, -side), below).astype(jnp.int32),
            reinforcement=reinforcement.astype(jnp.float32),
            preempts=jogging,
        )
        new_state = AvoidState(history=jnp.stack([state.history[1], total]), steps=state.steps + 1)
        return proposal, new_state


#: What a trained-DA RI's input group reads where the vehicle has no sensor for it (static):
#: "zeros", no signal on any of its units; "dark", each ring sensor's farthest level (what a
#: sensor present that sees nothing reads: the light ring's "far").
UNSENSED_READS = ("zeros", "dark")


@dataclasses.dataclass(frozen=True)
class PolicyReflex:
    """A trained DA acting as an RI (7.7.2, vehicle 4): see :func:`from_policy`."""

    learner: Any
    inputs: tuple[str, ...]
    trained_on: tuple = ()
    rank: int = 1
    punishment: float = -1.0
    name: str = "teacher"
    unsensed: tuple[str, ...] = ()
    unsensed_reads: str = "zeros"
    n_noise = 0

    def __post_init__(self):
        _validate.integer(f"reflex {self.name}.rank", self.rank, lo=1)
        _validate.number(f"reflex {self.name}.punishment", self.punishment, -1e6, 1e6)
        if not isinstance(self.inputs, tuple) or not self.inputs or any(n not in INPUT_SIZES for n in self.inputs):
            raise ValueError(f"reflex {self.name}.inputs: {self.inputs!r}; each must be one of {sorted(INPUT_SIZES)}")
        if not isinstance(self.unsensed, tuple) or any(n not in self.inputs for n in self.unsensed):
            raise ValueError(
                f"reflex {self.name}.unsensed: {self.unsensed!r}; each must be one of its inputs {self.inputs}"
            )
        _validate.choice(f"reflex {self.name}.unsensed_reads", self.unsensed_reads, UNSENSED_READS)
        if not isinstance(self.trained_on, tuple):
            raise ValueError(f"reflex {self.name}.trained_on: expected a tuple of (VehicleConfig, steps) pairs")
        for i, phase in enumerate(self.trained_on):
            if not (isinstance(phase, tuple) and len(phase) == 2 and hasattr(phase[0], "da_inputs")):
                raise ValueError(f"reflex {self.name}.trained_on[{i}]: expected a (VehicleConfig, steps) pair")
            _validate.integer(f"reflex {self.name}.trained_on[{i}].steps", phase[1], lo=1)
            if phase[0].learner != self.learner:
                raise ValueError(
                    f"reflex {self.name}.trained_on[{i}]: its DA {phase[0].learner} is not this RI's "
                    f"learner {self.learner}"
                )
            if tuple(phase[0].da_inputs) != self.inputs:
                raise ValueError(
                    f"reflex {self.name}.inputs: {self.inputs} differ from the inputs "
                    f"{tuple(phase[0].da_inputs)} of trained_on[{i}]"
                )

    @property
    def needs_light(self) -> bool:
        return "light" in self.inputs and "light" not in self.unsensed

    @property
    def n_inputs(self) -> int:
        return sum(INPUT_SIZES[name] for name in self.inputs)

    def params(self):
        return {"punishment": jnp.float32(self.punishment)}

    def init(self):
        raise ValueError(
            f"reflex {self.name}: its state is a trained DA's, made by the engine "
            "(trained_on) or given to ridax.run(..., policy_states=)"
        )

    def _reading(self, senses, name):
        if name not in self.unsensed:
            return senses[name]
        if self.unsensed_reads == "zeros" or name == "sonar_near":  # sonar_near's nothing-near is 0
            return jnp.zeros(INPUT_SIZES[name], jnp.float32)
        return jnp.tile(jnp.eye(N_LEVELS, dtype=jnp.float32)[N_LEVELS - 1], N_RING)  # every sensor far

    def propose(self, params, state, senses, below, u):
        action = self.learner.act(state, jnp.concatenate([self._reading(senses, name) for name in self.inputs]))
        differs = action != below
        return Proposal(
            active=differs,
            action=action,
            reinforcement=jnp.where(differs, params["punishment"], 0.0).astype(jnp.float32),
            preempts=differs,
        ), state


def from_policy(
    trained_on=(),
    learner=None,
    inputs=None,
    rank: int = 1,
    punishment: float = -1.0,
    name: str = "teacher",
    unsensed=(),
    unsensed_reads: str = "zeros",
) -> PolicyReflex:
    """A trained DA wrapped as an RI (7.7.2).

    Either the engine trains it per seed inside the same compiled program on `trained_on`
    ((config, steps), ...; `learner` and `inputs` default to the first phase's), or, with no
    `trained_on`, you give `learner` and `inputs` and pass its trained states (a leading seed
    axis, e.g. ``result.final.learner`` or a loaded checkpoint) to
    ``ridax.run(config, ..., policy_states={name: states})``. It acts greedily (no noise, no
    learning) on its own ``inputs``. When the apprentice's action differs it takes control and
    sends ``punishment`` and, through the engine's ``teacher`` signal, the action it took: the
    supervised target of App. D's comparator. ``unsensed``: input groups it was trained on that
    this vehicle has no sensor for (7.7.2: "Whiskers and sonar were the only sensors employed");
    they read ``unsensed_reads`` (:data:`UNSENSED_READS`) instead.
    """
    trained_on = tuple(trained_on)
    if trained_on:
        first = trained_on[0][0] if isinstance(trained_on[0], tuple) and trained_on[0] else None
        if not hasattr(first, "learner"):
            raise ValueError(f"reflex {name}.trained_on[0]: expected a (VehicleConfig, steps) pair")
        learner = learner if learner is not None else first.learner
        inputs = inputs if inputs is not None else first.da_inputs
    elif learner is None or inputs is None:
        raise ValueError(
            f"reflex {name}: without trained_on, give the learner and inputs of the trained DA "
            "you will pass to ridax.run(..., policy_states=)"
        )
    return PolicyReflex(
        learner=learner,
        inputs=tuple(inputs),
        trained_on=trained_on,
        rank=rank,
        punishment=punishment,
        name=name,
        unsensed=tuple(unsensed),
        unsensed_reads=unsensed_reads,
    )
