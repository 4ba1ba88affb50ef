"""Numeric health: a seed whose DA goes NaN or inf is flagged, stops, and is never averaged in
as a good performer; known-divergent settings warn before running."""

from __future__ import annotations

import warnings

import jax
import numpy as np
import pytest

import ridax
from ridax.experiments import compare
from ridax.experiments import reports
from ridax.experiments import tasks
from ridax.runner.engine import DivergenceWarning
from ridax.learners import RRNN

SEEDS, STEPS = 48, 400


@pytest.fixture(scope="module")
def printed():
    """The printed App. C form: about half the seeds go non-finite within a few hundred steps."""
    config = tasks.task1(learner=RRNN(critic="printed"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DivergenceWarning)
        return config, ridax.run(config, seeds=SEEDS, steps=STEPS)


@pytest.mark.parametrize("name", ["task1", "task1-no-ri", "task2", "task3", "task4"])
def test_the_defaults_stay_finite(name):
    with warnings.catch_warnings():
        warnings.simplefilter("error", DivergenceWarning)  # the defaults warn about nothing
        result = ridax.run(tasks.get(name), seeds=16, steps=300 if name.startswith("task2") else None, record="bins")
    assert np.asarray(result.finite).all()
    assert all(np.isfinite(np.asarray(leaf)).all() for leaf in jax.tree.leaves(result.final.learner))


def test_a_nonfinite_seed_is_flagged_at_the_step_it_went_bad(printed):
    _, result = printed
    at = np.asarray(result.nonfinite_at)
    bad = at >= 0
    assert bad.sum() >= SEEDS // 4 and (~bad).sum() >= 2
    leaves = [np.asarray(leaf) for leaf in jax.tree.leaves(result.final.learner)]
    state_bad = np.logical_or.reduce([~np.isfinite(leaf.reshape(SEEDS, -1)).all(1) for leaf in leaves])
    np.testing.assert_array_equal(bad, state_bad)  # flagged exactly where the final state holds a NaN/inf


def test_a_nonfinite_vehicle_stops_and_counts_for_nothing(printed):
    _, result = printed
    at = np.asarray(result.nonfinite_at)
    poses, winner = np.asarray(result.poses), np.asarray(result.winner)
    collisions, reinforcement = np.asarray(result.collisions), np.asarray(result.reinforcement)
    for s in np.flatnonzero(at >= 0):
        after = slice(at[s] - 1, None)  # step at[s] is index at[s] - 1
        assert (poses[s, at[s] :] == poses[s, at[s] - 1]).all()  # it no longer moves
        assert (winner[s, after] == -1).all() and not collisions[s, after].any()
        assert (reinforcement[s, after] == 0).all()


def test_nonfinite_at_is_exactly_the_first_step_the_vehicle_sat_out(printed):
    """Step k is record index k - 1: the first index whose winner is -1 is nonfinite_at - 1, and
    every step before it was taken (an off-by-one in either direction fails here)."""
    _, result = printed
    at, winner = np.asarray(result.nonfinite_at), np.asarray(result.winner)
    sat_out = winner == -1
    for s in range(SEEDS):
        if at[s] < 0:
            assert not sat_out[s].any()
            continue
        first = int(np.argmax(sat_out[s]))
        assert sat_out[s].any() and first == at[s] - 1, (s, first, at[s])
        assert (winner[s, :first] >= 0).all()


def test_statistics_leave_nonfinite_seeds_out_and_say_so(printed):
    config, result = printed
    finite = np.asarray(result.finite)
    kept, counts, note = reports.finite_seeds({"printed": result})
    assert counts == {"printed": int((~finite).sum())} and note and "non-finite" in note[0]
    np.testing.assert_array_equal(kept["printed"].total_collisions, np.asarray(result.total_collisions)[finite])
    variants = compare.Variants()
    variants.add("printed", np.asarray(result.collisions_per_bin), finite)
    variants.add(
        "task1", np.asarray(ridax.run(tasks.task1(), seeds=SEEDS, steps=STEPS).collisions_per_bin), np.ones(SEEDS, bool)
    )
    report = compare.compare_variants(variants, reps=50)
    assert report["variants"]["printed"]["seeds"] == int(finite.sum())
    assert report["variants"]["printed"]["nonfinite_seeds"] == int((~finite).sum())
    assert "went non-finite" in compare.format_table(report)


def test_nonfinite_at_is_batch_independent(printed):
    config, result = printed
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DivergenceWarning)
        alone = ridax.run(config, seeds=[5], steps=STEPS)
    assert int(alone.nonfinite_at[0]) == int(result.nonfinite_at[5])


def test_known_divergent_settings_warn_before_running(no_compiling):
    with pytest.warns(DivergenceWarning, match="critic='printed'"):
        with pytest.raises(AssertionError, match="make_run was reached"):
            ridax.run(tasks.task1(learner=RRNN(critic="printed")), seeds=2, steps=5)
    config = tasks.task1()
    params = config.params()
    grid = params.replace(learner=params.learner.replace(feature_rate=np.array([0.01, 0.7], np.float32)))
    with pytest.warns(DivergenceWarning, match="feature_rate=0.7"):
        ridax.engine.warn_divergence(config, grid)


def test_a_sweep_stores_nonfinite_at_and_warns_on_a_divergent_grid(tmp_path):
    with pytest.warns(DivergenceWarning, match="feature_rate=1"):
        result = ridax.sweep(
            "task1", seeds=6, steps=1000, grid={"learner.feature_rate": [0.01, 1.0]}, out=tmp_path / "s", progress=False
        )
    at = result.load(["nonfinite_at"])["nonfinite_at"]
    assert at.shape == (2, 6) and (at[0] < 0).all() and (at[1] >= 0).all()


def test_the_cli_names_the_count_and_warns_in_one_line(capsys):
    from ridax.cli.app import main

    assert (
        main(
            [
                "sweep",
                "task1",
                "--seeds",
                "4",
                "--steps",
                "1000",
                "--grid",
                "learner.feature_rate=0.01,1.0",
                "--out",
                str(__import__("tempfile").mkdtemp()) + "/s",
                "--no-progress",
            ]
        )
        == 0
    )
    out, err = capsys.readouterr()
    assert "ridax: warning: learner.feature_rate=1" in err
    assert "4 of 4" in out and "all" in out
