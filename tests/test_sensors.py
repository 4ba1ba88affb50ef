"""ridax.sensors: the sonar semi-ring (quantised, one-hot, relative to heading) and whiskers."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ridax import sensors
from ridax.worlds.grid.arena import ACTIONS, N_HEADINGS

from helpers import arena_from, blocked_of

F, L, R = ACTIONS.index("F"), ACTIONS.index("L"), ACTIONS.index("R")
NEAR, MIDDLE, FAR = 0, 1, 2
EAST, SOUTH, NORTH, WEST = 4, 6, 2, 0
CORRIDOR = arena_from("." * 12)  # one row: every ray but east/west meets a wall at once


def levels_of(arena, **bounds):
    return sensors.sonar_levels(arena.tables, **bounds)


def test_quantise_boundaries():
    np.testing.assert_array_equal(
        sensors.quantise(np.arange(1, 10)), [NEAR, MIDDLE, MIDDLE, MIDDLE, MIDDLE, FAR, FAR, FAR, FAR]
    )
    np.testing.assert_array_equal(
        sensors.quantise(np.arange(1, 6), near_max=2, middle_max=3), [NEAR, NEAR, MIDDLE, FAR, FAR]
    )


@pytest.mark.parametrize(
    "col, distance, level",
    [
        (11, 1, NEAR),
        (10, 2, MIDDLE),
        (7, 5, MIDDLE),
        (6, 6, FAR),
        (0, 12, FAR),
    ],
)
def test_forward_sonar_quantises_distance_to_the_wall(col, distance, level):
    """Facing east along a corridor, the forward ray S2 meets the wall `distance` moves away."""
    assert CORRIDOR.tables.wall_distance[0, col, EAST] == distance
    reading = np.asarray(sensors.sonar(jnp.asarray(levels_of(CORRIDOR)), 0, col, EAST))
    assert reading.shape == (15,) and reading.dtype == np.float32
    expected = np.zeros(3, np.float32)
    expected[level] = 1.0
    np.testing.assert_array_equal(reading.reshape(5, 3)[2], expected)
    # every other ray points at least 45 degrees off the corridor: a wall at once
    for k in (0, 1, 3, 4):
        np.testing.assert_array_equal(reading.reshape(5, 3)[k], [1.0, 0.0, 0.0])


def test_one_hot_has_exactly_one_unit_per_ring_sensor(thesis_arena):
    onehot = np.asarray(sensors.one_hot_levels(jnp.asarray(levels_of(thesis_arena))))
    assert onehot.shape == (10, 10, N_HEADINGS, 15)
    assert set(np.unique(onehot)) <= {0.0, 1.0}
    np.testing.assert_array_equal(onehot.reshape(10, 10, N_HEADINGS, 5, 3).sum(-1), 1.0)
    # all three levels occur for each sensor somewhere in the arena
    assert (onehot.reshape(-1, 5, 3).max(0) == 1.0).all()


def test_ring_angles_are_relative_to_heading(thesis_arena):
    levels = levels_of(thesis_arena)
    distance = thesis_arena.tables.wall_distance
    quantised = sensors.quantise(distance)
    for k, angle in enumerate(sensors.RING_ANGLES):
        for h in range(N_HEADINGS):
            np.testing.assert_array_equal(levels[:, :, h, k], quantised[:, :, (h + angle) % N_HEADINGS])
    # turning one unit clockwise shifts the ring by one sensor
    np.testing.assert_array_equal(levels[:, :, 1:, :4], levels[:, :, :-1, 1:])
    np.testing.assert_array_equal(sensors.RING_ANGLES, [-2, -1, 0, 1, 2])


def test_s0_is_the_left_sensor_and_s4_the_right():
    """At the top edge of a tall room facing east: the wall is on the left (north)."""
    room = arena_from(*["........"] * 8)
    levels = levels_of(room)[0, 3, EAST]
    assert levels[0] == NEAR  # S0, left: north, out of the map
    assert levels[4] == FAR  # S4, right: south, 8 moves to the bottom
    assert levels[2] == MIDDLE  # forward: 5 moves to the east wall


def test_custom_quantiser_bounds_change_the_levels():
    wide = levels_of(CORRIDOR, near_max=3, middle_max=8)
    assert wide[0, 10, EAST, 2] == NEAR  # distance 2
    assert wide[0, 5, EAST, 2] == MIDDLE  # distance 7
    assert wide[0, 2, EAST, 2] == FAR  # distance 10


# --- whiskers: the vehicle at (1, 1) facing north; row 0 is what lies ahead ----------------


@pytest.mark.parametrize(
    "top_row, expected",
    [
        ("###", (True, True)),  # flat wall ahead: head-on
        (".#.", (True, True)),  # a lone post: neither side more than the other, head-on
        ("##.", (True, False)),  # front-left is wall too: touched on the left
        (".##", (False, True)),  # front-right is wall too: touched on the right
        ("#.#", (False, False)),  # the cell ahead is free: no contact
        ("...", (False, False)),
    ],
)
def test_whiskers_report_the_touched_side(top_row, expected):
    arena = arena_from(top_row, "...", "...")
    left, right = np.asarray(sensors.whiskers(blocked_of(arena), 1, 1, NORTH, F))
    assert (bool(left), bool(right)) == expected


def test_whiskers_test_the_proposed_action_not_the_heading():
    arena = arena_from("...", "#..", "...")  # wall west of (1, 1)
    blocked = blocked_of(arena)
    assert not np.asarray(sensors.whiskers(blocked, 1, 1, NORTH, F)).any()  # ahead is free
    assert np.asarray(sensors.whiskers(blocked, 1, 1, NORTH, L)).any()  # L turns west into it
    assert not np.asarray(sensors.whiskers(blocked, 1, 1, NORTH, R)).any()  # R turns east: free


def test_whiskers_contact_iff_the_move_is_blocked(thesis_arena):
    blocked = blocked_of(thesis_arena)
    r, c, h, a = np.meshgrid(np.arange(10), np.arange(10), np.arange(N_HEADINGS), np.arange(5), indexing="ij")
    touch = np.asarray(sensors.whiskers(blocked, r, c, h, a))
    turned = (h + np.array([-2, -1, 0, 1, 2])[a]) % N_HEADINGS
    np.testing.assert_array_equal(touch.any(0), thesis_arena.tables.blocked[r, c, turned])


def _light_reference(walls, light, threshold=2.0, decay=2.0):
    """The light table cell by cell, as first written (before it was vectorised)."""
    from ridax.worlds.grid.arena import DELTAS
    from ridax.worlds.grid.sensors import N_RING, RING_ANGLES, line_of_sight, photo_response

    h, w = walls.shape
    table = np.zeros((h, w, 8, N_RING), np.float32)
    for r in range(h):
        for c in range(w):
            if walls[r, c] or not line_of_sight(walls, (r, c), light):
                continue
            dr, dc = light[0] - r, light[1] - c
            distance = float(np.hypot(dr, dc))
            response = float(photo_response(distance, threshold, decay))
            for heading in range(8):
                for k, angle in enumerate(RING_ANGLES):
                    if distance == 0.0:
                        table[r, c, heading, k] = response
                        continue
                    sr, sc = DELTAS[(heading + angle) % 8]
                    if (sr * dr + sc * dc) / (np.hypot(sr, sc) * distance) >= np.cos(np.radians(22.5)) - 1e-9:
                        table[r, c, heading, k] = response
    return table


def _distance_reference(walls):
    from ridax.worlds.grid.arena import DELTAS

    h, w = walls.shape
    distance = np.zeros((h, w, 8), np.int32)
    for r in range(h):
        for c in range(w):
            for k, (dr, dc) in enumerate(DELTAS):
                steps, rr, cc = 0, r, c
                while True:
                    steps, rr, cc = steps + 1, rr + dr, cc + dc
                    if not (0 <= rr < h and 0 <= cc < w) or walls[rr, cc]:
                        break
                distance[r, c, k] = steps
    return distance


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(4, 16), st.integers(4, 16), st.floats(0.05, 0.45))
def test_vectorised_tables_equal_the_cell_by_cell_definition(seed, h, w, density):
    from ridax.worlds.grid import arena as arena_lib
    from ridax.worlds.grid.sensors import light_intensity

    rng = np.random.default_rng(seed)
    walls = rng.random((h, w)) < density
    walls[0, :] = walls[-1, :] = walls[:, 0] = walls[:, -1] = True
    walls[1, 1] = False
    arena = arena_lib.from_ascii("\n".join("".join("#" if x else "." for x in row) for row in walls) + "\n")
    np.testing.assert_array_equal(arena.tables.wall_distance, _distance_reference(walls))
    np.testing.assert_array_equal(arena.tables.blocked, _distance_reference(walls) == 1)
    free = np.argwhere(~walls)
    light = tuple(int(v) for v in free[rng.integers(len(free))])
    np.testing.assert_array_equal(light_intensity(walls, light), _light_reference(walls, light))
