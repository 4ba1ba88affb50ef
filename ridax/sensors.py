"""The sensor array (thesis 7.2.3, App. D): whiskers and the sonar semi-ring.

Sensors are perfect. The arena is static, so what each sonar ray reads from each
(row, col, heading) is precomputed once in NumPy and a step only gathers it.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ridax.arena import N_HEADINGS, ArenaTables, turn

#: Headings of the five semi-ring sensors relative to the vehicle's (S0 .. S4).
RING_ANGLES = np.array([-2, -1, 0, 1, 2], dtype=np.int32)
N_RING = len(RING_ANGLES)
#: Quantiser levels (7.2.3): near, middle, far.
LEVELS = ("near", "middle", "far")
N_LEVELS = len(LEVELS)
SONAR_INPUTS = N_RING * N_LEVELS


def quantise(distance, near_max: int = 1, middle_max: int = 5):
    """Quantise a distance in steps: 0 near (<= near_max), 1 middle (<= middle_max), 2 far."""
    distance = np.asarray(distance)
    return np.where(distance <= near_max, 0, np.where(distance <= middle_max, 1, 2)).astype(np.int32)


def ring_table(per_heading: np.ndarray) -> np.ndarray:
    """Rearrange a per-absolute-heading table [H, W, 8] into the ring's view [H, W, 8, 5].

    Entry [r, c, h, k] is what sensor k reads from pose (r, c, h).
    """
    headings = (np.arange(N_HEADINGS)[:, None] + RING_ANGLES[None, :]) % N_HEADINGS
    return per_heading[:, :, headings]


def sonar_levels(tables: ArenaTables, near_max: int = 1, middle_max: int = 5) -> np.ndarray:
    """int32 [H, W, 8, 5]: the quantised sonar level of each ring sensor from each pose."""
    return ring_table(quantise(tables.wall_distance, near_max, middle_max))


def one_hot_levels(levels):
    """[..., 5] levels -> float32 [..., 15] one-hot input units, sensor-major (App. D)."""
    return jnp.eye(N_LEVELS, dtype=jnp.float32)[levels].reshape(*levels.shape[:-1], -1)


def sonar(levels_table, row, col, heading):
    """float32 [15]: the sonar semi-ring's one-hot reading at a pose."""
    return one_hot_levels(levels_table[row, col, heading])


def whiskers(blocked, row, col, heading, action):
    """The two front contact sensors, tested against a proposed action.

    The proposed move touches a wall iff it would enter one. The side touched is the side
    whose diagonal neighbour of the move is also wall; when both or neither are, the
    contact is head-on and both whiskers report it.

    Args:
      blocked: bool [H, W, 8] from :class:`ArenaTables`.
    Returns:
      bool [2]: (left, right).
    """
    new_heading = turn(heading, action)
    contact = blocked[row, col, new_heading]
    left_wall = blocked[row, col, (new_heading - 1) % N_HEADINGS]
    right_wall = blocked[row, col, (new_heading + 1) % N_HEADINGS]
    left = contact & (left_wall | ~right_wall)
    right = contact & (right_wall | ~left_wall)
    return jnp.stack([left, right])
