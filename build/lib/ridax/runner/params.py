"""Hyperparameter names and grids: the param table of a config, :func:`param_names`,
:func:`set_param`, value coercion, grid normalisation, :func:`grid_points` and the params
stacked over the grid points (:func:`_grid_params`)."""

from __future__ import annotations

import dataclasses
import itertools
import math
import numbers
from typing import Any, Mapping, Sequence

import numpy as np


def _key_name(key) -> str:
    for attr in ("name", "key", "idx"):
        if hasattr(key, attr):
            return str(getattr(key, attr))
    return str(key)


#: Tuple fields of ``config.params()`` whose leaves are named ``<field>.<component name>.<leaf>``.
_PREFIXED = ("faults",)


def _components(config, field: str) -> tuple:
    """The static specs behind ``params().<field>`` (a tuple field: reflexes, critics)."""
    return getattr(config, f"ranked_{field}", None) or tuple(getattr(config, field, ()))


def _param_table(config) -> dict[str, dict]:
    """name -> {index: leaf index in jax.tree.leaves(config.params()), dtype, spec: (where,
    component, field path)} for every leaf; ambiguous names map to {"ambiguous": [...]}."""
    import jax

    leaves = jax.tree_util.tree_flatten_with_path(config.params())[0]
    table: dict[str, dict] = {}
    for index, (path, leaf) in enumerate(leaves):
        keys = [_key_name(k) for k in path]
        head = keys[0]
        if isinstance(getattr(config, head, None), tuple) and len(keys) >= 2 and keys[1].isdigit():
            component = _components(config, head)[int(keys[1])]
            # a fault's name is free, so its leaves are faults.<name>.at, apart from the RIs' <name>.<field>
            name = ".".join(([head] if head in _PREFIXED else []) + [component.name] + keys[2:])
            spec = (head, int(keys[1]), tuple(keys[2:]))
        else:
            name = ".".join(keys)
            spec = (head, None, tuple(keys[1:]))
        entry = {
            "index": index,
            "dtype": np.asarray(leaf).dtype,
            "shape": np.shape(leaf),
            "spec": spec,
            "path": jax.tree_util.keystr(path),
        }
        if name in table:
            previous = table[name].get("ambiguous") or [table[name]["path"]]
            table[name] = {"ambiguous": previous + [entry["path"]]}
        else:
            table[name] = entry
    return table


def param_names(config) -> list[str]:
    """The sweepable hyperparameter names of `config` (dotted paths into ``config.params()``)."""
    return sorted(name for name, entry in _param_table(config).items() if "ambiguous" not in entry)


def _lookup(config, name: str, table=None) -> dict:
    table = _param_table(config) if table is None else table
    if not isinstance(name, str) or name not in table:
        known = ", ".join(param_names(config)) or "none"
        raise ValueError(f"grid: unknown hyperparameter {name!r} for vehicle {config.name!r}; known: {known}")
    entry = table[name]
    if "ambiguous" in entry:
        raise ValueError(
            f"grid: hyperparameter name {name!r} is ambiguous (components share a name: "
            f"{', '.join(entry['ambiguous'])}); give the components distinct names"
        )
    return entry


def set_param(config, params, name: str, values):
    """``params`` with the leaf `name` replaced by `values` (cast to the leaf's dtype; an array
    with leading grid axes is fine). `config` resolves reflex and critic names."""
    import jax

    entry = _lookup(config, name)
    leaves, treedef = jax.tree.flatten(params)
    leaves = list(leaves)
    leaves[entry["index"]] = np.asarray(values, entry["dtype"])
    return jax.tree.unflatten(treedef, leaves)


def _coerce(name: str, dtype: np.dtype, value):
    """A grid value as the Python int/float the leaf takes; ValueError names the problem."""
    if np.issubdtype(dtype, np.integer):
        if isinstance(value, str):
            try:
                return int(value.strip().replace("_", ""), 10)
            except ValueError:
                raise ValueError(f"grid {name}: expected an integer, got {value!r}") from None
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise ValueError(f"grid {name}: expected an integer, got {value!r} ({type(value).__name__})")
        info = np.iinfo(dtype)
        if not info.min <= int(value) <= info.max:
            raise ValueError(
                f"grid {name}: {int(value)} does not fit the leaf's {np.dtype(dtype)} ({info.min}..{info.max})"
            )
        return int(value)
    if np.issubdtype(dtype, np.floating):
        if isinstance(value, str):
            try:
                value = float(value.strip())
            except ValueError:
                raise ValueError(f"grid {name}: expected a number, got {value!r}") from None
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ValueError(f"grid {name}: expected a number, got {value!r} ({type(value).__name__})")
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"grid {name}: must be finite, got {value}")
        if abs(value) > float(np.finfo(dtype).max):
            raise ValueError(f"grid {name}: {value} overflows the leaf's {np.dtype(dtype)} (it would be inf)")
        return value
    raise ValueError(f"grid {name}: leaves of dtype {dtype} cannot be swept")


