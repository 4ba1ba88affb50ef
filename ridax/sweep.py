"""Sweeps: many seeds x a grid of hyperparameters, in chunks, stored, resumable, sharded.

    import ridax
    result = ridax.sweep("task1", seeds=100_000, steps=1000,
                         grid={"learner.action_rate": [0.3, 0.5], "collision.sustain": [1, 3]},
                         out="runs/lr_sustain")
    arrays = result.load()          # "collisions_per_bin": int8 [G=4, S=100000, B=100], ...
    result.points                   # [{"learner.action_rate": 0.3, "collision.sustain": 1}, ...]

The same from the shell: ``ridax sweep task1 --seeds 100000 --steps 1000 --grid
learner.action_rate=0.3,0.5 --grid collision.sustain=1,3 --out runs/lr_sustain``.

How it runs:

- **Names.** A hyperparameter is a dotted path into ``config.params()``: ``learner.action_rate``,
  ``<reflex name>.<field>`` (``collision.sustain``), ``<critic name>.<field>``,
  ``collision_reinforcement``; :func:`param_names` lists them. Every value is checked in plain
  Python before anything is compiled or written: its type against the leaf (integers for int
  leaves such as ``sustain``, numbers otherwise), its range by building the static spec with it
  (``dataclasses.replace(config.learner, action_rate=v)`` raises the spec's own ValueError).
  The grid is the cartesian product, in the given order, the last name varying fastest.
- **One compile.** The numeric hyperparameters are traced: a chunk of seeds times a block of
  grid points is one call of ``jax.vmap(ridax.make_run(config, steps, "bins"), in_axes=(None,
  0))``; the last chunk is padded to the chunk size with repeated seeds (and grid points) and
  the padding dropped, so the whole sweep is one compiled program. Bins are reduced inside the
  scan, so memory does not grow with steps, and only one or two chunks are in memory at a
  time, so it does not grow with seeds either.
- **Devices.** The seed axis of each chunk is sharded over the local devices
  (``ridax.engine.shard_seeds``: a ``Mesh`` with ``NamedSharding``); the results are
  bit-identical to one device. Under ``jax.distributed`` (several processes or hosts, one shared
  directory) each process computes its share of the chunks on its own devices and process 0
  writes the manifest; see :func:`sweep` and the README.
- **Storage.** A :class:`ridax.store.SweepStore` directory: ``manifest.json`` records the
  config (task, vehicle description, steps, seeds as a range or a SHA-256 of the seed array,
  grid, chunking, array dtypes) and the ridax / jax / jaxlib / numpy versions; one checksummed
  ``chunks/chunk_NNNNN.npz`` per chunk, written atomically (explicit seed arrays that are not a
  range also go to ``seeds.npz``). Kill the sweep at any moment and rerun the same call: the
  stored chunks are verified and kept, the rest computed, and the results are identical to an
  uninterrupted run. A different config in the same directory is refused (the message names
  the differing keys). A corrupted or truncated chunk is refused with a message naming the file
  (``repair=True`` / ``--repair`` deletes the damaged chunks and recomputes them); nothing
  stored is ever modified otherwise.

Chunk arrays: ``seeds`` uint32 [n], ``points`` int32 [g] (the grid indices of the chunk's
block) and, with the grid axis first, ``collisions_per_bin`` [g, n, B], ``control_per_bin``
[g, n, B, p + 1], ``positive_per_bin`` and ``negative_per_bin`` [g, n, B] (int8 when
``bin_steps`` <= 127, else int16 or int32), and with a legs protocol ``steps_to_light`` and
``leg_collisions`` int32 [g, n, n_legs] and ``light_found`` [g, n, n_legs] (stored as int32, 1 = found).

This module is callable: ``ridax.sweep(...)`` is :func:`sweep`.
"""

from __future__ import annotations

import dataclasses
import hashlib
import itertools
import math
import numbers
import os
import sys
import time
import types
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

