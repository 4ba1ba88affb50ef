"""The walker (SOLENODON IV on Brax/MJX): walking, turning, whiskers, the RI strategies, the
trials' counts, determinism, the light-seeking release and bad input.

Every simulated test shares one compiled trial program (batch 8, 6 s): the drivers, the
strategies, the lights and the start poses are all traced parameters.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
import scipy.stats
from hypothesis import given, settings
from hypothesis import strategies as st
from mujoco import mjx

from ridax import core
from ridax.cli import app as cli
from ridax.runner import engine
from ridax.worlds.walker import drivers
from ridax.experiments import walker as experiment
from ridax.worlds.walker.course import Course, locate
from ridax.worlds.walker.env import LightParams, WalkerEnv, no_lights
from ridax.worlds.walker.reflexes import LightSeekingReflex, WhiskerReflex
from ridax.worlds.walker import scene as scene_lib
from ridax.worlds.walker.scene import load
from ridax.runner.walker_trial import TrialSpec, default_params, make_trial

BATCH = 8
SPEC = TrialSpec(max_time=6.0, record_every=5)
OPEN = (2.0, -1.0, 0.0)  # open floor below lane 1: no pylon within 0.8 m, the wall 2.5 m ahead


@pytest.fixture(scope="module")
def env():
    return WalkerEnv()


@pytest.fixture(scope="module")
def simulate(env):
    """simulate([(seed, params), ...]) -> numpy TrialResult fields, padded to one batch size."""
    compiled = engine.jit(jax.vmap(make_trial(env, SPEC)))

    def run(items):
        assert 1 <= len(items) <= BATCH
        padded = items + [items[-1]] * (BATCH - len(items))
        seeds = jnp.asarray([s for s, _ in padded], jnp.uint32)
        params = jax.tree.map(lambda *a: jnp.stack(a), *[p for _, p in padded])
        out = jax.device_get(compiled(seeds, params))
        return {k: np.asarray(v)[: len(items)] for k, v in vars(out).items()}

    return run


def params(env, driver, strategy=1, pose=OPEN, lights=None, light_threshold=None):
    p = default_params(env, driver, strategy, lights=lights)
    p = p.replace(pose=jnp.asarray(pose, jnp.float32))
    if light_threshold is not None:
        p = p.replace(light=p.light.replace(threshold=jnp.float32(light_threshold)))
    return p


def test_forward_commands_walk_forward_without_falling(env, simulate):
    out = simulate([(s, params(env, drivers.fixed(1.0, 1.0))) for s in range(4)])
    dx = out["path"][:, -1, 0] - OPEN[0]
    dy = out["path"][:, -1, 1] - OPEN[1]
    assert not out["fell"].any()
    assert (dx > 0.8).all(), dx  # ~0.25 m/s for 6 s
    assert (np.abs(dy) < 0.5 * dx).all()
    assert (out["sensor_contacts"] == 0).all() and (out["collisions"] == 0).all()


def test_opposite_commands_turn_in_place(env, simulate):
    out = simulate(
        [(s, params(env, drivers.fixed(-1.0, 1.0))) for s in range(2)] + [(0, params(env, drivers.fixed(1.0, -1.0)))]
    )
    turned = np.unwrap(out["yaw"], axis=1)[:, -1] - np.unwrap(out["yaw"], axis=1)[:, 0]
    moved = np.linalg.norm(out["path"][:, -1] - np.asarray(OPEN[:2]), axis=1)
    assert (turned[:2] > 3.0).all(), turned  # left train back, right forward: counter-clockwise
    assert turned[2] < -3.0, turned
    assert (moved < 0.15).all(), moved
    assert not out["fell"].any()


def test_a_whisker_fires_on_a_pylon_in_front(env, simulate):
    pylon = env.course.pylon_xy()[0]  # the first pylon of lane 1's left edge, (0, 0.115)
    pose = (pylon[0] - 0.25, pylon[1] - 0.04, 0.0)  # facing it, 4 cm to its right
    out = simulate([(s, params(env, drivers.fixed(0.6, 0.6), strategy=1, pose=pose)) for s in range(3)])
    assert (out["sensor_contacts"] >= 1).all(), out["sensor_contacts"]
    first_touch = np.argmax(out["events"] & 1 > 0, axis=1)
    for row, first in zip(out["events"], first_touch):
        hits = np.flatnonzero(row & 2)
        assert hits.size == 0 or hits[0] >= first  # the whisker touched before the body did


def test_whiskers_sense_a_pylon_without_pushing_it(env, simulate):
    pylon = env.course.pylon_xy()[0]
    pose = (pylon[0] - 0.105, pylon[1] - 0.05, 0.0)  # the pylon on the left whisker, clear of the torso
    out = simulate([(s, params(env, drivers.fixed(0.0, 0.0), strategy=1, pose=pose)) for s in range(6)])
    touched = (out["sensor_contacts"] >= 1) & (out["collisions"] == 0)  # the start jitter is +-2 cm
    assert touched.sum() >= 3, out["sensor_contacts"]
    assert out["displacement"][touched].max() < 1e-4  # microswitches, not bumpers


def test_collisions_are_real_contacts_that_displace_pylons(env, simulate):
    pylon = env.course.pylon_xy()[0]
    into = (pylon[0] - 0.25, pylon[1], 0.0)  # dead ahead: the pylon slips between the whiskers
    out = simulate([(s, params(env, drivers.fixed(0.8, 0.8), strategy=1, pose=into)) for s in range(3)])
    assert (out["collisions"] >= 1).all(), out["collisions"]
    assert (out["displacement"].max(axis=1) > 0.01).all()  # the pylon was pushed
    open_floor = simulate([(0, params(env, drivers.fixed(0.8, 0.8)))])
    assert open_floor["collisions"][0] == 0 and open_floor["displacement"].max() < 1e-6


def test_the_same_seed_gives_the_same_trial_in_any_batch(env, simulate):
    driver = drivers.PROFILES["erratic"]
    a = simulate(
        [(7, params(env, driver, 4, pose=env.course.start)), (8, params(env, driver, 4, pose=env.course.start))]
    )
    b = simulate(
        [(8, params(env, driver, 4, pose=env.course.start))] * 5 + [(7, params(env, driver, 4, pose=env.course.start))]
    )
    for key in a:
        np.testing.assert_array_equal(a[key][0], b[key][5], err_msg=key)
        np.testing.assert_array_equal(a[key][1], b[key][0], err_msg=key)
    assert not np.array_equal(a["path"][0], a["path"][1])  # and different seeds differ


def test_strategies_override_and_long_sustain_holds_longer(env, simulate):
    pylon = env.course.pylon_xy()[0]
    pose = (pylon[0] - 0.25, pylon[1] - 0.04, 0.0)
    driver = drivers.fixed(0.6, 0.6)
    out = simulate([(0, params(env, driver, s, pose=pose)) for s in (1, 2, 3, 4, 5)])
    overrides = out["overrides"]
    assert overrides[0] == 0  # strategy 1: no RI
    assert (overrides[1:] > 0).all(), overrides
    assert overrides[2] > overrides[1] and overrides[4] > overrides[3]  # 1.5 s holds longer than 0.5 s


# -- the RIs as pure functions ------------------------------------------------------------------
def _run_reflex(reflex, touches, below=(0.8, 0.6)):
    p, state = reflex.params(), reflex.init()
    active, actions = [], []
    for touch in touches:
        proposal, state = reflex.propose(p, state, {"whiskers": jnp.asarray(touch)}, jnp.asarray(below), jnp.zeros(0))
        active.append(bool(proposal.active))
        actions.append(np.asarray(proposal.action))
    return np.asarray(active), np.asarray(actions)


@settings(max_examples=25, deadline=None)
@given(sustain=st.floats(0.0, 2.0), dt=st.sampled_from([0.01, 0.02, 0.05]), touch_steps=st.integers(1, 4))
def test_the_override_lasts_its_sustain_time(sustain, dt, touch_steps):
    reflex = WhiskerReflex(wiring="cross", sustain=sustain, dt=dt)
    touches = [(True, False)] * touch_steps + [(False, False)] * (int(sustain / dt) + 10)
    active, actions = _run_reflex(reflex, touches)
    held = active[touch_steps:].sum()
    assert active[:touch_steps].all()
    assert held == round(sustain / dt) or abs(held - sustain / dt) <= 1  # rounding at the boundary
    assert not active[touch_steps + held :].any()
    # a left touch backs up the right train at full power; the left keeps the driver's command
    np.testing.assert_allclose(actions[0], [0.8, -1.0])


@settings(max_examples=20, deadline=None)
@given(steps=st.integers(0, 80), dt=st.sampled_from([0.01, 0.02, 0.05]), touch_steps=st.integers(1, 3))
def test_a_sustain_of_whole_steps_holds_exactly_that_many_steps(steps, dt, touch_steps):
    """No slack where the sustain is a whole number of control steps: one step short or long
    fails (the test above allows one step either side where sustain / dt is fractional)."""
    reflex = WhiskerReflex(wiring="shunted", sustain=steps * dt, dt=dt)
    touches = [(False, True)] * touch_steps + [(False, False)] * (steps + 5)
    active, _ = _run_reflex(reflex, touches)
    assert active[:touch_steps].all()
    assert active[touch_steps:].sum() == steps and active[touch_steps : touch_steps + steps].all()


def test_shunted_wiring_reverses_the_other_side_with_the_drivers_power():
    reflex = WhiskerReflex(wiring="shunted", sustain=0.0)
    _, left = _run_reflex(reflex, [(True, False)], below=(0.7, 0.5))
    _, right = _run_reflex(reflex, [(False, True)], below=(0.7, 0.5))
    _, both = _run_reflex(reflex, [(True, True)], below=(0.7, 0.5))
    np.testing.assert_allclose(left[0], [0.7, -0.7])  # "do the opposite on the other side"
    np.testing.assert_allclose(right[0], [-0.5, 0.5])
    np.testing.assert_allclose(both[0], [-0.5, -0.7])
    released, _ = _run_reflex(reflex, [(True, False)], below=(0.0, 0.0))
    assert released[0]  # releasing the controls: the shunt has no power to reverse


def test_no_strategy_never_acts_and_the_cascade_is_the_cores():
    none = WhiskerReflex.strategy(1)
    active, actions = _run_reflex(none, [(True, True)] * 3)
    assert not active.any()
    np.testing.assert_allclose(actions, [[0.8, 0.6]] * 3)
    light, whiskers = LightSeekingReflex(), WhiskerReflex.strategy(4)
    senses = {"whiskers": jnp.asarray([True, False]), "light": jnp.asarray([1.0, 0.0])}
    decision, _ = core.decide(
        (light, whiskers),
        (light.params(), whiskers.params()),
        (light.init(), whiskers.init()),
        senses,
        jnp.asarray([0.9, 0.9]),
        (jnp.zeros(0), jnp.zeros(0)),
    )
    assert int(decision.winner) == 2  # the whisker RI outranks the light RI
    np.testing.assert_allclose(decision.action, [0.0, -1.0])  # over the light's jog (0, 1): right backs up


# -- light (5.3.7-5.3.9) ------------------------------------------------------------------------
def test_released_without_a_driver_it_seeks_lights_and_avoids_obstacles(env, simulate):
    """Walking straight on toward lane 1's pylon row, with a light to its right: with the light
    RI it turns to the light; with the whisker RI it touches fewer pylons than without."""
    start = (2.0, -0.45, 0.7)  # heading up-left, into lane 1's right-hand pylon row
    lights = LightParams(
        xy=jnp.asarray([[3.0, -1.0]], jnp.float32),
        intensity=jnp.asarray([1.0], jnp.float32),
        falloff=jnp.float32(0.7),
        field=jnp.float32(math.radians(90.0)),
        blinder=jnp.float32(math.radians(8.0)),
    )
    walk = drivers.fixed(0.7, 0.7)
    seeds = range(8)
    seek = simulate([(s, params(env, walk, 4, start, lights)) for s in seeds])
    blind = simulate([(s, params(env, walk, 4, start, lights, light_threshold=1e9)) for s in seeds])
    bare = simulate([(s, params(env, walk, 1, start, lights, light_threshold=1e9)) for s in seeds])
    closest_seek, closest_blind = seek["light_distance"].min(axis=1), blind["light_distance"].min(axis=1)
    assert (seek["light_overrides"] > 0).all()
    assert (closest_seek < 0.3).mean() >= 0.75, closest_seek
    # paired over seeds: closer with the light RI (one-sided Wilcoxon)
    assert scipy.stats.wilcoxon(closest_blind - closest_seek, alternative="greater").pvalue < 0.05
    assert blind["collisions"].sum() < bare["collisions"].sum(), (blind["collisions"], bare["collisions"])
    assert (blind["overrides"] > 0).all()


def test_light_banks_see_sideways_and_the_blinders_hide_the_light_ahead(env):
    from ridax.worlds.walker.env import _light

    lights = no_lights().replace(xy=jnp.asarray([[1.0, 0.0]]), intensity=jnp.asarray([1.0]))
    ahead = np.asarray(_light(lights, jnp.zeros(2), jnp.float32(0.0)))
    left = np.asarray(_light(lights, jnp.zeros(2), jnp.float32(-0.5)))  # light 0.5 rad to the left
    right = np.asarray(_light(lights, jnp.zeros(2), jnp.float32(0.5)))
    assert (ahead == 0).all()
    assert left[0] > 0 and left[1] == 0
    assert right[1] > 0 and right[0] == 0


# -- the course ---------------------------------------------------------------------------------
def test_the_course_is_the_thesiss():
    course = Course()
    xy = course.pylon_xy()
    assert xy.shape == (47, 2)
    s, lateral, _ = locate(course, jnp.asarray(course.centre_line(50)))
    np.testing.assert_allclose(np.asarray(s), np.linspace(0, 9.2, 50), atol=1e-4)
    np.testing.assert_allclose(np.asarray(lateral), 0, atol=1e-5)
    s_pylons, lat_pylons, _ = locate(course, jnp.asarray(xy))
    widths = 2 * np.abs(np.asarray(lat_pylons))
    straight = (np.asarray(s_pylons) < course.lane_length - 0.05) | (
        np.asarray(s_pylons) > course.length - course.lane_length + 0.05
    )
    np.testing.assert_allclose(widths[straight], 0.23, atol=1e-3)
    assert widths.max() <= 0.35 + 1e-3 and widths.max() > 0.30
    scene = load(course)
    assert scene.model.npair == 7 + 3 * 48  # feet and torso on the floor; torso and legs' reach on each obstacle


def test_static_pylons_have_no_joints_and_their_collisions_still_count():
    """WalkerEnv(pylons="static"): the pylons are fixed (18 DOFs rather than 112, the same contact
    pairs), and MJX's contacts of the body with one count as a collision that displaces nothing."""
    free, static = load(Course()), load(Course(), pylons="static")
    assert (free.model.nv, static.model.nv) == (112, 18)
    assert static.model.npair == free.model.npair and static.pylon_qpos.shape == (0, 2)
    env = WalkerEnv(pylons="static")
    model, data = env.scene.model, mujoco.MjData(env.scene.model)
    pylon = env.course.pylon_xy()[0]
    data.qpos[0:2] = pylon[0] - 0.09, pylon[1]  # the torso's front overlaps the first pylon
    mujoco.mj_forward(model, data)
    contacts = jax.jit(mjx.collision)(mjx.put_model(model), mjx.put_data(model, data))
    info = jax.device_get(jax.jit(lambda d: env._read(d, 0.0, no_lights()))(contacts))
    np.testing.assert_array_equal(np.flatnonzero(info.touching), [0])
    assert not info.displacement.any()


