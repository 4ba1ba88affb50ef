"""The walker's open readings as options (thesis 5.3): the whiskers' reach and the feet's
collisions (the scene), what the driver does during an override and where the erratic turns
act (the trial), and the start (the course), each validated, each default today's, each
non-default choice doing what it says.

Cheap by design: the driver and trial options run :func:`make_trial` on a kinematic stand-in
for the walker (no MJX: its "position" is the command the legs execute, so a trial's path is
its commands), the whisker reach is checked on MuJoCo's kinematics, and the feet's collision
on one MJX collision pass (as ``test_walker.py``'s static-pylon test does).
"""

from __future__ import annotations

import json
import math
import re
from types import SimpleNamespace

import jax
import jax.numpy as jnp
import mujoco
import numpy as np
import pytest
from flax import struct
from mujoco import mjx

from ridax.cli import app as cli
from ridax.worlds.walker import drivers
from ridax.cli import walker as command
from ridax.experiments import walker as experiment
from ridax.worlds.walker import scene as scene_lib
from ridax.worlds.walker.course import Course, locate
from ridax.worlds.walker.env import WalkerEnv, WalkerInfo, no_lights, whisker_touch
from ridax.worlds.walker.reflexes import Readings, WhiskerReflex
from ridax.runner.walker_trial import TrialSpec, default_params, make_trial

DT = 0.02
TOUCH = (10, 13)  # control steps the left whisker touches in the stand-in
SUSTAIN = 0.1  # s: the short sustain of these trials (5 steps)
BACKUP = 0.5  # the cross-connection's reverse speed, off the clip


# -- a kinematic stand-in for the walker --------------------------------------------------------
@struct.dataclass
class _State:
    t: jnp.ndarray
    info: dict


class _Standin:
    """What :func:`make_trial` reads of a :class:`WalkerEnv`. It never moves: its ``xy`` is the
    command it was last given (so ``TrialResult.path`` is the executed commands) and its left
    whisker touches during the steps :data:`TOUCH`."""

    control_dt = DT
    max_range = 0.5
    course = Course()
    scene = SimpleNamespace(obstacle_geoms=np.zeros(1, np.int32))
    _lights = no_lights()

    def _info(self, t, xy):
        return WalkerInfo(
            phase=jnp.float32(0.0),
            whiskers=jnp.stack([(t >= TOUCH[0]) & (t < TOUCH[1]), jnp.bool_(False)]),
            touching=jnp.zeros(1, bool),
            light=jnp.zeros(2, jnp.float32),
            ranges=jnp.full(3, 0.5, jnp.float32),
            s=jnp.float32(1.0),
            lateral=jnp.float32(0.0),
            heading_error=jnp.float32(0.0),
            xy=jnp.asarray(xy, jnp.float32),
            yaw=jnp.float32(0.0),
            upright=jnp.float32(1.0),
            displacement=jnp.zeros(1, jnp.float32),
            lights=self._lights,
        )

    def reset(self, key, pose=None):
        return _State(t=jnp.int32(0), info={"walker": self._info(jnp.int32(0), jnp.zeros(2))})

    def with_lights(self, state, lights):
        return state

    def step(self, state, action):
        return _State(t=state.t + 1, info={"walker": self._info(state.t + 1, action)})

    def senses(self, state):
        info = state.info["walker"]
        keys = ("whiskers", "light", "ranges", "s", "lateral", "heading_error")
        return {k: getattr(info, k) for k in keys} | {"bumped": info.touching.any()}


@pytest.fixture(scope="module")
def commands():
    """commands(spec fields, [(seed, driver, strategy), ...]) -> float32 [n, steps, 2], the
    commands the stand-in's legs executed; one compiled program per spec."""
    standin, programs = _Standin(), {}
    readings = Readings(short=SUSTAIN, long=3 * SUSTAIN, backup=BACKUP)

    def run(items, **fields):
        key = tuple(sorted(fields.items()))
        if key not in programs:
            spec = TrialSpec(max_time=1.0, record_every=1, **fields)
            programs[key] = jax.jit(jax.vmap(make_trial(standin, spec)))
        params = [default_params(standin, d, s, readings=readings) for _, d, s in items]
        batch = jax.tree.map(lambda *a: jnp.stack(a), *params)
        out = programs[key](jnp.asarray([seed for seed, _, _ in items], jnp.uint32), batch)
        return np.asarray(out.path), np.asarray(out.overrides)

    return run