def _replace_spec(spec, path: tuple, value, name: str):
    """`spec` (a frozen dataclass) with field ``path[0]`` set to `value`, validated by the
    spec's own constructor; None when the spec has no such static field."""
    if len(path) != 1:
        return None
    field = path[0]
    if dataclasses.is_dataclass(spec) and field in {f.name for f in dataclasses.fields(spec)}:
        return dataclasses.replace(spec, **{field: value})
    numeric = getattr(spec, "numeric", None)  # FunctionReflex: numeric=((key, value), ...)
    if isinstance(numeric, tuple) and field in dict(numeric) and dataclasses.is_dataclass(spec):
        from ridax import _validate

        _validate.number(f"reflex {getattr(spec, 'name', '?')}.{field}", value)
        return dataclasses.replace(spec, numeric=tuple(sorted({**dict(numeric), field: value}.items())))
    return None


def _point_config(config, assignment: Mapping[str, Any], table):
    """(config with the static specs rebuilt from `assignment`, names with no static field)."""
    unresolved = []
    for name, value in assignment.items():
        head, position, path = table[name]["spec"]
        try:
            if position is None and not path:  # a top-level field, e.g. collision_reinforcement
                if head in {f.name for f in dataclasses.fields(config)}:
                    config = config.replace(**{head: value})
                else:
                    unresolved.append(name)
            elif position is None:
                new = _replace_spec(getattr(config, head), path, value, name)
                if new is None:
                    unresolved.append(name)
                else:
                    config = config.replace(**{head: new})
            else:
                ranked = _components(config, head)
                new = _replace_spec(ranked[position], path, value, name)
                if new is None:
                    unresolved.append(name)
                else:
                    original = tuple(getattr(config, head))
                    at = next(i for i, c in enumerate(original) if c is ranked[position])
                    config = config.replace(**{head: original[:at] + (new,) + original[at + 1 :]})
        except ValueError as error:
            raise ValueError(f"grid {name}={value!r}: {error}") from None
    return config, unresolved


def check_values(config, params) -> None:
    """The range checks of the static fields behind each numeric leaf of ``params`` that
    differs from ``config.params()`` (its smallest and largest value, so leaves with grid axes
    are covered): ValueError ``params <name>=<value>: ...``, as a sweep grid is checked."""
    import jax

    table = _param_table(config)
    leaves, reference = jax.tree.leaves(params), jax.tree.leaves(config.params())
    for name, entry in table.items():
        if "ambiguous" in entry:
            continue
        value = np.asarray(leaves[entry["index"]])
        if value.size == 0 or np.array_equal(
            value, np.broadcast_to(np.asarray(reference[entry["index"]]), value.shape)
        ):
            continue
        for extreme in sorted({value.min().item(), value.max().item()}):
            try:
                _point_config(config, {name: extreme}, table)
            except ValueError as error:
                raise ValueError("params" + str(error)[len("grid") :]) from None


def _normalise_grid(config, grid) -> dict[str, list]:
    """Validate `grid` ({name: values}) into {name: [int | float]}; ValueError names the problem."""
    if grid is None:
        return {}
    if not isinstance(grid, Mapping):
        raise ValueError(f"grid: expected a dict of name -> list of values, got {type(grid).__name__}")
    table = _param_table(config)
    out: dict[str, list] = {}
    for name, values in grid.items():
        entry = _lookup(config, name, table)
        if entry["shape"] != ():
            raise ValueError(f"grid {name}: only scalar hyperparameters can be swept (shape {entry['shape']})")
        if isinstance(values, (str, bytes)) or not isinstance(values, (Sequence, np.ndarray)):
            values = [values]
        values = list(values)
        if not values:
            raise ValueError(f"grid {name}: no values given")
        out[name] = [_coerce(name, entry["dtype"], v) for v in values]
        stored = [np.asarray(v, entry["dtype"]).item() for v in out[name]]  # as the run will see it
        repeated = sorted({v for v in stored if stored.count(v) > 1})
        if repeated:
            given = [v for v, w in zip(out[name], stored) if w == repeated[0]]
            same = "" if len(set(given)) == 1 else f" ({' and '.join(map(repr, given))} are equal as {entry['dtype']})"
            raise ValueError(f"grid {name}: the value {repeated[0]!r} is given twice{same} (each grid point once)")
        for value in out[name]:  # each value alone, so the message names the bad one
            _point_config(config, {name: value}, table)
    return out


def grid_points(grid: Mapping[str, list]) -> list[dict]:
    """The cartesian product of `grid` as a list of {name: value}, the last name fastest."""
    names = list(grid)
    return [dict(zip(names, combo)) for combo in itertools.product(*(grid[n] for n in names))]


def _grid_params(config, points: list[dict]):
    """Params stacked over the grid points: every leaf gets a leading axis of len(points)."""
    import jax

    table = _param_table(config)
    per_point = []
    for point in points:
        point_config, unresolved = _point_config(config, point, table)
        params = point_config.params()
        if jax.tree.structure(params) != jax.tree.structure(config.params()):
            raise ValueError(f"grid point {point}: changes the structure of config.params()")
        for name in unresolved:
            params = set_param(config, params, name, point[name])
        per_point.append(params)
    return jax.tree.map(lambda *xs: np.stack([np.asarray(x) for x in xs]), *per_point)
