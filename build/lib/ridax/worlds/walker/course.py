"""The SOLENODON course (thesis 5.3.5): two straight lanes joined by a 180-degree turn.

Lane 1 runs along +x from the start at x = 0 (centre line y = 0); the turn is a left-hand
semicircle of centre-line radius ``turn_radius`` around (lane_length, turn_radius); lane 2
runs back along -x at y = 2 turn_radius and ends at x = 0. The centre line is
``2 lane_length + pi turn_radius`` long (920 cm by default). The lane is ``lane_width``
wide on the straights and widens smoothly to ``curve_width`` at the apex of the turn.
``n_pylons`` pylons line both edges, spread evenly over the edges' total length in
proportion to each edge's length; one wall (a vertical plane) stands across the far end,
tangent to the turn's outer edge plus ``wall_clearance``.

All lengths are metres. Positions along the course are the arc length ``s`` of the centre
line; ``lateral`` is the signed offset from it, positive to the left of travel.
"""

from __future__ import annotations

import dataclasses
import math

import jax.numpy as jnp
import numpy as np


#: The farthest back a start may stand from the first pylons (m).
MAX_START_BACK = 2.0


@dataclasses.dataclass(frozen=True)
class Course:
    """The course's geometry (static). The defaults give the thesis's course: 920 cm long,
    lanes 23 cm wide (35 cm at the curve), 47 pylons and one wall."""

    length: float = 9.20
    turn_radius: float = 0.50
    lane_width: float = 0.23
    curve_width: float = 0.35
    n_pylons: int = 47
    pylon_radius: float = 0.015
    pylon_height: float = 0.10
    wall_clearance: float = 0.05
    pylons: tuple | None = None  # ((x, y), ...) to place them yourself; None: lined evenly
    #: Metres the start stands back along lane 1 (its centre line, facing along it) from the
    #: first pair of pylons. 0 (the default): level with them, the 16 cm body in the 23 cm lane
    #: 2 cm clear of each pylon's surface (the start's jitter, ``WalkerEnv(start_noise)``, is
    #: +-2 cm too); from 0.14 (0.16 with that jitter) the whole body, whiskers included, starts
    #: behind the pylons.
    #: The thesis gives the course ("920 cm long ... lined with 47 pylons", "a minimum width of
    #: 23 cm", 5.3.5) but not where the vehicle started. The course's length and end stay: a
    #: start farther back walks that much farther.
    start_back: float = 0.0

    def __post_init__(self):
        for name in ("length", "turn_radius", "lane_width", "curve_width", "pylon_radius", "pylon_height"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"Course.{name}: {value!r}; expected a positive number of metres")
        if self.curve_width < self.lane_width:
            raise ValueError(f"Course.curve_width ({self.curve_width}) is narrower than lane_width ({self.lane_width})")
        if self.curve_width / 2 >= self.turn_radius:
            raise ValueError(f"Course.turn_radius ({self.turn_radius}) must exceed half the curve width")
        if self.lane_length <= 0:
            raise ValueError(f"Course.length ({self.length}) is too short for a turn of radius {self.turn_radius}")
        if self.pylons is None and (isinstance(self.n_pylons, bool) or not isinstance(self.n_pylons, int)):
            raise ValueError(f"Course.n_pylons: {self.n_pylons!r}; expected an int")
        if self.pylons is None and self.n_pylons < 2:
            raise ValueError(f"Course.n_pylons: {self.n_pylons}; at least 2 line the lanes")
        check_pylons(self.pylon_xy(), self.pylon_radius)
        if isinstance(self.start_back, bool) or not isinstance(self.start_back, (int, float)):
            raise ValueError(f"Course.start_back: {self.start_back!r}; expected a number of metres")
        if not (math.isfinite(self.start_back) and 0 <= self.start_back <= MAX_START_BACK):
            raise ValueError(
                f"Course.start_back: {self.start_back!r}; expected 0 to {MAX_START_BACK:g} m back from the first pylons"
            )

    @property
    def lane_length(self) -> float:
        """Length of each straight lane (m)."""
        return (self.length - math.pi * self.turn_radius) / 2

    @property
    def wall_x(self) -> float:
        """x of the wall across the far end of the course."""
        return self.lane_length + self.turn_radius + self.curve_width / 2 + self.wall_clearance

    @property
    def start(self) -> tuple[float, float, float]:
        """The walker's start: (x, y, yaw), on lane 1's centre line ``start_back`` metres before
        its first pylons, facing along it."""
        return (0.0 - self.start_back, 0.0, 0.0)

    def pylon_xy(self) -> np.ndarray:
        """float64 [n_pylons, 2]: the pylons' positions."""
        if self.pylons is not None:
            xy = np.asarray(self.pylons, dtype=np.float64)
            if xy.ndim != 2 or xy.shape[1] != 2 or len(xy) < 1:
                raise ValueError(f"Course.pylons: shape {xy.shape}; expected ((x, y), ...)")
            if not np.isfinite(xy).all():
                raise ValueError("Course.pylons: positions must be finite")
            return xy
        left, right = _edge(self, +1), _edge(self, -1)
        lengths = [_polyline_length(left), _polyline_length(right)]
        n_left = round(self.n_pylons * lengths[0] / sum(lengths))
        return np.concatenate([_spread(left, n_left), _spread(right, self.n_pylons - n_left)])

    def centre_line(self, n: int = 400) -> np.ndarray:
        """float64 [n, 2]: points along the centre line, for plots."""
        return _path_points(self, np.linspace(0, self.length, n), 0.0)


