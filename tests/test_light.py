"""Light sensors and the light reflexes (7.2.3, 7.5, 7.6, App. D vehicles 2 and 3)."""

import jax.numpy as jnp
import numpy as np
import pytest

import ridax
from ridax import arena as arena_lib, sensors
from ridax.worlds.grid import reflexes
from ridax.worlds.grid.arena import ACTIONS


@pytest.fixture(scope="module")
def thesis_light():
    arena = arena_lib.thesis()
    return arena, sensors.light_intensity(arena.walls, arena.light)


def test_the_central_wall_shields_the_other_chamber(thesis_light):
    arena, intensity = thesis_light
    right_chamber = intensity[0:7, 6:10]
    assert right_chamber.max() == 0.0
    assert intensity[2, 3, 0, 2] > 0  # facing the light (heading 0 points along -column) from next door


def test_response_falls_with_distance_linearly_then_exponentially():
    d = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 8.0])
    r = sensors.photo_response(d, threshold=2.0, decay=2.0)
    assert np.all(np.diff(r) < 0)
    assert r[1] - r[0] == pytest.approx(r[2] - r[1])  # linear up to the threshold
    assert r[4] / r[3] == pytest.approx(np.exp(-0.5))  # exponential beyond


def test_a_sensor_sees_only_its_own_sector(thesis_light):
    arena, intensity = thesis_light
    reading = intensity[2, 4, 0]  # light two cells along heading 0, straight ahead
    assert reading[2] > 0 and np.all(np.delete(reading, 2) == 0)


def test_levels_are_one_hot_and_far_when_unseen(thesis_light):
    arena, intensity = thesis_light
    levels = sensors.light_levels(intensity)
    assert np.all(levels[0:7, 6:10] == 2)
    assert levels[2, 3, 0, 2] == 0  # adjacent: near


def _senses(left, right):
    light = jnp.array([left, 0.0, 0.0, 0.0, right], jnp.float32)
    return {"light_intensity": light}


@pytest.mark.parametrize(
    "da_action,expect_action,expect_r", [("L", "L", 1.0), ("LF", "LF", 1.0), ("F", "LF", -1.0), ("R", "LF", -1.0)]
)
def test_light_seeking_jogs_toward_a_peripheral_light(da_action, expect_action, expect_r):
    ri = reflexes.LightSeekingReflex(jog="replace")
    proposal, _ = ri.propose(ri.params(), ri.init(), _senses(0.5, 0.0), jnp.int32(ACTIONS.index(da_action)), None)
    assert bool(proposal.active)
    assert int(proposal.action) == ACTIONS.index(expect_action)
    assert float(proposal.reinforcement) == expect_r


@pytest.mark.parametrize("da_action,expect_action", [("L", "L"), ("LF", "LF"), ("F", "LF"), ("RF", "F"), ("R", "RF")])
def test_a_nudging_light_ri_lets_a_persisting_da_turn_away(da_action, expect_action):
    """7.5.2: the RI only jogs the controls, so a DA turning away still turns away, one unit less."""
    ri = reflexes.LightSeekingReflex(jog="nudge")
    proposal, _ = ri.propose(ri.params(), ri.init(), _senses(0.5, 0.0), jnp.int32(ACTIONS.index(da_action)), None)
    assert int(proposal.action) == ACTIONS.index(expect_action)


@pytest.mark.parametrize(
    "da_action,expect_action,expect_r", [("L", "LF", -1.0), ("F", "RF", -1.0), ("RF", "RF", 1.0), ("R", "R", 1.0)]
)
def test_light_avoiding_own_move_reinforces_the_das_move(da_action, expect_action, expect_r):
    ri = reflexes.LightAvoidingReflex(reinforce="own-move", jog="nudge")
    proposal, _ = ri.propose(ri.params(), ri.init(), _senses(0.5, 0.0), jnp.int32(ACTIONS.index(da_action)), None)
    assert bool(proposal.active)
    assert int(proposal.action) == ACTIONS.index(expect_action)
    assert float(proposal.reinforcement) == expect_r
    quiet, _ = ri.propose(ri.params(), ri.init(), _senses(0.0, 0.0), jnp.int32(2), None)
    assert not bool(quiet.active)


@pytest.mark.parametrize("kwargs,field", [({"jog": "shove"}, "jog"), ({"reinforce": "sometimes"}, "reinforce")])
def test_an_unknown_light_ri_reading_is_refused(kwargs, field):
    with pytest.raises(ValueError, match=field):
        reflexes.LightAvoidingReflex(**kwargs)


def test_light_seeking_is_quiet_without_peripheral_light():
    ri = reflexes.LightSeekingReflex()
    proposal, _ = ri.propose(ri.params(), ri.init(), _senses(0.0, 0.0), jnp.int32(2), None)
    assert not bool(proposal.active)