__all__ = ["sweep", "open_sweep", "SweepResult", "param_names", "set_param", "grid_points",
           "auto_chunking", "BIN_FIELDS", "EXTRA_FIELDS"]

#: Per-bin arrays of a Result, stored for every sweep.
BIN_FIELDS = ("collisions_per_bin", "control_per_bin", "positive_per_bin", "negative_per_bin")
#: Per-leg arrays, stored when the vehicle has a legs protocol (they are not None).
EXTRA_FIELDS = ("steps_to_light", "leg_collisions", "light_found")
#: What the chunk sizing aims at: arenas (seeds x grid points) per chunk and device. On the
#: project's 2-core CPU, 2048-4096 arenas per device ran fastest (the carried state stays in
#: cache; 16384 ran at half the speed); accelerators want large batches.
TARGET_ARENAS_PER_DEVICE = {"cpu": 4096}
TARGET_ARENAS_ACCELERATOR = 65536
#: The memory a chunk may use per device (working set estimated as WORKING_FACTOR x the
#: carried state plus the bins, two chunks in flight).
CHUNK_MEMORY_PER_DEVICE = 1 << 30
WORKING_FACTOR = 4
SEED_ALIGN = 64
SWEEP_KIND = "ridax.sweep"
SWEEP_FORMAT = 1
SEEDS_FILE = "seeds.npz"
SEEDS_FORMAT = "ridax-sweep-seeds"


# ---------------------------------------------------------------------------- hyperparameter names
def _key_name(key) -> str:
    for attr in ("name", "key", "idx"):
        if hasattr(key, attr):
            return str(getattr(key, attr))
    return str(key)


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
            name = ".".join([component.name] + keys[2:])
            spec = (head, int(keys[1]), tuple(keys[2:]))
        else:
            name = ".".join(keys)
            spec = (head, None, tuple(keys[1:]))
        entry = {"index": index, "dtype": np.asarray(leaf).dtype, "shape": np.shape(leaf), "spec": spec,
                 "path": jax.tree_util.keystr(path)}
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
        raise ValueError(f"grid: hyperparameter name {name!r} is ambiguous (components share a name: "
                         f"{', '.join(entry['ambiguous'])}); give the components distinct names")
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
                    config = config.replace(**{head: original[:at] + (new,) + original[at + 1:]})
        except ValueError as error:
            raise ValueError(f"grid {name}={value!r}: {error}") from None
    return config, unresolved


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


