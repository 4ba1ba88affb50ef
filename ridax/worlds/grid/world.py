"""The grid world (7.2): an arena, a pose, the vehicle's sensors and its moves.

The world's pieces as pure functions of arrays, for the RIDA vehicle (``ridax.engine``) and
for :class:`ridax.ArenaEnv` alike:

    pose = world.start_pose(u)             the configured start, or a free pose drawn from u
    senses = world.sense(pose, objects)    {"sonar", "sonar_near", "light", "light_intensity", ...}
    world.probe(pose)(action)              {"whiskers": bool [2]}: the contacts a move would make
    pose', blocked = world.move_pose(pose, action, turn_if_blocked)
    objects' = world.advance(objects, pose, action, pose')   the moving objects' step

and, over these, the runner's world protocol (:mod:`ridax.worlds.base`) on a
:class:`GridState` (the pose and the moving objects): ``init``, ``sense``, ``probe``,
``move`` (the RIDA decision applied, its collisions counted), ``inputs`` and the specs.

Actions are int32 indices into ``ACTIONS`` (L, LF, F, RF, R) and, for reflexes only,
:data:`REFLEX_ACTIONS`: ``STAY`` (5, the motors stop) and ``FLASH`` (6, stay and fire the
flash, App. B's EMMA III); a DA chooses among the five moves.

World features are data. A map's ``H`` cells are a shadow (App. B, EMMA I), sensed as
``senses["shadow"]`` (bool []) by a world whose map has them. A :class:`Predator` (EMMA III's
cat) patrols a path of cells; its position is the world's small state (``objects``, None
without one), sensed as ``senses["predator"]`` (bool []: it touches the vehicle).
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from ridax import _validate, core
from ridax.worlds.base import Moved
from ridax.worlds.grid import arena as arena_lib, sensors


#: Actions only a reflex proposes, after the five moves: the vehicle keeps its pose.
REFLEX_ACTIONS = ("STAY", "FLASH")
STAY = arena_lib.N_ACTIONS + REFLEX_ACTIONS.index("STAY")
FLASH = arena_lib.N_ACTIONS + REFLEX_ACTIONS.index("FLASH")
#: Actions a reflex may propose: the five moves, then STAY and FLASH (0 .. 6).
N_REFLEX_ACTIONS = arena_lib.N_ACTIONS + len(REFLEX_ACTIONS)
#: What a DA move into a wall may do (:attr:`GridWorld.blocked_da_move`).
BLOCKED_DA_MOVES = ("stay", "turn", "deflect")
#: The noise stream of a blocked forward move's head-on deflection (``blocked_da_move="deflect"``).
STREAM_DEFLECT = 4


@dataclasses.dataclass(frozen=True)
class Predator:
    """A predator as data (App. B, EMMA III: a cat that attacks the vehicle).

    path: ((row, col), ...) free cells it patrols, one cell per step, each next to the one
      before (one of its 8 neighbours); after the last cell it steps back onto the first if
      that is next to it (a loop), else it walks the path back (a beat).
    away: steps it stays off the arena once a flash drives it off; it then comes back where
      it left. start: the index of its first cell on the path.

    While it touches the vehicle (on or next to its cell) it stays to attack; otherwise it
    walks on. It blocks nothing: the vehicle's sensors other than the contacts miss it.
    """

    path: tuple
    away: int = 100
    start: int = 0

    def __post_init__(self):
        if not isinstance(self.path, (tuple, list)) or not self.path:
            raise ValueError(f"predator.path: expected a non-empty tuple of (row, col) cells, got {self.path!r}")
        path = tuple(
            arena_lib.cells(cell, 2, f"predator.path[{i}]", "expected (row, col) integers")
            for i, cell in enumerate(self.path)
        )
        for i in range(1, len(path)):
            (r0, c0), (r1, c1) = path[i - 1], path[i]
            if max(abs(r1 - r0), abs(c1 - c0)) != 1:
                raise ValueError(
                    f"predator.path[{i}]: ({r1}, {c1}) is not next to ({r0}, {c0}), the cell before it; "
                    "the predator moves one cell per step"
                )
        object.__setattr__(self, "path", path)
        _validate.integer("predator.away", self.away, lo=1, hi=10**9)
        _validate.integer("predator.start", self.start, lo=0, hi=len(path) - 1)

    def validated(self, arena: arena_lib.Arena) -> "Predator":
        """This predator, its cells checked against ``arena``; ValueError names the cell."""
        for i, (row, col) in enumerate(self.path):
            if not arena.is_free(row, col):
                raise ValueError(f"predator.path[{i}]: ({row}, {col}) is outside arena {arena.name!r} or inside a wall")
        return self

    @property
    def lap(self) -> np.ndarray:
        """int32 [N, 2]: the cells of one lap, in the order walked (a beat walks back)."""
        path = list(self.path)
        (r0, c0), (r1, c1) = path[0], path[-1]
        loop = len(path) > 2 and max(abs(r1 - r0), abs(c1 - c0)) == 1
        if not loop and len(path) > 1:
            path += path[-2:0:-1]
        return np.array(path, np.int32).reshape(-1, 2)


@struct.dataclass
class PredatorState:
    """The predator's part of the world state (all int32 [])."""

    phase: jnp.ndarray  # its index on the lap
    away: jnp.ndarray  # steps until it comes back (0: it is in the arena)
    contacts: jnp.ndarray  # steps so far on which it touched the vehicle
    flashes: jnp.ndarray  # times a flash drove it off