def _override_steps(strategy: int, steps: int = 50) -> np.ndarray:
    """bool [steps]: when the whisker RI holds control in the stand-in (the RI run alone)."""
    reflex = WhiskerReflex.strategy(strategy, Readings(short=SUSTAIN, long=3 * SUSTAIN, backup=BACKUP), dt=DT)
    p, state, active = reflex.params(), reflex.init(), []
    for t in range(steps):
        touch = jnp.asarray([TOUCH[0] <= t < TOUCH[1], False])
        proposal, state = reflex.propose(p, state, {"whiskers": touch}, jnp.zeros(2), jnp.zeros(0))
        active.append(bool(proposal.active))
    return np.asarray(active)


WOBBLY = drivers.profile(speed=0.4, noise=0.3, noise_time=0.2)  # a new command every step


def test_the_driver_during_an_override_steers_holds_or_lets_go(commands):
    """Under strategy 4 a left touch backs the right train up at BACKUP and leaves the left one the
    driver's command: "steer" keeps steering it, "hold" holds what it gave the step before, and
    "release" lets go (0). Outside the override the three are the same driver, step for step;
    under the shunted RI (strategy 2) a released driver stops the walker ("stop the vehicle by
    releasing the controls", 5.3.5.3)."""
    items = [(3, WOBBLY, 4), (3, WOBBLY, 2)]
    steer, n = commands(items)
    hold, _ = commands(items, driver_during_override="hold")
    release, _ = commands(items, driver_during_override="release")
    over = _override_steps(4)
    assert over.sum() == 8 and (n == over.sum()).all()  # the touch's 3 steps and the sustain's 5
    first = np.flatnonzero(over)[0]
    for other in (hold, release):
        np.testing.assert_array_equal(other[:, ~over], steer[:, ~over])
    np.testing.assert_array_equal(steer[0, over, 1], -BACKUP)  # the RI's own power, in every choice
    np.testing.assert_array_equal(hold[0, over, 1], -BACKUP)
    np.testing.assert_array_equal(release[0, over, 1], -BACKUP)
    assert np.ptp(steer[0, over, 0]) > 0.05  # steering on: the wobble reaches the left train
    np.testing.assert_array_equal(hold[0, over, 0], steer[0, first - 1, 0])  # the command before
    np.testing.assert_array_equal(release[0, over, 0], 0.0)  # let go: no steer, no speed
    np.testing.assert_array_equal(release[1, over], 0.0)  # shunted: minus nothing is nothing
    np.testing.assert_allclose(steer[1, over, 1], -steer[1, over, 0])  # shunted: the driver's command reversed


def test_erratic_turns_in_the_vehicle_go_on_during_an_override(commands):
    """A driver whose lapse (steer 0.2, one side) lasts the whole trial: with the lapses in the
    driver, the train the cross-connected RI backs up runs at exactly BACKUP; with them in the
    vehicle, the lapse is added to both trains through the override too. Outside the override
    the two are the same commands."""
    lapsing = drivers.profile(speed=0.4, lapse_rate=1e3, lapse_steer=0.2, lapse_time=100.0)
    items = [(5, lapsing, 4), (6, lapsing, 4)]
    driver, _ = commands(items, erratic="driver")
    vehicle, n = commands(items, erratic="vehicle")
    over = _override_steps(4)
    assert (n == over.sum()).all()
    np.testing.assert_allclose(vehicle[:, ~over], driver[:, ~over], atol=1e-6)
    side = np.sign(driver[:, -1, 1] - driver[:, -1, 0])  # +1: the lapse turns left
    assert (np.abs(side) == 1).all()
    np.testing.assert_array_equal(driver[:, over, 1], -BACKUP)  # the RI alone on its train
    lapse = np.broadcast_to(0.2 * side[:, None], (len(items), over.sum()))
    np.testing.assert_allclose(vehicle[:, over, 1], -BACKUP + lapse, atol=1e-6)
    np.testing.assert_allclose(vehicle[:, over, 0], 0.4 - lapse, atol=1e-6)


