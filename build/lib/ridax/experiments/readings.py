"""The readings: every choice the thesis's text leaves open or contradicts, as a named option.

    readings = ridax.readings.Readings(collision_turn="slight", headings="N-cw")
    config = ridax.tasks.task1(readings=readings)
    ridax.readings.parse(["collision_turn=slight"])     # from the command line's --reading

Each :class:`Reading` names its choices, its default and the lines of the thesis it rests on
(:data:`READINGS`); :class:`Readings` holds one choice of each and is what the task builders
(``ridax.tasks``) take. Defaults follow the text where the text decides; elsewhere they are the
choices the README's objective ranks best on calibration seeds (README, "Readings").
"""

from __future__ import annotations

import dataclasses

#: The directions of the grid's internal headings 0..7 (``ridax.worlds.grid.arena.DELTAS``):
#: 0 points along -column (west on the map as printed) and +1 turns 45 degrees clockwise.
DIRECTIONS = ("W", "NW", "N", "NE", "E", "SE", "S", "SW")
#: A heading convention is "<direction of the thesis's heading 0>-<cw|ccw>" (the sense of +1).
HEADING_CONVENTIONS = tuple(f"{d}-{sense}" for sense in ("cw", "ccw") for d in DIRECTIONS)


@dataclasses.dataclass(frozen=True)
class Reading:
    """One open choice: its ``choices``, its ``default``, what it changes (``doc``), the tasks
    it applies to, and the thesis's words it rests on (``cites``)."""

    name: str
    choices: tuple
    default: str
    tasks: tuple[str, ...]
    doc: str
    cites: str


READINGS = {
    r.name: r
    for r in (
        Reading(
            "collision_turn",
            ("quarter", "slight"),
            "quarter",
            ("task0", "task1", "task2", "task3", "task4"),
            "the collision RI's turn away from the touched side: a quarter turn (L / R) or one heading unit (LF / RF)",
            'App. D: "a quarter turn in the direction away from the obstacle"; 7.3.1: "turn slightly away from '
            'where it happened"; 7.3.3: "deflect slightly right or left"',
        ),
        Reading(
            "headings",
            HEADING_CONVENTIONS,
            "SE-ccw",
            ("task0", "task1", "task2", "task3", "task4"),
            "how the thesis's orientations 0..7 map onto the grid: the direction of orientation 0 and the sense of +1; "
            "it turns the quoted start poses (2,2,0), (3,2,7), (2,7,2), ...",
            '7.3.3: "started at row 2 column 2 and orientation 0"; 7.5.3 gives the five starts; '
            "the text defines no convention",
        ),
        Reading(
            "blocked_da_move",
            ("stay", "turn", "turn-in-performance", "deflect", "deflect-in-performance"),
            "deflect-in-performance",
            ("task1", "task2", "task3", "task4"),
            "a DA move into a wall: the vehicle keeps its cell and heading (stay); turns in place as a reflex's "
            "blocked turn does, a blocked F keeping its pose (turn); or turns in place and a blocked F turns one "
            "heading unit away from the touched whisker (deflect), so no blocked move leaves the pose as it was; "
            "the -in-performance choices do so only in task 4's performance phase and stay elsewhere",
            '7.4.3: the DA-only vehicle "continued to collide until virtually the end of the trial"; 7.7.3: the '
            'perceptron "quickly discovered a collision-free path and repeated it", "only one collision occurred '
            '... when the vehicle was released"',
        ),
        Reading(
            "leg_cap",
            ("400", "1000"),
            "400",
            ("task2",),
            "the step cap of each task-2 leg (the thesis has none; its longest leg took 379 steps)",
            "7.5.3, Table 7-1: legs end when the light is found; no cap is given",
        ),
        Reading(
            "goal_radius",
            ("0", "1"),
            "1",
            ("task2",),
            "a task-2 leg ends on the light's cell (0) or on a cell next to it (1)",
            '7.5.3: "Once the light was found the vehicle was placed at ..."',
        ),
        Reading(
            "teacher",
            ("task1", "task2"),
            "task2",
            ("task4",),
            "task 4's instructor: the RRNN trained on task 1 (sonar only) or on task 2 (sonar and light)",
            '7.7.1: "a reinforcement collision avoidance RI based on the DA created in Test 2 Trial 1"',
        ),
        Reading(
            "teacher_light",
            ("zeros", "dark", "ring"),
            "zeros",
            ("task4",),
            "what the light inputs of a task-2 instructor read in task 4, whose vehicle has no light sensors: "
            "no signal (zeros), every sensor far (dark: what the ring reads where it sees no light), or the light "
            "ring itself, against 7.7.2 (ring)",
            '7.7.2: the RI "received sensory input from all the sonar sensors", "Whiskers and sonar were the only '
            'sensors employed in the test"; App. D: vehicle 4 "was equipped with a sonar semi-ring and contact '
            'sensors only"',
        ),
        Reading(
            "task4_start",
            ("task1", "table-7-1", "random"),
            "random",
            ("task4",),
            "task 4's start (training and performance phases): task 1's (2,2,0), the map's start cell (on the "
            "thesis arena the light's cell, which no task-4 sensor sees under teacher_light=zeros or dark), "
            "Table 7-1's first start (3,2,7), or a random free pose per seed",
            "7.7 gives no start for task 4; 7.3.3: tasks 0 and 1 start at (2,2,0); 7.5.3: task 2 starts at (3,2,7)",
        ),
        Reading(
            "light_detect",
            ("any", "threshold"),
            "any",
            ("task2", "task3"),
            "when a peripheral light sensor detects light: any light it sees, or only above the photo response at "
            "the threshold distance (0.5)",
            '5.3: the comparator RI acts "once a certain threshold of light has been surpassed"; 7.2.3: the response '
            '"is reduced exponentially as they are placed beyond a certain threshold"',
        ),
        Reading(
            "task3_start",
            ("thesis", "random"),
            "random",
            ("task3",),
            "task 3's start: (3,2,7) as task 2's first leg, or a random free pose per seed",
            "7.6 gives no start for task 3",
        ),
        Reading(
            "jog",
            ("nudge", "replace"),
            "nudge",
            ("task2", "task3"),
            "the light RI's jog: it turns the DA's own action one heading unit, or replaces it with LF / RF",
            '7.5.2: "if the DA persists in attempting to move away from the light it can since the RI only jogs the '
            'vehicle controls"; App. D: "jog the vehicle toward it"',
        ),
        Reading(
            "reinforce",
            ("own-move", "light-change"),
            "own-move",
            ("task3",),
            "the light-avoiding RI's reinforcement: the DA's own move away (+1) or toward (-1) the light, or the sign "
            "of the light's change over 2 steps whoever moved",
            '7.6.2: "Positive reinforcement is employed if the vehicle moves away from detected light on its own"; '
            "App. D, vehicle 3: measured over 2 steps",
        ),
        Reading(
            "feature_rate",
            ("0.01", "0.03", "0.05"),
            "0.03",
            ("task1", "task2", "task3", "task4"),
            "the RRNN's feature-detector learning rate alpha",
            'App. C: only "0 <= alpha <= 1"',
        ),
    )
}


