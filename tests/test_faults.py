"""Fault schedules (graceful degradation, thesis 1.7 claim 3, fig. 3-15): each kind does what it
says from its step on, over seeds; nothing changes before it; bad schedules are refused before
anything is compiled; a grid over the step is one vmapped program."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.stats

import ridax
from ridax.runner import engine
from ridax.runner import faults as fault_lib
from ridax.experiments import tasks
from ridax.runner.faults import Fault, parse_fault
from ridax.runner import params as sweep_grid
from ridax.worlds.grid.arena import FORWARD

STEPS, AT, SEEDS = 160, 100, 256  # the task-1 DA is trained by step 100 (about 0.7 collisions per 10 steps)
BINS_BEFORE, BINS_AFTER = slice(5, AT // 10), slice(AT // 10, STEPS // 10)


def window_rate(result, bins) -> np.ndarray:
    """float [S]: each seed's collisions per 10 steps over `bins`."""
    return np.asarray(result.collisions_per_bin)[:, bins].mean(1)


def params_with(config, **values):
    """config.params() with faults.<name>.<field> set, e.g. params_with(c, **{"faults.x.scale": 1.0})."""
    params = config.params()
    for name, value in values.items():
        params = sweep_grid.set_param(config, params, name, value)
    return params


def assert_same(a, b, fields=("collisions_per_bin", "control_per_bin", "overrides_per_bin")):
    for field in fields:
        assert np.array_equal(np.asarray(getattr(a, field)), np.asarray(getattr(b, field))), field


@pytest.fixture(scope="module")
def base():
    return tasks.task1()


@pytest.fixture(scope="module")
def healthy(base):
    return ridax.run(base, seeds=SEEDS, steps=STEPS, record="bins")


@pytest.fixture(scope="module")
def no_ri(base):
    config = base.replace(faults=(Fault("remove", "collision", at=AT),))
    return config, ridax.run(config, seeds=SEEDS, steps=STEPS, record="bins")


@pytest.fixture(scope="module")
def damaged(base):
    """One program for both damage kinds; each is switched off by scale 0."""
    return base.replace(faults=(Fault("damage", "DA", at=AT), Fault("damage", "collision", at=AT)))


# ---------------------------------------------------------------------------- text and validation
def test_parse_fault_reads_the_cli_form_and_round_trips():
    assert parse_fault("remove:collision@200") == Fault("remove", "collision", at=200)
    fault = parse_fault(" noisy:sonar@1_000, scale=0.25 ,name=fuzz")
    assert (fault.kind, fault.target, fault.at, fault.scale, fault.name) == ("noisy", "sonar", 1000, 0.25, "fuzz")
    assert parse_fault(fault.text) == fault
    assert parse_fault("zeroed:whiskers") == Fault("zeroed", "whiskers", at=0)
    assert Fault("damage", "DA").scale == 0.5 and Fault("stuck", "sonar").scale == 0.0


@pytest.mark.parametrize(
    "text, match",
    [
        ("remove", "expected KIND:TARGET"),
        ("melt:sonar@3", "kind 'melt' is not one of remove, damage"),
        ("remove:@3", "no target"),
        ("remove:DA@soon", "the step 'soon' is not an integer"),
        ("remove:DA@-1", "at: -1 is below the allowed minimum 0"),
        ("noisy:sonar@3,scale=2", "scale: 2.0 is above the allowed range"),
        ("noisy:sonar@3,scale=lots", "scale 'lots' is not a number"),
        ("remove:DA@3,scale=0.5", "kind 'remove' takes no scale"),
        ("noisy:sonar@3,colour=red", "'colour=red' is not scale=S or name=N"),
        ("noisy:sonar@3,name=a.b", "fault name: 'a.b'"),
    ],
)
def test_parse_fault_errors_quote_the_text_and_name_the_part(text, match):
    with pytest.raises(ValueError, match=match) as error:
        parse_fault(text)
    assert f"fault {text!r}" in str(error.value)


@pytest.mark.parametrize(
    "build, faults, match",
    [
        ("task1", (Fault("remove", "bump"),), r"faults\[0\].target: 'bump' is not a component .*\(DA, collision\)"),
        (
            "task1-no-ri",
            (Fault("remove", "collision"),),
            r"faults\[0\].target: 'collision' is not a component .*\(DA\)",
        ),
        (
            "task1",
            (Fault("zeroed", "predator"),),
            r"faults\[0\].target: 'predator' is not a sensor .*sonar, sonar_near",
        ),
        ("task1", (Fault("remove", "sonar"),), r"faults\[0\].target: 'sonar' is a sensor; its faults are stuck"),
        ("task1", (Fault("stuck", "DA"),), r"faults\[0\].target: 'DA' is a component; its faults are remove"),
        ("task1", (Fault("zeroed", "sonar"), Fault("zeroed", "sonar", at=5)), r"faults\[1\].name: two faults"),
        ("task1", ("remove:DA@3",), r"faults\[0\]: expected a ridax.faults.Fault"),
        ("task1", [Fault("remove", "DA")], "faults: expected a tuple"),
    ],
)
def test_faults_on_what_the_vehicle_lacks_are_refused_naming_the_field(build, faults, match):
    with pytest.raises(ValueError, match=match):
        tasks.get(build).replace(faults=faults)


