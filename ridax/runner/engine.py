"""The engine: the grid vehicle, scanned over time and vmapped over seeds.

    config = ridax.tasks.task1()
    result = ridax.run(config, seeds=1024)

Like PureJaxRL's ``make_train``, :func:`make_run` turns a static configuration into one pure,
un-jitted function ``run_fn(seeds, params) -> Result``; :func:`jit` compiles it with the
batch-invariant options, and :func:`run` validates its arguments in plain Python, shards the
seeds over the devices and calls it.

One step, for each vehicle: the grid world (:class:`ridax.worlds.grid.world.GridWorld`)
senses, the RIDA core (:func:`ridax.core.rida_step`) decides, the world moves:

    senses  = world.sense(pose)                             (the DA's inputs)
    phi_DA  = DA.step(x, R_{t-1}, teacher_{t-1})            (learns from step t-1, then acts)
    cascade: RI_k proposes, its whiskers testing the move from below
    action, R_RI, winner = arbitrate(...)                   (precedence masking)
    pose', blocked = world.move(pose, action)               (a reflex's blocked move still turns)
    collided = blocked, or the attempted move that reached the winner touched a wall
    R_t = R_RI, or, when the DA acted, collision_reinforcement if it collided, else the shaping reflexes' R

Every seed's random numbers derive from its own integer seed (``ridax.rng``), so a seed's
results do not depend on the seeds run beside it.
"""

from __future__ import annotations

import dataclasses
import functools
import os
import warnings
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct

from ridax import _validate, core
from ridax.worlds import base as world_protocol
from ridax.runner import faults as fault_lib
from ridax.runner import rng
from ridax.worlds.grid import arena as arena_lib, sensors
from ridax.runner.devices import arenas_per_chunk, resolve as resolve_devices, shard_seeds
from ridax.core import Teacher
from ridax.runner.protocols import Legs
from ridax.worlds.grid.reflexes import PolicyReflex
from ridax.worlds.grid.world import GridWorld
from ridax.learners.base import sized
from ridax.learners.rrnn import RRNN

RECORDS = ("full", "bins", "telemetry")
#: DA input kinds and their widths: the sonar and the light ring one-hot (near/middle/far),
#: and the sonar's binary "wall within near_within steps" units of vehicle 4 (App. D).
DA_INPUTS = sensors.INPUT_SIZES
MAX_SEED = 2**32 - 1
#: The most steps a run takes: its step counter is an int32 (and t + 1 must fit).
MAX_STEPS = 2**31 - 2
#: Steps of a trial without a legs protocol (7.3.3, 7.4.3: 100 time steps).
DEFAULT_STEPS = 100


def _same_da(a, b) -> bool:
    """Whether two learner specs build the same DA state: the same type and the same static
    fields. Their traced hyperparameters (``params()``) may differ: each pretraining phase runs
    with its own (e.g. a DA trained on task 2 and then frozen, every rate 0, in task 3)."""
    if type(a) is not type(b) or not dataclasses.is_dataclass(a):
        return a == b
    traced = {f.name for f in dataclasses.fields(a.params())} if dataclasses.is_dataclass(a.params()) else set()
    static = [f.name for f in dataclasses.fields(a) if f.name not in traced]
    return all(getattr(a, n) == getattr(b, n) for n in static)


def _check_learner_actions(learner, n_inputs: int, world) -> None:
    """ValueError when the DA's action (traced abstractly) is not of the world's action layout."""
    params = learner.params()
    try:
        action = jax.eval_shape(
            lambda: learner.step(
                params,
                learner.init(params, n_inputs, jnp.zeros(learner.n_init(n_inputs), jnp.float32)),
                jnp.zeros(n_inputs, jnp.float32),
                jnp.float32(0.0),
                jnp.zeros(learner.n_noise, jnp.float32),
                teacher=core.init_state((), (), _zeros(world.action_spec)).teacher,
            )[0]
        )
    except Exception as error:  # noqa: BLE001 - reported with the learner's name
        raise ValueError(
            f"learner: {learner.name} failed on this world's inputs: {type(error).__name__}: {error}"
        ) from None
    want = world.action_spec
    if jax.tree.structure(action) != jax.tree.structure(want) or any(
        a.shape != w.shape or jnp.dtype(a.dtype).kind != jnp.dtype(w.dtype).kind
        for a, w in zip(jax.tree.leaves(action), jax.tree.leaves(want))
    ):
        raise ValueError(
            f"learner: {learner.name} proposes {_describe(action)}, but the {world.name} world's actions are "
            f"{_describe(want)}; a discrete learner picks a row of a table: ridax.learners.Tabled(learner, commands)"
        )


def _zeros(spec):
    return jax.tree.map(lambda s: jnp.zeros(s.shape, s.dtype), spec)


def _describe(tree) -> str:
    return ", ".join(f"{jnp.dtype(leaf.dtype).name} {list(leaf.shape)}" for leaf in jax.tree.leaves(tree))


def _check_learner(learner) -> None:
    if not isinstance(learner, core.Learner):
        raise ValueError(
            f"learner: {learner!r} is not a learner (it needs name, n_noise, n_init, params, init and step; "
            "e.g. ridax.learners.RRNN())"
        )


#: The agent's flat field names (``config.replace`` routes them, and the world's own fields, to
#: the part that holds them: ``config.replace(arena=...)`` changes ``config.world``).
AGENT_FIELDS = ("learner", "reflexes", "shaping", "da_inputs", "collision_reinforcement")


@dataclasses.dataclass(frozen=True)
class Agent:
    """What acts in a world: the DA, its RIs, its shaping reflexes, the senses it reads, and what
    it is told when its own move collides. Static, hashable, validated on construction.

    Attributes:
      learner: the DA spec (``RRNN()``, ``Forward()``); its action count is the world's
        (``VehicleConfig`` sizes a learner whose ``n_actions`` is None).
      reflexes: the RIs, any order; their ``rank`` fields give the precedence.
      shaping: reflexes that never take control and only shape the DA's reward: when the DA
        acts and does not collide, the highest-ranked active one's reinforcement reaches it
        (the "simple reinforcement" of the no-RI comparison vehicles, 7.5, 7.6).
      da_inputs: which senses feed the DA, concatenated in this order.
      collision_reinforcement: what the DA receives when its own move collides and no RI
        took control (the DA-only vehicle learns from collision punishment, 7.4.3).
    """

    learner: Any = dataclasses.field(default_factory=RRNN)
    reflexes: tuple = ()
    shaping: tuple = ()
    da_inputs: tuple[str, ...] = ("sonar",)
    collision_reinforcement: float = -1.0

    def __post_init__(self):
        unsized = dataclasses.is_dataclass(self.learner) and getattr(self.learner, "n_actions", 0) is None
        if not unsized:  # an unsized one is checked once the vehicle sizes it
            _check_learner(self.learner)
        if not isinstance(self.reflexes, tuple):
            raise ValueError("reflexes: expected a tuple of reflexes")
        if (
            not isinstance(self.da_inputs, tuple)
            or not self.da_inputs
            or not all(isinstance(n, str) for n in self.da_inputs)
        ):
            raise ValueError(f"da_inputs: {self.da_inputs!r}; expected a non-empty tuple of sense names")
        twice = sorted({name for name in self.da_inputs if list(self.da_inputs).count(name) > 1})
        if twice:
            raise ValueError(f"da_inputs: {twice[0]!r} is given twice; the DA would read the same sense twice")
        if not isinstance(self.shaping, tuple):
            raise ValueError("shaping: expected a tuple of reflexes")
        for shaper in self.shaping:
            if isinstance(shaper, PolicyReflex):
                raise ValueError(f"shaping: {shaper.name!r} is a trained-DA RI (from_policy); it can only be a reflex")
        _validate.number("collision_reinforcement", self.collision_reinforcement, -1e6, 1e6)

    def replace(self, **changes) -> "Agent":
        return dataclasses.replace(self, **changes)


