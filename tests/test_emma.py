"""The EMMA robots (App. B) as RIs in the grid arena: each one's behaviour over seeds, and the
world features they need (the shadow under the light, a moving predator) as data."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.stats import binomtest, fisher_exact, mannwhitneyu

import ridax
from ridax.experiments import emma
from ridax.runner import engine
from ridax.worlds.grid import arena as arena_lib
from ridax.worlds.grid.world import FLASH, STAY, GridWorld, Pose, Predator

from helpers import arena_from, assert_trees_bitwise_equal

#: One seed count and length for every helper run of a config, so each compiles once.
SEEDS = 128
STEPS = 300
ARENA = emma.emma_arena()
ALPHA = 1e-6


@functools.lru_cache(maxsize=None)
def _compiled(config, steps):
    init, step = engine.make_vehicle(config)
    params = config.params()

    def one(seed, start):
        state = init(seed, params)
        given = start[0] >= 0  # else the config's start (a random free pose per seed)
        world = state.world.replace(
            row=jnp.where(given, start[0], state.row),
            col=jnp.where(given, start[1], state.col),
            heading=jnp.where(given, start[2], state.heading),
        )
        state = state.replace(world=world)
        return jax.lax.scan(lambda s, _: (step(s, params)[0],) * 2, state, None, length=steps)[1]

    return engine.jit(jax.vmap(one))


def trajectories(config, start=None, n_seeds=SEEDS, steps=STEPS):
    """The VehicleState after each step, [n_seeds, steps] leaves, from ``start`` (a pose for
    every seed) or the config's start."""
    starts = jnp.tile(jnp.asarray(start if start is not None else (-1, -1, -1), jnp.int32), (n_seeds, 1))
    return jax.device_get(_compiled(config, steps)(jnp.arange(n_seeds, dtype=jnp.uint32), starts))


def cells(states):
    return np.asarray(states.row), np.asarray(states.col)


def near_wall(rows, cols):
    """bool [...]: a wall (or the outside) is one of the cell's 8 neighbours."""
    walls = np.pad(ARENA.walls, 1, constant_values=True)
    return np.any([walls[rows + 1 + dr, cols + 1 + dc] for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc], 0)


def in_shadow(rows, cols):
    shadow = np.zeros(ARENA.shape, bool)
    shadow[tuple(np.array(ARENA.shadow).T)] = True
    return shadow[rows, cols]


@pytest.fixture(scope="module")
def wanderer():
    """The comparison wanderer: the drifting wanderer under the collision RI (EMMA II's without)."""
    return trajectories(emma.emma_config("II", ri=False))


# --- the world's features -------------------------------------------------------------------


def test_features_are_data_and_absent_worlds_are_unchanged():
    assert ARENA.shadow == tuple((r, c) for r in (2, 3, 4) for c in (2, 3, 4) if (r, c) != (3, 3))
    assert ARENA.light == (3, 3) and not ARENA.walls[ARENA.shadow[0]]
    plain = GridWorld(arena_lib.thesis())
    assert sorted(plain.senses_spec()) == ["light", "light_intensity", "sonar", "sonar_near", "whiskers"]
    assert plain.init_objects() is None and plain.advance(None, None, 0, None) is None
    world = GridWorld(ARENA, predator=emma.PATROL)
    spec = world.senses_spec()
    assert spec["shadow"].dtype == jnp.bool_ and spec["predator"].shape == ()

    def pose(row, col, heading):
        return Pose(row=jnp.int32(row), col=jnp.int32(col), heading=jnp.int32(heading))

    @jax.jit
    def readings():
        objects = world.init_objects()
        touched, shaded, far = pose(0, 1, 4), pose(3, 2, 0), pose(11, 0, 0)  # the cat starts at (1, 1)
        moves = [world.move_pose(touched, jnp.int32(a)) for a in (STAY, FLASH)]
        return dict(
            touched=world.sense(touched, objects),
            shaded=world.sense(shaded, objects),
            still=[(m.as_array(), blocked) for m, blocked in moves],
            whiskers=[world.probe(touched)(jnp.int32(a))["whiskers"] for a in (STAY, FLASH)],
            flashed=world.advance(objects, touched, FLASH, touched),
            attacks=world.advance(objects, touched, STAY, touched),
            walks=world.advance(objects, far, STAY, far),
        )

    out = jax.device_get(readings())
    assert out["touched"]["predator"] and not out["touched"]["shadow"]
    assert out["shaded"]["shadow"] and not out["shaded"]["predator"]
    for moved, blocked in out["still"]:  # a reflex's STAY or FLASH keeps the pose and touches nothing
        assert moved.tolist() == [0, 1, 4] and not blocked
    assert not np.any(out["whiskers"])
    flashed = out["flashed"]
    assert (int(flashed.away), int(flashed.flashes), int(flashed.contacts)) == (emma.PATROL.away, 1, 1)
    assert int(out["attacks"].phase) == 0 and int(out["attacks"].away) == 0  # touching: it stays to attack
    assert int(out["walks"].phase) == 1 and int(out["walks"].contacts) == 0  # else it walks its path
    with pytest.raises(ValueError, match="objects: this world has a predator"):
        world.sense(pose(0, 1, 4))


