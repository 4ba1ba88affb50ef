"""The walker's reflexive instructors (thesis 5.3.3-5.3.9), over the two drive commands.

An action is float32 [2] (left, right drive train). Both RIs implement
:class:`ridax.core.Reflex`, so the core's cascade and precedence masking run them.

**The whisker RI** (5.3.4) fires when a whisker touches and, like the thesis's RC circuit,
holds for ``sustain`` seconds after the last touch. Its wiring is a traced parameter, so the
five strategies of Tables 5-1 to 5-5 share one compiled program:

- ``"none"`` (strategy 1): never acts.
- ``"shunted"`` (2, 3): "whatever the legs were doing on this side of the vehicle, do the
  opposite on the other side": a left touch drives the right train at minus the command
  reaching the left one (and a right touch the left train at minus the right one). The
  driver's own power is what is reversed, so releasing the controls stops the walker.
- ``"cross"`` (4, 5): "whatever side comes in contact with an obstacle, have the other
  side's legs back up", with extra power from the vehicle's own supply: the other train
  runs in reverse at ``backup``, whatever the driver commands; the driver keeps the rest.

A touch of both whiskers engages both sides (the walker backs up). The RI sends
``reinforcement`` on every step a whisker touches, and 0 while it only holds.

**The light-seeking RI** (5.3.7) is a comparator: once a light bank's reading passes
``threshold`` (and the other bank's), it powers the drive train farthest from the light at
``power`` and cuts the near one to ``near``, jogging the walker toward the light. It holds
nothing: once the light is ahead the blinders hide it and control returns. Ranked below
the whisker RI, both coexist on one vehicle (5.3.9).
"""

from __future__ import annotations

import dataclasses
import math

import jax.numpy as jnp
from flax import struct

from ridax import _validate
from ridax.core.types import Proposal

WIRINGS = ("none", "shunted", "cross")
#: The thesis's five strategies (Tables 5-1..5-5): wiring and sustain (s). "Short" is < 1 s
#: in the text (an RC constant); 0.15 s is the walker objective's choice on calibration seeds
#: (``scripts/choose_walker_readings.py``; 0.5 s before). "Long" is "about 1.5 seconds".
STRATEGIES = {
    1: ("none", 0.0),
    2: ("shunted", 0.15),
    3: ("shunted", 1.5),
    4: ("cross", 0.15),
    5: ("cross", 1.5),
}


#: The walker's turn in place (one train full forward, the other full reverse), rad/s,
#: measured on the packaged body (2.72-2.75 over three seeds); one train full reverse and
#: the other stopped turns it half as fast (1.33-1.35).
TURN_RATE = 2.7


@dataclasses.dataclass(frozen=True)
class Readings:
    """The open readings of the five strategies (named options, measured in
    ``scripts/walker_readings.py``): the short and long sustain (s) and the cross-connection's
    reverse speed (1: full power, the text's "force the other side's legs to back-up").

    The sustain sets the turn each activation makes. The strategies were designed to "break
    contact with the surface the sensors contacted" and "veer the vehicle to one side" (5.3.4);
    the RI holds while the whisker touches and for the sustain after ("a brief "sustain" period
    governed by the RC constant of the circuit (< 1 sec)", 5.3.4; strategy 3's "about 1.5
    seconds"), reversing one train. The walker turns in place at about :data:`TURN_RATE` (2.7
    rad/s) when the other train walks forward at full, half that when it stands, so a 0.5 s
    sustain veers it some 40-80 degrees past the touch, 0.15 s (``short``, the default) some
    12-23 degrees, and 1.5 s (``long``) 115-230 degrees. The thesis's conclusion: "A short
    sustain period tends to be quite helpful" (5.3.6); 0.15 s, the walker objective's choice
    among 0.15, 0.3 and 0.5, is our reading of "< 1 sec".
    """

    short: float = STRATEGIES[2][1]
    long: float = STRATEGIES[3][1]
    backup: float = 1.0

    def __post_init__(self):
        check_sustain(self.short, "short sustain")
        check_sustain(self.long, "long sustain")
        _validate.number("backup", self.backup, 0.0, 1.0)

    def sustain(self, strategy: int) -> float:
        return 0.0 if strategy == 1 else (self.short if strategy in (2, 4) else self.long)


def check_strategy(strategy) -> int:
    if isinstance(strategy, bool) or not isinstance(strategy, int) or strategy not in STRATEGIES:
        raise ValueError(f"strategy: {strategy!r}; expected 1 to 5 (1 none, 2-3 shunted, 4-5 cross-connected)")
    return strategy


@struct.dataclass
class WhiskerParams:
    wiring: jnp.ndarray  # int32 [], index into WIRINGS
    sustain: jnp.ndarray  # float32 [], seconds held after the last touch
    backup: jnp.ndarray  # float32 [], the cross-connection's reverse speed (0..1)
    reinforcement: jnp.ndarray  # float32 [], R sent while a whisker touches


@struct.dataclass
class WhiskerState:
    hold: jnp.ndarray  # float32 [2], seconds each side's circuit still holds (left, right whisker)


