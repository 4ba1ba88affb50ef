"""The thesis's vehicles and tasks (ch. 6, 7; App. D) as configurations.

Each function returns an immutable :class:`ridax.engine.VehicleConfig`; change any field with
``config.replace(...)``, e.g. ``task1().replace(arena=ridax.arena.load("my_map.txt"))``. Every
builder takes ``readings=`` (:class:`ridax.readings.Readings`): the choices the thesis's text
leaves open, e.g. ``task1(readings=Readings(collision_turn="slight"))``.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

from ridax import _validate
from ridax.worlds.grid import arena as arena_lib
from ridax.runner.engine import Agent, VehicleConfig
from ridax.worlds.grid.world import GridWorld
from ridax.runner.protocols import Legs
from ridax.learners.base import Forward
from ridax.learners.perceptron import Perceptron
from ridax.learners.rrnn import RRNN
from ridax.experiments.readings import Readings
from ridax.worlds.grid.reflexes import CollisionReflex, LightAvoidingReflex, LightSeekingReflex, from_policy

#: The task-0 start, 7.3.3: row 2, column 2, orientation 0.
THESIS_START = (2, 2, 0)


def start_of(arena: arena_lib.Arena, readings: Readings | None = None) -> tuple[int, int, int]:
    """Where a task's vehicle starts on ``arena``: its map's first ``S`` cell (in reading
    order) at orientation 0, or, on a map without one, the thesis's start (2, 2, 0); the
    orientation turned into a heading by ``readings.headings``."""
    return (readings or Readings()).pose((*arena.start_cell, 0))


def _learner(learner, readings: Readings):
    return learner or RRNN(feature_rate=float(readings.feature_rate))


def _collision(readings: Readings, **kwargs) -> CollisionReflex:
    return CollisionReflex(turn=readings.collision_turn, **kwargs)


def _inputs(arena, readings, **flags) -> tuple[arena_lib.Arena, Readings]:
    """``arena`` and ``readings`` with their defaults, checked with the bool ``flags``, before a
    config is built; ValueError names the argument."""
    for name, value in flags.items():
        _validate.flag(name, value)
    if arena is not None and not isinstance(arena, arena_lib.Arena):
        raise ValueError(f"arena: expected a ridax Arena (ridax.arena.load or from_ascii), got {type(arena).__name__}")
    if readings is not None and not isinstance(readings, Readings):
        raise ValueError(f"readings: expected a ridax.readings.Readings, got {type(readings).__name__}")
    return arena or arena_lib.thesis(), readings or Readings()


def _blocked(readings: Readings, performance: bool = False) -> str:
    """The engine's ``blocked_da_move`` under ``readings``; ``performance``: task 4's performance phase."""
    choice, _, phase = readings.blocked_da_move.partition("-in-")
    return choice if performance or not phase else "stay"


def task0(
    arena: arena_lib.Arena | None = None, sustain: int = 1, ri: bool = True, readings: Readings | None = None
) -> VehicleConfig:
    """Task 0 (7.3): reflexive avoidance. The collision RI alone over a DA that goes forward.
    ``ri=False``: the same vehicle with no RI, driving into the first wall."""
    arena, readings = _inputs(arena, readings, ri=ri)
    return VehicleConfig(
        name="task0" if ri else "task0-no-ri",
        world=GridWorld(arena, start=start_of(arena, readings)),
        agent=Agent(learner=Forward(), reflexes=(_collision(readings, sustain=sustain),) if ri else ()),
    )


def task1(
    ri: bool = True,
    arena: arena_lib.Arena | None = None,
    learner: RRNN | None = None,
    sustain: int = 1,
    readings: Readings | None = None,
) -> VehicleConfig:
    """Task 1 (7.4): learned avoidance. An RRNN DA on the sonar, with the collision RI.

    ``ri=False`` is the thesis's comparison vehicle: the same DA, no RI; a collision still
    gives it -1 (``collision_reinforcement``) but nothing overrides its move.
    """
    arena, readings = _inputs(arena, readings, ri=ri)
    return VehicleConfig(
        name="task1" if ri else "task1-no-ri",
        world=GridWorld(arena, start=start_of(arena, readings), blocked_da_move=_blocked(readings)),
        agent=Agent(
            learner=_learner(learner, readings), reflexes=(_collision(readings, sustain=sustain),) if ri else ()
        ),
    )


#: Table 7-1: the five successive starts of task 2, and the steps each leg took to find the light.
TABLE_7_1_STARTS = ((3, 2, 7), (2, 7, 2), (8, 6, 4), (3, 8, 3), (0, 9, 7))
TABLE_7_1 = {
    "RIDA": {"steps": (10, 212, 34, 90, 65), "collisions": (0, 57, 1, 3, 2)},
    "no-RI": {"steps": (22, 198, 76, 379, 97), "collisions": (7, 60, 8, 15, 5)},
}
#: Task 2's step cap per leg (the thesis's longest leg took 379 steps).
LEG_STEPS = 400


def task2(
    ri: bool = True,
    arena: arena_lib.Arena | None = None,
    learner: RRNN | None = None,
    leg_steps: int | None = None,
    goal_radius: int | None = None,
    jog: str | None = None,
    readings: Readings | None = None,
) -> VehicleConfig:
    """Task 2 (7.5): avoid collisions and find the light, over Table 7-1's five legs.

    The task-1 DA gets the light ring as well as the sonar (30 inputs); the light-seeking RI
    (rank 1) is outranked by the collision RI (rank 2). A leg ends on the light's cell (within
    ``goal_radius``) or after ``leg_steps``. ``ri=False``: the same DA with no RI; it is
    reinforced as the light RI would have reinforced it (a critic) but nothing overrides it.
    ``jog``: how the light RI moves the vehicle (``ridax.reflexes.JOGS``). ``leg_steps``,
    ``goal_radius`` and ``jog`` default to ``readings`` (``leg_cap``, ``goal_radius``, ``jog``).
    Run it for ``5 * leg_steps`` steps so that every leg can finish.
    """
    arena, readings = _inputs(arena, readings, ri=ri)
    leg_steps = int(readings.leg_cap) if leg_steps is None else leg_steps
    goal_radius = int(readings.goal_radius) if goal_radius is None else goal_radius
    starts = tuple(readings.pose(start) for start in TABLE_7_1_STARTS)
    protocol = Legs(starts, leg_steps=leg_steps, goal_radius=goal_radius)
    world = GridWorld(arena, blocked_da_move=_blocked(readings))  # each leg's start: the protocol's
    agent = Agent(learner=_learner(learner, readings), da_inputs=("sonar", "light"))
    light_ri = LightSeekingReflex(rank=1, jog=jog or readings.jog, detect=readings.detect)
    if ri:
        agent = agent.replace(reflexes=(light_ri, _collision(readings, rank=2)))
        return VehicleConfig(name="task2", world=world, agent=agent, protocol=protocol)
    return VehicleConfig(name="task2-no-ri", world=world, agent=agent.replace(shaping=(light_ri,)), protocol=protocol)


#: Task 3 starts from a DA trained this many steps on task 2 (7.6.2).
TASK3_PRETRAIN_STEPS = 200


def task3(
    ri: bool = True,
    arena: arena_lib.Arena | None = None,
    learner: RRNN | None = None,
    start="thesis",
    pretrain_steps: int = TASK3_PRETRAIN_STEPS,
    pretrained_with_ri: bool = True,
    jog: str | None = None,
    reinforce: str | None = None,
    readings: Readings | None = None,
) -> VehicleConfig:
    """Task 3 (7.6): avoid the light and avoid collisions, starting from a task-2 DA.

    Each seed's DA is first trained ``pretrain_steps`` steps on task 2 (0: none, for a DA
    given to ``ridax.run(..., learner=)``), inside the same compiled program: with its RIs
    (``pretrained_with_ri=True``, the default, so that both
    vehicles start from the same DA), or as task 2's no-RI vehicle (``False``: each vehicle
    keeps its own history). ``ri=True``: the light-avoiding RI (rank 1) under the collision
    RI; ``ri=False``: the simple-reinforcement vehicle, reinforced by the light-avoiding policy
    (a critic) with nothing overriding it. ``jog`` and ``reinforce`` choose the RI's readings
    (``ridax.reflexes.JOGS``, ``ridax.reflexes.AVOID_REINFORCEMENTS``); ``start``: a pose, None
    (a random free pose per seed) or "thesis" (``readings.task3_start``: (3, 2, 7), task 2's
    first start, or random). ``jog`` and ``reinforce`` default to ``readings``.
    """
    arena, readings = _inputs(arena, readings, ri=ri, pretrained_with_ri=pretrained_with_ri)
    learner = _learner(learner, readings)
    jog, reinforce = jog or readings.jog, reinforce or readings.reinforce
    if isinstance(start, str) and start == "thesis":
        start = readings.pose(TABLE_7_1_STARTS[0]) if readings.task3_start == "thesis" else None
    _validate.integer("pretrain_steps", pretrain_steps, lo=0)
    pretrain = (
        (
            (
                task2(ri=pretrained_with_ri, arena=arena, learner=learner, jog=jog, readings=readings),
                pretrain_steps,
            ),
        )
        if pretrain_steps
        else ()
    )
    world = GridWorld(arena, start=start, blocked_da_move=_blocked(readings))
    agent = Agent(learner=learner, da_inputs=("sonar", "light"))
    light_ri = LightAvoidingReflex(rank=1, jog=jog, reinforce=reinforce, detect=readings.detect)
    if ri:
        agent = agent.replace(reflexes=(light_ri, _collision(readings, rank=2)))
        return VehicleConfig(name="task3", world=world, agent=agent, pretrain=pretrain)
    return VehicleConfig(name="task3-no-ri", world=world, agent=agent.replace(shaping=(light_ri,)), pretrain=pretrain)


#: Task 4 (7.7): the instructor's training, the apprentice's training and performance phases.
TASK4_TEACHER_STEPS = 500
TASK4_TRAINING_STEPS = 200
TASK4_PERFORMANCE_STEPS = 100
#: A task-4 seed is trapped when its performance phase has at least this many collisions (half its steps).
TASK4_TRAPPED = 50


def task4_start(arena: arena_lib.Arena, readings: Readings | None = None):
    """Task 4's start on ``arena`` under ``readings.task4_start``: task 1's (:func:`start_of`),
    Table 7-1's first start (3, 2, 7), or None (a random free pose per seed)."""
    readings = readings or Readings()
    if readings.task4_start == "task1":
        return start_of(arena, readings)
    return readings.pose(TABLE_7_1_STARTS[0]) if readings.task4_start == "table-7-1" else None


