"""The grid arena (thesis 7.2.1, 7.2.2): layouts as data, poses, moves and collisions.

A layout is an ASCII map, one line per row: ``#`` wall, ``.`` free, ``L`` the light,
``S`` a start and ``H`` a shadow cell (all three free cells; App. B's shadow under the light,
sensed as ``senses["shadow"]``). Lines starting with ``;`` are comments; blank lines may
stand before and after the map, not between its rows. Every cell outside the map is wall, so
the map holds only the interior and its coordinates are the thesis's (row, column), rows and
columns counted from 0.

Poses are ``(row, col, heading)`` with 8 headings 45 degrees apart. Heading 0 points
along -column (west on the map as printed, row 0 at the top) and each +1 turns 45 degrees
clockwise. The thesis's quoted orientations ((2,2,0), Table 7-1's (3,2,7), ...) are turned into
these headings by a convention that the text does not give: ``ridax.readings``, ``headings``
(six conventions face every quoted start toward a free cell).

The five actions L, LF, F, RF, R turn the heading by -2, -1, 0, +1, +2 and then move one
cell along the new heading (fig. 7-2); the vehicle cannot reverse. A move into a wall is a
collision: it is blocked, and the vehicle keeps its cell and its heading. A reflex's move
is the exception: a blocked reflex turn still turns the vehicle in place. Without it, a
vehicle that enters a corner diagonally (say (0, 0) facing heading 1) faces walls for all
five actions and is trapped for good, whereas the thesis's reflexive vehicle "could find a
new unobstructed path after every collision" (7.3.3); the DA alone stays trapped, as its
vehicle "continued to collide until virtually the end of the trial" (7.4.3).
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.resources
import os
from pathlib import Path

import jax.numpy as jnp
import numpy as np

N_HEADINGS = 8
#: (drow, dcol) of one step along each heading.
DELTAS = np.array([(0, -1), (-1, -1), (-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1)], dtype=np.int32)
ACTIONS = ("L", "LF", "F", "RF", "R")
#: Heading change of each action, in 45-degree units.
TURNS = np.array([-2, -1, 0, 1, 2], dtype=np.int32)
N_ACTIONS = len(ACTIONS)
FORWARD = ACTIONS.index("F")

_CELL_CHARS = {"#": True, ".": False, "L": False, "S": False, "H": False}


@dataclasses.dataclass(frozen=True)
class Arena:
    """A static arena layout: hashable, so it can be part of a compiled configuration.

    Attributes:
      rows: the map lines (``#``, ``.``, ``L``, ``S``, ``H``), all of one length.
      name: a label for reports.
    """

    rows: tuple[str, ...]
    name: str = "custom"

    def __post_init__(self):
        _validate_rows(self.rows)
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"arena name: expected a non-empty str, got {self.name!r}")

    @property
    def shape(self) -> tuple[int, int]:
        return len(self.rows), len(self.rows[0])

    @functools.cached_property
    def walls(self) -> np.ndarray:
        """bool [H, W]: True where a wall is."""
        return np.array([[_CELL_CHARS[ch] for ch in line] for line in self.rows], dtype=bool)

    @property
    def light(self) -> tuple[int, int] | None:
        """(row, col) of the ``L`` cell, or None."""
        cells = self._cells("L")
        return cells[0] if cells else None

    @property
    def shadow(self) -> tuple[tuple[int, int], ...]:
        """(row, col) of every ``H`` (shadow) cell, in reading order."""
        return self._cells("H")

    @property
    def starts(self) -> tuple[tuple[int, int], ...]:
        """(row, col) of every ``S`` cell, in reading order."""
        return self._cells("S")

    @property
    def start_cell(self) -> tuple[int, int]:
        """Where a task starts on this map: its first ``S`` cell, or the thesis's (2, 2) (7.3.3)."""
        return self.starts[0] if self.starts else (2, 2)

    def _cells(self, char: str) -> tuple[tuple[int, int], ...]:
        return tuple((r, c) for r, line in enumerate(self.rows) for c, ch in enumerate(line) if ch == char)

    def is_free(self, row: int, col: int) -> bool:
        h, w = self.shape
        return 0 <= row < h and 0 <= col < w and not self.walls[row, col]

    def validate_pose(self, pose, field: str = "start") -> tuple[int, int, int]:
        """Check a (row, col, heading) pose in plain Python; raises ValueError naming `field`."""
        row, col, heading = cells(pose, 3, field, "a pose is (row, col, heading) integers")
        h, w = self.shape
        if not (0 <= row < h and 0 <= col < w):
            raise ValueError(f"{field}: ({row}, {col}) is outside the {h} x {w} arena {self.name!r}")
        if self.walls[row, col]:
            raise ValueError(f"{field}: ({row}, {col}) is inside a wall of arena {self.name!r}")
        if not 0 <= heading < N_HEADINGS:
            raise ValueError(f"{field}: heading {heading} is not in 0..{N_HEADINGS - 1}")
        return row, col, heading

    def to_ascii(self) -> str:
        return "\n".join(self.rows) + "\n"

    @functools.cached_property
    def tables(self) -> "ArenaTables":
        return ArenaTables.build(self)


def cells(values, n: int, field: str, what: str) -> tuple[int, ...]:
    """``n`` integers from ``values``, refusing what would be truncated or is not a number:
    floats with a fraction, bools, strings (ValueError naming ``field``)."""
    try:
        items = tuple(values)
    except TypeError:
        raise ValueError(f"{field}: {what}, got {values!r}") from None
    out = []
    for v in items:
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating)):
            raise ValueError(f"{field}: {what}, got {values!r}")
        if not float(v).is_integer():
            raise ValueError(f"{field}: {what}, got {values!r} ({v} is not a whole number)")
        out.append(int(v))
    if len(out) != n:
        raise ValueError(f"{field}: {what}, got {values!r}")
    return tuple(out)