def test_light_avoiding_reinforces_the_change_over_two_steps():
    ri = reflexes.LightAvoidingReflex(reinforce="light-change")
    state, params = ri.init(), ri.params()
    rs = []
    for total in (0.9, 0.9, 0.5, 0.5, 0.5, 0.8):  # light readings on L2 only: no jogging
        senses = {"light_intensity": jnp.array([0.0, 0.0, total, 0.0, 0.0], jnp.float32)}
        proposal, state = ri.propose(params, state, senses, jnp.int32(2), None)
        rs.append(float(proposal.reinforcement))
    # step 2 sees 0.5 vs 0.9 two steps before: +1; step 3 0.5 vs 0.9: +1; step 4 0.5 vs 0.5: 0; step 5 rose: -1
    assert rs == [0.0, 0.0, 1.0, 1.0, 0.0, -1.0]


def test_light_avoiding_jogs_away():
    ri = reflexes.LightAvoidingReflex()
    proposal, _ = ri.propose(ri.params(), ri.init(), _senses(0.0, 0.5), jnp.int32(ACTIONS.index("F")), None)
    assert bool(proposal.active) and int(proposal.action) == ACTIONS.index("LF")


def test_a_light_task_needs_a_light():
    dark = arena_lib.from_ascii("....\n....\n....\n", name="dark")
    with pytest.raises(ValueError, match="light"):
        ridax.tasks.task2(arena=dark)


def test_a_light_inside_a_wall_is_refused():
    with pytest.raises(ValueError, match="light"):
        ridax.tasks.task2().replace(light=(0, 5))


def test_a_leg_start_outside_the_arena_is_refused():
    with pytest.raises(ValueError, match="legs"):
        ridax.tasks.task2().replace(protocol=ridax.protocols.Legs(((3, 2, 7), (12, 2, 0))))


def _at(row, col, heading=0):
    from ridax.worlds.grid.world import Pose

    return Pose(row=jnp.int32(row), col=jnp.int32(col), heading=jnp.int32(heading))


@pytest.mark.parametrize("starts", [(), [(0, 0, 0)], "abc"])
def test_legs_need_a_non_empty_tuple_of_starts(starts):
    with pytest.raises(ValueError, match=r"legs.starts: expected a non-empty tuple"):
        ridax.protocols.Legs(starts)


def test_a_leg_ends_on_the_light_or_at_its_cap_and_the_protocol_after_the_last():
    """Legs.advance, step by step: on the light cell (goal_radius 0) the leg ends with its step
    count and the vehicle moves to the next start; next to it (distance 1) it does not; a leg
    that never finds it ends at its cap as not found; after the last leg the protocol stops."""
    legs = ridax.protocols.Legs(((1, 1, 0), (2, 3, 4)), leg_steps=3)
    assert legs.steps == 6 and ridax.protocols.Legs(((1, 1, 0),)).leg_steps == 400  # the default cap
    assert ridax.protocols.Legs(((1, 1, 0),), leg_steps=1).steps == 1
    light = (5, 6)
    state = legs.init()
    state, pose = legs.advance(state, _at(5, 5), jnp.bool_(True), light)  # next to the light: no
    assert int(state.leg) == 0 and int(state.leg_t) == 1 and state.leg_collisions.tolist() == [1, 0]
    state, pose = legs.advance(state, _at(5, 6), jnp.bool_(False), light)  # on it, at step 2
    assert int(state.leg) == 1 and int(state.leg_t) == 0 and bool(legs.running(state))
    assert state.steps_to_light.tolist() == [2, -1] and state.light_found.tolist() == [True, False]
    assert (int(pose.row), int(pose.col), int(pose.heading)) == (2, 3, 4)  # placed at the next start
    for step in range(1, 4):  # leg 2 never finds the light: its cap of 3 steps ends it
        state, pose = legs.advance(state, _at(0, 0), jnp.bool_(False), light)
        assert bool(legs.running(state)) is (step < 3)
    assert state.steps_to_light.tolist() == [2, 3] and state.light_found.tolist() == [True, False]
    assert int(state.leg) == 2 and (int(pose.row), int(pose.col), int(pose.heading)) == (0, 0, 0)  # no next start
    state, pose = legs.advance(state, _at(5, 6), jnp.bool_(True), light)  # over: nothing counts or moves
    assert int(state.leg) == 2 and state.leg_collisions.tolist() == [1, 0] and state.steps_to_light.tolist() == [2, 3]
    assert (int(pose.row), int(pose.col), int(pose.heading)) == (5, 6, 0)
    near = ridax.protocols.Legs(((1, 1, 0),), leg_steps=3, goal_radius=1)
    assert near.advance(near.init(), _at(5, 5), jnp.bool_(False), light)[0].light_found.tolist() == [True]
    assert near.advance(near.init(), _at(4, 4), jnp.bool_(False), light)[0].light_found.tolist() == [False]
