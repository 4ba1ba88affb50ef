"""How a sweep is cut into chunks: per-arena shapes (:func:`_shapes`), :func:`auto_chunking`,
the chunking already stored in a directory, the chunk layout and the runs in a chunk."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ridax.experiments.sweep.manifest import BIN_FIELDS, EXTRA_FIELDS, OLDER_FORMATS, SWEEP_FORMAT, SWEEP_KIND
from ridax.runner.devices import arenas_per_chunk

#: The memory a chunk may use per device (working set estimated as WORKING_FACTOR x the
#: carried state plus the bins, two chunks in flight).
CHUNK_MEMORY_PER_DEVICE = 1 << 30
WORKING_FACTOR = 4
SEED_ALIGN = 64


def _shapes(config, steps: int) -> tuple[dict, int]:
    """Per-arena output shapes of the stored fields and the bytes of one arena (state + outputs)."""
    import jax
    import jax.numpy as jnp

    from ridax.runner.engine import make_run_one

    out = jax.eval_shape(make_run_one(config, steps, "bins"), jax.ShapeDtypeStruct((), jnp.uint32), config.params())
    nbytes = sum(int(np.prod(x.shape)) * np.dtype(x.dtype).itemsize for x in jax.tree.leaves(out))
    shapes = {f: tuple(getattr(out, f).shape) for f in BIN_FIELDS}
    for f in EXTRA_FIELDS:
        if getattr(out, f, None) is not None:
            shapes[f] = tuple(getattr(out, f).shape)
    return shapes, nbytes


def auto_chunking(
    n_seeds: int,
    n_points: int,
    bytes_per_arena: int,
    chunk_seeds: int | None = None,
    n_devices: int = 1,
    platform: str = "cpu",
) -> tuple[int, int]:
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
    target = arenas_per_chunk(platform, n_devices)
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


def _stored_chunking(out: Path):
    """(chunk_seeds, chunk_points) of the sweep already in `out`, if it is this sweep up to its
    chunking (so a rerun without --chunk-seeds resumes whatever chunking the first run chose)."""
    from ridax.io.store import StoreError, SweepStore

    if not (out / "manifest.json").is_file():
        return None
    try:
        stored = SweepStore.open(out).config
    except StoreError:
        return None  # create_or_open reports it
    if isinstance(stored, dict) and stored.get("kind") == SWEEP_KIND and stored.get("format") != SWEEP_FORMAT:
        why = OLDER_FORMATS.get(stored.get("format"), "this ridax does not read it")
        raise StoreError(
            f"{out} holds a sweep of format {stored.get('format')!r}, and this ridax writes format {SWEEP_FORMAT}: "
            f"{why}; sweep into a new directory (its stored arrays still load with ridax.sweep.open_sweep)"
        )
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
    return {
        "chunk_seeds": chunk_seeds,
        "chunk_points": chunk_points,
        "n_seed_chunks": n_seed_chunks,
        "n_point_chunks": n_point_chunks,
        "n_chunks": n_seed_chunks * n_point_chunks,
    }


def _chunk_runs(i: int, layout: dict, n_seeds: int, n_points: int) -> int:
    block, part = divmod(i, layout["n_seed_chunks"])
    n = min(layout["chunk_seeds"], n_seeds - part * layout["chunk_seeds"])
    g = min(layout["chunk_points"], n_points - block * layout["chunk_points"])
    return n * g