# -- bad input ----------------------------------------------------------------------------------
def test_bad_input_is_a_clear_error(tmp_path, capsys):
    broken = tmp_path / "broken.xml"
    broken.write_text("<mujoco><worldbody><geom name='floor' type='plane'")
    body = Path(scene_lib.body_path()).read_text()
    misspelt, no_servos = tmp_path / "misspelt.xml", tmp_path / "no_servos.xml"
    misspelt.write_text(body.replace("<actuator>", "<actuatr>").replace("</actuator>", "</actuatr>"))
    no_servos.write_text(re.sub(r"<actuator>.*?</actuator>", "", body, flags=re.S))
    with pytest.raises(ValueError, match="does not load"):
        WalkerEnv(body=str(broken))
    with pytest.raises(ValueError, match="strategy"):
        WhiskerReflex.strategy(6)
    with pytest.raises(ValueError, match="cannot be negative"):
        WhiskerReflex(sustain=-0.5)
    with pytest.raises(ValueError, match="overlap"):
        Course(pylons=((0.0, 0.2), (0.01, 0.2)))
    with pytest.raises(ValueError, match="pylons: 'loose'"):
        WalkerEnv(pylons="loose")
    with pytest.raises(ValueError, match="drivers"):
        experiment.check_counts(0, 3)
    with pytest.raises(ValueError, match="seeds"):
        experiment.check_counts(2, 0)
    cases = {
        ("--strategy", "0"): "--strategy",
        ("--strategy", "1..6"): "--strategy",
        ("--drivers", "0"): "--drivers",
        ("--drivers", "5"): "profiles",
        ("--seeds", "0"): "--seeds",
        ("--mjcf", str(broken)): "does not load",
        ("--mjcf", str(misspelt)): "unrecognized element Element 'actuatr'",
        ("--mjcf", str(no_servos)): "its actuators are []; the gait drives these 12 servos",
        ("--strategy", "5..1"): "runs downward; write 1..5, or 5,1",  # it ran 5 and 1 only
        ("--max-time", "0.01"): "--max-time: 0.01 s is shorter than the shortest trial, 0.1 s",  # a table of zeros
        ("--max-time", "1e6"): "at most 100000 s",
        ("--out", "/proc/walker"): "--out: cannot make the folder /proc/walker",  # refused after the trials
    }
    out = tmp_path / "never"
    for flags, message in cases.items():
        argv = ["walker", "trial", "--out", str(out), *flags, "--no-progress"]  # a later --out wins
        assert cli.main(argv) == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1, err
    assert not out.exists()  # nothing written


def test_the_trial_command_writes_its_table_and_picture(tmp_path, capsys):
    out = tmp_path / "walker"
    argv = ["walker", "trial", "--strategy", "1,4", "--drivers", "1", "--seeds", "2", "--max-time", "3"]
    assert cli.main([*argv, "--out", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "cross-connected, short" in printed and "thesis" in printed
    report = json.loads((out / "walker_trials.json").read_text())
    for s in ("1", "4"):
        for metric in ("sensor_contacts", "collisions", "time_s"):
            assert set(report["strategies"][s][metric]) >= {"mean", "ci95"}
    assert report["strategies"]["4"]["collisions"]["thesis"] == [2, 2, 3, 2]
    assert any(c["claim"].startswith("strategy 4 has fewer collisions than none") for c in report["ordering"])
    assert (out / "course.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in out.iterdir()) == ["course.png", "walker_trials.json"]