def test_a_beat_walks_back_and_a_loop_goes_round():
    assert Predator(path=((0, 0), (0, 1), (0, 2))).lap.tolist() == [[0, 0], [0, 1], [0, 2], [0, 1]]
    assert Predator(path=((0, 0), (0, 1), (1, 1), (1, 0))).lap.shape == (4, 2)


# --- EMMA I: foraging -------------------------------------------------------------------------


def test_emma_i_reaches_and_stays_in_the_shadow_under_the_light(wanderer):
    """Crossed connections bring it to the light; the shadow stops it there for good."""
    states = trajectories(emma.emma_config("I"))
    shaded = in_shadow(*cells(states))
    entered = shaded.any(1)
    first = np.argmax(shaded, 1)
    stays = entered & np.array([shaded[s, first[s] :].all() for s in range(SEEDS)])
    base = in_shadow(*cells(wanderer))
    base_stays = base[:, -1] & np.array([base[s, np.argmax(base[s]) :].all() for s in range(SEEDS)])
    assert stays.mean() >= 0.9
    assert fisher_exact([[stays.sum(), SEEDS - stays.sum()], [base_stays.sum(), SEEDS - base_stays.sum()]])[1] < ALPHA
    # once in the shadow it does not move at all (its motors stopped)
    rows, cols = cells(states)
    heading = np.asarray(states.heading)
    for s in np.flatnonzero(stays)[:16]:
        pose = np.stack([rows[s, first[s] :], cols[s, first[s] :], heading[s, first[s] :]])
        assert (pose == pose[:, :1]).all()


# --- EMMA II: following -----------------------------------------------------------------------


@pytest.fixture(scope="module")
def emma_ii():
    return emma.emma_config("II")


def test_emma_ii_keeps_to_the_walls(emma_ii, wanderer):
    near = near_wall(*cells(trajectories(emma_ii))).mean(1)
    base = near_wall(*cells(wanderer)).mean(1)
    assert np.median(near) > np.median(base) + 0.15
    assert mannwhitneyu(near, base, alternative="greater").pvalue < ALPHA


def test_emma_ii_rounds_a_corner_along_the_walls(emma_ii):
    """Started along the bottom wall heading west (the wall on its left), it follows the wall
    round the bottom-left corner and up the left wall."""

    def rounded(config):
        rows, cols = cells(trajectories(config, start=(11, 5, 0)))
        rows, cols = rows[:, :30], cols[:, :30]
        up = (cols == 0) & (rows <= 6)
        first = np.where(up.any(1), np.argmax(up, 1), 30)
        along = [near_wall(rows[s, : first[s]], cols[s, : first[s]]).all() for s in range(SEEDS)]
        return up.any(1) & np.array(along)

    ours, base = rounded(emma_ii), rounded(emma.emma_config("II", ri=False))
    assert ours.mean() >= 0.5
    assert fisher_exact([[ours.sum(), SEEDS - ours.sum()], [base.sum(), SEEDS - base.sum()]])[1] < ALPHA


def test_emma_ii_reverses_out_of_a_blind_alley(emma_ii):
    """Driven into the dead end of the one-cell alley (column 11, rows 9..11), both front
    whiskers fire between two walls: it turns round by R turns and leaves."""
    states = trajectories(emma_ii, start=(10, 11, 6))
    rows, heading = np.asarray(states.row), np.asarray(states.heading)
    np.testing.assert_array_equal(rows[:, 0], 11)  # into the dead end
    np.testing.assert_array_equal(heading[:, :3], [[6, 0, 2]] * SEEDS)  # R, R: turned round
    assert (rows[:, :5] <= 8).any(1).all()  # out of the alley within 5 steps, every seed
    base = (np.asarray(trajectories(emma.emma_config("II", ri=False), start=(10, 11, 6)).row)[:, :5] <= 8).any(1)
    # the collision RI's random quarter turns take longer to find the way out
    assert fisher_exact([[SEEDS, 0], [base.sum(), SEEDS - base.sum()]], alternative="greater")[1] < ALPHA


# --- EMMA II.5: switching ---------------------------------------------------------------------


