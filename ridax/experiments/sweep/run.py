"""The sweep itself: :func:`sweep` validates, opens (or creates) the store, finds the chunks
still to do (also under ``jax.distributed``) and computes them."""

from __future__ import annotations

import contextlib

import os
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from ridax.experiments.sweep.chunking import _chunk_runs, _layout, _shapes, _stored_chunking, auto_chunking
from ridax.runner.params import _grid_params, _normalise_grid, grid_points
from ridax.experiments.sweep.manifest import _record, _seed_description, _versions
from ridax.runner.progress import _Progress
from ridax.experiments.sweep.result import SweepResult, _result_from_record, _write_seeds


def _resolve_config(task):
    from ridax.experiments import tasks
    from ridax.runner.engine import VehicleConfig

    if isinstance(task, str):
        return task, tasks.get(task)
    if isinstance(task, VehicleConfig):
        return None, task
    raise ValueError(
        f"task: expected a task name ({', '.join(sorted(tasks.REGISTRY))}) or a VehicleConfig, "
        f"got {type(task).__name__}"
    )


def _resolve_devices(devices):
    from ridax.runner.devices import resolve

    return resolve(devices)


def _process_info():
    import jax

    return jax.process_index(), jax.process_count()


def sweep(
    task,
    seeds,
    steps: int | None = None,
    grid: Mapping[str, Sequence] | None = None,
    out=None,
    chunk_seeds: int | None = None,
    progress: bool = True,
    devices=None,
    repair: bool = False,
    allow_version_change: bool = False,
) -> SweepResult:
    """Run `task` over `seeds` x the `grid` for `steps` steps, chunk by chunk, into `out`.

    Args:
      task: a task name (``ridax.tasks.REGISTRY``) or a :class:`ridax.VehicleConfig`.
      seeds: a count N (seeds 0..N-1) or a 1-D array of integer seeds in [0, 2**32).
      steps: steps per vehicle; default the task's own protocol length (100, or every leg's cap
        of task 2's legs).
      grid: {hyperparameter name: values} (see :func:`param_names`); None for the defaults.
      out: the sweep directory (created; or resumed when it holds this sweep).
      chunk_seeds: seeds per chunk; default from the sizes (:func:`auto_chunking`), or, on a
        rerun, the chunking stored in `out`.
      progress: show a progress bar on stderr.
      devices: devices to shard each chunk's seeds over: None (all local devices), a count
        (the first N local devices) or a list.
      repair: delete corrupted chunk files and recompute them, instead of refusing.
      allow_version_change: resume a sweep that other versions (ridax's source hash, jax,
        numpy, ...) wrote, instead of refusing (its chunks may then differ in their bits).

    One process writes a sweep directory at a time: a second is refused (``StoreError``,
    naming it), and a lock left by a killed process is taken over.

    Returns a :class:`SweepResult`. Raises ValueError (``ridax.store.StoreError`` for the
    directory) naming the problem, before anything is compiled or written.

    Under ``jax.distributed`` (``jax.process_count() > 1``; every process makes the same call
    with the same `out` on a shared filesystem) process 0 creates or checks the directory,
    every process computes its share of the missing chunks on its local devices, and all
    return once every chunk is stored.
    """
    from ridax import _validate
    from ridax.runner.engine import MAX_STEPS, seeds_array
    from ridax.io.store import StoreError

    # -- validate everything in plain Python, before compiling or writing
    task_name, config = _resolve_config(task)
    seed_array = seeds_array(seeds)
    steps = _validate.integer("steps", config.protocol_steps if steps is None else steps, lo=1, hi=MAX_STEPS)
    grid = _normalise_grid(config, grid)
    points = grid_points(grid)
    from ridax.runner.engine import generalised

    config = generalised(config, {name.split(".", 1)[1] for name in grid if name.startswith("learner.")})
    if out is None:
        raise ValueError("out: a sweep directory is required")
    if not isinstance(out, (str, os.PathLike)) or os.fspath(out) in ("", b""):
        raise ValueError(f"out: expected a sweep directory path, got {out!r}")
    for field, value in (("progress", progress), ("repair", repair), ("allow_version_change", allow_version_change)):
        _validate.flag(field, value)
    out = Path(os.fspath(out))
    if out.exists() and not out.is_dir():
        raise StoreError(f"out: {out} exists and is not a directory")
    if chunk_seeds is not None:
        chunk_seeds = _validate.integer("chunk_seeds", chunk_seeds, lo=1)
    from ridax.runner.engine import usable_devices

    devices = usable_devices(config, _resolve_devices(devices))
    process, n_processes = _process_info()

    shapes, bytes_per_arena = _shapes(config, steps)
    seed_info = _seed_description(seed_array)
    n_seeds, n_points = len(seed_array), len(points)
    stored = _stored_chunking(out) if chunk_seeds is None else None
    chunk_seeds, chunk_points = stored or auto_chunking(
        n_seeds, n_points, bytes_per_arena, chunk_seeds, len(devices), devices[0].platform
    )
    chunk_seeds, chunk_points = min(chunk_seeds, n_seeds), min(max(1, chunk_points), n_points)
    layout = _layout(n_seeds, n_points, chunk_seeds, chunk_points)
    record = _record(task_name, config, steps, seed_info, grid, layout, shapes)
    grid_params = _grid_params(config, points)
    from ridax.runner.faults import check_schedule

    check_schedule(config, steps, grid_params)
    from ridax.runner.engine import warn_divergence

    warn_divergence(config, grid_params)

    # -- open the store (process 0), verify what is there
    with contextlib.ExitStack() as held:
        if n_processes == 1:
            store = _create_or_open(out, record, layout["n_chunks"], allow_version_change)
            held.enter_context(store.lock())
            todo = _todo(store, repair)
            if seed_info["range"] is None:
                _write_seeds(out, seed_array, seed_info)
            mine = todo
        else:
            store, todo = _open_distributed(
                out, record, layout, seed_array, seed_info, repair, process, n_processes, allow_version_change
            )
            mine = todo[process::n_processes]
        result = _result_from_record(out, store.config)
        pending = set(todo)
        done_runs = sum(
            _chunk_runs(i, layout, n_seeds, n_points) for i in range(layout["n_chunks"]) if i not in pending
        )
        bar = _Progress(
            progress and process == 0,
            n_seeds * n_points if n_processes == 1 else sum(_chunk_runs(i, layout, n_seeds, n_points) for i in mine),
            done_runs if n_processes == 1 else 0,
            steps,
            n_points,
        )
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