@struct.dataclass
class Pose:
    row: jnp.ndarray  # int32 []
    col: jnp.ndarray  # int32 []
    heading: jnp.ndarray  # int32 [], 0..7, 45 degrees apart

    def as_array(self):
        """int8 [3]: (row, col, heading)."""
        return jnp.stack([self.row, self.col, self.heading]).astype(jnp.int8)


@struct.dataclass
class GridState(Pose):
    """A vehicle's grid world: its pose and the moving objects (a :class:`PredatorState`, or None)."""

    objects: Any = None

    @property
    def as_pose(self) -> Pose:
        return Pose(row=self.row, col=self.col, heading=self.heading)


#: The DA input groups a grid world offers, and their widths.
INPUTS = sensors.INPUT_SIZES


@dataclasses.dataclass(frozen=True)
class GridWorld:
    """A grid world: static and hashable. The tables it senses from are built once, on first use.

    arena: the layout; start: (row, col, heading) or None for a free pose drawn per vehicle;
    light: the light cell (None: the map's ``L``, or no light); light_threshold, light_decay:
    the photo-resistor response; near_max, middle_max: the quantiser's bounds in steps (7.2.3:
    near <= 1 < middle <= 5 < far); near_within: the binary "near" units' distance; predator: a
    :class:`Predator` or None; blocked_da_move: what a DA move into a wall does (one of
    :data:`BLOCKED_DA_MOVES`): "stay" keeps the cell and heading (the vehicle can repeat it
    forever, 7.4.3), "turn" turns in place as a reflex's blocked turn always does (a blocked F,
    which has no turn, still keeps the pose), "deflect" turns in place as "turn" does and turns a
    blocked F one heading unit away from the whisker it touched (head-on: either way with
    probability 1/2), so that no blocked move leaves the pose as it was. Validated on construction.
    """

    arena: arena_lib.Arena
    start: tuple | None = None
    light: tuple | None = None
    light_threshold: float = 2.0
    light_decay: float = 2.0
    near_max: int = 1
    middle_max: int = 5
    near_within: int = 3
    predator: Predator | None = None
    blocked_da_move: str = "stay"

    def __post_init__(self):
        if self.predator is not None:
            if not isinstance(self.predator, Predator):
                raise ValueError(
                    f"predator: expected None or a ridax.worlds.grid.world.Predator, got {type(self.predator).__name__}"
                )
            if isinstance(self.arena, arena_lib.Arena):
                object.__setattr__(self, "predator", self.predator.validated(self.arena))
        _validate.choice("blocked_da_move", self.blocked_da_move, BLOCKED_DA_MOVES)
        if not isinstance(self.arena, arena_lib.Arena):
            raise ValueError(f"arena: expected a ridax.arena.Arena, got {type(self.arena).__name__}")
        if self.light is not None:
            row, col = arena_lib.cells(self.light, 2, "light", "expected (row, col) integers")
            if not self.arena.is_free(row, col):
                raise ValueError(f"light: ({row}, {col}) is outside arena {self.arena.name!r} or inside a wall")
            object.__setattr__(self, "light", (row, col))
        _validate.number("light_threshold", self.light_threshold, 0.0, 1e3, lo_open=True)
        _validate.number("light_decay", self.light_decay, 0.0, 1e3, lo_open=True)
        _validate.integer("near_within", self.near_within, lo=1)
        if self.start is not None:
            object.__setattr__(self, "start", self.arena.validate_pose(self.start, "start"))
        _validate.integer("near_max", self.near_max, lo=0)
        _validate.integer("middle_max", self.middle_max, lo=self.near_max)

    def replace(self, **changes) -> "GridWorld":
        return dataclasses.replace(self, **changes)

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
        if self.arena.shadow:
            spec["shadow"] = jax.ShapeDtypeStruct((), jnp.bool_)
        if self.predator is not None:
            spec["predator"] = jax.ShapeDtypeStruct((), jnp.bool_)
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
        if self.arena.shadow:
            out["shadow"] = sensors.shadow_cells(self.arena.shape, self.arena.shadow)
        if self.predator is not None:
            out["predator_lap"] = self.predator.validated(self.arena).lap
        out.update(_pose_tables(self.arena, out))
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

    def sense(self, pose: Pose, objects=None) -> dict:
        """The action-independent readings at a pose (``sensors``); ``objects``: the moving
        objects' state (:meth:`init_objects`), needed when the world has any (a
        :class:`GridState` carries its own)."""
        if objects is None and isinstance(pose, GridState):
            objects = pose.objects
        t = self._tables
        p = self.packed(pose)
        senses = {
            "sonar": sensors.one_hot_levels(t["pose_sonar"][p]),
            "sonar_near": t["pose_sonar_near"][p],
        }
        if self.light_cell is not None:
            senses["light"] = sensors.one_hot_levels(t["pose_light"][p])
            senses["light_intensity"] = t["pose_light_intensity"][p]
        if self.arena.shadow:
            senses["shadow"] = t["shadow"][pose.row, pose.col]
        if self.predator is not None:
            if objects is None:
                raise ValueError("objects: this world has a predator; pass its state (world.init_objects())")
            senses["predator"] = self.touching(objects, pose)
        return senses

    def probe(self, pose: Pose):
        """``probe(action) -> {"whiskers": bool [2]}``: the whiskers tested against a move
        (a reflex's STAY or FLASH moves nothing and touches nothing)."""

        bits_table, p = self._tables["pose_whiskers"], self.packed(pose) * arena_lib.N_ACTIONS

        def whiskers(action):
            action = jnp.asarray(action, jnp.int32)
            still = action >= arena_lib.N_ACTIONS
            bits = bits_table[p + jnp.where(still, arena_lib.FORWARD, action)]
            return {"whiskers": jnp.stack([(bits & 1) > 0, (bits & 2) > 0]) & ~still}

        return whiskers

    def packed(self, pose: Pose):
        """int32 []: the pose as one index, (row * W + col) * 8 + heading."""
        return (pose.row * self.arena.shape[1] + pose.col) * arena_lib.N_HEADINGS + pose.heading

    def unpacked(self, p):
        """(row, col, heading) of a packed pose."""
        cells = p // arena_lib.N_HEADINGS
        return cells // self.arena.shape[1], cells % self.arena.shape[1], p % arena_lib.N_HEADINGS

    def move_pose(self, pose: Pose, action, turn_if_blocked=False):
        """(pose', blocked): a blocked move keeps the cell, and the heading unless turn_if_blocked;
        STAY and FLASH keep the pose."""
        action = jnp.asarray(action, jnp.int32)
        still = action >= arena_lib.N_ACTIONS
        t, p = self._tables, self.packed(pose)
        index = p * arena_lib.N_ACTIONS + jnp.where(still, arena_lib.FORWARD, action)
        blocked = t["pose_blocked"][index]
        ahead = jnp.where(
            blocked, jnp.where(jnp.asarray(turn_if_blocked), t["pose_turned"][index], p), t["pose_ahead"][index]
        )
        row, col, heading = self.unpacked(ahead)
        moved = Pose(row=row, col=col, heading=heading)
        return jax.tree.map(lambda old, new: jnp.where(still, old, new), pose, moved), blocked & ~still

    @staticmethod
    def valid_action(action, by_reflex):
        """bool []: ``action`` is one this world takes: a move (0 .. 4) from the DA, or also STAY
        and FLASH (5, 6) from a reflex (``by_reflex``, bool []). Anything else (a user's reflex
        proposing 9, or -1) is not one: the engine does not take it (``invalid_action_at``)."""
        action = jnp.asarray(action, jnp.int32)
        return (action >= 0) & (action < jnp.where(by_reflex, N_REFLEX_ACTIONS, arena_lib.N_ACTIONS))

    def init_objects(self):
        """The moving objects' first state: a :class:`PredatorState`, or None without one."""
        if self.predator is None:
            return None
        zero = jnp.int32(0)
        return PredatorState(phase=jnp.int32(self.predator.start), away=zero, contacts=zero, flashes=zero)

    def predator_cell(self, objects: PredatorState):
        """int32 [2]: the predator's (row, col) (where it will come back while it is away)."""
        return jnp.asarray(self._host_tables["predator_lap"])[objects.phase]

    def touching(self, objects: PredatorState, pose: Pose):
        """bool []: the predator is in the arena and on or next to the vehicle's cell."""
        cell = self.predator_cell(objects)
        return (objects.away == 0) & sensors.touching(pose.row, pose.col, cell[0], cell[1])

    def advance(self, objects, pose: Pose, action, new_pose: Pose):
        """The moving objects' step, once the vehicle has moved from ``pose`` to ``new_pose``
        by ``action``. The predator counts a contact when it touched the vehicle at ``pose``
        (what the vehicle sensed); a FLASH then drives it off for ``away`` steps. Else it stays
        to attack while it touches the vehicle at ``new_pose``, and walks on when it does not."""
        if objects is None:
            return None
        lap_length = self.predator.lap.shape[0]
        sensed = self.touching(objects, pose)
        flashed = sensed & (jnp.asarray(action, jnp.int32) == FLASH)
        present = (objects.away == 0) & ~flashed
        walks = present & ~self.touching(objects, new_pose)
        return PredatorState(
            phase=jnp.where(walks, (objects.phase + 1) % lap_length, objects.phase).astype(jnp.int32),
            away=jnp.where(flashed, self.predator.away, jnp.maximum(objects.away - 1, 0)).astype(jnp.int32),
            contacts=objects.contacts + sensed.astype(jnp.int32),
            flashes=objects.flashes + flashed.astype(jnp.int32),
        )

    def inputs(self, senses: dict, names) -> jnp.ndarray:
        """float32 [n]: the named input groups of ``senses``, concatenated."""
        return jnp.concatenate([senses[name] for name in names])

    # -- the runner's world protocol (ridax.worlds.base) ------------------------------------
    name = "grid"
    input_sizes = INPUTS
    n_actions = arena_lib.N_ACTIONS
    reflex_action_range = (0, N_REFLEX_ACTIONS)
    forward = arena_lib.FORWARD
    n_start_noise = 1

    def params(self):
        return None  # every number of the grid world is static (its tables are built from them)

    def init(self, seed, u, params=None) -> GridState:
        """The first state: :meth:`start_pose` from ``u[0]``, and the moving objects'."""
        pose = self.start_pose(u[0])
        return GridState(row=pose.row, col=pose.col, heading=pose.heading, objects=self.init_objects())

    def pose(self, state: GridState):
        """int8 [3]: (row, col, heading)."""
        return state.as_array()

    def running(self, state):
        return None  # a grid run ends with its steps (or its protocol's legs)

    def move(self, state: GridState, decision, noise, healthy, params=None) -> tuple[GridState, Moved]:
        """Apply ``decision``'s action. A collision is a blocked move, or the move that reached
        the winning RI was tried and touched (:func:`ridax.core.tried_below`), or the DA's own
        move touched. A blocked DA move does :attr:`blocked_da_move`; a reflex's always turns.
        Where ``healthy`` is False nothing moves and nothing collides; the predator steps."""
        probe = self.probe(state)
        action, winner = decision.action, decision.winner
        da_contact = probe(decision.da_action)["whiskers"].any()
        if decision.proposals:  # the true contacts (a faulted whisker may have felt otherwise)
            contacts = jnp.stack([probe(below)["whiskers"].any() for below in core.belows(decision)])
            tried_contact = jnp.where(winner > 0, core.tried_below(decision, contacts), da_contact)
        else:
            tried_contact = da_contact
        old = state.as_pose
        turn_da = self.blocked_da_move != "stay"
        pose, blocked = self.move_pose(old, action, turn_if_blocked=(winner > 0) | turn_da)
        if self.blocked_da_move == "deflect":  # a blocked F: one heading unit away from the touched whisker
            left, right = probe(action)["whiskers"]
            coin = noise(STREAM_DEFLECT, (1,))[0] < 0.5
            away = jnp.where(left & right, jnp.where(coin, 1, -1), jnp.where(left, 1, -1))
            deflected = blocked & (winner == 0) & (action == arena_lib.FORWARD)
            heading = jnp.where(deflected, (pose.heading + away) % arena_lib.N_HEADINGS, pose.heading)
            pose = pose.replace(heading=heading.astype(pose.heading.dtype))
        pose = jax.tree.map(lambda new, was: jnp.where(healthy, new, was), pose, old)
        collided = (blocked | tried_contact) & healthy
        objects = self.advance(state.objects, old, action, pose)
        new = GridState(row=pose.row, col=pose.col, heading=pose.heading, objects=objects)
        return new, Moved(collided=collided, reward=jnp.float32(0.0))

    def check_vehicle(self, agent, protocol):
        """ValueError when the agent or the protocol needs a light this world lacks, or a
        protocol's starts are not free poses of the arena; returns the protocol, its starts
        normalised."""
        needs_light = (
            "light" in agent.da_inputs
            or protocol is not None
            or any(getattr(r, "needs_light", False) for r in agent.reflexes + agent.shaping)
        )
        if needs_light and self.light_cell is None:
            raise ValueError(
                f"light: this vehicle needs a light, and arena {self.arena.name!r} has no 'L' and no light was given"
            )
        return protocol.validated(self.arena) if protocol is not None else None