@dataclasses.dataclass(frozen=True)
class VehicleConfig:
    """A vehicle: a world, an agent and a protocol. Static, hashable, validated on construction.

        config = VehicleConfig("mine", world=GridWorld(arena, start=(2, 2, 0)), agent=Agent(RRNN()))
        config.replace(arena=other_map, learner=MLP())   # routed to config.world and config.agent

    Attributes:
      name: a label for reports.
      world: the world (:class:`ridax.worlds.grid.world.GridWorld`: the arena, the start, the
        light, the sensors' settings, a predator, what a blocked DA move does).
      agent: the :class:`Agent` (the DA, the RIs, the shaping reflexes, the DA's inputs).
      protocol: None, or a :class:`ridax.protocols.Legs` (task 2's successive legs, 7.5.3): the
        world's ``start`` is then its first start, and the vehicle stops after the last leg.
      pretrain: ((config, steps), ...) phases the DA is trained on first, inside the same
        compiled program (task 3 starts from a DA trained 200 steps on task 2, 7.6.2).
      faults: a tuple of :class:`ridax.faults.Fault`, scheduled inside the compiled run: the DA,
        an RI or a sensor removed or damaged from a given step (graceful degradation, 1.7
        claim 3, fig. 3-15).
      rng: "hash" or "threefry" (``ridax.rng``).
      bin_steps: the width of the metric bins (the thesis plots per 10 steps).

    The world's and the agent's fields read through as shorthands: ``config.arena`` is
    ``config.world.arena``, ``config.learner`` is ``config.agent.learner``, and so on.
    """

    name: str
    world: GridWorld
    agent: Agent = dataclasses.field(default_factory=Agent)
    protocol: Legs | None = None
    pretrain: tuple = ()
    faults: tuple = ()
    rng: str = "hash"
    bin_steps: int = 10

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"name: expected a non-empty str (the label in reports), got {self.name!r}")
        lacks = world_protocol.missing(self.world)
        if lacks:
            raise ValueError(
                f"world: a {type(self.world).__name__} is not a world the runner can run (it lacks "
                f"{', '.join(lacks)}; see ridax.worlds.base), e.g. a ridax.GridWorld"
            )
        if not isinstance(self.agent, Agent):
            raise ValueError(f"agent: expected a ridax.engine.Agent, got {type(self.agent).__name__}")
        world = self.world
        n_world = world.n_actions
        if n_world is not None:
            learner = sized(self.agent.learner, n_world)  # e.g. the grid's five moves
            if learner is not self.agent.learner:
                object.__setattr__(self, "agent", self.agent.replace(learner=learner))
        elif dataclasses.is_dataclass(self.learner) and getattr(self.learner, "n_actions", 0) is None:
            raise ValueError(
                f"learner: {self.learner.name} picks one of n actions, but the {world.name} world's actions are "
                f"{_describe(world.action_spec)}; a discrete learner picks a row of a table: "
                "ridax.learners.Tabled(learner, commands)"
            )
        _check_learner(self.learner)
        n_actions = getattr(self.learner, "n_actions", n_world)
        if n_world is not None and n_actions != n_world:
            moves = f" ({', '.join(arena_lib.ACTIONS)})" if isinstance(world, GridWorld) else ""
            raise ValueError(
                f"learner: {self.learner.name} proposes one of {n_actions} actions, but the {world.name} world has "
                f"{n_world} moves{moves}; give it n_actions={n_world}"
            )
        unknown = [name for name in self.da_inputs if name not in world.input_sizes]
        if unknown:
            raise ValueError(f"da_inputs: {unknown[0]!r}; each must be one of {sorted(world.input_sizes)}")
        if n_world is None:  # a world of vector actions: the DA must propose one
            _check_learner_actions(self.learner, self.n_inputs, world)
        if self.protocol is not None and not isinstance(self.protocol, Legs):
            raise ValueError(f"protocol: expected None or a ridax.protocols.Legs, got {type(self.protocol).__name__}")
        object.__setattr__(self, "protocol", world.check_vehicle(self.agent, self.protocol))
        if not isinstance(self.pretrain, tuple):
            raise ValueError("pretrain: expected a tuple of (VehicleConfig, steps) pairs")
        for i, phase in enumerate(self.pretrain):
            if not (isinstance(phase, tuple) and len(phase) == 2 and isinstance(phase[0], VehicleConfig)):
                raise ValueError(f"pretrain[{i}]: expected a (VehicleConfig, steps) pair")
            _validate.integer(f"pretrain[{i}].steps", phase[1], lo=1)
            if not _same_da(phase[0].learner, self.learner) or phase[0].n_inputs != self.n_inputs:
                raise ValueError(
                    f"pretrain[{i}]: its DA ({phase[0].learner}, {phase[0].n_inputs} inputs) differs from "
                    "this vehicle's"
                )
        if self.protocol is not None and world.start != self.protocol.starts[0]:
            world = world.replace(start=self.protocol.starts[0])
        object.__setattr__(self, "world", _world(world))
        world = self.world
        for field, components in (("reflexes", self.reflexes), ("shaping", self.shaping)):
            checkable = tuple(r for r in components if not isinstance(r, PolicyReflex))  # its state is a trained DA's
            core.check_ranks(components, where=field)
            core.check_actions(  # a shaping reflex's action is never taken: only the RIs' range matters
                checkable,
                world.senses_spec(),
                world.action_spec,
                where=field,
                action_range=world.reflex_action_range if field == "reflexes" else None,
            )
        _validate.choice("rng", self.rng, rng.GENERATORS)
        _validate.integer("bin_steps", self.bin_steps, lo=1)
        fault_lib.check_faults(self.faults, [r.name for r in self.reflexes], tuple(world.senses_spec()))

    def replace(self, **changes) -> "VehicleConfig":
        """A copy with ``changes``: its own fields, or the world's (``arena``, ``start``,
        ``light``, ...) and the agent's (``learner``, ``reflexes``, ...), routed to them. A new
        ``arena`` without a new ``start`` moves a start that was the old map's start cell (its
        ``S``, or (2, 2)) to the new map's, keeping the heading, so ``task1().replace(arena=my_map)``
        starts on my_map's ``S``."""
        own = [f.name for f in dataclasses.fields(self)]
        world_fields = [f.name for f in dataclasses.fields(self.world)] if dataclasses.is_dataclass(self.world) else []
        fields = own + world_fields + list(AGENT_FIELDS)
        unknown = sorted(set(changes) - set(fields))
        if unknown:
            raise ValueError(f"{unknown[0]}: not a field of VehicleConfig (fields: {', '.join(fields)})")
        protocol = changes.get("protocol", self.protocol)
        if "start" in changes and protocol is not None:
            raise ValueError("start: a legs protocol starts each leg at its own start; change protocol.starts")
        new_arena = changes.get("arena")
        if (
            isinstance(new_arena, arena_lib.Arena)
            and isinstance(self.world, GridWorld)
            and "start" not in changes
            and protocol is None
        ):
            if self.start is not None and tuple(self.start[:2]) == self.arena.start_cell:
                changes["start"] = (*new_arena.start_cell, self.start[2])
        world = {k: changes.pop(k) for k in world_fields if k in changes}
        agent = {k: changes.pop(k) for k in AGENT_FIELDS if k in changes}
        if world:
            changes["world"] = changes.get("world", self.world).replace(**world)
        if agent:
            changes["agent"] = changes.get("agent", self.agent).replace(**agent)
        return dataclasses.replace(self, **changes)

    # The world's and the agent's fields, read through.
    arena = property(lambda self: self.world.arena)
    start = property(lambda self: self.world.start)
    light = property(lambda self: self.world.light)
    light_threshold = property(lambda self: self.world.light_threshold)
    light_decay = property(lambda self: self.world.light_decay)
    near_max = property(lambda self: self.world.near_max)
    middle_max = property(lambda self: self.world.middle_max)
    near_within = property(lambda self: self.world.near_within)
    predator = property(lambda self: self.world.predator)
    blocked_da_move = property(lambda self: self.world.blocked_da_move)
    learner = property(lambda self: self.agent.learner)
    reflexes = property(lambda self: self.agent.reflexes)
    shaping = property(lambda self: self.agent.shaping)
    da_inputs = property(lambda self: self.agent.da_inputs)
    collision_reinforcement = property(lambda self: self.agent.collision_reinforcement)

    @property
    def protocol_steps(self) -> int:
        """The task's own length: every leg's cap for a legs protocol, else 100 (the thesis's trials)."""
        if self.protocol is not None:
            return self.protocol.steps
        return getattr(self.world, "default_steps", DEFAULT_STEPS)

    @property
    def light_cell(self) -> tuple[int, int] | None:
        return getattr(self.world, "light_cell", None)

    @property
    def ranked_shaping(self) -> tuple:
        return tuple(sorted(self.shaping, key=lambda r: r.rank))

    @property
    def ranked_reflexes(self) -> tuple:
        """The RIs ordered by rank, lowest first (RI_1 .. RI_p)."""
        return tuple(sorted(self.reflexes, key=lambda r: r.rank))

    @property
    def components(self) -> tuple[str, ...]:
        """Names of the components by winner index: 0 the DA, k RI_k."""
        return ("DA",) + tuple(r.name for r in self.ranked_reflexes)

    @property
    def n_inputs(self) -> int:
        return sum(self.world.input_sizes[name] for name in self.da_inputs)

    def params(self) -> "Params":
        """The numeric hyperparameters as a pytree of arrays (vmap it for a grid)."""
        return Params(
            learner=self.learner.params(),
            reflexes=tuple(r.params() for r in self.ranked_reflexes),
            collision_reinforcement=jnp.float32(self.collision_reinforcement),
            shaping=tuple(r.params() for r in self.ranked_shaping),
            faults=tuple(f.params() for f in self.faults),
            world=self.world.params(),
        )