def _create_or_open(out: Path, record: dict, n_chunks: int, allow_version_change: bool = False):
    from ridax.io.store import CorruptChunkError, StoreError, SweepStore, VersionChangeError

    try:
        return SweepStore.create_or_open(out, record, n_chunks, _versions(), allow_version_change)
    except (CorruptChunkError, VersionChangeError):
        raise
    except StoreError as error:
        raise StoreError(f"{error} -- nothing was changed; give another output directory") from None


def _todo(store, repair: bool) -> list[int]:
    """Missing chunk indices, after verifying the stored ones (CorruptChunkError, or with
    `repair` the damaged files are deleted and returned as missing)."""
    from ridax.io.store import CorruptChunkError

    try:
        done = set(store.completed(verify=True))
    except CorruptChunkError as error:
        if not repair:
            raise CorruptChunkError(
                f"{error} -- nothing was changed; rerun with --repair (repair=True) to delete and "
                f"recompute the damaged chunk(s)",
                error.indices,
                error.paths,
            ) from None
        for i in error.indices:
            store.remove_chunk(i)
        done = set(store.completed(verify=True))
    return [i for i in range(store.n_chunks) if i not in done]


def _open_distributed(out, record, layout, seed_array, seed_info, repair, process, n_processes, allow_version_change):
    """Process 0 creates/checks the store; every process learns the missing chunks from it."""
    from jax.experimental import multihost_utils

    from ridax.io.store import StoreError, SweepStore, config_hash

    n_chunks = layout["n_chunks"]
    status, message, todo_mask = 0, "", np.zeros(n_chunks, np.int32)
    if process == 0:
        try:
            store = _create_or_open(out, record, n_chunks, allow_version_change)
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
        message = (
            "" if ok else f"{out} as seen by process {process} holds another sweep (a shared filesystem is needed)"
        )
    except StoreError as error:
        ok, message = False, f"process {process}: {error} (a shared filesystem is needed)"
    oks = np.asarray(multihost_utils.process_allgather(np.int32(ok)))
    if not oks.all():
        raise StoreError(
            message
            or f"process(es) {np.flatnonzero(oks == 0).tolist()} cannot see the sweep "
            f"directory {out}; a shared filesystem is needed"
        )
    return store, [int(i) for i in np.flatnonzero(todo_mask)]


def _compute(store, config, steps, seed_array, grid_params, layout, record, chunks, devices, bar):
    """Run and store `chunks`, dispatching chunk k + 1 before storing chunk k."""
    if not chunks:
        return
    import jax

    from ridax.runner.devices import shard_seeds
    from ridax.runner.engine import _compiled_grid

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
            blocks[block] = (jax.device_put(params, sharding if sharding is not None else devices[0]), np.unique(index))
        return blocks[block]

    def dispatch(i):
        block, part = divmod(i, layout["n_seed_chunks"])
        s0 = part * chunk_seeds
        seeds = seed_array[s0 : s0 + chunk_seeds]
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
            if dtypes[f] != a.dtype and (
                a.min(initial=0) < np.iinfo(dtypes[f]).min or a.max(initial=0) > np.iinfo(dtypes[f]).max
            ):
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