def _pose_tables(arena: arena_lib.Arena, tables: dict) -> dict:
    """Tables indexed by the packed pose p = (row * W + col) * 8 + heading (and, times 5 plus a
    move, by pose and move): one gather a reading instead of three indices each. Built by
    :func:`sensors.whiskers` and :func:`arena_lib.move` themselves, so they hold the same values."""
    h, w = arena.shape
    n_poses = h * w * arena_lib.N_HEADINGS
    row, col, heading = np.unravel_index(np.arange(n_poses), (h, w, arena_lib.N_HEADINGS))
    out = {f"pose_{k}": tables[k].reshape(n_poses, -1) for k in ("sonar_levels", "sonar_near") if k in tables}
    out["pose_sonar"] = out.pop("pose_sonar_levels")
    if "light_levels" in tables:
        out["pose_light"] = tables["light_levels"].reshape(n_poses, -1)
        out["pose_light_intensity"] = tables["light_intensity"].reshape(n_poses, -1)
    # every (pose, move) through the step's own functions, once, on the host
    pose = np.repeat(np.arange(n_poses), arena_lib.N_ACTIONS)
    move = np.tile(np.arange(arena_lib.N_ACTIONS), n_poses)
    row, col, heading = (np.asarray(x)[pose] for x in (row, col, heading))
    with jax.ensure_compile_time_eval():
        blocked = jnp.asarray(tables["blocked"])
        left, right = np.asarray(sensors.whiskers(blocked, row, col, heading, move))
        moved = [np.asarray(x) for x in arena_lib.move(blocked, row, col, heading, move, True)]
    next_row, next_col, next_heading, blocked = moved
    out["pose_whiskers"] = (left.astype(np.int8) | (right.astype(np.int8) << 1)).astype(np.int8)
    out["pose_blocked"] = blocked
    out["pose_turned"] = ((row * w + col) * arena_lib.N_HEADINGS + next_heading).astype(np.int32)
    out["pose_ahead"] = ((next_row * w + next_col) * arena_lib.N_HEADINGS + next_heading).astype(np.int32)
    return out


def free_poses(arena: arena_lib.Arena) -> np.ndarray:
    """int32 [F, 3]: every (row, col, heading) on a free cell."""
    cells = np.argwhere(~arena.walls)
    return np.array([(r, c, h) for r, c in cells for h in range(arena_lib.N_HEADINGS)], np.int32).reshape(-1, 3)