@functools.lru_cache(maxsize=128)
def _world(world):
    return world  # one instance per distinct world, so its tables are built once


@struct.dataclass
class Params:
    learner: Any
    reflexes: tuple
    collision_reinforcement: jnp.ndarray
    shaping: tuple = ()
    faults: tuple = ()  # ridax.faults.FaultParams, one per VehicleConfig.faults
    world: Any = None  # the world's traced numbers (world.params(); None for the grid's)


@struct.dataclass
class VehicleState:
    seed: jnp.ndarray  # uint32 []
    t: jnp.ndarray  # int32 [], steps taken
    world: Any  # the vehicle's world state (the grid's GridState: pose and moving objects)
    learner: Any
    reflexes: tuple
    reinforcement: jnp.ndarray  # float32 [], R for the last step, not yet learned from
    teacher: Teacher  # the winning RI's action at the last step, if an RI won
    shaping: tuple = ()  # the shaping reflexes' states
    protocol: Any = None  # the protocol's state (ridax.protocols.LegsState), None without one
    nonfinite_at: jnp.ndarray = -1  # int32 [], the step its DA's state first held a NaN or inf (-1: never)
    faults: tuple = ()  # per fault: a stuck sensor's reading or a removed DA's state, else None (ridax.faults)
    invalid_action_at: jnp.ndarray = -1  # int32 [], the step an action out of the world's range first won (-1: never)

    # a grid vehicle's pose, read through from its GridState
    row = property(lambda self: self.world.row)
    col = property(lambda self: self.world.col)
    heading = property(lambda self: self.world.heading)


@struct.dataclass
class StepRecord:
    collided: jnp.ndarray  # bool []
    winner: jnp.ndarray  # int8 [], 0 the DA, k RI_k
    reinforcement: jnp.ndarray  # float32 []
    pose: jnp.ndarray  # int8 [3], (row, col, heading) after the step
    overrode: jnp.ndarray  # bool [], the winner's action differs from the DA's
    telemetry: Any = None  # :class:`Telemetry` of this step (kept by a run with record="telemetry")


@struct.dataclass
class Telemetry:
    """One step's read-outs (thesis 7.2.4's playback telemetry), recorded with
    ``record="telemetry"``; with a leading [S, T] in :attr:`Result.telemetry`.

    senses: {name: float32 [n]} the readings the step started from (``sonar`` [15] and,
      with a light, ``light`` [15] and ``light_intensity`` [5]: the one-hot near/middle/far
      levels of the five ring directions, and the photo-resistors' response).
    whiskers: bool [2], the whiskers' contacts testing the DA's proposal.
    da_action: int32 [], phi_DA. action: int32 [], the move that reached the actuators.
    ri_active: bool [p], each RI's activation (by rank). ri_action: int32 [p], its proposal.
    """

    senses: dict
    whiskers: jnp.ndarray
    da_action: jnp.ndarray
    action: jnp.ndarray
    ri_active: jnp.ndarray
    ri_action: jnp.ndarray


@struct.dataclass
class BinRecord:
    collisions: jnp.ndarray  # int32 []
    control: jnp.ndarray  # int32 [p + 1], steps each component controlled
    positive: jnp.ndarray  # int32 [], steps with R > 0
    negative: jnp.ndarray  # int32 [], steps with R < 0
    overrides: jnp.ndarray  # int32 [p + 1], steps each RI changed the DA's action (its "activations")


@struct.dataclass
class Result:
    """What a run returns; leading axis the seeds.

    seeds: uint32 [S].
    collisions_per_bin: int32 [S, B], collisions per ``bin_steps`` steps (the last bin may be
      shorter when steps is not a multiple of bin_steps).
    control_per_bin: int32 [S, B, p + 1], steps controlled by the DA (0) and each RI.
    positive_per_bin, negative_per_bin: int32 [S, B], steps with R > 0, R < 0.
    overrides_per_bin: int32 [S, B, p + 1], steps each RI changed the DA's action (the
      thesis's RI "activations", figs. 7-12, 7-14; index 0 stays 0). After the last leg of a
      legs protocol a stopped vehicle counts for no component.
    collisions: bool [S, T], winner: int8 [S, T], reinforcement: float32 [S, T] and
      poses: int8 [S, T + 1, 3] (start pose first), with record="full"; None with "bins".
    telemetry: :class:`Telemetry` [S, T] with record="telemetry" (the per-step arrays of "full"
      as well); None otherwise. ``ridax.telemetry`` writes and reads it as a file.
    steps_to_light, leg_collisions: int32 [S, n_legs] with a legs protocol (task 2): steps
      each leg took to reach the light (``leg_steps`` where it was not found, -1 where the run
      ended before the leg did) and its collisions; None otherwise.
    light_found: bool [S, n_legs] with a legs protocol: the leg ended on the light (it tells
      a leg that found the light at its very last step from one that did not find it).
    nonfinite_at: int32 [S], the first step the seed's vehicle sat out because its DA state held
      a NaN or inf (0: a given or trained-DA RI state already did), -1 where it stayed finite.
      The DA's small leaves (its per-step signals) are checked every step, its weight matrices
      after every bin, so a NaN that has not reached the signals is found by the bin's end.
      From that step the vehicle stops: it no longer moves and its steps count for no
      component, so it never passes for a good performer; statistics leave it out (:attr:`finite`).
    invalid_action_at: int32 [S], the first step (counted as ``nonfinite_at`` counts) the action
      reaching the actuators was outside the world's range (a move 0..4 from the DA, or also
      STAY 5 and FLASH 6 from an RI; a user's reflex proposing 9 or -1), -1 where none was. Such
      an action is never taken, wrapped or clipped: the vehicle sits out from that step on, as
      for a non-finite DA, and statistics leave it out too (:attr:`healthy`).
    final: the VehicleState after the last step (learner state included).
    """

    seeds: jnp.ndarray
    collisions_per_bin: jnp.ndarray
    control_per_bin: jnp.ndarray
    positive_per_bin: jnp.ndarray
    negative_per_bin: jnp.ndarray
    overrides_per_bin: jnp.ndarray
    final: VehicleState
    steps_to_light: Any = None
    leg_collisions: Any = None
    light_found: Any = None
    nonfinite_at: Any = None
    invalid_action_at: Any = None
    collisions: Any = None
    winner: Any = None
    reinforcement: Any = None
    poses: Any = None
    telemetry: Any = None

    @property
    def total_collisions(self):
        """int32 [S]."""
        return self.collisions_per_bin.sum(-1)

    def _arrays(self) -> dict:
        from ridax.runner.analysis import DIMS

        return {k: np.asarray(getattr(self, k))[None] for k in DIMS if getattr(self, k) is not None}

    def _components(self, components) -> list:
        n = np.shape(self.control_per_bin)[-1]
        return list(components) if components is not None else ["DA", *(f"RI{k}" for k in range(1, n))]

    def to_xarray(self, components=None, bin_steps: int = 10):
        """The per-bin and per-seed arrays as an ``xarray.Dataset`` (dims grid of length 1, seed,
        bin, component, leg; :func:`ridax.analysis.to_xarray`). ``components``: the names by
        winner index (``config.components``; default DA, RI1, ...); ``bin_steps``: the config's."""
        from ridax.runner import analysis

        return analysis.to_xarray(self._arrays(), self.seeds, [{}], self._components(components), bin_steps)

    def to_dataframe(self, components=None):
        """One row per seed, the arrays summed over bins (:func:`ridax.analysis.to_dataframe`)."""
        from ridax.runner import analysis

        return analysis.to_dataframe(self._arrays(), self.seeds, [{}], self._components(components))

    @property
    def finite(self):
        """bool [S]: the seed's DA (and trained-DA RIs) stayed finite for the whole run."""
        return self.nonfinite_at < 0

    @property
    def valid_actions(self):
        """bool [S]: every action that reached the seed's actuators was in the world's range."""
        return self.invalid_action_at < 0 if self.invalid_action_at is not None else np.ones(np.shape(self.seeds), bool)

    @property
    def healthy(self):
        """bool [S]: the seed's vehicle ran to the end: :attr:`finite` and :attr:`valid_actions`.
        Statistics use these seeds."""
        return self.finite & self.valid_actions