def task4_training(
    arena: arena_lib.Arena | None = None,
    teacher_steps: int = TASK4_TEACHER_STEPS,
    taught: bool = True,
    mode: str = "online",
    readings: Readings | None = None,
) -> VehicleConfig:
    """Task 4's training phase (7.7.2): a perceptron DA on the 5 binary "near" sonar inputs,
    taught by an RRNN trained ``teacher_steps`` steps on task 1 and acting as an RI (rank 1,
    named "teacher"), backed by the collision RI (rank 2). ``teacher_steps=0``: the RRNN's
    trained states are given to ``ridax.run(..., policy_states={"teacher": states})`` instead.
    ``taught=False``: the perceptron alone, for comparison. ``mode="offline"``: the perceptron
    collects its training set and learns from it after the phase (App. D); ``"online"`` learns
    as it goes (fig. 7-16). ``readings.teacher``: the instructor is trained on task 1 (sonar
    inputs) or on task 2 (sonar and light, 7.7.1: "the DA created in Test 2 Trial 1"), for
    ``teacher_steps`` steps; a task-2 instructor's light inputs read what ``readings.teacher_light``
    says (7.7.2: "Whiskers and sonar were the only sensors employed in the test"). The start is
    ``readings.task4_start``'s (:func:`task4_start`).
    """
    arena, readings = _inputs(arena, readings, taught=taught)
    _validate.integer("teacher_steps", teacher_steps, lo=0)
    if readings.teacher == "task2":
        if arena.light is None:
            raise ValueError(
                f"teacher: task 4's instructor is trained on task 2 (7.7.1), which needs a light, and arena "
                f"{arena.name!r} has none; give a map with an 'L', or the reading teacher=task1"
            )
        inputs, lesson = ("sonar", "light"), task2(arena=arena, readings=readings)
    else:
        inputs, lesson = ("sonar",), task1(arena=arena, readings=readings)
    blind = {}
    if "light" in inputs and readings.teacher_light != "ring":  # 7.7.2: no light sensor in task 4
        blind = {"unsensed": ("light",), "unsensed_reads": readings.teacher_light}
    if teacher_steps:
        teacher = from_policy(((lesson, teacher_steps),), inputs=inputs, rank=1, **blind)
    else:
        teacher = from_policy(learner=lesson.learner, inputs=inputs, rank=1, **blind)
    return VehicleConfig(
        name="task4-training" if taught else "task4-untaught",
        world=GridWorld(arena, start=task4_start(arena, readings), blocked_da_move=_blocked(readings)),
        agent=Agent(
            learner=Perceptron(mode=mode),
            da_inputs=("sonar_near",),
            reflexes=(teacher, _collision(readings, rank=2)) if taught else (),
        ),
    )