@dataclasses.dataclass(frozen=True)
class Readings:
    """One choice of every reading (defaults: :data:`READINGS`); static and hashable."""

    collision_turn: str = READINGS["collision_turn"].default
    headings: str = READINGS["headings"].default
    blocked_da_move: str = READINGS["blocked_da_move"].default
    leg_cap: str = READINGS["leg_cap"].default
    goal_radius: str = READINGS["goal_radius"].default
    teacher: str = READINGS["teacher"].default
    teacher_light: str = READINGS["teacher_light"].default
    task4_start: str = READINGS["task4_start"].default
    light_detect: str = READINGS["light_detect"].default
    task3_start: str = READINGS["task3_start"].default
    jog: str = READINGS["jog"].default
    reinforce: str = READINGS["reinforce"].default
    feature_rate: str = READINGS["feature_rate"].default

    def __post_init__(self):
        for field in dataclasses.fields(self):
            value = str(getattr(self, field.name))
            reading = READINGS[field.name]
            if value not in reading.choices:
                raise ValueError(f"reading {field.name}={value!r}: choose one of {', '.join(reading.choices)}")
            object.__setattr__(self, field.name, value)

    def replace(self, **changes) -> "Readings":
        unknown = sorted(set(changes) - set(READINGS))
        if unknown:
            raise ValueError(f"reading {unknown[0]!r}: unknown; known: {', '.join(READINGS)}")
        return dataclasses.replace(self, **changes)

    def changed(self) -> dict:
        """{name: choice} of the readings that differ from the defaults."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if getattr(self, f.name) != f.default}

    def pose(self, pose):
        """A thesis pose (row, col, orientation) as the grid's (row, col, heading), by :attr:`headings`;
        None stays None (a random start)."""
        if pose is None:
            return None
        row, col, orientation = pose
        direction, sense = self.headings.split("-")
        base = DIRECTIONS.index(direction)
        return (row, col, int((base + (orientation if sense == "cw" else -orientation)) % len(DIRECTIONS)))

    @property
    def detect(self) -> float:
        """The light RIs' detection threshold on the photo response."""
        from ridax.worlds.grid.sensors import photo_response

        return 0.0 if self.light_detect == "any" else float(photo_response(2.0))


def parse(items) -> Readings:
    """Readings from "NAME=VALUE" strings (the command line's ``--reading``); ValueError naming an
    unknown name, a repeated one or a value that is not one of the choices."""
    changes = {}
    for item in items or ():
        name, eq, value = str(item).partition("=")
        name, value = name.strip(), value.strip()
        if not eq or not name or not value:
            raise ValueError(f"--reading: expected NAME=VALUE, got {item!r}")
        if name not in READINGS:
            raise ValueError(f"--reading {name}: unknown reading; known: {', '.join(READINGS)}")
        if name in changes:
            raise ValueError(f"--reading {name}: given twice")
        changes[name] = value
    return Readings(**changes)


def free_ahead(arena, poses, readings: Readings) -> bool:
    """Whether every thesis pose in ``poses`` faces a free cell under ``readings.headings``."""
    from ridax.worlds.grid.arena import DELTAS

    for pose in poses:
        row, col, heading = readings.pose(pose)
        drow, dcol = DELTAS[heading]
        if not arena.is_free(row + int(drow), col + int(dcol)):
            return False
    return True


def conventions_facing_free(arena, poses) -> list[str]:
    """The heading conventions under which every thesis pose in ``poses`` faces a free cell."""
    return [h for h in HEADING_CONVENTIONS if free_ahead(arena, poses, Readings(headings=h))]


def table(readings: Readings | None = None) -> list[dict]:
    """Every reading as a row: name, choices, the default, this choice, tasks, what and why."""
    readings = readings or Readings()
    return [
        {
            "name": r.name,
            "choices": list(r.choices),
            "default": r.default,
            "value": getattr(readings, r.name),
            "tasks": list(r.tasks),
            "doc": r.doc,
            "cites": r.cites,
        }
        for r in READINGS.values()
    ]


__all__ = ["READINGS", "Reading", "Readings", "parse", "table", "conventions_facing_free", "HEADING_CONVENTIONS"]
