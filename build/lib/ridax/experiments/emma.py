"""The EMMA robots (App. B) as reusable RIs in the grid arena.

The EMMAs (Electro-Mechanical Mobile Animats) were reflex-only robots built before RIDA; each
of their reflexes is an RI here (``ridax.reflexes`` explains the interface), to stand alone or
over a learning DA:

- :class:`WanderReflex`: the "bit of entropy" that makes an EMMA wander (unequal motors; EMMA II
  "liked to move slightly left").
- :class:`EmmaIReflex` (EMMA I, foraging): Braitenberg's crossed connections turn it toward the
  light, and the shadow under the light stops it there.
- :class:`EmmaIIReflex` (EMMA II, following): a whisker touch cuts the opposite motor (it turns
  away one heading unit), a head-on touch swings it round a corner, and a head-on touch in a
  blind alley reverses it.
- :class:`EmmaII5Reflex` (EMMA II.5, switching): an energy level drained by wandering (EMMA II)
  and recharged by feeding (EMMA I, in the shadow), switched by a hysteresis loop.
- :class:`FlashReflex` (EMMA III, defence): a touch by a predator fires the flash, which drives
  it off.

The world features they need are data: a map's ``H`` cells are the shadow, a
:class:`ridax.worlds.grid.world.Predator` (``VehicleConfig.predator``) the moving predator.
:func:`emma_config` builds the four robots (and a comparison vehicle for each) in the EMMA
arena (:func:`emma_arena`).
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np
from flax import struct

from ridax import _validate
from ridax.core.types import Proposal
from ridax.runner.engine import Agent, VehicleConfig
from ridax.learners.base import Forward
from ridax.worlds.grid.reflexes import CollisionReflex
from ridax.worlds.grid import arena as arena_lib
from ridax.worlds.grid.arena import ACTIONS, N_ACTIONS
from ridax.worlds.grid.sensors import N_LEVELS, N_RING
from ridax.worlds.grid.world import FLASH, STAY, GridWorld, Predator

_L, _R = ACTIONS.index("L"), ACTIONS.index("R")


@struct.dataclass
class _Empty:
    pass


def _need(senses, name: str, reflex: str, what: str):
    if name not in senses:  # a static check on the world's senses, before tracing
        raise ValueError(f"reflex {reflex}: needs senses[{name!r}], {what}")
    return senses[name]


# --- wandering ----------------------------------------------------------------------------

#: The wanderer's default move probabilities over L, LF, F, RF, R: mostly forward, drifting
#: left (App. B: "EMMA II liked to move slightly left").
LEFT_DRIFT = (0.0, 0.3, 0.65, 0.05, 0.0)


@struct.dataclass
class WanderParams:
    cumulative: jnp.ndarray  # float32 [5], the cumulative move probabilities


@dataclasses.dataclass(frozen=True)
class WanderReflex:
    """Always active: a random move drawn from ``probs`` (over L, LF, F, RF, R), sending
    ``reinforcement`` (0). The lowest-ranked RI of an EMMA, its unequal motors (App. B)."""

    rank: int = 1
    probs: tuple = LEFT_DRIFT
    reinforcement: float = 0.0
    name: str = "wander"
    n_noise = 1

    def __post_init__(self):
        _validate.integer(f"reflex {self.name}.rank", self.rank, lo=1)
        probs = tuple(self.probs) if isinstance(self.probs, (tuple, list)) else ()
        if len(probs) != N_ACTIONS:
            raise ValueError(f"reflex {self.name}.probs: expected {N_ACTIONS} probabilities, got {self.probs!r}")
        for i, p in enumerate(probs):
            _validate.number(f"reflex {self.name}.probs[{i}]", p, 0.0, 1.0)
        if abs(sum(probs) - 1.0) > 1e-6:
            raise ValueError(f"reflex {self.name}.probs: {probs} sum to {sum(probs)}, not 1")
        object.__setattr__(self, "probs", tuple(float(p) for p in probs))
        _validate.number(f"reflex {self.name}.reinforcement", self.reinforcement, -1e6, 1e6)

    def params(self) -> WanderParams:
        return WanderParams(cumulative=jnp.asarray(np.cumsum(self.probs), jnp.float32))

    def init(self):
        return _Empty()

    def propose(self, params: WanderParams, state, senses, below, u):
        action = jnp.minimum((u[0] >= params.cumulative).sum(), N_ACTIONS - 1).astype(jnp.int32)
        return Proposal(active=jnp.bool_(True), action=action, reinforcement=jnp.float32(self.reinforcement)), state


# --- EMMA I: foraging ---------------------------------------------------------------------


@struct.dataclass
class EmmaIParams:
    detect: jnp.ndarray  # float32 [], a photo-resistor drives its motor above this intensity
    reinforcement: jnp.ndarray  # float32 [], R sent when it acts


def _forage(detect, senses, reflex: str):
    """(active, action, stopped): EMMA I's circuit (App. B figs. B-3 .. B-5)."""
    light = _need(senses, "light_intensity", reflex, "a light in the arena")
    shaded = _need(senses, "shadow", reflex, "a map with shadow cells 'H' under the light")
    # Crossed connections: sensor k of the ring (at k - 2 heading units) speeds the motor on
    # the other side, so the brightest sensor turns the vehicle its way: action k turns k - 2.
    seen = light.max() > detect
    toward = jnp.argmax(light).astype(jnp.int32)
    # Under the light the panel shades the photo-resistors: no current, the motors stop.
    return seen | shaded, jnp.where(shaded, STAY, toward).astype(jnp.int32), shaded