def test_the_driver_options_as_pure_functions():
    command_, held = jnp.asarray([0.3, 0.7]), jnp.asarray([0.5, 0.5])
    for overriding, expected in ((True, {"steer": command_, "hold": held, "release": (0, 0)}), (False, {})):
        for mode in drivers.DURING_OVERRIDE:
            got = drivers.during_override(mode, command_, held, jnp.bool_(overriding))
            np.testing.assert_allclose(got, expected.get(mode, command_))
    np.testing.assert_allclose(drivers.disturb(jnp.asarray([0.9, -0.5]), jnp.float32(0.3)), [0.6, -0.2])
    np.testing.assert_allclose(drivers.disturb(jnp.asarray([-0.9, 0.9]), jnp.float32(0.3)), [-1.0, 1.0])
    # "vehicle" leaves the lapse out of the driver's command but runs the same lapse process
    lapsing = drivers.profile(speed=0.5, lapse_rate=1e3, lapse_steer=0.25, lapse_time=1.0)
    senses = {"lateral": jnp.float32(0.0), "heading_error": jnp.float32(0.0), "bumped": jnp.bool_(False)}
    u = jnp.asarray([0.5, 0.0, 0.9])
    a, state_a = drivers.drive(lapsing, drivers.init(), senses, u, DT)
    b, state_b = drivers.drive(lapsing, drivers.init(), senses, u, DT, erratic="vehicle")
    np.testing.assert_allclose(a, [0.25, 0.75])
    np.testing.assert_allclose(b, [0.5, 0.5])
    for field in ("lapse_left", "lapse_side", "wobble"):
        assert getattr(state_a, field) == getattr(state_b, field)
    assert float(drivers.lapse(lapsing, state_b)) == 0.25
    np.testing.assert_allclose(drivers.disturb(b, drivers.lapse(lapsing, state_b)), a)


# -- the body: the whiskers' reach and the feet ---------------------------------------------------
def test_the_whiskers_reach_is_measured_and_set():
    """The packaged body's whisker tips stand 3 mm beyond its sides (the legs' reach, 8 cm out);
    whisker_reach moves each tip along its own line to stand that far out, its base kept."""
    course = Course()
    today = scene_lib.load(course)
    assert today.whisker_reach == 0.003
    assert scene_lib._sides(today.model) == pytest.approx((0.08, -0.08))
    assert scene_lib.scene_xml(course) == scene_lib.scene_xml(course, whisker_reach=None, feet_collide=False)
    same = scene_lib.load(course, whisker_reach=0.003)
    np.testing.assert_allclose(same.model.geom_pos, today.model.geom_pos, atol=1e-6)
    np.testing.assert_allclose(same.model.geom_size, today.model.geom_size, atol=1e-6)
    for reach in (0.02, -0.01):
        moved = scene_lib.load(course, whisker_reach=reach)
        assert moved.whisker_reach == pytest.approx(reach, abs=1e-6)
        assert scene_lib._reaches(moved.model) == pytest.approx((reach, reach), abs=1e-6)
        fromto = re.search(r'name="whisker_left"[^>]*fromto="([^"]+)"', moved.xml).group(1).split()
        base, tip = np.asarray(fromto[:3], float), np.asarray(fromto[3:], float)
        np.testing.assert_allclose(base, [0.09, 0.015, 0.0])  # the base stays
        dx, dy = tip[:2] - base[:2]
        assert dx * 0.065 - dy * 0.03 == pytest.approx(0.0, abs=1e-6)  # on its line


