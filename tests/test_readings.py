"""The readings (ridax.readings): each option is named, checked, and changes what it says it changes."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, strategies as st

import ridax
from ridax.experiments import readings as R
from ridax.experiments import tasks
from ridax.cli.app import main
from ridax.worlds.grid.reflexes import CollisionReflex, LightSeekingReflex, PolicyReflex
from ridax.worlds.grid import arena as arena_lib
from ridax.worlds.grid.arena import ACTIONS


def test_every_reading_has_choices_a_default_among_them_and_its_citation():
    for name, reading in R.READINGS.items():
        assert reading.default in reading.choices and reading.cites and reading.doc and reading.tasks
        assert getattr(R.Readings(), name) == reading.default
    assert [row["name"] for row in R.table()] == list(R.READINGS)


@pytest.mark.parametrize(
    "items,words",
    [
        (["bogus=1"], "unknown reading"),
        (["collision_turn=big"], "choose one of quarter, slight"),
        (["collision_turn"], "expected NAME=VALUE"),
        (["jog=nudge", "jog=replace"], "given twice"),
    ],
)
def test_bad_readings_are_refused_naming_them(items, words):
    with pytest.raises(ValueError, match=words):
        R.parse(items)


def test_an_unknown_reading_on_the_command_line_is_one_line(capsys):
    assert main(["run", "task1", "--reading", "sustainn=3"]) == 2
    err = capsys.readouterr().err
    assert "unknown reading" in err and len(err.strip().splitlines()) == 1


@given(convention=st.sampled_from(R.HEADING_CONVENTIONS))
def test_a_heading_convention_maps_the_eight_orientations_one_to_one(convention):
    readings = R.Readings(headings=convention)
    mapped = [readings.pose((0, 0, h))[2] for h in range(8)]
    assert sorted(mapped) == list(range(8))
    step = (mapped[1] - mapped[0]) % 8
    assert step == (1 if convention.endswith("-cw") else 7)  # +1 turns one way throughout
    assert all((mapped[h + 1] - mapped[h]) % 8 == step for h in range(7))
    assert R.DIRECTIONS[mapped[0]] == convention.split("-")[0]


def test_six_conventions_face_every_thesis_start_toward_a_free_cell():
    faces = R.conventions_facing_free(arena_lib.thesis(), tasks.TABLE_7_1_STARTS + (tasks.THESIS_START,))
    assert faces == ["W-cw", "NW-cw", "SW-cw", "SE-ccw", "S-ccw", "SW-ccw"]
    assert R.Readings().headings in faces


def test_the_heading_convention_turns_the_quoted_starts():
    readings = R.Readings(headings="N-cw", task3_start="thesis")
    assert tasks.task2(readings=readings).protocol.starts == tuple(readings.pose(s) for s in tasks.TABLE_7_1_STARTS)
    assert tasks.task1(readings=readings).start == (2, 2, 2)  # orientation 0 faces north
    assert tasks.task3(readings=readings).start == (3, 2, 1)


def test_the_slight_collision_turn_turns_one_heading_unit():
    quarter = ridax.run(tasks.task0(), seeds=4, steps=60, record="telemetry")
    slight = ridax.run(tasks.task0(readings=R.Readings(collision_turn="slight")), seeds=4, steps=60, record="telemetry")
    assert tasks.task0(readings=R.Readings(collision_turn="slight")).reflexes[0].turn == "slight"
    for result, turns in ((quarter, {"L", "R"}), (slight, {"LF", "RF"})):
        winner, action = np.asarray(result.winner), np.asarray(result.telemetry.action)
        taken = {ACTIONS[a] for a in action[winner > 0]}
        assert taken and taken <= turns


def test_a_blocked_da_move_turns_in_place_only_when_the_reading_says_so():
    """The DA-only vehicle: a blocked move keeps the heading ('stay'), takes its own turn
    ('turn'; a blocked F keeps it), or, 'deflect', takes its turn and a blocked F turns one
    heading unit away from the touched whisker (head-on either way): no blocked move keeps the pose."""
    forward = ACTIONS.index("F")
    for choice in ("stay", "turn", "deflect"):
        config = tasks.task1(ri=False, readings=R.Readings(blocked_da_move=choice))
        assert config.blocked_da_move == choice
        result = ridax.run(config, seeds=16, steps=100, record="telemetry")
        poses, collided = np.asarray(result.poses).astype(int), np.asarray(result.collisions)
        action, whiskers = np.asarray(result.telemetry.action), np.asarray(result.telemetry.whiskers)
        s, t = np.nonzero(collided & (np.asarray(result.winner) == 0))
        assert s.size and (action[s, t] == forward).any() and (action[s, t] != forward).any()
        assert np.array_equal(poses[s, t + 1, :2], poses[s, t, :2])  # the cell is kept every time
        change = (poses[s, t + 1, 2] - poses[s, t, 2]) % 8
        own_turn = np.asarray(arena_lib.TURNS)[action[s, t]] % 8
        is_f = action[s, t] == forward
        if choice == "stay":
            assert not change.any()
        else:
            assert np.array_equal(change[~is_f], own_turn[~is_f])  # a turning move takes its own turn
        if choice == "deflect":
            left, right = whiskers[s, t, 0][is_f], whiskers[s, t, 1][is_f]
            assert set(change[is_f].tolist()) <= {1, 7} and (change != 0).all()
            assert np.all(change[is_f][left & ~right] == 1) and np.all(change[is_f][right & ~left] == 7)
        elif choice == "turn":
            assert not change[is_f].any()  # a blocked F keeps its pose: the move that can freeze


@pytest.mark.parametrize("choice,engine", [("turn-in-performance", "turn"), ("deflect-in-performance", "deflect")])
def test_in_performance_changes_only_task_4s_performance_phase(choice, engine):
    readings = R.Readings(blocked_da_move=choice)
    performance = tasks.task4(readings=readings)
    assert performance.blocked_da_move == engine and performance.pretrain[0][0].blocked_da_move == "stay"
    assert tasks.task1(ri=False, readings=readings).blocked_da_move == "stay"
    assert tasks.task4(readings=R.Readings(blocked_da_move=engine)).pretrain[0][0].blocked_da_move == engine


def _released(blocked: str, seeds: int = 64):
    """Task 4's performance phase under ``blocked_da_move``: (collisions [S], frozen [S]), a seed
    frozen when some collision of the apprentice left its pose as it was (the instructor reads the
    light ring, as before 7.7.2 was followed: its apprentices freeze most often under stay)."""
    readings = R.Readings(blocked_da_move=blocked, teacher_light="ring")
    result = ridax.run(tasks.task4(readings=readings), seeds=seeds, steps=tasks.TASK4_PERFORMANCE_STEPS)
    poses, collided = np.asarray(result.poses), np.asarray(result.collisions)
    kept = np.all(poses[:, 1:] == poses[:, :-1], axis=-1)
    return np.asarray(result.total_collisions), (collided & kept).any(1)


def test_the_deflecting_world_never_freezes_the_released_apprentice_and_the_others_do():
    """7.7.3: the released perceptron, deterministic and no longer learning, "quickly discovered a
    collision-free path". Under deflect no collision leaves its pose as it was; under stay and turn
    some seeds freeze, colliding on every step left (the controls: the check can fail)."""
    collisions, frozen = _released("deflect-in-performance")
    assert not frozen.any()
    for control in ("stay", "turn-in-performance"):
        control_collisions, control_frozen = _released(control)
        assert control_frozen.any() and control_collisions[control_frozen].min() >= tasks.TASK4_TRAPPED
        assert (collisions >= tasks.TASK4_TRAPPED).sum() < (control_collisions >= tasks.TASK4_TRAPPED).sum()


def test_the_instructor_is_trained_on_the_task_the_teacher_reading_names():
    for teacher, lesson, inputs in (("task1", "task1", ("sonar",)), ("task2", "task2", ("sonar", "light"))):
        training = tasks.task4_training(readings=R.Readings(teacher=teacher))
        (instructor,) = [r for r in training.reflexes if isinstance(r, PolicyReflex)]
        assert instructor.inputs == inputs and instructor.trained_on[0][0].name == lesson
        assert instructor.trained_on[0][0].da_inputs == inputs  # task 2's DA learned on the light ring


@pytest.mark.parametrize("choice", ["zeros", "dark", "ring"])
def test_a_task2_instructor_reads_no_light_in_task_4_unless_the_reading_says_ring(choice):
    """7.7.2: "Whiskers and sonar were the only sensors employed in the test": the task-2 DA's 15
    light units get no signal (zeros) or read every sensor far (dark); ring reads the light."""
    training = tasks.task4_training(readings=R.Readings(teacher_light=choice))
    (instructor,) = [r for r in training.reflexes if isinstance(r, PolicyReflex)]
    senses = {"sonar": np.arange(15, dtype=np.float32), "light": np.full(15, 7.0, np.float32)}
    read = np.asarray(instructor._reading(senses, "light"))
    want = {"zeros": np.zeros(15), "dark": np.tile([0.0, 0.0, 1.0], 5), "ring": senses["light"]}[choice]
    assert np.array_equal(read, want) and np.array_equal(instructor._reading(senses, "sonar"), senses["sonar"])
    assert instructor.needs_light == (choice == "ring")
    assert not tasks.task4_training(readings=R.Readings(teacher="task1")).reflexes[0].unsensed


def test_the_instructors_light_reading_changes_what_it_teaches():
    runs = {
        choice: ridax.run(tasks.task4_training(readings=R.Readings(teacher_light=choice)), seeds=8, steps=60)
        for choice in ("zeros", "ring")
    }
    assert not np.array_equal(np.asarray(runs["zeros"].winner), np.asarray(runs["ring"].winner))


def test_task_4_starts_where_the_reading_says_in_both_phases():
    for choice, want in (("task1", (2, 2, 0)), ("table-7-1", (3, 2, 7)), ("random", None)):
        readings = R.Readings(task4_start=choice)
        want = readings.pose(want)
        performance, untaught = tasks.task4(readings=readings), tasks.task4(taught=False, readings=readings)
        assert performance.start == want == performance.pretrain[0][0].start == untaught.start


def test_the_other_readings_change_their_fields():
    def reflex(config, kind):
        return next(r for r in config.reflexes if isinstance(r, kind))

    assert tasks.task2(readings=R.Readings(leg_cap="1000")).protocol.leg_steps == 1000
    assert tasks.task2(readings=R.Readings(goal_radius="1")).protocol.goal_radius == 1
    assert reflex(tasks.task2(readings=R.Readings(light_detect="threshold")), LightSeekingReflex).detect == 0.5
    assert reflex(tasks.task2(), LightSeekingReflex).detect == 0.0
    assert tasks.task3(readings=R.Readings(task3_start="random")).start is None
    assert reflex(tasks.task2(readings=R.Readings(jog="replace")), LightSeekingReflex).jog == "replace"
    assert tasks.task3(readings=R.Readings(reinforce="light-change")).reflexes[0].reinforce == "light-change"
    assert tasks.task1(readings=R.Readings(feature_rate="0.05")).learner.feature_rate == 0.05
    assert isinstance(tasks.task1().reflexes[0], CollisionReflex)


def test_the_light_detection_threshold_makes_the_light_ri_act_less():
    config = tasks.task2(leg_steps=60)
    threshold = tasks.task2(leg_steps=60, readings=R.Readings(light_detect="threshold"))
    jogs = [
        np.asarray(ridax.run(c, seeds=16, steps=300, record="bins").overrides_per_bin)[..., 1].sum()
        for c in (config, threshold)
    ]
    assert jogs[1] < jogs[0]