@dataclasses.dataclass(frozen=True)
class EmmaIReflex:
    """EMMA I (App. B, foraging): turns toward the ring sensor that reads the most light
    (Braitenberg's crossed connections: action k for sensor k) when one reads above
    ``detect``, and STAYs on a shadow cell (``senses["shadow"]``): there the solar panel
    shades its photo-resistors, so it stops directly under the light. Inactive when it sees
    no light and is not in the shadow. Needs a light and a map with ``H`` cells."""

    rank: int = 2
    detect: float = 0.0
    reinforcement: float = 0.0
    name: str = "emma-i"
    n_noise = 0
    needs_light = True

    def __post_init__(self):
        _validate.integer(f"reflex {self.name}.rank", self.rank, lo=1)
        _validate.number(f"reflex {self.name}.detect", self.detect, 0.0, 1.0)
        _validate.number(f"reflex {self.name}.reinforcement", self.reinforcement, -1e6, 1e6)

    def params(self) -> EmmaIParams:
        return EmmaIParams(detect=jnp.float32(self.detect), reinforcement=jnp.float32(self.reinforcement))

    def init(self):
        return _Empty()

    def propose(self, params: EmmaIParams, state, senses, below, u):
        active, action, stopped = _forage(params.detect, senses, self.name)
        return Proposal(active=active, action=action, reinforcement=params.reinforcement, preempts=stopped), state


# --- EMMA II: following -------------------------------------------------------------------


@struct.dataclass
class EmmaIIParams:
    reverse_steps: jnp.ndarray  # int32 [], steps of R turns that reverse it out of a blind alley
    reinforcement: jnp.ndarray  # float32 [], R sent on a touch


@struct.dataclass
class EmmaIIState:
    hold: jnp.ndarray  # int32 [], further steps of the reversal