def _touches(scene, course, offsets) -> np.ndarray:
    """bool [len(offsets)]: the left whisker touches the first pylon with the walker standing
    ``offset`` m to the right of the spot where the pylon would just meet today's tip."""
    model, data = scene.model, mujoco.MjData(scene.model)
    pylons = jnp.asarray(course.pylon_xy(), jnp.float32)
    touch = jax.jit(
        lambda xpos, xmat: whisker_touch(scene, course, SimpleNamespace(geom_xpos=xpos, geom_xmat=xmat), pylons)
    )
    pylon, out = course.pylon_xy()[0], []
    for offset in offsets:
        data.qpos[0:2] = pylon[0] - 0.12, pylon[1] - (0.08 + 0.003 + course.pylon_radius) - offset
        mujoco.mj_kinematics(model, data)
        out.append(bool(touch(data.geom_xpos, data.geom_xmat.reshape(-1, 3, 3))[0]))
    return np.asarray(out)


def test_longer_whiskers_touch_a_pylon_from_farther_off():
    course = Course()
    offsets = np.linspace(-0.005, 0.03, 36)  # walker to pylon gap, beyond today's touching distance
    today = _touches(scene_lib.load(course), course, offsets)
    longer = _touches(scene_lib.load(course, whisker_reach=0.02), course, offsets)
    shorter = _touches(scene_lib.load(course, whisker_reach=-0.005), course, offsets)
    assert today[offsets < -0.001].all() and not today[offsets > 0.001].any()
    assert (longer >= today).all() and longer.sum() >= today.sum() + 8  # touches from 8 mm farther out, and more
    assert (shorter <= today).all() and shorter.sum() < today.sum()


def test_feet_collide_only_when_asked_and_count_as_collisions():
    """With feet_collide a middle foot pressed on a pylon, clear of the legs' reach, counts as a
    collision of that pylon (MJX's contacts, read as a trial reads them); by default it passes
    through."""
    counted = {}
    for feet in (False, True):
        env = WalkerEnv(pylons="static", feet_collide=feet)
        assert env.scene.feet_collide is feet
        assert env.scene.model.npair == 7 + (9 if feet else 3) * 48
        feet_ids = [mujoco.mj_name2id(env.scene.model, mujoco.mjtObj.mjOBJ_GEOM, f) for f in scene_lib.FEET]
        assert (set(feet_ids) & set(env.scene.body_geoms.tolist())) == (set(feet_ids) if feet else set())
        model, data = env.scene.model, mujoco.MjData(env.scene.model)
        pylon = env.course.pylon_xy()[0]
        data.qpos[0:2] = (
            pylon[0],
            pylon[1] - 0.105,
        )  # foot_lm (9.4 cm out) overlaps the pylon; legs_left (8 cm) does not
        mujoco.mj_forward(model, data)
        contacts = jax.jit(mjx.collision)(mjx.put_model(model), mjx.put_data(model, data))
        info = jax.device_get(jax.jit(lambda d: env._read(d, 0.0, no_lights()))(contacts))
        counted[feet] = np.flatnonzero(info.touching).tolist()
        assert not info.whiskers.any()
    assert counted == {False: [], True: [0]}


# -- the start ------------------------------------------------------------------------------------
def test_the_start_stands_back_from_the_first_pylons():
    today, back = Course(), Course(start_back=0.3)
    assert today.start == (0.0, 0.0, 0.0) and math.copysign(1.0, today.start[0]) == 1.0
    assert back.start == (-0.3, 0.0, 0.0)
    np.testing.assert_array_equal(back.pylon_xy(), today.pylon_xy())  # the course itself stays
    s, lateral, _ = locate(back, jnp.asarray(back.start[:2]))
    assert float(s) == pytest.approx(-0.3) and float(lateral) == 0.0
    first = today.pylon_xy()[[0, np.argmin(today.pylon_xy()[:, 0] ** 2 + (today.pylon_xy()[:, 1] + 0.115) ** 2)]]
    np.testing.assert_allclose(
        first, [[0.0, 0.115], [0.0, -0.115]], atol=1e-9
    )  # the first pair, level with today's start
    # the body (16 cm wide) 2 cm clear of each pylon's surface, today
    assert first[0, 1] - today.pylon_radius - scene_lib._sides(scene_lib.load(today).model)[0] == pytest.approx(0.02)
    env = WalkerEnv(course=back, start_noise=0.05)
    pose = default_params(env, drivers.PROFILES["steady"], 4).pose
    np.testing.assert_array_equal(np.asarray(pose), np.asarray([-0.3, 0.0, 0.0], np.float32))
    assert env.start_noise == 0.05