def make_vehicle(config: VehicleConfig):
    """(init, step) pure functions for one vehicle of `config`: its world (the runner's world
    protocol, :mod:`ridax.worlds.base`) driven by the RIDA core (:mod:`ridax.core`).

    init(seed: uint32 [], params, learner=None, reflex_states=None) -> VehicleState
      (learner: a trained DA state; reflex_states: {rank index: state} for trained-DA RIs)
    step(state, params) -> (VehicleState, StepRecord): the record carries the step's
      :class:`Telemetry` too; what a run keeps of it is its record mode's choice (``make_run``'s
      ``record``), made outside the step (what nothing keeps, XLA does not compute).
    """
    world = config.world
    reflexes, shaping = config.ranked_reflexes, config.ranked_shaping
    learner = config.learner
    generator = config.rng
    protocol = config.protocol
    light_cell = config.light_cell
    faults = config.faults
    action_dtype = jax.tree.leaves(world.action_spec)[0].dtype

    def init(seed, params: Params, learner_state=None, reflex_states=None) -> VehicleState:
        seed = jnp.asarray(seed, jnp.uint32)
        if learner_state is None:
            learner_state = init_learner(config, seed, params.learner)
        u_start = rng.uniform(generator, seed, 0, rng.STREAM_START, (world.n_start_noise,))
        world_state = world.init(seed, u_start, params.world)
        agent = core.init_state(
            learner_state,
            [reflex_states[k] if reflex_states and k in reflex_states else r.init() for k, r in enumerate(reflexes)],
            _zeros(world.action_spec),
        )
        return VehicleState(
            seed=seed,
            t=jnp.int32(0),
            world=world_state,
            learner=agent.learner,
            reflexes=agent.reflexes,
            reinforcement=agent.reinforcement,
            teacher=agent.teacher,
            shaping=tuple(r.init() for r in shaping),
            protocol=protocol.init() if protocol is not None else None,
            nonfinite_at=jnp.where(all_finite((learner_state, reflex_states)), -1, 0).astype(jnp.int32),
            faults=fault_lib.init_state(faults, world.senses_spec(), learner_state),
            invalid_action_at=jnp.int32(-1),
        )

    def noise(components, seed, t, stream):
        return [rng.uniform(generator, seed, t, stream + c.rank, (c.n_noise,)) for c in components]

    def step(state: VehicleState, params: Params):
        t1 = state.t + 1
        senses = world.sense(state.world)
        probe = world.probe(state.world)
        # what the faulted components see and do (ridax.faults); no fault: all as they are
        senses, sensed_probe, step_learner, learner_state, step_reflexes, fault_states = fault_lib.apply(
            faults,
            params.faults,
            state.faults,
            state.t,
            state.seed,
            generator,
            senses,
            probe,
            learner,
            state.learner,
            reflexes,
            world.forward,
        )
        agent = core.RidaState(
            learner=learner_state, reflexes=state.reflexes, reinforcement=state.reinforcement, teacher=state.teacher
        )
        decision, agent = core.rida_step(
            step_learner,
            step_reflexes,
            params.learner,
            params.reflexes,
            agent,
            world.inputs(senses, config.da_inputs),
            senses,
            rng.uniform(generator, state.seed, t1, rng.STREAM_LEARNER, (learner.n_noise,)),
            noise(reflexes, state.seed, t1, rng.STREAM_REFLEX),
            sensed_probe,
        )
        action, winner = decision.action, decision.winner

        # Reward shaping ("simple reinforcement", 7.5, 7.6) reinforces the DA's own move, never acts.
        shaped, shaping_states = core.decide(
            shaping,
            params.shaping,
            state.shaping,
            senses,
            decision.da_action,
            noise(shaping, state.seed, t1, rng.STREAM_SHAPING),
            sensed_probe,
        )

        # A DA whose state holds a NaN or inf stops the vehicle from the step it is found: it
        # no longer moves, and its steps count for no component (never as a good performer).
        # So does an action outside the world's range reaching the actuators (a user's reflex
        # proposing 9 or -1): it is never taken, wrapped or clipped.
        finite = (state.nonfinite_at < 0) & all_finite(agent.learner, SMALL_LEAF)
        nonfinite_at = jnp.where((state.nonfinite_at < 0) & ~finite, t1, state.nonfinite_at)
        in_range = world.valid_action(action, winner > 0)
        invalid_action_at = jnp.where((state.invalid_action_at < 0) & ~in_range, t1, state.invalid_action_at)
        healthy = finite & (invalid_action_at < 0)

        world_state, moved = world.move(
            state.world, decision, functools.partial(rng.uniform, generator, state.seed, t1), healthy, params.world
        )
        collided = moved.collided
        da_reinforcement = jnp.where(
            collided, params.collision_reinforcement, jnp.where(shaped.winner > 0, shaped.reinforcement, moved.reward)
        )
        agent = core.reinforce(agent, decision, da_reinforcement)
        protocol_state = state.protocol
        if protocol is not None:
            advanced, placed = protocol.advance(state.protocol, world_state, collided, light_cell)
            protocol_state = jax.tree.map(lambda new, old: jnp.where(healthy, new, old), advanced, state.protocol)
            world_state = world_state.replace(
                **{
                    k: jnp.where(healthy, getattr(placed, k), getattr(world_state, k))
                    for k in ("row", "col", "heading")
                }
            )

        new_state = VehicleState(
            seed=state.seed,
            t=t1,
            world=world_state,
            learner=agent.learner,
            reflexes=agent.reflexes,
            reinforcement=agent.reinforcement,
            teacher=agent.teacher,
            shaping=shaping_states,
            protocol=protocol_state,
            nonfinite_at=nonfinite_at,
            faults=fault_states,
            invalid_action_at=invalid_action_at.astype(jnp.int32),
        )
        proposals = decision.proposals
        probed = sensed_probe(decision.da_action) if sensed_probe is not None else senses
        record = StepRecord(
            collided=collided,
            winner=jnp.where(healthy, winner, -1).astype(jnp.int8),
            reinforcement=jnp.where(healthy, agent.reinforcement, 0.0),
            pose=world.pose(world_state),
            overrode=decision.overrode & healthy,
            telemetry=Telemetry(
                senses={k: v.astype(jnp.float32) for k, v in senses.items()},
                whiskers=jnp.asarray(probed["whiskers"], bool) if "whiskers" in probed else jnp.zeros((0,), bool),
                da_action=jnp.asarray(decision.da_action, action_dtype),
                action=jnp.asarray(action, action_dtype),
                ri_active=_stacked([p.active for p in proposals], bool),
                ri_action=_stacked([p.action for p in proposals], action_dtype, jnp.shape(action)),
            ),
        )
        # once the protocol is over, or the world ends the run, the vehicle stops: nothing moves, learns or counts
        running = [
            r for r in (world.running(state.world), protocol and protocol.running(state.protocol)) if r is not None
        ]
        if running:
            running = functools.reduce(jnp.logical_and, running)
            new_state = jax.tree.map(lambda new, old: jnp.where(running, new, old), new_state, state)
            new_state = new_state.replace(t=t1)
            record = record.replace(
                collided=record.collided & running,
                overrode=record.overrode & running,
                winner=jnp.where(running, record.winner, -1).astype(jnp.int8),
                reinforcement=jnp.where(running, record.reinforcement, 0.0),
            )
        return new_state, record

    return init, step