# ---------------------------------------------------------------------------- descriptions
def _describe(obj, depth: int = 0):
    """A stable JSON-able description of a static config (no memory addresses)."""
    if depth > 20:
        return repr(obj)
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        out = {"type": f"{type(obj).__module__}.{type(obj).__qualname__}"}
        for f in dataclasses.fields(obj):
            out[f.name] = _describe(getattr(obj, f.name), depth + 1)
        return out
    if isinstance(obj, (tuple, list)):
        return [_describe(v, depth + 1) for v in obj]
    if isinstance(obj, Mapping):
        return {str(k): _describe(v, depth + 1) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    if callable(obj):
        return f"{getattr(obj, '__module__', '?')}.{getattr(obj, '__qualname__', type(obj).__name__)}"
    return repr(obj)


def _seed_description(seed_array: np.ndarray) -> dict:
    s = np.ascontiguousarray(seed_array, dtype="<u4")
    is_range = bool(np.all(np.diff(s.astype(np.int64)) == 1)) if len(s) > 1 else True
    return {
        "count": int(len(s)),
        "range": [int(s[0]), int(s[0]) + int(len(s))] if is_range else None,
        "first": int(s[0]), "last": int(s[-1]),
        "sha256": hashlib.sha256(s.tobytes()).hexdigest(),
    }


def _versions() -> dict:
    import jax
    import jaxlib

    import ridax

    return {"ridax": ridax.__version__, "jax": jax.__version__, "jaxlib": jaxlib.__version__,
            "numpy": np.__version__, "python": sys.version.split()[0]}


def _bin_dtype(bin_steps: int) -> str:
    for dtype in ("int8", "int16"):
        if bin_steps <= np.iinfo(dtype).max:
            return dtype
    return "int32"


# ---------------------------------------------------------------------------- chunking
def _shapes(config, steps: int) -> tuple[dict, int]:
    """Per-arena output shapes of the stored fields and the bytes of one arena (state + outputs)."""
    import jax
    import jax.numpy as jnp

    from ridax.engine import make_run_one

    out = jax.eval_shape(make_run_one(config, steps, "bins"), jax.ShapeDtypeStruct((), jnp.uint32),
                         config.params())
    nbytes = sum(int(np.prod(x.shape)) * np.dtype(x.dtype).itemsize for x in jax.tree.leaves(out))
    shapes = {f: tuple(getattr(out, f).shape) for f in BIN_FIELDS}
    for f in EXTRA_FIELDS:
        if getattr(out, f, None) is not None:
            shapes[f] = tuple(getattr(out, f).shape)
    return shapes, nbytes


def auto_chunking(n_seeds: int, n_points: int, bytes_per_arena: int, chunk_seeds: int | None = None,
                  n_devices: int = 1, platform: str = "cpu") -> tuple[int, int]:
    """(chunk_seeds, chunk_points) from the sizes and the devices, never from the free memory:
    about ``TARGET_ARENAS_PER_DEVICE`` arenas (seeds x grid points) per device and chunk, within
    ``CHUNK_MEMORY_PER_DEVICE``, seeds in multiples of SEED_ALIGN, chunks of equal size. With
    `chunk_seeds` given, only the grid points per chunk are chosen (all, if they fit). A rerun
    without `chunk_seeds` adopts the chunking stored in the directory, whatever the devices."""
    per_arena = max(1, WORKING_FACTOR * bytes_per_arena)
    memory = CHUNK_MEMORY_PER_DEVICE * max(1, n_devices)
    if chunk_seeds is not None:
        chunk_seeds = min(chunk_seeds, n_seeds)
        fit = max(1, memory // (2 * per_arena * chunk_seeds))
        return chunk_seeds, n_points if n_points <= fit else math.ceil(n_points / math.ceil(n_points / fit))
    target = TARGET_ARENAS_PER_DEVICE.get(platform, TARGET_ARENAS_ACCELERATOR) * max(1, n_devices)
    max_arenas = max(SEED_ALIGN, min(target, memory // (2 * per_arena)))
    if n_points * SEED_ALIGN <= max_arenas:
        chunk_points = n_points
    else:
        blocks = math.ceil(n_points / max(1, max_arenas // SEED_ALIGN))
        chunk_points = math.ceil(n_points / blocks)
    cap = max(1, max_arenas // chunk_points)
    if n_seeds <= cap:
        return n_seeds, chunk_points
    n_chunks = math.ceil(n_seeds / cap)
    chunk_seeds = math.ceil(n_seeds / n_chunks)
    if chunk_seeds >= SEED_ALIGN:
        chunk_seeds = math.ceil(chunk_seeds / SEED_ALIGN) * SEED_ALIGN
    return min(chunk_seeds, n_seeds), chunk_points


# ---------------------------------------------------------------------------- results
@dataclasses.dataclass
class SweepResult:
    """A sweep directory: what was swept and a loader for the stored arrays.

    directory: the sweep directory. task: the task name (None for a config object).
    steps: steps per vehicle. seeds: uint32 [S]. grid: {name: values}. points: the grid
    points, [{name: value}], in the order of the leading axis of :meth:`load`'s arrays.
    record: the config dict stored in the manifest.
    """

    directory: Path
    task: str | None
    steps: int
    seeds: np.ndarray
    grid: dict
    points: list
    record: dict

    @property
    def store(self):
        from ridax.store import SweepStore

        return SweepStore.open(self.directory)

    @property
    def fields(self) -> list[str]:
        return list(self.record["arrays"])

    def load(self, keys: Sequence[str] | None = None, dtype=None) -> dict[str, np.ndarray]:
        """The stored arrays, grid axis first: ``collisions_per_bin`` [G, S, B], ...; ``seeds``
        [S]. Every chunk is verified (checksum) as it is read; missing chunks raise StoreError.
        `dtype` (e.g. np.int32) casts the counts; by default they keep the stored dtype."""
        from ridax.store import StoreError

        store = self.store
        keys = list(["seeds"] + self.fields if keys is None else keys)
        unknown = [k for k in keys if k not in self.record["arrays"] and k != "seeds"]
        if unknown:
            raise StoreError(f"load: unknown arrays {unknown}; stored: {['seeds'] + self.fields}")
        missing = store.missing()
        if missing:
            raise StoreError(f"sweep {self.directory} is incomplete: {len(missing)} of {store.n_chunks} "
                             f"chunks missing; rerun the sweep to complete it")
        layout = self.record["chunks"]
        n_points, n_seeds = len(self.points), len(self.seeds)
        out = {}
        for k in keys:
            if k == "seeds":
                out[k] = np.empty(n_seeds, np.uint32)
                continue
            spec = self.record["arrays"][k]
            out[k] = np.empty((n_points, n_seeds, *spec["shape"]), dtype or spec["dtype"])
        for i in range(store.n_chunks):
            chunk = store.read_chunk(i)
            block, part = divmod(i, layout["n_seed_chunks"])
            s0 = part * layout["chunk_seeds"]
            n = len(chunk["seeds"])
            points = chunk["points"]
            if s0 + n > n_seeds or points.min(initial=0) < 0 or points.max(initial=0) >= n_points:
                raise StoreError(f"chunk {i} of {self.directory} does not fit the sweep's layout")
            for k in keys:
                if k == "seeds":
                    out[k][s0:s0 + n] = chunk["seeds"]
                else:
                    out[k][points, s0:s0 + n] = chunk[k]
        return out

    def totals(self) -> np.ndarray:
        """int32 [G, S]: collisions per seed over the whole run, summed chunk by chunk (memory
        O(G x S), not O(G x S x B))."""
        from ridax.store import StoreError

        store = self.store
        if store.missing():
            raise StoreError(f"sweep {self.directory} is incomplete; rerun the sweep to complete it")
        layout = self.record["chunks"]
        out = np.zeros((len(self.points), len(self.seeds)), np.int32)
        for i in range(store.n_chunks):
            chunk = store.read_chunk(i)
            s0 = (i % layout["n_seed_chunks"]) * layout["chunk_seeds"]
            out[chunk["points"], s0:s0 + len(chunk["seeds"])] = chunk["collisions_per_bin"].sum(-1, dtype=np.int32)
        return out


def _result_from_record(directory: Path, record: dict) -> SweepResult:
    from ridax.store import StoreError

    seeds_info = record["seeds"]
    if seeds_info.get("range"):
        start, stop = seeds_info["range"]
        seeds = np.arange(start, stop, dtype=np.uint32)
    else:
        seeds = _read_seeds(directory, seeds_info)
    if hashlib.sha256(np.ascontiguousarray(seeds, "<u4").tobytes()).hexdigest() != seeds_info["sha256"]:
        raise StoreError(f"the seeds of {directory} do not match the manifest's checksum")
    grid = {name: list(values) for name, values in record["grid"]}
    return SweepResult(directory=Path(directory), task=record.get("task"), steps=int(record["steps"]),
                       seeds=seeds, grid=grid, points=grid_points(grid), record=record)


def open_sweep(directory) -> SweepResult:
    """A :class:`SweepResult` for an existing sweep directory (complete or not)."""
    from ridax.store import StoreError, SweepStore

    store = SweepStore.open(directory)
    if store.config.get("kind") != SWEEP_KIND:
        raise StoreError(f"{directory} is a sweep store but not a ridax.sweep directory")
    return _result_from_record(Path(directory), store.config)


def _read_seeds(directory: Path, info: dict) -> np.ndarray:
    from ridax._io import NpzReader
    from ridax.store import StoreError

    path = Path(directory) / SEEDS_FILE
    if not path.is_file():
        raise StoreError(f"{path} is missing (the sweep's explicit seed list)")
    with NpzReader(path, StoreError, SEEDS_FORMAT, (1,)) as reader:
        seeds = reader.read_all()["seeds"]
    if len(seeds) != info["count"]:
        raise StoreError(f"{path} holds {len(seeds)} seeds, the manifest {info['count']}")
    return seeds.astype(np.uint32)


def _write_seeds(directory: Path, seed_array: np.ndarray, info: dict) -> None:
    from ridax._io import write_npz
    from ridax.store import StoreError

    path = Path(directory) / SEEDS_FILE
    if path.exists():
        try:
            stored = _read_seeds(directory, info)
        except StoreError as error:
            raise StoreError(f"{error}; delete {path} to rewrite it") from None
        if not np.array_equal(stored, seed_array):
            raise StoreError(f"{path} holds other seeds than the manifest's")
        return
    write_npz(path, {"seeds": np.asarray(seed_array, np.uint32)}, {"format": SEEDS_FORMAT, "version": 1})


# ---------------------------------------------------------------------------- the sweep
def _resolve_config(task):
    from ridax import tasks
    from ridax.engine import VehicleConfig

    if isinstance(task, str):
        return task, tasks.get(task)
    if isinstance(task, VehicleConfig):
        return None, task
    raise ValueError(f"task: expected a task name ({', '.join(sorted(tasks.REGISTRY))}) or a VehicleConfig, "
                     f"got {type(task).__name__}")


def _resolve_devices(devices):
    from ridax.devices import resolve

    return resolve(devices)


def _stored_chunking(out: Path):
    """(chunk_seeds, chunk_points) of the sweep already in `out`, if it is this sweep up to its
    chunking (so a rerun without --chunk-seeds resumes whatever chunking the first run chose)."""
    from ridax.store import StoreError, SweepStore

    if not (out / "manifest.json").is_file():
        return None
    try:
        stored = SweepStore.open(out).config
    except StoreError:
        return None  # create_or_open reports it
    layout = stored.get("chunks") if isinstance(stored, dict) else None
    if not isinstance(layout, dict):
        return None
    try:
        return int(layout["chunk_seeds"]), int(layout["chunk_points"])
    except (KeyError, TypeError, ValueError):
        return None


def _layout(n_seeds: int, n_points: int, chunk_seeds: int, chunk_points: int) -> dict:
    n_seed_chunks = math.ceil(n_seeds / chunk_seeds)
    n_point_chunks = math.ceil(n_points / chunk_points)
    return {"chunk_seeds": chunk_seeds, "chunk_points": chunk_points, "n_seed_chunks": n_seed_chunks,
            "n_point_chunks": n_point_chunks, "n_chunks": n_seed_chunks * n_point_chunks}


def _record(task_name, config, steps, seed_info, grid, layout, shapes) -> dict:
    dtype = _bin_dtype(config.bin_steps)
    arrays = {f: {"dtype": dtype if f in BIN_FIELDS else "int32", "shape": list(shapes[f])} for f in shapes}
    return {
        "kind": SWEEP_KIND, "format": SWEEP_FORMAT, "task": task_name, "vehicle": _describe(config),
        "steps": int(steps), "record": "bins", "bin_steps": int(config.bin_steps),
        "components": list(config.components), "seeds": seed_info,
        "grid": [[name, list(values)] for name, values in grid.items()],  # a list: JSON keeps its order
        "n_points": len(grid_points(grid)), "chunks": layout, "arrays": arrays,
    }


class _Progress:
    """tqdm on stderr: seeds done (x grid points), vehicle-steps per second, time left."""

    def __init__(self, enabled: bool, total: int, initial: int, steps: int, n_points: int):
        self.steps, self.bar, self.done, self.start = steps, None, 0, time.perf_counter()
        if enabled:
            from tqdm.auto import tqdm

            unit = "seed" if n_points == 1 else "seed-point"
            self.bar = tqdm(total=total, initial=initial, unit=unit, unit_scale=True, file=sys.stderr,
                            desc="sweep", dynamic_ncols=True, smoothing=0.1,
                            mininterval=0.5 if sys.stderr.isatty() else 10.0)

    def update(self, runs: int):
        self.done += runs
        if self.bar is not None:
            rate = self.done * self.steps / max(time.perf_counter() - self.start, 1e-9)
            self.bar.set_postfix_str(f"{rate / 1e6:.2f}M vehicle-steps/s", refresh=False)
            self.bar.update(runs)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def _process_info():
    import jax

    return jax.process_index(), jax.process_count()


def sweep(task, seeds, steps: int, grid: Mapping[str, Sequence] | None = None, out=None,
          chunk_seeds: int | None = None, progress: bool = True, devices=None,
          repair: bool = False) -> SweepResult:
    """Run `task` over `seeds` x the `grid` for `steps` steps, chunk by chunk, into `out`.

    Args:
      task: a task name (``ridax.tasks.REGISTRY``) or a :class:`ridax.VehicleConfig`.
      seeds: a count N (seeds 0..N-1) or a 1-D array of integer seeds in [0, 2**32).
      steps: steps per vehicle.
      grid: {hyperparameter name: values} (see :func:`param_names`); None for the defaults.
      out: the sweep directory (created; or resumed when it holds this sweep).
      chunk_seeds: seeds per chunk; default from the sizes (:func:`auto_chunking`), or, on a
        rerun, the chunking stored in `out`.
      progress: show a progress bar on stderr.
      devices: devices to shard each chunk's seeds over: None (all local devices), a count
        (the first N local devices) or a list.
      repair: delete corrupted chunk files and recompute them, instead of refusing.

    Returns a :class:`SweepResult`. Raises ValueError (``ridax.store.StoreError`` for the
    directory) naming the problem, before anything is compiled or written.

    Under ``jax.distributed`` (``jax.process_count() > 1``; every process makes the same call
    with the same `out` on a shared filesystem) process 0 creates or checks the directory,
    every process computes its share of the missing chunks on its local devices, and all
    return once every chunk is stored.
    """
    from ridax import _validate
    from ridax.engine import seeds_array
    from ridax.store import StoreError

    # -- validate everything in plain Python, before compiling or writing
    task_name, config = _resolve_config(task)
    seed_array = seeds_array(seeds)
    steps = _validate.integer("steps", steps, lo=1)
    grid = _normalise_grid(config, grid)
    points = grid_points(grid)
    if out is None:
        raise ValueError("out: a sweep directory is required")
    out = Path(os.fspath(out))
    if out.exists() and not out.is_dir():
        raise StoreError(f"out: {out} exists and is not a directory")
    if chunk_seeds is not None:
        chunk_seeds = _validate.integer("chunk_seeds", chunk_seeds, lo=1)
    devices = _resolve_devices(devices)
    process, n_processes = _process_info()

    shapes, bytes_per_arena = _shapes(config, steps)
    seed_info = _seed_description(seed_array)
    n_seeds, n_points = len(seed_array), len(points)
    stored = _stored_chunking(out) if chunk_seeds is None else None
    chunk_seeds, chunk_points = stored or auto_chunking(n_seeds, n_points, bytes_per_arena, chunk_seeds,
                                                        len(devices), devices[0].platform)
    chunk_seeds, chunk_points = min(chunk_seeds, n_seeds), min(max(1, chunk_points), n_points)
    layout = _layout(n_seeds, n_points, chunk_seeds, chunk_points)
    record = _record(task_name, config, steps, seed_info, grid, layout, shapes)
    grid_params = _grid_params(config, points)

    # -- open the store (process 0), verify what is there
    if n_processes == 1:
        store = _create_or_open(out, record, layout["n_chunks"])
        todo = _todo(store, repair)
        if seed_info["range"] is None:
            _write_seeds(out, seed_array, seed_info)
        mine = todo
    else:
        store, todo = _open_distributed(out, record, layout, seed_array, seed_info, repair, process, n_processes)
        mine = todo[process::n_processes]

    result = _result_from_record(out, store.config)
    pending = set(todo)
    done_runs = sum(_chunk_runs(i, layout, n_seeds, n_points) for i in range(layout["n_chunks"]) if i not in pending)
    bar = _Progress(progress and process == 0, n_seeds * n_points if n_processes == 1 else
                    sum(_chunk_runs(i, layout, n_seeds, n_points) for i in mine),
                    done_runs if n_processes == 1 else 0, steps, n_points)
    try:
        _compute(store, config, steps, seed_array, grid_params, layout, record, mine, devices, bar)
    finally:
        bar.close()

    if n_processes > 1:
        from jax.experimental import multihost_utils

        multihost_utils.sync_global_devices(f"ridax.sweep done {store.config_hash[:16]}")
        status, message = 0, ""
        if process == 0:
            try:
                if _todo(store, repair=False):  # verifies every chunk
                    status, message = 1, f"sweep {out}: chunks are missing after the run"
            except StoreError as error:
                status, message = 1, str(error)
        if int(multihost_utils.broadcast_one_to_all(np.int32(status))) != 0:  # also a barrier
            raise StoreError(message or f"sweep {out}: process 0 found damaged or missing chunks; see its message")
    missing = store.missing()
    if missing:
        raise StoreError(f"sweep {out}: {len(missing)} chunks still missing after the run")
    return result


def _create_or_open(out: Path, record: dict, n_chunks: int):
    from ridax.store import CorruptChunkError, StoreError, SweepStore

    try:
        return SweepStore.create_or_open(out, record, n_chunks, _versions())
    except CorruptChunkError:
        raise
    except StoreError as error:
        raise StoreError(f"{error} -- nothing was changed; give another output directory") from None


def _todo(store, repair: bool) -> list[int]:
    """Missing chunk indices, after verifying the stored ones (CorruptChunkError, or with
    `repair` the damaged files are deleted and returned as missing)."""
    from ridax.store import CorruptChunkError

    try:
        done = set(store.completed(verify=True))
    except CorruptChunkError as error:
        if not repair:
            raise CorruptChunkError(
                f"{error} -- nothing was changed; rerun with --repair (repair=True) to delete and "
                f"recompute the damaged chunk(s)", error.indices, error.paths) from None
        for i in error.indices:
            store.remove_chunk(i)
        done = set(store.completed(verify=True))
    return [i for i in range(store.n_chunks) if i not in done]


def _chunk_runs(i: int, layout: dict, n_seeds: int, n_points: int) -> int:
    block, part = divmod(i, layout["n_seed_chunks"])
    n = min(layout["chunk_seeds"], n_seeds - part * layout["chunk_seeds"])
    g = min(layout["chunk_points"], n_points - block * layout["chunk_points"])
    return n * g


def _open_distributed(out, record, layout, seed_array, seed_info, repair, process, n_processes):
    """Process 0 creates/checks the store; every process learns the missing chunks from it."""
    from jax.experimental import multihost_utils

    from ridax.store import StoreError, SweepStore, config_hash

    n_chunks = layout["n_chunks"]
    status, message, todo_mask = 0, "", np.zeros(n_chunks, np.int32)
    if process == 0:
        try:
            store = _create_or_open(out, record, n_chunks)
            todo = _todo(store, repair)
            if seed_info["range"] is None:
                _write_seeds(out, seed_array, seed_info)
            todo_mask[todo] = 1
        except ValueError as error:
            status, message = 1, str(error)
    status_all = multihost_utils.broadcast_one_to_all(np.int32(status))
    todo_mask = np.asarray(multihost_utils.broadcast_one_to_all(todo_mask))
    if int(status_all) != 0:
        if process == 0:
            raise StoreError(message)
        raise StoreError(f"process 0 refused the sweep directory {out}; see its error message")
    try:
        store = SweepStore.open(out) if process != 0 else store
        ok = store.config_hash == config_hash(record)
        message = "" if ok else f"{out} as seen by process {process} holds another sweep (a shared filesystem is needed)"
    except StoreError as error:
        ok, message = False, f"process {process}: {error} (a shared filesystem is needed)"
    oks = np.asarray(multihost_utils.process_allgather(np.int32(ok)))
    if not oks.all():
        raise StoreError(message or f"process(es) {np.flatnonzero(oks == 0).tolist()} cannot see the sweep "
                                    f"directory {out}; a shared filesystem is needed")
    return store, [int(i) for i in np.flatnonzero(todo_mask)]


def _compute(store, config, steps, seed_array, grid_params, layout, record, chunks, devices, bar):
    """Run and store `chunks`, dispatching chunk k + 1 before storing chunk k."""
    if not chunks:
        return
    import jax

    from ridax.devices import shard_seeds
    from ridax.engine import _compiled_grid

    batched = _compiled_grid(config, steps, "bins")
    chunk_seeds, chunk_points = layout["chunk_seeds"], layout["chunk_points"]
    n_points = jax.tree.leaves(grid_params)[0].shape[0] if jax.tree.leaves(grid_params) else 1
    fields = list(record["arrays"])
    dtypes = {f: np.dtype(record["arrays"][f]["dtype"]) for f in fields}
    blocks = {}

    def params_block(block):
        if block not in blocks:
            index = np.arange(block * chunk_points, (block + 1) * chunk_points)
            index = np.minimum(index, n_points - 1)  # pad the last block by repeating its last point
            params = jax.tree.map(lambda a: a[index], grid_params)
            sharding = None
            if len(devices) > 1:
                mesh = jax.sharding.Mesh(np.array(devices), ("seeds",))
                sharding = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec())
            blocks.clear()
            blocks[block] = (jax.device_put(params, sharding if sharding is not None else devices[0]),
                             np.unique(index))
        return blocks[block]

    def dispatch(i):
        block, part = divmod(i, layout["n_seed_chunks"])
        s0 = part * chunk_seeds
        seeds = seed_array[s0:s0 + chunk_seeds]
        padded = np.concatenate([seeds, np.repeat(seeds[-1:], chunk_seeds - len(seeds))])
        params, points = params_block(block)
        out = batched(shard_seeds(padded, devices), params)
        return i, seeds, points, {f: getattr(out, f) for f in fields}

    def finish(item):
        i, seeds, points, arrays = item
        n, g = len(seeds), len(points)
        host = {f: np.asarray(jax.device_get(a))[:g, :n] for f, a in arrays.items()}
        chunk = {"seeds": seeds.astype(np.uint32), "points": points.astype(np.int32)}
        for f, a in host.items():
            if dtypes[f] != a.dtype and (a.min(initial=0) < np.iinfo(dtypes[f]).min
                                         or a.max(initial=0) > np.iinfo(dtypes[f]).max):
                raise RuntimeError(f"{f} does not fit {dtypes[f]} (a bug: bins hold at most bin_steps)")
            chunk[f] = a.astype(dtypes[f])
        store.write_chunk(i, chunk)
        bar.update(n * g)

    pending = None
    for i in chunks:
        item = dispatch(i)
        if pending is not None:
            finish(pending)
        pending = item
    finish(pending)


class _CallableModule(types.ModuleType):
    """Makes ``ridax.sweep(...)`` call :func:`sweep` while ``ridax.sweep.param_names`` etc. work."""

    def __call__(self, *args, **kwargs):
        return sweep(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