def _follow(reverse_steps, hold, senses, below):
    """(active, action, preempts, fired, hold'): EMMA II's whiskers (App. B figs. B-8 .. B-10).

    The front whiskers test the move from below; the side sensors are the sonar's S0 and S4
    reading "near" (a wall in the next cell to the left or right).
    """
    left, right = senses["whiskers"][0], senses["whiskers"][1]
    near = senses["sonar"].reshape(N_RING, N_LEVELS)[:, 0] > 0.5
    left_side, right_side = near[0], near[-1]
    head_on = left & right
    # Both front switches at once between two walls: the blind alley; reverse the right
    # track (R turns) for reverse_steps steps, turning it round.
    alley = head_on & left_side & right_side
    # A touch on one side cuts the other side's motor: one heading unit away from the wall.
    away = jnp.clip(jnp.where(left, below + 1, below - 1), 0, N_ACTIONS - 1)
    # Head-on at a corner the more sensitive left whisker cuts the right motor first and it
    # swings right round the corner; left only when the wall is on its right alone.
    corner = jnp.where(right_side & ~left_side, _L, _R)
    holding = hold > 0
    action = jnp.where(holding | alley, _R, jnp.where(head_on, corner, away)).astype(jnp.int32)
    fired = (left | right) & ~holding
    new_hold = jnp.where(fired & alley, reverse_steps - 1, jnp.maximum(hold - 1, 0)).astype(jnp.int32)
    return holding | fired, action, holding, fired, new_hold


@dataclasses.dataclass(frozen=True)
class EmmaIIReflex:
    """EMMA II (App. B, wall following and wandering), on the whiskers' test of the move from
    below (``senses["whiskers"]``) and the side sonar (S0, S4 near):

    - one whisker touches: the opposite motor is cut, so the move turns one heading unit away
      (LF becomes F for a wall on the left); with the wanderer's left drift it comes back to
      the wall, and so follows it;
    - both (head-on, a wall or corner ahead): a quarter turn right round the corner (left
      when only its right side is against a wall);
    - both, with walls on both sides (a blind alley): R turns for ``reverse_steps`` steps
      (held, preempting), which turn it round.

    Inactive without a touch, so a lower RI (the wanderer) moves it. Sends ``reinforcement``
    on a touch, 0 while it holds.
    """

    rank: int = 2
    reverse_steps: int = 2
    reinforcement: float = 0.0
    name: str = "emma-ii"
    n_noise = 0

    def __post_init__(self):
        _validate.integer(f"reflex {self.name}.rank", self.rank, lo=1)
        _validate.integer(f"reflex {self.name}.reverse_steps", self.reverse_steps, lo=1, hi=10_000)
        _validate.number(f"reflex {self.name}.reinforcement", self.reinforcement, -1e6, 1e6)

    def params(self) -> EmmaIIParams:
        return EmmaIIParams(reverse_steps=jnp.int32(self.reverse_steps), reinforcement=jnp.float32(self.reinforcement))

    def init(self) -> EmmaIIState:
        return EmmaIIState(hold=jnp.int32(0))

    def propose(self, params: EmmaIIParams, state: EmmaIIState, senses, below, u):
        active, action, preempts, fired, hold = _follow(params.reverse_steps, state.hold, senses, below)
        proposal = Proposal(
            active=active,
            action=action,
            reinforcement=jnp.where(fired, params.reinforcement, 0.0).astype(jnp.float32),
            preempts=preempts,
        )
        return proposal, EmmaIIState(hold=hold)


# --- EMMA II.5: switching -----------------------------------------------------------------


@struct.dataclass
class EmmaII5Params:
    low: jnp.ndarray  # float32 [], it starts feeding once its energy is at or below this
    high: jnp.ndarray  # float32 [], it stops feeding once its energy is at or above this
    drain: jnp.ndarray  # float32 [], energy used per step of wandering
    charge: jnp.ndarray  # float32 [], energy gained per step of feeding in the shadow
    detect: jnp.ndarray  # float32 [], EMMA I's light threshold
    reverse_steps: jnp.ndarray  # int32 [], EMMA II's reversal
    reinforcement: jnp.ndarray  # float32 [], R sent when a whisker fires or it forages


@struct.dataclass
class EmmaII5State:
    energy: jnp.ndarray  # float32 [], the primary cells' charge, 0..1
    feeding: jnp.ndarray  # bool [], the relays' position: feeding (EMMA I) or wandering (EMMA II)
    hold: jnp.ndarray  # int32 [], EMMA II's reversal