def task4(
    arena: arena_lib.Arena | None = None,
    training_steps: int = TASK4_TRAINING_STEPS,
    teacher_steps: int = TASK4_TEACHER_STEPS,
    taught: bool = True,
    mode: str = "online",
    readings: Readings | None = None,
) -> VehicleConfig:
    """Task 4's performance phase (7.7.3): the perceptron alone, no RI, after ``training_steps``
    of training (:func:`task4_training`) inside the same compiled program. ``taught=False``:
    a perceptron that had no teacher."""
    readings = readings or Readings()
    training = task4_training(arena, teacher_steps, taught=taught, mode=mode, readings=readings)
    return VehicleConfig(
        name="task4" if taught else "task4-untaught",
        world=training.world.replace(
            start=task4_start(training.arena, readings), blocked_da_move=_blocked(readings, performance=True)
        ),
        agent=Agent(learner=training.learner, da_inputs=training.da_inputs),
        pretrain=((training, training_steps),),
    )


def walker(ri: bool = True, strategy: int = 4, learner: RRNN | None = None, readings=None, **world) -> VehicleConfig:
    """The walker (5.3) as a RIDA vehicle: an RRNN DA picking one of five drive commands
    (``ridax.worlds.walker.world.DA_COMMANDS``) from its whiskers, rangefinders and place in
    the lane, under the light-seeking RI (rank 1) and the whisker RI of strategy ``strategy``
    (rank 2; 5.3.5.2's 1-5). ``ri=False``: the same DA alone, punished by its collisions
    (``collision_reinforcement``) and paid for its progress. ``world``: fields of
    :class:`ridax.worlds.walker.world.WalkerWorld` (``max_time``, ``pylons``, ...). The grid's
    ``readings`` do not apply to it (the whisker RI's own are ``ridax.worlds.walker.reflexes.Readings``)."""
    from ridax.learners.base import Tabled
    from ridax.worlds.walker import reflexes as walker_reflexes
    from ridax.worlds.walker.world import DA_COMMANDS, WalkerWorld

    _validate.flag("ri", ri)
    options = [f.name for f in dataclasses.fields(WalkerWorld)]
    unknown = sorted(set(world) - set(options))
    if unknown:
        raise ValueError(f"{unknown[0]}: not an option of the walker task (its world's: {', '.join(options)})")
    world = WalkerWorld(**world)
    ris = (walker_reflexes.LightSeekingReflex(), walker_reflexes.WhiskerReflex.strategy(strategy, dt=0.02))
    return VehicleConfig(
        name="walker" if ri else "walker-no-ri",
        world=world,
        agent=Agent(
            learner=Tabled(learner or RRNN(), DA_COMMANDS),
            reflexes=ris if ri else (),
            da_inputs=("whiskers", "closeness", "lane"),
        ),
    )


