"""Simulated drivers: stochastic lane-followers in place of the thesis's four people (5.3.5).

A driver steers toward the course's centre line and along it:

    steer  = -lateral_gain * lateral - heading_gain * heading_error + turn + wobble + lapse
    drive  = clip([speed - steer, speed + steer], -1, 1)         (left, right)

``wobble`` is an Ornstein-Uhlenbeck process (``noise`` its standard deviation, ``noise_time``
its time constant): the unsteady hand. A ``lapse`` (rate ``lapse_rate`` per second) is a
burst of hard steering to a random side for ``lapse_time`` seconds: the "unexpected turns"
of 5.3.5.1. The driver acts on what it saw ``reaction`` seconds ago, by holding each command
for that long (sample and hold). A driver who sees the body hit something (``bumped``)
backs off for ``recoil`` seconds, reversing while steering back toward the centre line, as
the thesis's drivers could see their vehicle. With the gains, noise and lapses at 0 a driver is a fixed
command: ``speed`` on both sides plus ``turn`` (the tests' straight walk and turn in place;
a driverless release walks straight on).

The profiles in :data:`PROFILES` are ours, chosen to span careful to erratic; the thesis
gives no model of its drivers. Every number is traced, so profiles are vmapped.

Two readings the thesis leaves open are static choices (``TrialSpec`` fields, validated there):

- where the erratic turns live (:data:`ERRATIC`). The thesis puts them in the vehicle: "Most
  collisions were caused by "unexpected" turns of the vehicle as it walked erratically"
  (5.3.5.1). ``"driver"`` (the default) makes the lapses part of the driver's steering, as
  above, so they reach the legs only through the driver's command (held by its reaction
  time, reversed by a shunted RI, kept on the side a cross-connected RI leaves the driver).
  ``"vehicle"`` leaves them out of the driver's steer and adds the same lapses (the same
  draws, so a seed's lapses fall at the same times) to the command the legs execute, after
  the RIs (:func:`disturb`), so they go on acting during an override, on the RI's own power
  too.
- what the driver does while an RI holds control (:data:`DURING_OVERRIDE`,
  :func:`during_override`). ``"steer"`` (the default): it keeps steering as if nothing held
  control (the shunted RI reverses what it steers: "the control signals they were supplying
  were being reversed by the vehicle's RI circuit", 5.3.5.2). ``"hold"``: it holds the
  command it gave the step before the override began. ``"release"``: it lets go of the
  controls, (0, 0), no speed and no steer: "Most drivers learned quickly that they could
  stop the vehicle by releasing the controls" (5.3.5.3). In every choice the driver's own
  state (its wobble, lapses, reaction and recoil) runs on as under ``"steer"``, so it takes
  the controls back where it would have been.
"""

from __future__ import annotations

import jax.numpy as jnp
from flax import struct

N_NOISE = 3
#: Where the erratic turns (the lapses) act: in the driver's steering, or on the vehicle.
ERRATIC = ("driver", "vehicle")
#: What the driver does while an RI holds control: keeps steering, holds its last command, lets go.
DURING_OVERRIDE = ("steer", "hold", "release")


@struct.dataclass
class DriverParams:
    speed: jnp.ndarray  # command on both sides when on course, [-1, 1]
    lateral_gain: jnp.ndarray  # steer per metre off the centre line
    heading_gain: jnp.ndarray  # steer per radian off the course's direction
    turn: jnp.ndarray  # constant steer (+ turns left)
    noise: jnp.ndarray  # wobble standard deviation (steer units)
    noise_time: jnp.ndarray  # wobble time constant (s)
    lapse_rate: jnp.ndarray  # lapses per second
    lapse_steer: jnp.ndarray  # steer during a lapse
    lapse_time: jnp.ndarray  # seconds a lapse lasts
    reaction: jnp.ndarray  # seconds each command is held
    recoil: jnp.ndarray  # seconds the driver backs off after seeing a collision


@struct.dataclass
class DriverState:
    wobble: jnp.ndarray  # float32 []
    lapse_left: jnp.ndarray  # float32 [], seconds of lapse remaining
    lapse_side: jnp.ndarray  # float32 [], +1 or -1
    command: jnp.ndarray  # float32 [2], the held command
    wait: jnp.ndarray  # float32 [], seconds until the next command
    recoil_left: jnp.ndarray  # float32 [], seconds of backing off remaining


def profile(**values) -> DriverParams:
    """A driver: the fields of :class:`DriverParams` (missing ones 0, ``noise_time`` 1 s)."""
    unknown = set(values) - set(DriverParams.__dataclass_fields__)
    if unknown:
        raise ValueError(f"driver profile: unknown fields {sorted(unknown)}")
    base = {name: 0.0 for name in DriverParams.__dataclass_fields__} | {"noise_time": 1.0}
    base.update(values)
    return DriverParams(**{k: jnp.float32(v) for k, v in base.items()})


