"""Results as labelled tables: a pandas DataFrame and an xarray Dataset (the ``analysis`` extra).

    df = ridax.sweep(...).to_dataframe()            # one row per (grid point, seed)
    ds = ridax.run(config, seeds=64, record="bins").to_xarray()   # dims grid, seed, bin, ...

Both take the per-bin and per-seed arrays that ``ridax.run(..., record="bins")`` returns and
a sweep stores. A run is one grid point (its ``grid`` axis has length 1 and no parameters).

- :func:`to_xarray`: a Dataset with dimensions ``grid``, ``seed``, ``bin`` and, where they
  apply, ``component`` (``"DA"``, then each RI by rank) and ``leg`` (task 2's legs). Each grid
  parameter is a coordinate along ``grid``, the seeds are ``seed``'s coordinate, and ``bin``'s
  coordinate is each bin's first step.
- :func:`to_dataframe`: one row per (grid point, seed): the grid parameters, ``seed``, the
  totals over bins (``collisions``, ``positive``, ``negative``, ``control[NAME]``,
  ``overrides[NAME]``), per-leg columns (``steps_to_light[0]``, ...) and ``nonfinite_at``.

pandas and xarray are imported only here; without them a call raises ImportError naming the
extra (``pip install 'ridax[analysis]'``).
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping, Sequence

import numpy as np

#: The trailing dimensions of each stored array, after (grid, seed).
DIMS = {
    "collisions_per_bin": ("bin",),
    "control_per_bin": ("bin", "component"),
    "positive_per_bin": ("bin",),
    "negative_per_bin": ("bin",),
    "overrides_per_bin": ("bin", "component"),
    "steps_to_light": ("leg",),
    "leg_collisions": ("leg",),
    "light_found": ("leg",),
    "nonfinite_at": (),
    "invalid_action_at": (),
}


def _need(name: str):
    try:
        return importlib.import_module(name)
    except ImportError:
        raise ImportError(f"{name} is not installed: the analysis tables need the extra, pip install 'ridax[analysis]'")


def _check(arrays: Mapping[str, np.ndarray], seeds, points: Sequence[dict]) -> tuple[int, int]:
    n_points, n_seeds = len(points), len(seeds)
    for name, value in arrays.items():
        if name not in DIMS:
            raise ValueError(f"arrays: {name!r} is not a known result array; known: {', '.join(DIMS)}")
        want = 2 + len(DIMS[name])
        if np.ndim(value) != want or np.shape(value)[:2] != (n_points, n_seeds):
            raise ValueError(
                f"arrays[{name!r}]: expected [grid={n_points}, seed={n_seeds}, {', '.join(DIMS[name])}], "
                f"got shape {np.shape(value)}"
            )
    return n_points, n_seeds


def to_xarray(arrays: Mapping[str, np.ndarray], seeds, points: Sequence[dict], components, bin_steps: int):
    """An ``xarray.Dataset`` of ``arrays`` ({name: [G, S, ...]}); ``points``: the G grid points
    ({parameter: value}); ``components``: the component names by winner index."""
    xr = _need("xarray")
    n_points, _ = _check(arrays, seeds, points)
    names = list(points[0]) if points else []
    coords = {"grid": np.arange(n_points), "seed": np.asarray(seeds, np.uint32)}
    for name in names:
        coords[name] = ("grid", np.asarray([point[name] for point in points]))
    data = {}
    for key, value in arrays.items():
        value = np.asarray(value)
        dims = ("grid", "seed", *DIMS[key])
        data[key] = (dims, value)
        if "bin" in dims:
            coords["bin"] = np.arange(value.shape[2]) * int(bin_steps)
        if "component" in dims:
            coords["component"] = list(components)[: value.shape[-1]]
        if "leg" in dims:
            coords["leg"] = np.arange(value.shape[-1])
    return xr.Dataset(data, coords=coords, attrs={"bin_steps": int(bin_steps)})


def to_dataframe(arrays: Mapping[str, np.ndarray], seeds, points: Sequence[dict], components):
    """A ``pandas.DataFrame``, one row per (grid point, seed), grid points outer."""
    pd = _need("pandas")
    n_points, n_seeds = _check(arrays, seeds, points)
    columns = {"grid": np.repeat(np.arange(n_points), n_seeds)}
    for name in list(points[0]) if points else []:
        columns[name] = np.repeat(np.asarray([point[name] for point in points]), n_seeds)
    columns["seed"] = np.tile(np.asarray(seeds, np.uint32), n_points)
    for key, value in arrays.items():
        value = np.asarray(value)
        dims = DIMS[key]
        base = key.removesuffix("_per_bin")
        if dims and dims[0] == "bin":
            value = value.sum(axis=2)
            dims = dims[1:]
        if not dims:
            columns[base] = value.reshape(-1)
        else:
            labels = list(components) if dims[0] == "component" else range(value.shape[-1])
            for i, label in enumerate(labels):
                columns[f"{base}[{label}]"] = value[..., i].reshape(-1)
    return pd.DataFrame(columns)