def test_a_fault_at_or_after_the_runs_end_raises_before_compiling(base, no_compiling, tmp_path):
    config = base.replace(faults=(Fault("remove", "collision", at=50),))
    with pytest.raises(ValueError, match=r"faults\[0\].at: step 50 is not before the run's end \(50 steps\)"):
        ridax.run(config, seeds=4, steps=50)
    late = params_with(config, **{"faults.remove-collision.at": 80})  # a traced value, checked in Python
    with pytest.raises(ValueError, match=r"faults\[0\].at: step 80 is not before the run's end \(60 steps\)"):
        ridax.run(config, seeds=4, steps=60, params=late)
    with pytest.raises(ValueError, match=r"fault remove-collision.at: -3 is below"):
        ridax.run(config, seeds=4, steps=60, params=params_with(config, **{"faults.remove-collision.at": -3}))
    with pytest.raises(ValueError, match=r"faults\[0\].at: step 50 is not before"):
        ridax.sweep(config, seeds=4, steps=50, out=tmp_path / "sweep", progress=False)
    assert not (tmp_path / "sweep").exists()
    points = sweep_grid.grid_points(sweep_grid._normalise_grid(config, {"faults.remove-collision.at": [10, 70]}))
    grid_params = sweep_grid._grid_params(config, points)
    with pytest.raises(ValueError, match=r"faults\[0\].at: step 70 is not before the run's end \(60 steps\)"):
        fault_lib.check_schedule(config, 60, grid_params)
    with pytest.raises(ValueError, match=r"grid faults.remove-collision.at=-1: fault remove-collision.at"):
        sweep_grid._normalise_grid(config, {"faults.remove-collision.at": [-1]})


def test_no_faults_leave_the_params_and_state_as_they_were(base):
    assert base.faults == () and base.params().faults == ()
    assert jax.tree.structure(base.params()) == jax.tree.structure(
        engine.Params(
            learner=base.learner.params(),
            reflexes=tuple(r.params() for r in base.ranked_reflexes),
            collision_reinforcement=jnp.float32(base.collision_reinforcement),
            shaping=(),
        )
    )
    assert not any(name.startswith("faults.") for name in ridax.sweep.param_names(base))


def test_noise_flips_binary_units_and_jitters_continuous_readings():
    u, on = jnp.arange(1000, dtype=jnp.float32) / 1000, jnp.bool_(True)
    whiskers = Fault("noisy", "whiskers", scale=0.25)
    flipped = fault_lib._sensor_fault(whiskers, whiskers.params(), jnp.zeros(1000, bool), None, on, u)
    assert flipped.dtype == jnp.bool_ and float(flipped.mean()) == 0.25
    light = Fault("noisy", "light_intensity", scale=0.25)
    jittered = np.asarray(fault_lib._sensor_fault(light, light.params(), jnp.full(1000, 0.9), None, on, u))
    assert jittered.min() >= 0.65 - 1e-6 and jittered.max() == 1.0 and (jittered == 1.0).mean() > 0.25
    off = fault_lib._sensor_fault(light, light.params(), jnp.full(1000, 0.9), None, jnp.bool_(False), u)
    assert (np.asarray(off) == np.float32(0.9)).all()