def _stacked(values, dtype, shape=()):
    """[len(values), *shape] of ``dtype``; [0, *shape] for none (a vehicle without RIs)."""
    return jnp.stack([jnp.asarray(v, dtype) for v in values]) if values else jnp.zeros((0, *shape), dtype)


#: Learner-state leaves of at most this many numbers (a DA's per-step signals: the RRNN's g,
#: critic and P, the perceptron's weights) are checked for NaN and inf every step; larger
#: ones (weight matrices, traces) once per bin, where reading them again costs little.
SMALL_LEAF = 64


def all_finite(tree, max_size: int | None = None):
    """bool []: every floating leaf of `tree` (of at most `max_size` numbers) is finite."""
    leaves = [
        jnp.isfinite(leaf).all()
        for leaf in jax.tree.leaves(tree)
        if jnp.issubdtype(jnp.asarray(leaf).dtype, jnp.inexact) and (max_size is None or jnp.size(leaf) <= max_size)
    ]
    return jnp.stack(leaves).all() if leaves else jnp.bool_(True)


def check_health(state: VehicleState) -> VehicleState:
    """The full check of a vehicle's DA state: if any number is NaN or inf, the vehicle sits
    out from the next step on (``nonfinite_at = t + 1``). ``make_vehicle``'s step checks only
    the small leaves (:data:`SMALL_LEAF`); ``make_run`` calls this after every bin."""
    bad = (state.nonfinite_at < 0) & ~all_finite(state.learner)
    return state.replace(nonfinite_at=jnp.where(bad, state.t + 1, state.nonfinite_at).astype(jnp.int32))


def _bin_record(records: StepRecord, n_components: int) -> BinRecord:
    """Reduce per-step records with a leading step axis into one bin."""
    return BinRecord(
        collisions=records.collided.sum(0, dtype=jnp.int32),
        control=(records.winner[:, None] == jnp.arange(n_components, dtype=jnp.int8)).sum(0, dtype=jnp.int32),
        positive=(records.reinforcement > 0).sum(0, dtype=jnp.int32),
        negative=(records.reinforcement < 0).sum(0, dtype=jnp.int32),
        overrides=(
            (records.winner[:, None] == jnp.arange(n_components, dtype=jnp.int8)) & records.overrode[:, None]
        ).sum(0, dtype=jnp.int32),
    )


def train_phases(phases, seed, learner_state, policy_states=None):
    """Compose runs: train a DA through ``(config, steps)`` phases in order, each starting from
    the state the last one left and ending with the learner's ``end_phase`` (e.g. the
    perceptron's off-line pass, App. D). Pure; one seed."""
    for phase_config, phase_steps in phases:
        phase = make_run_one(phase_config, phase_steps, "bins")
        phase_params = phase_config.params()
        learner_state = phase(seed, phase_params, learner_state, policy_states).final.learner
        learner_state = phase_config.learner.end_phase(phase_params.learner, learner_state)
    return learner_state


def instructor_states(config: VehicleConfig, seed, policy_states=None) -> dict:
    """{rank index: state} of `config`'s trained-DA RIs (``from_policy``): the states given in
    ``policy_states`` by RI name, else trained here on the RI's ``trained_on`` phases."""
    policy_states = policy_states or {}
    states = {}
    for k, reflex in enumerate(config.ranked_reflexes):
        if not isinstance(reflex, PolicyReflex):
            continue
        if reflex.name in policy_states:
            states[k] = policy_states[reflex.name]
        elif reflex.trained_on:  # train it here, from its own fresh DA
            first = reflex.trained_on[0][0]
            states[k] = train_phases(
                reflex.trained_on, seed, init_learner(first, seed, first.params().learner), policy_states
            )
        else:
            raise ValueError(f"policy_states: give the trained DA of reflex {reflex.name!r} (it has no trained_on)")
    return states


def init_learner(config: VehicleConfig, seed, learner_params):
    """A fresh DA state for `config` and one seed (weights from the seed's init stream)."""
    u_init = rng.uniform(
        config.rng, jnp.asarray(seed, jnp.uint32), 0, rng.STREAM_INIT, (config.learner.n_init(config.n_inputs),)
    )
    return config.learner.init(learner_params, config.n_inputs, u_init)


def make_run_one(config: VehicleConfig, steps: int, record: str = "full"):
    """A pure function ``run_one(seed, params, learner=None, policy_states=None) -> Result`` for one vehicle.

    ``learner``: a DA state to start from (a trained DA) instead of a fresh one. With
    ``config.pretrain``, the DA first runs those phases (their own default params).
    ``policy_states``: {name: state} for trained-DA RIs (``from_policy``), used instead of
    training them, and required for those without ``trained_on``.
    """
    fault_lib.check_schedule(config, steps)
    init, step = make_vehicle(config)
    n_components = len(config.reflexes) + 1
    width = config.bin_steps
    n_full, remainder = divmod(steps, width)
    keep_steps = record in ("full", "telemetry")
    unroll = getattr(config.world, "scan_unroll", 2)

    def recorded(state, params):
        state, record_ = step(state, params)
        # the record mode keeps the per-step read-outs, or drops them inside the scan
        return state, record_ if record == "telemetry" else record_.replace(telemetry=None)

    def run_bin(state, params, length):
        # unroll=2: two steps per loop iteration, 10-14 % less CPU time per task-1 step on
        # the CPU at 1024-4096 seeds; task-1 results stay bit-identical. Larger unrolls are
        # faster still but let XLA fuse across steps and change the floats' last bits.
        state, records = jax.lax.scan(lambda s, _: recorded(s, params), state, None, length=length, unroll=unroll)
        return check_health(state), (_bin_record(records, n_components), records if keep_steps else None)

    def run_one(seed, params: Params, learner_state=None, policy_states=None) -> Result:
        # The composition: pretraining phases, then the instructors' own training, then this run.
        if config.pretrain:
            if learner_state is None:
                learner_state = init_learner(config, seed, params.learner)
            learner_state = train_phases(config.pretrain, seed, learner_state, policy_states)
        state = init(seed, params, learner_state, instructor_states(config, seed, policy_states))
        start_pose = config.world.pose(state.world)
        pieces = []
        if n_full:
            state, (bins, records) = jax.lax.scan(lambda s, _: run_bin(s, params, width), state, None, length=n_full)
            if keep_steps:
                records = jax.tree.map(lambda a: a.reshape(n_full * width, *a.shape[2:]), records)
            pieces.append((bins, records))
        if remainder:
            state, (bins, records) = run_bin(state, params, remainder)
            pieces.append((jax.tree.map(lambda a: a[None], bins), records))
        state = fault_lib.finish(config.faults, params.faults, state)  # a removed DA's state: as removed
        bins = jax.tree.map(lambda *xs: jnp.concatenate(xs), *[p[0] for p in pieces])
        full = {}
        if keep_steps:
            records = jax.tree.map(lambda *xs: jnp.concatenate(xs), *[p[1] for p in pieces])
            full = dict(
                collisions=records.collided,
                winner=records.winner,
                reinforcement=records.reinforcement,
                poses=jnp.concatenate([start_pose[None], records.pose]),
                telemetry=records.telemetry,
            )
        if config.protocol is not None:
            full.update(
                steps_to_light=state.protocol.steps_to_light,
                leg_collisions=state.protocol.leg_collisions,
                light_found=state.protocol.light_found,
            )
        return Result(
            seeds=state.seed,
            collisions_per_bin=bins.collisions,
            control_per_bin=bins.control,
            positive_per_bin=bins.positive,
            negative_per_bin=bins.negative,
            overrides_per_bin=bins.overrides,
            final=state,
            nonfinite_at=state.nonfinite_at,
            invalid_action_at=state.invalid_action_at,
            **full,
        )

    return run_one