def test_emma_ii5_alternates_wandering_and_feeding_with_hysteresis():
    reflex = emma.EmmaII5Reflex()
    config = emma.emma_config("II.5")
    states = trajectories(config, n_seeds=64, steps=400)
    own = states.reflexes[1]
    energy = np.concatenate([np.full((64, 1), reflex.energy, np.float32), np.asarray(own.energy)], 1)
    feeding = np.concatenate([np.zeros((64, 1), bool), np.asarray(own.feeding)], 1)
    before, mode_before, mode = energy[:, :-1], feeding[:, :-1], feeding[:, 1:]
    # the relays switch exactly at the thresholds, and only there
    np.testing.assert_array_equal(mode, np.where(mode_before, before < reflex.high, before <= reflex.low))
    to_feed, to_wander = mode & ~mode_before, ~mode & mode_before
    assert (before[to_feed] <= np.float32(reflex.low)).all() and (before[to_wander] >= np.float32(reflex.high)).all()
    # hysteresis: between the thresholds the mode depends on the history, not the energy
    between = (before > reflex.low + 0.05) & (before < reflex.high - 0.05)
    assert mode[between].any() and (~mode[between]).any()
    cycles = to_wander.sum(1)
    assert binomtest(int((cycles >= 2).sum()), 64, 0.5, alternative="greater").pvalue < ALPHA
    # it gains energy only by feeding in the shadow, where it stays still
    rows, cols = cells(states)
    gained = np.diff(energy, axis=1) > 0
    assert gained.any() and in_shadow(rows, cols)[gained].all() and mode[gained].all()
    still = (rows[:, 1:] == rows[:, :-1]) & (cols[:, 1:] == cols[:, :-1])
    assert still[gained[:, 1:]].all()


# --- EMMA III: defence ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def emma_iii():
    config = emma.emma_config("III")
    return config, ridax.run(config, seeds=SEEDS, steps=STEPS, record="full")


def test_emma_iii_flash_drives_the_predator_off(emma_iii):
    config, result = emma_iii
    without = ridax.run(emma.emma_config("III", ri=False), seeds=SEEDS, steps=STEPS, record="full")
    contacts, base = np.asarray(result.final.world.objects.contacts), np.asarray(without.final.world.objects.contacts)
    assert mannwhitneyu(base, contacts, alternative="greater").pvalue < ALPHA
    assert np.median(base) >= 3 * max(np.median(contacts), 1)
    # the flash is the highest RI: every touch is answered by a flash, and the cat leaves
    np.testing.assert_array_equal(np.asarray(result.final.world.objects.flashes), contacts)
    assert (np.asarray(without.final.world.objects.flashes) == 0).all()


def test_emma_runs_are_deterministic(emma_iii):
    config, result = emma_iii
    assert_trees_bitwise_equal(result, ridax.run(config, seeds=SEEDS, steps=STEPS, record="full"))


# --- bad input ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "path, match",
    [
        ((), r"predator\.path: expected a non-empty"),
        (((0, 0), (0, 2)), r"predator\.path\[1\]: \(0, 2\) is not next to \(0, 0\)"),
        (((0, 0), (0, 1.5)), r"predator\.path\[1\]: expected \(row, col\) integers"),
        (((0, 0), "ab"), r"predator\.path\[1\]"),
    ],
)
def test_malformed_predator_paths_are_refused(path, match):
    with pytest.raises(ValueError, match=match):
        Predator(path=path)


def test_bad_feature_data_is_refused_before_tracing():
    with pytest.raises(ValueError, match=r"predator\.path\[1\]: \(7, 8\) is outside arena 'emma' or inside a wall"):
        emma.emma_config("III", predator=Predator(path=((6, 8), (7, 8))))
    with pytest.raises(ValueError, match="predator: expected None or a ridax.worlds.grid.world.Predator"):
        emma.emma_config("II").replace(predator=((0, 0),))
    with pytest.raises(ValueError, match=r"predator\.away"):
        Predator(path=((0, 0),), away=0)
    with pytest.raises(ValueError, match=r"reflex emma-ii\.5\.high: 0\.2 must be above low"):
        emma.EmmaII5Reflex(low=0.3, high=0.2)
    no_shadow = arena_from("..L..", ".....")
    with pytest.raises(ValueError, match=r"needs senses\['shadow'\], a map with shadow cells 'H'"):
        emma.emma_config("I", arena=no_shadow)
    with pytest.raises(ValueError, match=r"needs senses\['predator'\]"):
        emma.emma_config("II").replace(reflexes=(emma.FlashReflex(),))
    with pytest.raises(ValueError, match="arena map: unknown character 'x'.*allowed: # . L S H"):
        arena_from("..x")