# ---------------------------------------------------------------------------- effects over seeds
def test_nothing_changes_before_the_fault_and_removing_the_ri_makes_rida_collide_more(healthy, no_ri):
    _, broken = no_ri
    before = np.asarray(broken.collisions_per_bin)[:, : AT // 10]
    assert np.array_equal(before, np.asarray(healthy.collisions_per_bin)[:, : AT // 10])
    pre, post = window_rate(broken, BINS_BEFORE), window_rate(broken, BINS_AFTER)
    assert post.mean() > 2 * pre.mean()
    assert scipy.stats.wilcoxon(post, pre, alternative="greater").pvalue < 1e-6
    # the RI never controls once removed; the DA does all the steps
    control = np.asarray(broken.control_per_bin)
    assert control[:, AT // 10 :, 1].sum() == 0 and control[:, : AT // 10, 1].sum() > 0


def run_damaged(config, da_scale: float, ri_scale: float):
    params = params_with(config, **{"faults.damage-DA.scale": da_scale, "faults.damage-collision.scale": ri_scale})
    return ridax.run(config, SEEDS, STEPS, record="bins", params=params)


def test_damage_with_scale_0_is_no_fault_and_an_ri_failing_always_is_removed(damaged, healthy, no_ri):
    assert_same(run_damaged(damaged, 0.0, 0.0), healthy)
    assert_same(run_damaged(damaged, 0.0, 1.0), no_ri[1])
    half = run_damaged(damaged, 0.0, 0.5)
    # an RI failing half the time still controls, less than a healthy one
    control = np.asarray(half.control_per_bin)[:, AT // 10 :, 1].sum()
    assert 0 < control < np.asarray(healthy.control_per_bin)[:, AT // 10 :, 1].sum()
    assert_same(run_damaged(damaged, 0.0, 0.5), half)  # deterministic


def test_cutting_the_trained_das_weights_makes_it_collide_more(damaged, healthy):
    lesioned = run_damaged(damaged, 1.0, 0.0)
    after, control = window_rate(lesioned, BINS_AFTER), window_rate(healthy, BINS_AFTER)
    assert scipy.stats.wilcoxon(after, control, alternative="greater").pvalue < 1e-3


def test_a_zeroed_sonar_makes_the_trained_da_worse(base, healthy):
    config = base.replace(faults=(Fault("zeroed", "sonar", at=AT),))
    blind = ridax.run(config, SEEDS, STEPS, record="bins")
    assert np.array_equal(
        np.asarray(blind.collisions_per_bin)[:, : AT // 10], np.asarray(healthy.collisions_per_bin)[:, : AT // 10]
    )
    after, control = window_rate(blind, BINS_AFTER), window_rate(healthy, BINS_AFTER)
    assert after.mean() > 1.5 * control.mean()
    assert scipy.stats.wilcoxon(after, control, alternative="greater").pvalue < 1e-6


@pytest.fixture(scope="module")
def wrecked(base):
    """32 seeds' telemetry with the DA removed and three sensor faults from step AT."""
    config = base.replace(
        faults=(
            Fault("remove", "DA", at=AT),
            Fault("stuck", "sonar", at=AT),
            Fault("noisy", "sonar_near", at=AT, scale=0.3),  # read by nothing on task 1: a clean count
            Fault("zeroed", "whiskers", at=AT),
        )
    )
    return config, ridax.run(config, seeds=32, steps=STEPS, record="telemetry")


def test_a_removed_da_goes_forward_and_stops_learning(base, wrecked):
    _, result = wrecked
    da_action = np.asarray(result.telemetry.da_action)
    assert (da_action[:, AT:] == FORWARD).all() and (da_action[:, :AT] != FORWARD).any()
    trained = ridax.run(base, seeds=32, steps=AT, record="bins")
    for a, b in zip(jax.tree.leaves(result.final.learner), jax.tree.leaves(trained.final.learner)):
        assert np.array_equal(np.asarray(a), np.asarray(b))  # as it was at step AT


def test_sensor_faults_change_what_the_components_read_not_what_the_world_counts(wrecked):
    config, result = wrecked
    senses = result.telemetry.senses
    sonar = np.asarray(senses["sonar"])
    assert (sonar[:, AT:] == sonar[:, AT : AT + 1]).all()  # frozen at the reading of step AT
    assert (sonar[:, :AT] != sonar[:, :1]).any()
    poses = np.asarray(result.poses)[:, :-1].astype(np.int64)  # the pose each step sensed from
    true_near = config.world._host_tables["sonar_near"][poses[..., 0], poses[..., 1], poses[..., 2]]
    flipped = np.asarray(senses["sonar_near"]) != np.asarray(true_near)
    assert not flipped[:, :AT].any()
    assert abs(flipped[:, AT:].mean() - 0.3) < 0.03
    whiskers, winner = np.asarray(result.telemetry.whiskers), np.asarray(result.winner)
    assert not whiskers[:, AT:].any() and whiskers[:, :AT].any()
    assert (winner[:, AT:] != 1).all() and (winner[:, :AT] == 1).any()  # the RI never feels a contact again
    assert np.asarray(result.collisions)[:, AT:].sum() > 0  # yet the world counts the collisions


def test_a_sweep_over_the_fault_step_is_one_program_matching_separate_runs(no_ri, tmp_path):
    config, _ = no_ri
    name = "faults.remove-collision.at"
    assert name in ridax.sweep.param_names(config)
    at_values = [60, 100, 140]
    swept = ridax.sweep(config, seeds=SEEDS, steps=STEPS, grid={name: at_values}, out=tmp_path / "a", progress=False)
    arrays = swept.load()
    for g, at in enumerate(at_values):
        alone = ridax.run(config, seeds=SEEDS, steps=STEPS, record="bins", params=params_with(config, **{name: at}))
        assert np.array_equal(arrays["collisions_per_bin"][g], np.asarray(alone.collisions_per_bin)), at
        control = arrays["control_per_bin"][g]
        assert control[:, at // 10 :, 1].sum() == 0 and control[:, : at // 10, 1].sum() > 0
    ridax.sweep(config, seeds=SEEDS, steps=STEPS, grid={name: [0, 20, 159]}, out=tmp_path / "b", progress=False)
    assert engine._compiled_grid(config, STEPS, "bins")._cache_size() == 1  # new steps, no new program