@functools.lru_cache(maxsize=64)
def make_run(config: VehicleConfig, steps: int | None = None, record: str = "full"):
    """A pure, un-jitted ``run_fn(seeds: uint32 [S], params, learner=None, policy_states=None) -> Result``.

    Like PureJaxRL's ``make_train``: the caller jits, e.g. ``ridax.jit(ridax.make_run(config))``,
    and may vmap it over a params pytree with a leading grid axis, or call it inside its own
    ``jit``, ``vmap`` or ``scan``. ``steps`` defaults to the task's own protocol length
    (:attr:`VehicleConfig.protocol_steps`).

    ``learner``: trained DA states [S, ...] to start from; ``policy_states``: {trained-DA RI name:
    states [S, ...]}. Seeds are vmapped; params are shared by all seeds. Cached per (config,
    steps, record), so jitting the same returned function twice compiles once.

    Jit it with :func:`ridax.jit`, not ``jax.jit``, to keep each seed's floats independent of
    the batch size (see :data:`BATCH_INVARIANT_OPTIONS`).
    """
    if not isinstance(config, VehicleConfig):
        raise ValueError(f"config: expected a VehicleConfig, got {type(config).__name__}")
    steps = config.protocol_steps if steps is None else steps
    _validate.integer("steps", steps, lo=1, hi=MAX_STEPS)
    _validate.choice("record", record, RECORDS)
    run_one = make_run_one(config, steps, record)
    params_structure = jax.tree.structure(config.params())
    block = getattr(config.world, "block", None)

    def run_fn(seeds, params: Params, learner=None, policy_states=None) -> Result:
        _check_seed_input(seeds)
        if not isinstance(params, Params) or jax.tree.structure(params) != params_structure:
            raise ValueError(
                f"params: expected config.params()'s structure (a ridax.Params), got {type(params).__name__}"
            )
        batched = jax.vmap(run_one, in_axes=(0, None, 0, 0))
        if block is None:
            return batched(seeds, params, learner, policy_states)
        # Fixed blocks of vehicles, mapped in turn: every vehicle is vmapped at the same batch
        # size, so its floats do not depend on how many seeds run (MJX's do, at other sizes).
        n = seeds.shape[0]
        n_blocks = -(-n // block)
        index = jnp.minimum(jnp.arange(n_blocks * block), n - 1)  # the last block repeats its last seed
        blocks = jax.tree.map(
            lambda a: a[index].reshape(n_blocks, block, *a.shape[1:]), (seeds, learner, policy_states)
        )
        out = jax.lax.map(lambda b: batched(b[0], params, b[1], b[2]), blocks)
        return jax.tree.map(lambda a: a.reshape(n_blocks * block, *a.shape[2:])[:n], out)

    return run_fn


def _check_seed_input(seeds) -> None:
    """make_run's seeds: an integer array [S] (traced: checked by dtype and shape; concrete: by
    value too, so that a negative int32 seed is refused rather than wrapped)."""
    if not hasattr(seeds, "dtype") or not hasattr(seeds, "shape"):
        raise ValueError(
            f"seeds: expected a uint32 array [S] (jnp.asarray(seeds, jnp.uint32)), got {type(seeds).__name__}"
        )
    if not jnp.issubdtype(seeds.dtype, jnp.integer) or jnp.ndim(seeds) != 1:
        raise ValueError(f"seeds: expected an integer array [S], got {seeds.dtype} of shape {tuple(jnp.shape(seeds))}")
    if not isinstance(seeds, jax.core.Tracer) and jnp.issubdtype(seeds.dtype, jnp.signedinteger):
        if np.size(seeds) and int(np.min(np.asarray(seeds))) < 0:
            raise ValueError(f"seeds: every seed must be in 0..{MAX_SEED}; got {int(np.min(np.asarray(seeds)))}")


#: XLA:CPU's YNNPACK library fusions (on by default in recent jaxlibs) sum a vmapped dot's
#: products in an order that depends on the batch size, so a seed's float results changed
#: with the number of seeds run beside it. Without them XLA's own loops keep each vehicle's
#: arithmetic the same at any batch size (and task 1 ran faster on the CPU, 1.2 vs 1.9 us).
#: :func:`jit` passes these to ``jax.jit(..., compiler_options=...)`` where the backend takes them.
BATCH_INVARIANT_OPTIONS = {"xla_cpu_experimental_ynn_fusion_type": ""}


@functools.lru_cache(maxsize=8)
def _options_for(platform: str):
    """BATCH_INVARIANT_OPTIONS where this jaxlib and backend accept them, else None."""
    try:
        jax.jit(lambda x: x + 1, compiler_options=BATCH_INVARIANT_OPTIONS)(jnp.int32(0)).block_until_ready()
    except Exception:  # an older jaxlib without the option, or a backend that refuses it
        return None
    return BATCH_INVARIANT_OPTIONS


def jit(fn, **jit_kwargs):
    """``jax.jit(fn)`` with the compile options that keep every seed's results independent of
    the batch size (:data:`BATCH_INVARIANT_OPTIONS`, where the backend accepts them).

    Use it as the outermost jit of any program that runs ridax vehicles, e.g.
    ``ridax.jit(jax.vmap(run_fn, in_axes=(None, 0)))`` for a grid, or your own training loop
    that calls :func:`make_vehicle`'s ``step`` in a scan. Compile options apply only to a
    top-level jit: a ``jax.jit`` nested inside it inherits the outer one's.
    """
    options = _options_for(jax.default_backend())
    if options:
        jit_kwargs["compiler_options"] = {**options, **jit_kwargs.get("compiler_options", {})}
    return jax.jit(fn, **jit_kwargs)


@functools.lru_cache(maxsize=64)
def _compiled(config: VehicleConfig, steps: int, record: str):
    return jit(make_run(config, steps, record))


@functools.lru_cache(maxsize=64)
def _compiled_grid(config: VehicleConfig, steps: int, record: str):
    """``(seeds [S], params [G, ...]) -> Result [G, S, ...]``, jitted once per config. A world
    that runs in fixed blocks (``world.block``) maps the grid points in turn, so that its blocks
    keep their batch size."""
    run_fn = make_run(config, steps, record)
    if getattr(config.world, "block", None) is not None:
        return jit(lambda seeds, params: jax.lax.map(lambda p: run_fn(seeds, p), params))
    return jit(jax.vmap(run_fn, in_axes=(None, 0)))


#: Vehicle-steps (seeds x steps) from which :func:`run` estimates its memory exactly before
#: allocating anything (below it the results take at most a few hundred MiB).
CHECK_MEMORY_FROM = 1 << 22


def bytes_per_seed(config: VehicleConfig, steps: int, record: str = "full") -> int:
    """Bytes one seed's :class:`Result` holds (its final state and its records), from an
    abstract trace of the run (nothing is compiled or allocated)."""
    run_one = make_run_one(config, steps, record)
    # trained-DA RIs that are given their states (no trained_on) get placeholders of their shape
    given = {
        name: policy_state_template(reflexes[0])
        for name, reflexes in policy_reflexes(config).items()
        if not any(r.trained_on for r in reflexes)
    }
    out = jax.eval_shape(
        lambda s, states: run_one(s, config.params(), None, states or None), jax.ShapeDtypeStruct((), jnp.uint32), given
    )
    return int(sum(np.prod(leaf.shape, dtype=np.int64) * leaf.dtype.itemsize for leaf in jax.tree.leaves(out)))


def check_memory(config: VehicleConfig, n_seeds: int, steps: int, record: str = "full") -> None:
    """ValueError, with the figures, when ``n_seeds`` seeds' results for ``steps`` steps would not
    fit in this machine's memory (checked from :data:`CHECK_MEMORY_FROM` vehicle-steps on, before
    allocating), or when ``steps`` is past the run's int32 step counter."""
    _validate.integer("steps", steps, lo=1, hi=MAX_STEPS)
    if n_seeds * steps < CHECK_MEMORY_FROM:
        return
    try:
        total = os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return
    per_seed = bytes_per_seed(config, steps, record)
    need = per_seed * n_seeds * 2  # the result, and its copy on the way to the host
    if need > total:
        hint = "record='bins', " if record == "full" else ""
        raise ValueError(
            f"seeds: {n_seeds} seeds x {steps} steps need about {need / 2**30:.1f} GiB ({per_seed} bytes per seed "
            f"with record={record!r}, twice), more than this machine's {total / 2**30:.1f} GiB; use fewer seeds, "
            f"{hint}or ridax sweep, which runs and stores them in chunks"
        )


def seeds_array(seeds) -> np.ndarray:
    """Validate `seeds` (a count, or integer seeds) into uint32 [S]; ValueError names the problem."""
    if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
        _validate.integer("seeds", int(seeds), lo=1, hi=MAX_SEED + 1)
        return np.arange(int(seeds), dtype=np.uint32)
    array = np.asarray(seeds)
    if array.ndim != 1 or array.size == 0:
        raise ValueError(
            f"seeds: expected a positive count or a non-empty 1-D array of integers, got shape {array.shape}"
        )
    if not np.issubdtype(array.dtype, np.integer):
        raise ValueError(f"seeds: expected integers, got dtype {array.dtype}")
    if array.min() < 0 or array.max() > MAX_SEED:
        raise ValueError(f"seeds: every seed must be in 0..{MAX_SEED}")
    values, counts = np.unique(array, return_counts=True)
    repeated = np.flatnonzero(counts > 1)
    if repeated.size:
        k = int(repeated[0])
        raise ValueError(
            f"seeds: {int(values[k])} appears {int(counts[k])} times ({repeated.size} seeds repeat); give each seed "
            "once (a seed's results do not depend on its batch, so a repeat is the same run)"
        )
    return array.astype(np.uint32)


class DivergenceWarning(UserWarning):
    """A setting that is valid but was measured to drive seeds' DAs to NaN or inf."""


def warn_divergence(config: VehicleConfig, params=None) -> list[str]:
    """Warn (:class:`DivergenceWarning`) about every known-divergent setting that ``config``'s
    learner, or a params pytree for it (grid axes allowed), reaches; returns the messages."""
    learner = config.learner
    messages = (
        learner.divergence((params if params is not None else config.params()).learner)
        if isinstance(learner, core.KnownDivergence)
        else []
    )
    for message in messages:
        warnings.warn(message, DivergenceWarning, stacklevel=3)
    return messages


def with_learner(config: VehicleConfig, learner) -> VehicleConfig:
    """`config` with its DA spec (and its pretraining phases', which must match) replaced."""
    phases = tuple((with_learner(phase, learner), steps) for phase, steps in config.pretrain)
    return config.replace(learner=learner, pretrain=phases)


def generalised(config: VehicleConfig, varying) -> VehicleConfig:
    """`config` compiled for DA hyperparameters ``varying`` (learner field names) that take other
    values than its spec's, e.g. in a grid: a learner that specialises its layout for a value
    (the RRNN's lean trace at feature_trace = 0) is given its general form there."""
    general = getattr(config.learner, "general", None)
    learner = general(frozenset(varying)) if general is not None else config.learner
    return config if learner == config.learner else with_learner(config, learner)


def varying_learner_fields(config: VehicleConfig, params) -> frozenset:
    """The learner fields whose values in ``params`` (grid axes allowed) differ from the spec's."""
    if params is None:
        return frozenset()
    given, spec = params.learner, config.params().learner
    if not dataclasses.is_dataclass(spec):
        return frozenset()
    return frozenset(
        f.name
        for f in dataclasses.fields(spec)
        if not np.array_equal(
            np.asarray(getattr(given, f.name)), np.broadcast_to(getattr(spec, f.name), np.shape(getattr(given, f.name)))
        )
    )


def check_params(config: VehicleConfig, params) -> Params:
    """Check a user-supplied params pytree against the config's structure, for NaNs, and each
    changed value against the range of the static field behind it (as a sweep grid is)."""
    if params is None:
        return config.params()
    reference = config.params()
    if jax.tree.structure(params) != jax.tree.structure(reference):
        raise ValueError("params: structure differs from config.params()")
    for path, leaf in jax.tree_util.tree_flatten_with_path(params)[0]:
        value = np.asarray(leaf)
        if np.issubdtype(value.dtype, np.floating) and not np.all(np.isfinite(value)):
            raise ValueError(f"params{jax.tree_util.keystr(path)}: must be finite")
    from ridax.runner.params import check_values  # the sweep's range checks, for the same fields

    check_values(config, params)
    # as jax arrays, like config.params()'s, so NumPy leaves do not compile a second program
    return jax.tree.map(jnp.asarray, params)


def learner_template(config: VehicleConfig):
    """The shapes and dtypes of one vehicle's DA state (a pytree of ShapeDtypeStruct)."""
    init, _ = make_vehicle(config)
    return jax.eval_shape(lambda: init(jnp.uint32(0), config.params()).learner)


def check_learner(config: VehicleConfig, learner, n_seeds: int):
    """Check trained DA states [n_seeds, ...] against `config`'s DA; ValueError names the leaf."""
    return _check_states("learner", learner_template(config), learner, n_seeds, config.learner.name)


def _check_states(field: str, template, states, n_seeds: int, what: str):
    if jax.tree.structure(states) != jax.tree.structure(template):
        raise ValueError(f"{field}: its structure does not match this vehicle's DA ({what})")
    for (path, leaf), want in zip(jax.tree_util.tree_flatten_with_path(states)[0], jax.tree.leaves(template)):
        shape = tuple(np.shape(leaf))
        if shape != (n_seeds,) + tuple(want.shape):
            raise ValueError(
                f"{field}{jax.tree_util.keystr(path)}: shape {shape}, expected "
                f"{(n_seeds,) + tuple(want.shape)} for {n_seeds} seeds"
            )
    return states


def policy_reflexes(config: VehicleConfig) -> dict:
    """{name: [PolicyReflex, ...]}: every trained-DA RI of `config`, of its pretraining phases
    and of those RIs' own training phases, by name."""
    found, phases = {}, list(config.pretrain)
    for reflex in config.reflexes:
        if isinstance(reflex, PolicyReflex):
            found.setdefault(reflex.name, []).append(reflex)
            phases += reflex.trained_on
    for phase_config, _ in phases:
        for name, reflexes in policy_reflexes(phase_config).items():
            found.setdefault(name, []).extend(reflexes)
    return found


def policy_state_template(reflex: PolicyReflex):
    """The shapes and dtypes of one vehicle's state of a trained-DA RI."""
    n = reflex.n_inputs
    return jax.eval_shape(
        lambda: reflex.learner.init(reflex.learner.params(), n, jnp.zeros(reflex.learner.n_init(n), jnp.float32))
    )


def check_policy_states(config: VehicleConfig, policy_states, n_seeds: int) -> dict:
    """Check {trained-DA RI name: states [n_seeds, ...]} against `config`; ValueError names the problem."""
    if not isinstance(policy_states, dict):
        raise ValueError(
            f"policy_states: expected a dict of trained-DA RI name -> states, got {type(policy_states).__name__}"
        )
    policies = policy_reflexes(config)
    for name in policy_states:
        if name not in policies:
            raise ValueError(
                f"policy_states: {name!r} is not a trained-DA RI of this vehicle "
                f"(those are {sorted(policies) or 'none'})"
            )
        shapes = {(r.learner, r.n_inputs) for r in policies[name]}
        if len(shapes) > 1:
            raise ValueError(
                f"policy_states: the trained-DA RIs named {name!r} are different DAs; give them other names"
            )
    for name, reflexes in policies.items():
        if name not in policy_states and any(not r.trained_on for r in reflexes):
            raise ValueError(f"policy_states: give the trained DA of reflex {name!r} (it has no trained_on)")
    return {
        name: _check_states(
            f"policy_states[{name!r}]",
            policy_state_template(policies[name][0]),
            states,
            n_seeds,
            policies[name][0].learner.name,
        )
        for name, states in policy_states.items()
    }


def usable_devices(config: VehicleConfig, devices: list) -> list:
    """The devices a run of ``config`` shards its seeds over: all of ``devices``, or the first
    alone for a world that runs in fixed blocks (``world.block``), whose blocks run in turn."""
    return devices[:1] if getattr(config.world, "block", None) is not None else devices


def run(
    config: VehicleConfig,
    seeds=1,
    steps: int | None = None,
    params=None,
    record: str = "full",
    devices=None,
    learner=None,
    policy_states=None,
    progress: bool = False,
    chunk_seeds: int | None = None,
) -> Result:
    """Run every seed of `config` for `steps` steps as one compiled program.

    Args:
      config: a :class:`VehicleConfig` (e.g. ``ridax.tasks.task1()``).
      seeds: a count N (seeds 0..N-1) or an array of integer seeds in [0, 2**32).
      steps: time steps per vehicle; default the task's own protocol length
        (:attr:`VehicleConfig.protocol_steps`: 100, or every leg's cap for a legs protocol).
      params: numeric hyperparameters (default ``config.params()``).
      record: "full" keeps per-step arrays; "bins" only per-bin counts (memory O(S * T / 10));
        "telemetry" the per-step arrays and every step's read-outs (:class:`Telemetry`).
      devices: devices to shard the seed axis over: None (all local devices), a count (the
        first N local devices) or a list.
      learner: trained DA states with a leading seed axis (e.g. ``result.final.learner`` of
        an earlier run, or a loaded checkpoint) to start from instead of fresh DAs.
      policy_states: {name: trained DA states with a leading seed axis} for the trained-DA RIs
        (``ridax.reflexes.from_policy``) of the vehicle or its pretraining phases; required
        for those without ``trained_on``, and used instead of training the others.
      progress: show a progress bar on stderr (seeds done, vehicle-steps per second). The
        seeds then run in chunks of ``chunk_seeds`` (default: up to 20 equal chunks of at least
        256 seeds) through one compiled program; a seed's results do not depend on the seeds run
        beside it, so they are the same as in one batch.
      chunk_seeds: run the seeds in chunks of this many (the last one padded), e.g. to bound
        the working memory. Default: one batch up to twice ``ridax.sweep``'s arenas per device
        and chunk (16384 on a CPU, 65536 on an accelerator: the fastest batches measured),
        more seeds in chunks of about that many per device (or the progress bar's chunks,
        if smaller).
    Returns:
      :class:`Result`, seed axis first, in the order of `seeds`.
    """
    if not isinstance(config, VehicleConfig):
        raise ValueError(f"config: expected a VehicleConfig, got {type(config).__name__}")
    steps = config.protocol_steps if steps is None else steps
    _validate.integer("steps", steps, lo=1, hi=MAX_STEPS)
    _validate.choice("record", record, RECORDS)
    seed_array = seeds_array(seeds)
    n_seeds = len(seed_array)
    check_memory(config, n_seeds, int(steps), record)
    devices = usable_devices(config, resolve_devices(devices))
    params = check_params(config, params)
    for (path, leaf), want in zip(jax.tree_util.tree_flatten_with_path(params)[0], jax.tree.leaves(config.params())):
        if np.shape(leaf) != np.shape(want):  # one params for every seed; a grid is ridax.sweep's (or make_run + vmap)
            raise ValueError(
                f"params{jax.tree_util.keystr(path)}: shape {np.shape(leaf)}, expected {np.shape(want)} "
                "(run shares one value among the seeds; sweep a grid with ridax.sweep)"
            )
    fault_lib.check_schedule(config, int(steps), params)
    config = generalised(config, varying_learner_fields(config, params))
    warn_divergence(config, params)
    if learner is not None:
        learner = check_learner(config, learner, len(seed_array))
    if policy_states is not None or any(not r.trained_on for rs in policy_reflexes(config).values() for r in rs):
        policy_states = check_policy_states(config, policy_states if policy_states is not None else {}, len(seed_array))
    if chunk_seeds is not None:
        _validate.integer("chunk_seeds", chunk_seeds, lo=1)
    if progress is not None:  # None: no bar; a truthy "no" is not True
        _validate.flag("progress", progress)
    run_fn = _compiled(config, int(steps), record)
    per_chunk = arenas_per_chunk(devices[0].platform, len(devices))
    if chunk_seeds is None and not progress and n_seeds <= 2 * per_chunk:
        seed_array, learner, policy_states = shard_seeds((seed_array, learner, policy_states), devices)
        result = run_fn(seed_array, params, learner, policy_states)
        return jax.tree.map(lambda a: a[:n_seeds], result)
    n_chunks = -(-n_seeds // chunk_seeds) if chunk_seeds else -(-n_seeds // per_chunk)
    if progress and not chunk_seeds:
        n_chunks = max(n_chunks, min(20, -(-n_seeds // 256)))
    chunk = -(-n_seeds // n_chunks)
    chunk = -(-chunk // len(devices)) * len(devices)
    from ridax.runner.progress import _Progress

    bar = _Progress(bool(progress), n_seeds, 0, int(steps), 1, desc=config.name)
    pieces = []
    try:
        for first in range(0, n_seeds, chunk):
            # the last chunk repeats its last seed up to the chunk size: one compiled shape
            index = np.minimum(np.arange(first, first + chunk), n_seeds - 1)
            taken = jax.tree.map(lambda a: a[index], (seed_array, learner, policy_states))
            chunk_seeds_, chunk_learner, chunk_policy = shard_seeds(taken, devices)
            out = run_fn(chunk_seeds_, params, chunk_learner, chunk_policy)
            n = min(chunk, n_seeds - first)
            pieces.append(jax.device_get(jax.tree.map(lambda a: a[:n], out)))
            bar.update(n)
    finally:
        bar.close()
    return jax.tree.map(lambda *xs: jnp.asarray(np.concatenate(xs)), *pieces)
