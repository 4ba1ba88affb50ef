"""The grid world (7.2): an arena, a pose, the vehicle's sensors and its moves.

The world's pieces as pure functions of arrays, for the RIDA vehicle (``ridax.engine``) and
for :class:`ridax.ArenaEnv` alike:

    pose = world.start(u)                  the configured start, or a free pose drawn from u
    senses = world.sense(pose)             {"sonar", "sonar_near", "light", "light_intensity"}
    world.probe(pose)(action)              {"whiskers": bool [2]}: the contacts a move would make
    pose', blocked = world.move(pose, action, turn_if_blocked)

Actions are int32 indices into ``ACTIONS`` (L, LF, F, RF, R).
"""

from __future__ import annotations

import dataclasses
import functools

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from ridax.worlds.grid import arena as arena_lib, sensors


@struct.dataclass
class Pose:
    row: jnp.ndarray  # int32 []
    col: jnp.ndarray  # int32 []
    heading: jnp.ndarray  # int32 [], 0..7, 45 degrees apart

    def as_array(self):
        """int8 [3]: (row, col, heading)."""
        return jnp.stack([self.row, self.col, self.heading]).astype(jnp.int8)


#: The DA input groups a grid world offers, and their widths.
INPUTS = sensors.INPUT_SIZES


@dataclasses.dataclass(frozen=True)
class GridWorld:
    """A grid world: static and hashable. The tables it senses from are built once, on first use.

    arena: the layout; start: (row, col, heading) or None for a free pose drawn per vehicle;
    light: the light cell (None: the map's ``L``, or no light); light_threshold, light_decay:
    the photo-resistor response; near_max, middle_max: the quantiser's bounds in steps;
    near_within: the binary "near" units' distance.
    """

    arena: arena_lib.Arena
    start: tuple | None = None
    light: tuple | None = None
    light_threshold: float = 2.0
    light_decay: float = 2.0
    near_max: int = 1
    middle_max: int = 5
    near_within: int = 3

    @property
    def light_cell(self):
        return self.light if self.light is not None else self.arena.light

    def senses_spec(self) -> dict:
        """The shapes and dtypes of :meth:`sense` and :meth:`probe`'s readings (no tables built)."""
        f32 = lambda n: jax.ShapeDtypeStruct((n,), jnp.float32)  # noqa: E731
        spec = {
            "sonar": f32(INPUTS["sonar"]),
            "sonar_near": f32(INPUTS["sonar_near"]),
            "whiskers": jax.ShapeDtypeStruct((2,), jnp.bool_),
        }
        if self.light_cell is not None:
            spec.update(light=f32(INPUTS["light"]), light_intensity=f32(sensors.N_RING))
        return spec

    @property
    def action_spec(self):
        return jax.ShapeDtypeStruct((), jnp.int32)

    @functools.cached_property
    def _host_tables(self) -> dict:
        """NumPy tables (kept on the host: a cached device array would leak out of a trace)."""
        tables = self.arena.tables
        out = dict(
            blocked=tables.blocked,
            sonar_levels=sensors.sonar_levels(tables, self.near_max, self.middle_max),
            sonar_near=sensors.near_binary(tables, self.near_within),
            free_poses=free_poses(self.arena),
        )
        if self.light_cell is not None:
            intensity = sensors.light_intensity(
                self.arena.walls, self.light_cell, self.light_threshold, self.light_decay
            )
            out["light_intensity"] = intensity
            out["light_levels"] = sensors.light_levels(
                intensity, self.near_max, self.middle_max, self.light_threshold, self.light_decay
            )
        return out

    @property
    def _tables(self) -> dict:
        return {name: jnp.asarray(table) for name, table in self._host_tables.items()}

    @property
    def blocked(self):
        """bool [H, W, 8]: a move from (row, col) along heading would enter a wall."""
        return jnp.asarray(self._host_tables["blocked"])

    def start_pose(self, u) -> Pose:
        """The configured start, or the free pose indexed by u (a uniform [0, 1) scalar)."""
        if self.start is None:
            poses = self._tables["free_poses"]
            index = jnp.minimum((u * poses.shape[0]).astype(jnp.int32), poses.shape[0] - 1)
            return Pose(row=poses[index, 0], col=poses[index, 1], heading=poses[index, 2])
        row, col, heading = (jnp.int32(v) for v in self.start)
        return Pose(row=row, col=col, heading=heading)

    def sense(self, pose: Pose) -> dict:
        """The action-independent readings at a pose (``sensors``)."""
        t = self._tables
        senses = {
            "sonar": sensors.sonar(t["sonar_levels"], pose.row, pose.col, pose.heading),
            "sonar_near": t["sonar_near"][pose.row, pose.col, pose.heading],
        }
        if self.light_cell is not None:
            senses["light"] = sensors.one_hot_levels(t["light_levels"][pose.row, pose.col, pose.heading])
            senses["light_intensity"] = t["light_intensity"][pose.row, pose.col, pose.heading]
        return senses

    def probe(self, pose: Pose):
        """``probe(action) -> {"whiskers": bool [2]}``: the whiskers tested against a move."""
        return lambda action: {"whiskers": sensors.whiskers(self.blocked, pose.row, pose.col, pose.heading, action)}

    def move(self, pose: Pose, action, turn_if_blocked=False):
        """(pose', blocked): a blocked move keeps the cell, and the heading unless turn_if_blocked."""
        row, col, heading, blocked = arena_lib.move(
            self.blocked, pose.row, pose.col, pose.heading, action, turn_if_blocked=turn_if_blocked
        )
        return Pose(row=row, col=col, heading=heading), blocked

    def inputs(self, senses: dict, names) -> jnp.ndarray:
        """float32 [n]: the named input groups of ``senses``, concatenated."""
        return jnp.concatenate([senses[name] for name in names])


def free_poses(arena: arena_lib.Arena) -> np.ndarray:
    """int32 [F, 3]: every (row, col, heading) on a free cell."""
    cells = np.argwhere(~arena.walls)
    return np.array([(r, c, h) for r, c in cells for h in range(arena_lib.N_HEADINGS)], np.int32).reshape(-1, 3)