def _validate_rows(rows) -> None:
    if not isinstance(rows, tuple) or not rows:
        raise ValueError("arena map: no rows (the map is empty)")
    width = len(rows[0])
    if width == 0:
        raise ValueError("arena map: row 0 is empty")
    for r, line in enumerate(rows):
        if len(line) != width:
            raise ValueError(f"arena map: ragged rows: row {r} has {len(line)} cells, row 0 has {width}")
        for c, ch in enumerate(line):
            if ch not in _CELL_CHARS:
                raise ValueError(f"arena map: unknown character {ch!r} at row {r}, column {c} (allowed: # . L S H)")
    if all(ch == "#" for line in rows for ch in line):
        raise ValueError("arena map: no free cell")
    if sum(line.count("L") for line in rows) > 1:
        raise ValueError("arena map: more than one light 'L'")


def from_ascii(text: str, name: str = "custom") -> Arena:
    """Parse an ASCII map (see the module docstring) into an :class:`Arena`."""
    if not isinstance(text, str):
        raise ValueError(f"arena map: expected text, got {type(text).__name__}")
    numbered = [(i + 1, line.rstrip()) for i, line in enumerate(text.splitlines())]
    numbered = [(i, line) for i, line in numbered if not line.lstrip().startswith(";")]  # comments
    filled = [i for i, line in numbered if line]
    for i, line in numbered:  # blank lines around the map are fine; one inside it would drop a row
        if not line and filled and filled[0] < i < filled[-1]:
            raise ValueError(f"arena map: line {i} is blank between map rows (every row needs its cells)")
    return Arena(rows=tuple(line for _, line in numbered if line), name=name)


