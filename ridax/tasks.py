"""The thesis's vehicles and tasks (ch. 6, 7; App. D) as configurations.

Each function returns an immutable :class:`ridax.engine.VehicleConfig`; change any field with
``config.replace(...)``, e.g. ``task1().replace(arena=ridax.arena.load("my_map.txt"))``.
"""

from __future__ import annotations

from ridax import arena as arena_lib
from ridax.engine import VehicleConfig
from ridax.learners.base import Forward
from ridax.learners.rrnn import RRNN
from ridax.reflexes import CollisionReflex

#: Published results (7.3.3, 7.4.3): collisions in 100 steps, one trial each.
THESIS_COLLISIONS_PER_100 = {"task0": 37, "task1": 11, "task1-da-only": 64}
#: Task 1: collisions in the last third of the RIDA trial (7.4.3: "no further collisions").
THESIS_TASK1_LAST_THIRD = 0

#: The task-0 start, 7.3.3: row 2, column 2, orientation 0.
THESIS_START = (2, 2, 0)


def task0(arena: arena_lib.Arena | None = None, sustain: int = 1) -> VehicleConfig:
    """Task 0 (7.3): reflexive avoidance. The collision RI alone over a DA that goes forward."""
    return VehicleConfig(
        name="task0", arena=arena or arena_lib.thesis(), learner=Forward(),
        reflexes=(CollisionReflex(sustain=sustain),), start=THESIS_START,
    )


def task1(ri: bool = True, arena: arena_lib.Arena | None = None, learner: RRNN | None = None,
          sustain: int = 1) -> VehicleConfig:
    """Task 1 (7.4): learned avoidance. An RRNN DA on the sonar, with the collision RI.

    ``ri=False`` is the thesis's comparison vehicle: the same DA, no RI; a collision still
    gives it -1 (``collision_reinforcement``) but nothing overrides its move.
    """
    return VehicleConfig(
        name="task1" if ri else "task1-da-only", arena=arena or arena_lib.thesis(),
        learner=learner or RRNN(), reflexes=(CollisionReflex(sustain=sustain),) if ri else (),
        start=THESIS_START,
    )


#: Named vehicles for the command line and sweeps: name -> builder of a default config.
REGISTRY = {
    "task0": task0,
    "task1": task1,
    "task1-no-ri": lambda: task1(ri=False),
}


def get(name: str) -> VehicleConfig:
    """The default config of a named task (see ``REGISTRY``); ValueError for an unknown name."""
    if name not in REGISTRY:
        raise ValueError(f"task: unknown task {name!r}; known: {', '.join(sorted(REGISTRY))}")
    return REGISTRY[name]()
