"""The gait generator: two drive commands to the twelve leg servo targets.

SOLENODON IV walks on a tripod gait: the left front, right middle and left rear legs step
together, then the other three. One phase clock drives both sides; each side's signed
command in [-1, 1] scales the fore/aft sweep of its legs (forward, stop, reverse), as the
thesis's left and right drive trains do. Equal commands walk straight; equal and opposite
commands turn in place. A leg lifts during the half cycle its foot swings forward
(relative to the body) and pushes during the other half. When both commands are near 0 the
legs stop lifting and the walker stands.

Servo order (the MJCF's actuators): swing lf lm lr rf rm rr, then lift lf lm lr rf rm rr.
"""

from __future__ import annotations

import jax.numpy as jnp
from flax import struct

_OFFSET = jnp.array([0.0, jnp.pi, 0.0, jnp.pi, 0.0, jnp.pi])  # tripod A (lf, rm, lr) at 0, B at pi
_SIDE = jnp.array([0, 0, 0, 1, 1, 1])  # 0 left drive train, 1 right
# Joint angle per unit of foot-forward: a left leg's +yaw sweeps its foot back, a right leg's forward.
_SIGN = jnp.array([-1.0, -1.0, -1.0, 1.0, 1.0, 1.0])


@struct.dataclass
class GaitParams:
    frequency: jnp.ndarray  # Hz, steps per second of each tripod
    swing: jnp.ndarray  # rad, fore/aft sweep amplitude at full command
    lift: jnp.ndarray  # rad, leg lift at the top of a swing


def default_params() -> GaitParams:
    return GaitParams(frequency=jnp.float32(3.5), swing=jnp.float32(0.5), lift=jnp.float32(0.4))


def targets(params: GaitParams, phase, drive):
    """float32 [12] servo targets at gait ``phase`` (rad) for ``drive`` float32 [2] (left,
    right), each in [-1, 1]."""
    drive = jnp.clip(drive, -1.0, 1.0)
    p = phase + _OFFSET
    forward = -drive[_SIDE] * params.swing * jnp.cos(p)
    walking = jnp.clip(2.0 * jnp.max(jnp.abs(drive)), 0.0, 1.0)
    lift = params.lift * jnp.maximum(0.0, jnp.sin(p)) * walking
    return jnp.concatenate([_SIGN * forward, lift]).astype(jnp.float32)


def advance(params: GaitParams, phase, dt):
    """The phase after ``dt`` seconds, wrapped to [0, 2 pi)."""
    return jnp.mod(phase + 2 * jnp.pi * params.frequency * dt, 2 * jnp.pi)
