"""The sensor array (thesis 7.2.3, App. D): whiskers and the sonar semi-ring.

Sensors are perfect. The arena is static, so what each sonar ray reads from each
(row, col, heading) is precomputed once in NumPy and a step only gathers it.
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from ridax.worlds.grid.arena import N_HEADINGS, ArenaTables, turn

#: Headings of the five semi-ring sensors relative to the vehicle's (S0 .. S4).
RING_ANGLES = np.array([-2, -1, 0, 1, 2], dtype=np.int32)
N_RING = len(RING_ANGLES)
#: Quantiser levels (7.2.3): near, middle, far.
LEVELS = ("near", "middle", "far")
N_LEVELS = len(LEVELS)
SONAR_INPUTS = N_RING * N_LEVELS
#: The DA input groups a vehicle (or a trained-DA RI) can read, and their sizes.
INPUT_SIZES = {"sonar": SONAR_INPUTS, "light": SONAR_INPUTS, "sonar_near": N_RING}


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
    """[..., 5] levels -> float32 [..., 15] one-hot input units, sensor-major (App. D), by
    comparison (no gather inside the step)."""
    return (levels[..., None] == jnp.arange(N_LEVELS)).astype(jnp.float32).reshape(*levels.shape[:-1], -1)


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


def line_of_sight(walls: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> bool:
    """True if no wall cell lies on the straight segment between cell centres a and b."""
    (r0, c0), (r1, c1) = a, b
    n = 4 * max(abs(r1 - r0), abs(c1 - c0)) + 1
    for s in np.linspace(0.0, 1.0, n):
        r, c = int(round(r0 + s * (r1 - r0))), int(round(c0 + s * (c1 - c0)))
        if walls[r, c]:
            return False
    return True


def photo_response(distance, threshold: float = 2.0, decay: float = 2.0):
    """The photo-resistor response (7.2.3): linear near the source, exponential beyond.

    1 at the source falling linearly to 0.5 at `threshold` steps, then 0.5 * exp(-(d - threshold) / decay).
    """
    distance = np.asarray(distance, np.float64)
    linear = 1.0 - 0.5 * distance / threshold
    return np.where(distance <= threshold, linear, 0.5 * np.exp(-(distance - threshold) / decay))


def light_intensity(
    walls: np.ndarray, light: tuple[int, int], threshold: float = 2.0, decay: float = 2.0
) -> np.ndarray:
    """float32 [H, W, 8, 5]: what each light sensor of the ring reads from each pose.

    A sensor sees the light when the light is within 22.5 degrees of its direction (a
    sensor's own 45-degree sector; the vehicle's own cell lights every sensor) and no wall
    lies between (the central wall shields one chamber). It reads the photo response of the
    Euclidean distance; 0 when it does not see the light.
    """
    from ridax.worlds.grid.arena import DELTAS

    h, w = walls.shape
    table = np.zeros((h, w, N_HEADINGS, N_RING), np.float32)
    lr, lc = light
    rows, cols = np.nonzero(~walls)
    seen = _lines_of_sight(walls, rows, cols, light)
    rows, cols = rows[seen], cols[seen]
    dr, dc = (lr - rows).astype(np.float64), (lc - cols).astype(np.float64)
    distance = np.hypot(dr, dc)
    response = photo_response(distance, threshold, decay)
    # each sensor's direction (heading + its ring angle), and whether the light is within 22.5 deg
    deltas = np.asarray(DELTAS, np.float64)
    direction = deltas[(np.arange(N_HEADINGS)[:, None] + np.asarray(RING_ANGLES)[None, :]) % N_HEADINGS]  # [8, 5, 2]
    sr, sc = direction[..., 0], direction[..., 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        cos = (sr[None] * dr[:, None, None] + sc[None] * dc[:, None, None]) / (
            np.hypot(sr, sc)[None] * distance[:, None, None]
        )
    lit = (distance[:, None, None] == 0.0) | (cos >= np.cos(np.radians(22.5)) - 1e-9)
    table[rows, cols] = np.where(lit, response[:, None, None], 0.0).astype(np.float32)
    return table


def _lines_of_sight(walls: np.ndarray, rows: np.ndarray, cols: np.ndarray, light: tuple[int, int]) -> np.ndarray:
    """bool [n]: :func:`line_of_sight` from each cell (rows[i], cols[i]) to ``light``, the
    cells grouped by their number of samples so each group is one array operation."""
    lr, lc = light
    samples = 4 * np.maximum(np.abs(lr - rows), np.abs(lc - cols)) + 1
    seen = np.zeros(len(rows), bool)
    for n in np.unique(samples):
        group = np.flatnonzero(samples == n)
        s = np.linspace(0.0, 1.0, int(n))[None, :]
        r0, c0 = rows[group, None].astype(np.float64), cols[group, None].astype(np.float64)
        rr = np.rint(r0 + s * (lr - r0)).astype(np.int64)
        cc = np.rint(c0 + s * (lc - c0)).astype(np.int64)
        seen[group] = ~walls[rr, cc].any(axis=1)
    return seen


def light_levels(
    intensity: np.ndarray, near_max: int = 1, middle_max: int = 5, threshold: float = 2.0, decay: float = 2.0
) -> np.ndarray:
    """int32 [H, W, 8, 5]: intensity quantised near/middle/far at the sonar's distance bounds.

    A sensor that sees no light reads far.
    """
    near = photo_response(near_max, threshold, decay)
    middle = photo_response(middle_max, threshold, decay)
    return np.where(intensity >= near, 0, np.where(intensity >= middle, 1, 2)).astype(np.int32)


def near_binary(tables: ArenaTables, within: int = 3) -> np.ndarray:
    """float32 [H, W, 8, 5]: 1 where a sonar ray meets a wall within `within` steps (App. D, vehicle 4)."""
    return ring_table((tables.wall_distance <= within).astype(np.float32))


def shadow_cells(shape: tuple[int, int], cells) -> np.ndarray:
    """bool [H, W]: True on the shadow cells (the map's ``H``): where the panel shades the
    photo-resistors under the light (App. B, EMMA I)."""
    table = np.zeros(shape, bool)
    for row, col in cells:
        table[row, col] = True
    return table


def touching(row, col, other_row, other_col):
    """bool: a body at (other_row, other_col) is on or next to (row, col) (the 8 cells around
    it): it presses one of the contact switches around the vehicle (App. B, EMMA III). int arrays."""
    return jnp.maximum(jnp.abs(row - other_row), jnp.abs(col - other_col)) <= 1
