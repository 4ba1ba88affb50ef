"""ridax.analysis: a run's and a sweep's results as a pandas DataFrame and an xarray Dataset,
labelled by grid point, seed, bin, component and leg, equal to the arrays they come from."""

from __future__ import annotations

import sys

import numpy as np
import pytest

import ridax
from ridax.experiments import tasks

SEEDS, STEPS = 6, 30
GRID = {"learner.action_rate": [0.3, 0.5], "collision.sustain": [1, 2]}


@pytest.fixture(scope="module")
def swept(tmp_path_factory):
    out = tmp_path_factory.mktemp("analysis") / "sweep"
    return ridax.sweep("task1", seeds=SEEDS, steps=STEPS, grid=GRID, out=out, progress=False)


@pytest.fixture(scope="module")
def legs():
    config = tasks.task2(leg_steps=10)
    return config, ridax.run(config, seeds=4, steps=40, record="bins")


def test_a_sweep_as_a_dataframe_has_a_row_per_point_and_seed(swept):
    df = swept.to_dataframe()
    arrays = swept.load()
    assert len(df) == 4 * SEEDS
    assert list(df.columns[:4]) == ["grid", "learner.action_rate", "collision.sustain", "seed"]
    for g, point in enumerate(swept.points):
        rows = df[df["grid"] == g]
        assert (rows["learner.action_rate"] == point["learner.action_rate"]).all()
        assert (rows["collision.sustain"] == point["collision.sustain"]).all()
        np.testing.assert_array_equal(rows["seed"], swept.seeds)
        np.testing.assert_array_equal(rows["collisions"], arrays["collisions_per_bin"][g].sum(-1))
        for k, name in enumerate(["DA", "collision"]):
            np.testing.assert_array_equal(rows[f"control[{name}]"], arrays["control_per_bin"][g, :, :, k].sum(-1))
    # the README's five lines: grouped by a grid parameter
    means = df.groupby("learner.action_rate")["collisions"].mean()
    np.testing.assert_allclose(means.loc[0.3], arrays["collisions_per_bin"][:2].sum(-1).mean())


def test_a_sweep_as_a_dataset_is_labelled(swept):
    ds = swept.to_xarray()
    arrays = swept.load()
    assert dict(ds.sizes) == {"grid": 4, "seed": SEEDS, "bin": 3, "component": 2}
    np.testing.assert_array_equal(ds["collisions_per_bin"].values, arrays["collisions_per_bin"])
    np.testing.assert_array_equal(ds["bin"].values, [0, 10, 20])
    assert list(ds["component"].values) == ["DA", "collision"]
    np.testing.assert_array_equal(ds["learner.action_rate"].values, [p["learner.action_rate"] for p in swept.points])
    picked = ds.sel(seed=3, component="collision")["overrides_per_bin"].isel(grid=1).values
    np.testing.assert_array_equal(picked, arrays["overrides_per_bin"][1, 3, :, 1])
    assert ds.attrs["task"] == "task1" and ds.attrs["steps"] == STEPS


def test_load_and_the_tables_read_only_the_keys_asked(swept):
    only = swept.load(["collisions_per_bin"])
    assert set(only) == {"collisions_per_bin"}
    np.testing.assert_array_equal(only["collisions_per_bin"], swept.load()["collisions_per_bin"])
    assert list(swept.to_xarray(["nonfinite_at"]).data_vars) == ["nonfinite_at"]


def test_a_run_with_legs_as_tables(legs):
    config, result = legs
    df = result.to_dataframe(components=config.components)
    assert len(df) == 4 and list(df["seed"]) == [0, 1, 2, 3]
    np.testing.assert_array_equal(df["collisions"], np.asarray(result.collisions_per_bin).sum(-1))
    for leg in range(5):
        np.testing.assert_array_equal(df[f"steps_to_light[{leg}]"], np.asarray(result.steps_to_light)[:, leg])
    ds = result.to_xarray(components=config.components, bin_steps=config.bin_steps)
    assert ds.sizes["grid"] == 1 and ds.sizes["leg"] == 5 and list(ds["component"].values) == list(config.components)
    np.testing.assert_array_equal(ds["light_found"].values[0], np.asarray(result.light_found))
    assert list(result.to_dataframe().filter(like="control[").columns) == [
        "control[DA]",
        "control[RI1]",
        "control[RI2]",
    ]


def test_without_pandas_or_xarray_the_error_names_the_extra(swept, monkeypatch, legs):
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas now raises ImportError
    with pytest.raises(ImportError, match=r"pip install 'ridax\[analysis\]'"):
        swept.to_dataframe()
    monkeypatch.setitem(sys.modules, "xarray", None)
    with pytest.raises(ImportError, match=r"xarray is not installed.*ridax\[analysis\]"):
        legs[1].to_xarray()


def test_bad_arrays_are_refused_naming_them():
    from ridax.runner import analysis

    with pytest.raises(ValueError, match=r"arrays\['collisions_per_bin'\]: expected \[grid=1, seed=2, bin\]"):
        analysis.to_dataframe({"collisions_per_bin": np.zeros((1, 3, 4))}, [0, 1], [{}], ["DA"])
    with pytest.raises(ValueError, match="'velocity' is not a known result array"):
        analysis.to_xarray({"velocity": np.zeros((1, 2))}, [0, 1], [{}], ["DA"], 10)