def check_pylons(xy: np.ndarray, radius: float) -> None:
    """ValueError when two pylons overlap (centres closer than two radii)."""
    xy = np.asarray(xy, dtype=np.float64)
    if len(xy) < 2:
        return
    gaps = np.linalg.norm(xy[:, None] - xy[None], axis=-1) + np.eye(len(xy)) * 1e9
    i, j = np.unravel_index(np.argmin(gaps), gaps.shape)
    if gaps[i, j] < 2 * radius:
        raise ValueError(
            f"Course.pylons: pylons {min(i, j)} and {max(i, j)} overlap (centres {gaps[i, j] * 100:.1f} cm apart, "
            f"radius {radius * 100:.1f} cm)"
        )


def half_width(course: Course, s):
    """Half the lane's width at arc length ``s`` (array): lane_width/2 on the straights,
    widening as sin of the turn angle to curve_width/2 at the apex."""
    theta = jnp.clip((s - course.lane_length) / course.turn_radius, 0.0, math.pi)
    return course.lane_width / 2 + (course.curve_width - course.lane_width) / 2 * jnp.sin(theta)


def locate(course: Course, xy):
    """(s, lateral, tangent) of a point ``xy`` [..., 2]: arc length along the centre line
    (clipped to [0, length] only by the straights' ends), signed offset to the left of travel,
    and the direction of travel (radians) there. Pure jnp."""
    x, y = xy[..., 0], xy[..., 1]
    L, r = course.lane_length, course.turn_radius
    angle = jnp.arctan2(y - r, x - L)  # -pi/2 at the turn's entry, +pi/2 at its exit
    in_turn = x > L
    upper = y >= r
    s = jnp.where(in_turn, L + r * (angle + math.pi / 2), jnp.where(upper, L + math.pi * r + (L - x), x))
    lateral = jnp.where(in_turn, r - jnp.hypot(x - L, y - r), jnp.where(upper, 2 * r - y, y))
    tangent = jnp.where(in_turn, angle + math.pi / 2, jnp.where(upper, math.pi, 0.0))
    return s, lateral, tangent


def _path_points(course: Course, s: np.ndarray, lateral) -> np.ndarray:
    L, r = course.lane_length, course.turn_radius
    s = np.asarray(s, dtype=np.float64)
    lateral = np.broadcast_to(np.asarray(lateral, dtype=np.float64), s.shape)
    theta = np.clip((s - L) / r, 0, math.pi) - math.pi / 2
    turn = np.stack([L + (r - lateral) * np.cos(theta), r + (r - lateral) * np.sin(theta)], -1)
    lane1 = np.stack([s, lateral], -1)
    lane2 = np.stack([L - (s - L - math.pi * r), 2 * r - lateral], -1)
    return np.where((s < L)[:, None], lane1, np.where((s > L + math.pi * r)[:, None], lane2, turn))


def _edge(course: Course, side: int) -> np.ndarray:
    """A fine polyline of the lane's left (+1) or right (-1) edge."""
    s = np.linspace(0, course.length, 4001)
    return _path_points(course, s, side * np.asarray(half_width(course, s)))


def _polyline_length(points: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def _spread(points: np.ndarray, n: int) -> np.ndarray:
    """n points evenly spaced along a polyline, the first and last at its ends."""
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    at = np.linspace(0, arc[-1], n)
    return np.stack([np.interp(at, arc, points[:, 0]), np.interp(at, arc, points[:, 1])], -1)