#: Four driver profiles (ours): steady, hurried, erratic, slow to react.
PROFILES = {
    "steady": profile(
        speed=0.9,
        lateral_gain=8.0,
        heading_gain=2.5,
        noise=0.1,
        noise_time=0.5,
        lapse_rate=0.05,
        lapse_steer=0.6,
        lapse_time=0.3,
        reaction=0.1,
        recoil=0.3,
    ),
    "hurried": profile(
        speed=1.0,
        lateral_gain=7.0,
        heading_gain=2.0,
        noise=0.15,
        noise_time=0.4,
        lapse_rate=0.08,
        lapse_steer=0.7,
        lapse_time=0.3,
        reaction=0.12,
        recoil=0.25,
    ),
    "erratic": profile(
        speed=0.95,
        lateral_gain=9.0,
        heading_gain=2.5,
        noise=0.25,
        noise_time=0.3,
        lapse_rate=0.15,
        lapse_steer=0.8,
        lapse_time=0.4,
        reaction=0.1,
        recoil=0.3,
    ),
    "slow": profile(
        speed=0.9,
        lateral_gain=8.0,
        heading_gain=2.5,
        noise=0.12,
        noise_time=0.5,
        lapse_rate=0.08,
        lapse_steer=0.6,
        lapse_time=0.3,
        reaction=0.3,
        recoil=0.4,
    ),
}


def fixed(left: float, right: float) -> DriverParams:
    """A driver that holds one command (no feedback, no noise)."""
    return profile(speed=(left + right) / 2, turn=(right - left) / 2)


def init() -> DriverState:
    return DriverState(
        wobble=jnp.float32(0.0),
        lapse_left=jnp.float32(0.0),
        lapse_side=jnp.float32(1.0),
        command=jnp.zeros(2, jnp.float32),
        wait=jnp.float32(0.0),
        recoil_left=jnp.float32(0.0),
    )


def drive(params: DriverParams, state: DriverState, senses: dict, u, dt: float, erratic: str = "driver"):
    """(command float32 [2], new state). ``senses``: the walker's (``lateral`` m,
    ``heading_error`` rad, ``bumped`` bool); ``u``: float32 [N_NOISE] uniforms; ``dt``: seconds
    per step; ``erratic``: one of :data:`ERRATIC` (``"vehicle"``: the lapses run in the state
    but stay out of the command; :func:`lapse` and :func:`disturb` put them on the vehicle)."""
    if erratic not in ERRATIC:
        raise ValueError(f"erratic: {erratic!r}; expected one of {', '.join(ERRATIC)}")
    decay = dt / jnp.maximum(params.noise_time, dt)
    shock = jnp.sqrt(12.0) * (u[0] - 0.5)  # unit variance
    wobble = state.wobble * (1.0 - decay) + params.noise * jnp.sqrt(2.0 * decay) * shock
    start = (state.lapse_left <= 0) & (u[1] < params.lapse_rate * dt)
    lapse_left = jnp.where(start, params.lapse_time, jnp.maximum(state.lapse_left - dt, 0.0))
    lapse_side = jnp.where(start, jnp.where(u[2] < 0.5, -1.0, 1.0), state.lapse_side)
    if erratic == "driver":
        steer = (
            -params.lateral_gain * senses["lateral"]
            - params.heading_gain * senses["heading_error"]
            + params.turn
            + wobble
            + jnp.where(lapse_left > 0, lapse_side * params.lapse_steer, 0.0)
        )
    else:
        steer = -params.lateral_gain * senses["lateral"] - params.heading_gain * senses["heading_error"] + params.turn
        steer = steer + wobble
    recoil_left = jnp.where(senses["bumped"], params.recoil, jnp.maximum(state.recoil_left - dt, 0.0))
    speed = jnp.where(recoil_left > 0, -params.speed, params.speed)
    wanted = jnp.clip(jnp.stack([speed - steer, speed + steer]), -1.0, 1.0)
    update = state.wait <= 0.5 * dt
    command = jnp.where(update, wanted, state.command).astype(jnp.float32)
    wait = jnp.where(update, params.reaction, state.wait) - dt
    new = DriverState(
        wobble=wobble.astype(jnp.float32),
        lapse_left=lapse_left.astype(jnp.float32),
        lapse_side=lapse_side.astype(jnp.float32),
        command=command,
        wait=wait.astype(jnp.float32),
        recoil_left=recoil_left.astype(jnp.float32),
    )
    return command, new


def lapse(params: DriverParams, state: DriverState):
    """float32 []: the steer of the lapse under way in ``state`` (0 when none), + turning left."""
    return jnp.where(state.lapse_left > 0, state.lapse_side * params.lapse_steer, 0.0).astype(jnp.float32)


def disturb(action, steer):
    """The executed command: ``action`` float32 [2] (left, right) with ``steer`` added as the
    driver's steer is (left minus, right plus), clipped to [-1, 1]. ``erratic="vehicle"``'s
    lapses, after the RIs."""
    return jnp.clip(action + jnp.stack([-steer, steer]), -1.0, 1.0).astype(jnp.float32)


def during_override(mode: str, command, held, overriding):
    """The command the driver gives, float32 [2], under ``mode`` (one of :data:`DURING_OVERRIDE`):
    ``command`` what it would steer, ``held`` what it gave the step before, ``overriding`` bool []
    whether an RI holds control this step."""
    if mode not in DURING_OVERRIDE:
        raise ValueError(f"driver_during_override: {mode!r}; expected one of {', '.join(DURING_OVERRIDE)}")
    if mode == "steer":
        return command
    instead = held if mode == "hold" else jnp.zeros_like(command)
    return jnp.where(overriding, instead, command).astype(jnp.float32)