@dataclasses.dataclass(frozen=True)
class Task:
    """A named vehicle: how to build it, what the thesis published for it, and what the command
    line runs and reports beside it.

    name: the registry key. build: the builder (``task1``, ...); options: its fixed keyword
    arguments, e.g. (("ri", False),). thesis: the thesis's published values for this vehicle, as
    ((measure, value), ...). variants / no_ri_variants: (label, registry name) pairs that
    ``ridax run`` runs and prints (without / with ``--no-ri``). report: the name of its report in
    ``ridax.reports.REPORTS`` (tasks 2-4), None for the collision table of tasks 0-1.
    """

    name: str
    build: Callable[..., VehicleConfig]
    options: tuple = ()
    thesis: tuple = ()
    variants: tuple = ()
    no_ri_variants: tuple = ()
    report: str | None = None

    def config(self, **overrides) -> VehicleConfig:
        """The vehicle, with builder keyword arguments (``arena=``, ``sustain=``, ...) overridden."""
        return self.build(**{**dict(self.options), **overrides})

    @property
    def thesis_values(self) -> dict:
        return dict(self.thesis)


#: Every named vehicle (the command line, sweeps and compare read this, and only this).
#: Thesis values: collisions in 100 steps, one trial each (7.3.3, 7.4.3).
REGISTRY = {
    task.name: task
    for task in (
        Task(
            "task0",
            task0,
            thesis=(("collisions_per_100", 37),),
            variants=(("RI-only", "task0"),),
            no_ri_variants=(("no-RI", "task0-no-ri"),),
        ),
        Task("task0-no-ri", task0, options=(("ri", False),)),
        Task(
            "task1",
            task1,
            thesis=(("collisions_per_100", 11), ("collisions_last_third", 0)),
            variants=(("RIDA", "task1"), ("RI-only", "task0"), ("DA-only", "task1-no-ri")),
            no_ri_variants=(("DA-only", "task1-no-ri"),),
        ),
        Task("task1-no-ri", task1, options=(("ri", False),), thesis=(("collisions_per_100", 64),)),
        Task("task2", task2, report="task2"),
        Task("task2-no-ri", task2, options=(("ri", False),)),
        Task("task3", task3, report="task3"),
        Task("task3-no-ri", task3, options=(("ri", False),)),
        Task("task4", task4, report="task4"),
        Task("task4-training", task4_training),
        Task(
            "walker",
            walker,
            variants=(("RIDA", "walker"), ("DA-only", "walker-no-ri")),
            no_ri_variants=(("DA-only", "walker-no-ri"),),
        ),
        Task("walker-no-ri", walker, options=(("ri", False),)),
    )
}