@dataclasses.dataclass(frozen=True)
class WhiskerReflex:
    """The collision-avoidance RI of 5.3.4. ``dt``: seconds per control step (the env's)."""

    wiring: str = "cross"
    sustain: float = STRATEGIES[4][1]
    dt: float = 0.02
    backup: float = 1.0
    reinforcement: float = -1.0
    rank: int = 2
    name: str = "whiskers"
    n_noise = 0

    def __post_init__(self):
        _validate.choice(f"reflex {self.name}.wiring", self.wiring, WIRINGS)
        check_sustain(self.sustain, f"reflex {self.name}.sustain")
        _validate.number(f"reflex {self.name}.dt", self.dt, 1e-6, 10.0)
        _validate.number(f"reflex {self.name}.backup", self.backup, 0.0, 1.0)
        _validate.number(f"reflex {self.name}.reinforcement", self.reinforcement, -1e6, 1e6)
        _validate.integer(f"reflex {self.name}.rank", self.rank, lo=1)

    @classmethod
    def strategy(cls, number: int, readings: Readings | None = None, **kwargs) -> WhiskerReflex:
        """The RI of the thesis's strategy ``number`` (1-5; see :data:`STRATEGIES`), under
        ``readings`` (default :class:`Readings`: 0.15 s / 1.5 s, full-power backup)."""
        readings = readings or Readings()
        wiring, _ = STRATEGIES[check_strategy(number)]
        return cls(wiring=wiring, sustain=readings.sustain(number), backup=readings.backup, **kwargs)

    def params(self) -> WhiskerParams:
        return WhiskerParams(
            wiring=jnp.int32(WIRINGS.index(self.wiring)),
            sustain=jnp.float32(self.sustain),
            backup=jnp.float32(self.backup),
            reinforcement=jnp.float32(self.reinforcement),
        )

    def init(self) -> WhiskerState:
        return WhiskerState(hold=jnp.zeros(2, jnp.float32))

    def propose(self, params: WhiskerParams, state: WhiskerState, senses, below, u):
        touch = senses["whiskers"]  # bool [2]: left, right
        wired = params.wiring > 0
        # Holding counts down from the last touch; a step is engaged while touching or holding.
        engaged = wired & (touch | (state.hold > 0.5 * self.dt))
        hold = jnp.where(touch, params.sustain, jnp.maximum(state.hold - self.dt, 0.0))
        cross = params.wiring == 2
        # A left touch drives the right train, a right touch the left one.
        reverse_right = jnp.where(cross, -params.backup, -below[0])
        reverse_left = jnp.where(cross, -params.backup, -below[1])
        action = jnp.stack(
            [jnp.where(engaged[1], reverse_left, below[0]), jnp.where(engaged[0], reverse_right, below[1])]
        ).astype(jnp.float32)
        proposal = Proposal(
            active=engaged.any(),
            action=action,
            reinforcement=jnp.where(wired & touch.any(), params.reinforcement, 0.0).astype(jnp.float32),
        )
        return proposal, WhiskerState(hold=jnp.where(wired, hold, 0.0).astype(jnp.float32))


def check_sustain(sustain, where: str = "sustain") -> float:
    if isinstance(sustain, bool) or not isinstance(sustain, (int, float)) or not math.isfinite(sustain):
        raise ValueError(f"{where}: {sustain!r}; expected a number of seconds")
    if sustain < 0:
        raise ValueError(f"{where}: {sustain}; a sustain time cannot be negative")
    return float(sustain)


@struct.dataclass
class LightSeekParams:
    threshold: jnp.ndarray  # float32 [], reading a bank must pass
    power: jnp.ndarray  # float32 [], the far train's speed
    near: jnp.ndarray  # float32 [], the near train's speed
    reinforcement: jnp.ndarray  # float32 []


@struct.dataclass
class _Stateless:
    pass


@dataclasses.dataclass(frozen=True)
class LightSeekingReflex:
    """The comparator light-seeking RI of 5.3.7 (no sustain)."""

    threshold: float = 0.2
    power: float = 1.0
    near: float = 0.0
    reinforcement: float = 0.0
    rank: int = 1
    name: str = "light"
    n_noise = 0

    def __post_init__(self):
        _validate.number(f"reflex {self.name}.threshold", self.threshold, 0.0, 1e6)
        _validate.number(f"reflex {self.name}.power", self.power, -1.0, 1.0)
        _validate.number(f"reflex {self.name}.near", self.near, -1.0, 1.0)
        _validate.number(f"reflex {self.name}.reinforcement", self.reinforcement, -1e6, 1e6)
        _validate.integer(f"reflex {self.name}.rank", self.rank, lo=1)

    def params(self) -> LightSeekParams:
        return LightSeekParams(
            threshold=jnp.float32(self.threshold),
            power=jnp.float32(self.power),
            near=jnp.float32(self.near),
            reinforcement=jnp.float32(self.reinforcement),
        )

    def init(self):
        return _Stateless()

    def propose(self, params: LightSeekParams, state, senses, below, u):
        left, right = senses["light"][0], senses["light"][1]
        seen = jnp.maximum(left, right) > params.threshold
        light_left = left >= right
        # The far train gets power, the near one is cut: a jog toward the light.
        action = jnp.where(light_left, jnp.stack([params.near, params.power]), jnp.stack([params.power, params.near]))
        proposal = Proposal(
            active=seen,
            action=jnp.where(seen, action, below).astype(jnp.float32),
            reinforcement=jnp.where(seen, params.reinforcement, 0.0).astype(jnp.float32),
        )
        return proposal, state