# -- validation, the command line, the readings recorded ------------------------------------------
def test_bad_readings_are_value_errors_naming_the_field():
    cases = [
        (lambda: TrialSpec(driver_during_override="brake"), "driver_during_override"),
        (lambda: TrialSpec(erratic="road"), "erratic"),
        (lambda: Course(start_back=-0.1), "Course.start_back"),
        (lambda: Course(start_back="0.1"), "Course.start_back"),
        (lambda: Course(start_back=float("inf")), "Course.start_back"),
        (lambda: scene_lib.check_options(whisker_reach=0.5), "whisker_reach"),
        (lambda: scene_lib.check_options(whisker_reach=float("nan")), "whisker_reach"),
        (lambda: scene_lib.check_options(feet_collide="yes"), "feet_collide"),
        (lambda: WalkerEnv(whisker_reach=-0.06), "whisker_reach"),
        (lambda: drivers.during_override("brake", jnp.zeros(2), jnp.zeros(2), True), "driver_during_override"),
        (lambda: drivers.drive(drivers.fixed(1, 1), drivers.init(), {}, jnp.zeros(3), DT, "road"), "erratic"),
    ]
    for make, field in cases:
        with pytest.raises(ValueError, match=f"^{re.escape(field)}: "):
            make()
    assert command.DURING_OVERRIDE == drivers.DURING_OVERRIDE and command.ERRATIC == drivers.ERRATIC


def test_bad_readings_on_the_command_line_are_one_line_naming_the_flag(capsys):
    cases = {
        ("--whisker-reach", "0.5"): "--whisker-reach: 0.5 is above",
        ("--whisker-reach", "far"): "--whisker-reach: 'far'; expected a number",
        ("--start-back", "-0.2"): "--start-back: -0.2; expected 0 to 2 m",
        ("--start-noise", "-1"): "--start-noise: -1.0; expected a non-negative number",
        ("--erratic", "road"): "argument --erratic: invalid choice: 'road'",
        ("--driver-during-override", "brake"): "argument --driver-during-override: invalid choice: 'brake'",
    }
    for flags, message in cases.items():
        try:
            status = cli.main(["walker", "trial", *flags, "--no-progress"])
        except SystemExit as exit_info:  # argparse's own (a choice), one line too
            status = exit_info.code
        assert status == 2
        err = capsys.readouterr().err
        assert message in err and err.count("\n") == 1, err


def _fake_results(strategies, n_drivers, n_seeds, spec, env, **kwargs):
    shape = (len(strategies), n_drivers, n_seeds)
    zeros = np.zeros(shape)
    return {
        "sensor_contacts": zeros + 1,
        "collisions": zeros + np.arange(n_seeds),
        "time_s": zeros + 50.0,
        "finished": zeros == 0,
        "fell": zeros != 0,
        "strategies": np.asarray(strategies),
        "drivers": np.asarray(list(drivers.PROFILES)[:n_drivers]),
        "seeds": np.arange(n_drivers * n_seeds).reshape(n_drivers, n_seeds),
        "dt": np.float32(env.control_dt),
        "sustain_s": np.asarray([kwargs["readings"].sustain(s) for s in strategies], np.float32),
        "path": np.zeros(shape + (2, 2)),
        "events": np.zeros(shape + (2,), np.int32),
        "ran": (spec, env),
    }