@dataclasses.dataclass(frozen=True)
class EmmaII5Reflex:
    """EMMA II.5 (App. B, switching behaviour): EMMA II's wandering and EMMA I's feeding, the
    relays switched by the energy level with a hysteresis loop.

    Each step the relays first switch: a wandering vehicle starts feeding when its energy is
    at or below ``low``; a feeding one goes back to wandering when it is at or above ``high``;
    in between it keeps its mode. Wandering, it acts as :class:`EmmaIIReflex` and uses
    ``drain`` per step. Feeding, it forages as :class:`EmmaIReflex` (its whiskers still act
    when it sees no light), uses nothing (the motors run on the secondary cells) and gains
    ``charge`` per step in the shadow under the light. Energy stays in [0, 1], from ``energy``.
    """

    rank: int = 2
    low: float = 0.3
    high: float = 0.9
    drain: float = 0.01
    charge: float = 0.05
    energy: float = 1.0
    detect: float = 0.0
    reverse_steps: int = 2
    reinforcement: float = 0.0
    name: str = "emma-ii.5"
    n_noise = 0
    needs_light = True

    def __post_init__(self):
        _validate.integer(f"reflex {self.name}.rank", self.rank, lo=1)
        _validate.number(f"reflex {self.name}.low", self.low, 0.0, 1.0)
        _validate.number(f"reflex {self.name}.high", self.high, 0.0, 1.0)
        if not self.low < self.high:
            raise ValueError(f"reflex {self.name}.high: {self.high} must be above low ({self.low})")
        _validate.number(f"reflex {self.name}.drain", self.drain, 0.0, 1.0, lo_open=True)
        _validate.number(f"reflex {self.name}.charge", self.charge, 0.0, 1.0, lo_open=True)
        _validate.number(f"reflex {self.name}.energy", self.energy, 0.0, 1.0)
        _validate.number(f"reflex {self.name}.detect", self.detect, 0.0, 1.0)
        _validate.integer(f"reflex {self.name}.reverse_steps", self.reverse_steps, lo=1, hi=10_000)
        _validate.number(f"reflex {self.name}.reinforcement", self.reinforcement, -1e6, 1e6)

    def params(self) -> EmmaII5Params:
        f32 = jnp.float32
        return EmmaII5Params(
            low=f32(self.low),
            high=f32(self.high),
            drain=f32(self.drain),
            charge=f32(self.charge),
            detect=f32(self.detect),
            reverse_steps=jnp.int32(self.reverse_steps),
            reinforcement=f32(self.reinforcement),
        )

    def init(self) -> EmmaII5State:
        return EmmaII5State(energy=jnp.float32(self.energy), feeding=jnp.bool_(False), hold=jnp.int32(0))

    def propose(self, params: EmmaII5Params, state: EmmaII5State, senses, below, u):
        feeding = jnp.where(state.feeding, state.energy < params.high, state.energy <= params.low)
        seeks, seek_action, stopped = _forage(params.detect, senses, self.name)
        follows, follow_action, holding, fired, hold = _follow(params.reverse_steps, state.hold, senses, below)
        forage = feeding & seeks
        gain = jnp.where(feeding, jnp.where(senses["shadow"], params.charge, 0.0), -params.drain)
        proposal = Proposal(
            active=forage | follows,
            action=jnp.where(forage, seek_action, follow_action).astype(jnp.int32),
            reinforcement=jnp.where(forage | fired, params.reinforcement, 0.0).astype(jnp.float32),
            preempts=jnp.where(forage, stopped, holding),
        )
        new_state = EmmaII5State(
            energy=jnp.clip(state.energy + gain, 0.0, 1.0).astype(jnp.float32),
            feeding=feeding,
            hold=jnp.where(forage, 0, hold).astype(jnp.int32),
        )
        return proposal, new_state