def load(path_or_name: str | Path) -> Arena:
    """Load a map file, or a built-in arena by name (``thesis``) from ``envs/arenas``."""
    if not isinstance(path_or_name, (str, os.PathLike)) or str(path_or_name) == "":
        raise ValueError(f"arena: expected a map file path or a built-in arena's name, got {path_or_name!r}")
    path = Path(path_or_name)
    if path.suffix == "" and not path.exists():
        builtin = importlib.resources.files("ridax.envs") / "arenas" / f"{path_or_name}.txt"
        if builtin.is_file():
            return from_ascii(builtin.read_text(), name=str(path_or_name))
        raise ValueError(f"arena: no map file {str(path)!r} and no built-in arena of that name")
    if not path.is_file():
        raise ValueError(f"arena: no map file {str(path)!r}")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as error:
        raise ValueError(
            f"arena: map file {str(path)!r} is not UTF-8 text (byte {error.start}: {error.reason})"
        ) from None
    except OSError as error:
        raise ValueError(f"arena: map file {str(path)!r} cannot be read: {error.strerror}") from None
    return from_ascii(text, name=path.stem)


def thesis() -> Arena:
    """The default thesis arena: 10 x 10 interior, central wall with a gap, light at (2, 2)."""
    return load("thesis")


@dataclasses.dataclass(frozen=True)
class ArenaTables:
    """Everything about a static arena that a step needs, precomputed per (row, col, heading).

    Attributes:
      blocked: bool [H, W, 8], a move from (row, col) along the heading enters a wall.
      wall_distance: int32 [H, W, 8], moves along the heading until a wall is entered (>= 1).
    """

    blocked: np.ndarray
    wall_distance: np.ndarray

    @staticmethod
    def build(arena: Arena) -> "ArenaTables":
        h, w = arena.shape
        walls = arena.walls
        distance = np.zeros((h, w, N_HEADINGS), dtype=np.int32)
        # Steps to the first wall or edge along each heading: 1 where the next cell is blocked,
        # else 1 + the next cell's distance, swept against the heading one row (or column) at a time.
        padded = np.ones((h + 2, w + 2), dtype=bool)
        padded[1:-1, 1:-1] = walls
        for k, (dr, dc) in enumerate(DELTAS):
            d = np.zeros((h + 2, w + 2), dtype=np.int32)  # 0 on the frame: out of bounds
            if dr != 0:
                order = range(h, 0, -1) if dr > 0 else range(1, h + 1)
                for r in order:
                    nxt_blocked = padded[r + dr, 1 + dc : w + 1 + dc]
                    d[r, 1:-1] = np.where(nxt_blocked, 1, 1 + d[r + dr, 1 + dc : w + 1 + dc])
            else:
                order = range(w, 0, -1) if dc > 0 else range(1, w + 1)
                for c in order:
                    d[1:-1, c] = np.where(padded[1:-1, c + dc], 1, 1 + d[1:-1, c + dc])
            distance[:, :, k] = d[1:-1, 1:-1]
        blocked = distance == 1
        return ArenaTables(blocked=blocked, wall_distance=distance)


def turn(heading, action):
    """Heading after an action's turn. int arrays of any matching shape."""
    return (heading + jnp.asarray(TURNS)[action]) % N_HEADINGS


def move(blocked, row, col, heading, action, turn_if_blocked=False):
    """Apply one action (thesis fig. 7-2) to a pose.

    Args:
      blocked: bool [H, W, 8] from :class:`ArenaTables`.
      row, col, heading, action: int32 scalars (or matching arrays).
      turn_if_blocked: bool; if set, a blocked move still takes its turn (the vehicle turns
        in place). The engine sets it when a reflex moves the vehicle.
    Returns:
      (row, col, heading, collided): a blocked move keeps the cell, and the heading too
      unless `turn_if_blocked`.
    """
    new_heading = turn(heading, action)
    collided = blocked[row, col, new_heading]
    deltas = jnp.asarray(DELTAS)
    row_next = jnp.where(collided, row, row + deltas[new_heading, 0])
    col_next = jnp.where(collided, col, col + deltas[new_heading, 1])
    heading_next = jnp.where(collided & ~jnp.asarray(turn_if_blocked), heading, new_heading)
    return row_next, col_next, heading_next, collided