def test_the_trial_json_records_its_readings(tmp_path, monkeypatch, capsys):
    """The readings block of walker_trials.json says what a trial ran under (the trials
    themselves replaced by a stub: what reaches them is checked, not run)."""
    ran = []

    def fake(*args, **kwargs):
        out = _fake_results(*args, **kwargs)
        ran.append(out.pop("ran"))
        return out

    monkeypatch.setattr(experiment, "run_trials", fake)
    monkeypatch.setattr(experiment, "plot_course", lambda *a, **k: a[5].write_bytes(b"png"))
    base = ["walker", "trial", "--strategy", "1,4", "--drivers", "1", "--seeds", "2", "--no-progress"]
    assert cli.main([*base, "--out", str(tmp_path / "today")]) == 0
    today = json.loads((tmp_path / "today" / "walker_trials.json").read_text())["readings"]
    assert today == {
        "short_sustain_s": 0.15,
        "long_sustain_s": 1.5,
        "backup": 1.0,
        "whisker_reach_m": 0.003,
        "feet_collide": False,
        "driver_during_override": "steer",
        "erratic": "vehicle",
        "start_back_m": 0.0,
        "start_noise": 0.02,
    }
    spec, env = ran[0]
    assert spec == TrialSpec(max_time=90.0) and env.course == Course() and env.scene.xml == scene_lib.load(Course()).xml
    options = [
        "--whisker-reach", "0.02", "--feet-collide", "--driver-during-override", "release",
        "--erratic", "vehicle", "--start-back", "0.25", "--start-noise", "0.01", "--short-sustain", "0.15",
    ]  # fmt: skip
    assert cli.main([*base, *options, "--out", str(tmp_path / "other")]) == 0
    other = json.loads((tmp_path / "other" / "walker_trials.json").read_text())["readings"]
    assert other == today | {
        "short_sustain_s": 0.15,
        "whisker_reach_m": 0.02,
        "feet_collide": True,
        "driver_during_override": "release",
        "erratic": "vehicle",
        "start_back_m": 0.25,
        "start_noise": 0.01,
    }
    spec, env = ran[1]
    assert (spec.driver_during_override, spec.erratic) == ("release", "vehicle")
    assert env.course.start == (-0.25, 0.0, 0.0) and env.start_noise == 0.01
    assert env.scene.feet_collide and env.scene.whisker_reach == pytest.approx(0.02)
    capsys.readouterr()


# -- the walker objective (scripts/choose_walker_readings.py) -----------------------------------
def _results_at_thesis(override: dict) -> dict:
    """Results of 5 strategies x 4 drivers x 2 seeds at the thesis's own per-driver values (so
    every mean is the thesis's), strategy 1's whisker contacts 100 (the thesis gives none), with
    ``override`` {(strategy, metric): per-driver values}."""
    out = {"strategies": np.arange(1, 6)}
    for m in experiment.METRICS:
        values = [experiment.THESIS[s][m] or (100,) * 4 for s in range(1, 6)]
        values = [override.get((s, m), v) for s, v in zip(range(1, 6), values)]
        out[m] = np.repeat(np.asarray(values, float)[:, :, None], 2, axis=2)
    return out


def test_the_walker_objective_is_the_documented_formula():
    """At the thesis's means every distance is 0 and every ordering claim holds; strategy 4's
    collisions at 20 (thesis 2.25) add one |log(21 / 3.25)| of the 14 distances (strategy 1's
    whisker contacts sit out) and fail the 6 of the 16 claims that say it collides least."""
    at_thesis = _results_at_thesis({})
    assert experiment.objective_terms(at_thesis) == {"distance": 0.0, "claims": 0.0}
    worse = _results_at_thesis({(4, "collisions"): (19, 20, 21, 20)})
    claims = experiment.ordering(worse)
    assert len(claims) == 16 and sum(not c["holds"] for c in claims) == 6
    terms = experiment.objective_terms(worse)
    assert terms == pytest.approx({"distance": abs(math.log(21 / 3.25)) / 14, "claims": 6 / 16})
    assert experiment.objective(worse) == pytest.approx(sum(terms.values()))
    assert experiment.objective(worse, claims=claims[:2]) == pytest.approx(terms["distance"] + 0.5)
    # strategies 1 and 4 alone: their 5 distances, and the 3 claims they can test (2 fail)
    two = {k: (v[[0, 3]] if k != "strategies" else np.asarray([1, 4])) for k, v in worse.items()}
    assert experiment.objective_terms(two) == pytest.approx({"distance": abs(math.log(21 / 3.25)) / 5, "claims": 2 / 3})