def get(name: str) -> VehicleConfig:
    """The default config of a named task (see ``REGISTRY``); ValueError for an unknown name."""
    return task(name).config()


def frozen(learner):
    """``learner`` with every learning rate 0 (its fields named ``*rate``): a DA that acts as it
    would, noise included, but never learns; the control of a claim that learning does something."""
    rates = [f.name for f in dataclasses.fields(learner) if f.name.endswith("rate")]
    if not rates:
        raise ValueError(f"learner: {getattr(learner, 'name', learner)!r} has no learning rate to set to 0")
    return dataclasses.replace(learner, **{name: 0.0 for name in rates})


def with_learner(config: VehicleConfig, learner) -> VehicleConfig:
    """`config` with `learner` (a spec, or a name in :data:`ridax.learners.LEARNERS` with its
    default hyperparameters) as its DA, in its pretraining phases too; None leaves it as it is,
    and a DA that goes straight (task 0's) stays."""
    from ridax.runner import engine
    from ridax.learners import LEARNERS

    if learner is None or isinstance(config.learner, Forward):
        return config
    if isinstance(learner, str):
        if learner not in LEARNERS:
            raise ValueError(f"learner: unknown learner {learner!r}; known: {', '.join(sorted(LEARNERS))}")
        learner = LEARNERS[learner]()
    return engine.with_learner(config, learner)


def task(name: str) -> Task:
    """The registry entry of a named task; ValueError for an unknown name."""
    if name not in REGISTRY:
        raise ValueError(f"task: unknown task {name!r}; known: {', '.join(sorted(REGISTRY))}")
    return REGISTRY[name]