# --- EMMA III: defence --------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class FlashReflex:
    """EMMA III (App. B, the "photo-pine"): when the predator touches one of its contact
    switches (``senses["predator"]``) it fires the flash (the FLASH action: it stays, and the
    world drives the predator off, ``Predator.away``), preempting, and sends ``reinforcement``.
    Needs a vehicle with a predator."""

    rank: int = 3
    reinforcement: float = 0.0
    name: str = "flash"
    n_noise = 0

    def __post_init__(self):
        _validate.integer(f"reflex {self.name}.rank", self.rank, lo=1)
        _validate.number(f"reflex {self.name}.reinforcement", self.reinforcement, -1e6, 1e6)

    def params(self):
        return {"reinforcement": jnp.float32(self.reinforcement)}

    def init(self):
        return _Empty()

    def propose(self, params, state, senses, below, u):
        touched = _need(senses, "predator", self.name, "a vehicle with a predator (VehicleConfig.predator)")
        return Proposal(
            active=touched,
            action=jnp.int32(FLASH),
            reinforcement=jnp.where(touched, params["reinforcement"], 0.0).astype(jnp.float32),
            preempts=touched,
        ), state


# --- the robots ---------------------------------------------------------------------------


def emma_arena() -> arena_lib.Arena:
    """The EMMA arena (``envs/arenas/emma.txt``): 12 x 14, the light at (3, 3) in a 3 x 3
    shadow, an obstacle in row 7 and a blind alley in column 11 (rows 9..11)."""
    return arena_lib.load("emma")


def patrol_loop(top: int, left: int, bottom: int, right: int) -> tuple[tuple[int, int], ...]:
    """The cells of a rectangle's edge, clockwise from (top, left): a predator's loop."""
    cells = [(top, c) for c in range(left, right + 1)]
    cells += [(r, right) for r in range(top + 1, bottom + 1)]
    cells += [(bottom, c) for c in range(right - 1, left - 1, -1)]
    cells += [(r, left) for r in range(bottom - 1, top, -1)]
    return tuple(cells)


#: EMMA III's cat in the EMMA arena: a loop one cell in from the top and left walls.
PATROL = Predator(path=patrol_loop(1, 1, 6, 12), away=100)

ROBOTS = ("I", "II", "II.5", "III")


def emma_config(
    robot: str,
    ri: bool = True,
    arena: arena_lib.Arena | None = None,
    start=None,
    predator: Predator | None = None,
    **reflex_options,
) -> VehicleConfig:
    """An EMMA (App. B) in the grid: a DA that goes forward under the wanderer (rank 1) and
    the robot's RIs. ``ri=False`` gives the comparison vehicle its test measures against.

    - "I": :class:`EmmaIReflex` (rank 2); without: the wanderer alone.
    - "II": :class:`EmmaIIReflex` (rank 2); without: the wanderer under the collision RI
      (a quarter turn away, ``ridax.reflexes.CollisionReflex``).
    - "II.5": :class:`EmmaII5Reflex` (rank 2); without: EMMA II.
    - "III": EMMA II and :class:`FlashReflex` (rank 3), with ``predator`` (default
      :data:`PATROL`); without: EMMA II and the same predator.

    ``arena``: default :func:`emma_arena`; ``start``: a pose, or None for a random free pose per
    seed; ``reflex_options``: keyword arguments for the robot's own RI (``EmmaII5Reflex(low=...)``).
    """
    _validate.choice("robot", robot, ROBOTS)
    layout = arena if arena is not None else emma_arena()
    wander = WanderReflex(rank=1)
    kinds = {"I": EmmaIReflex, "II": EmmaIIReflex, "II.5": EmmaII5Reflex, "III": FlashReflex}
    own = kinds[robot](**reflex_options)
    if robot == "III":
        reflexes = (wander, EmmaIIReflex(rank=2)) + ((own,) if ri else ())
        predator = predator if predator is not None else PATROL
    elif ri:
        reflexes = (wander, own)
    else:
        reflexes = (wander,) + {"I": (), "II": (CollisionReflex(rank=2),), "II.5": (EmmaIIReflex(rank=2),)}[robot]
    suffix = "" if ri else "-no-ri"
    return VehicleConfig(
        name=f"emma-{robot.lower()}{suffix}",
        world=GridWorld(layout, start=start, predator=predator),
        agent=Agent(learner=Forward(), reflexes=reflexes),
    )
