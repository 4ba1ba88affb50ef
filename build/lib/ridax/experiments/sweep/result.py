"""A stored sweep: :class:`SweepResult` (what was swept, a loader for the arrays),
:func:`open_sweep`, and the explicit seed list (``seeds.npz``) read and written."""

from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path
from typing import Sequence

import numpy as np

from ridax.runner.params import grid_points
from ridax.experiments.sweep.manifest import SWEEP_KIND

SEEDS_FILE = "seeds.npz"
SEEDS_FORMAT = "ridax-sweep-seeds"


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
        from ridax.io.store import SweepStore

        return SweepStore.open(self.directory)

    @property
    def fields(self) -> list[str]:
        return list(self.record["arrays"])

    def load(self, keys: Sequence[str] | None = None, dtype=None) -> dict[str, np.ndarray]:
        """The stored arrays, grid axis first: ``collisions_per_bin`` [G, S, B], ...; ``seeds``
        [S]. Only the chunks' arrays ``keys`` are read, each verified against its own checksum;
        missing chunks raise StoreError.
        `dtype` (e.g. np.int32) casts the counts; by default they keep the stored dtype."""
        from ridax.io.store import StoreError

        store = self.store
        keys = list(["seeds"] + self.fields if keys is None else keys)
        unknown = [k for k in keys if k not in self.record["arrays"] and k != "seeds"]
        if unknown:
            raise StoreError(f"load: unknown arrays {unknown}; stored: {['seeds'] + self.fields}")
        missing = store.missing()
        if missing:
            raise StoreError(
                f"sweep {self.directory} is incomplete: {len(missing)} of {store.n_chunks} "
                f"chunks missing; rerun the sweep to complete it"
            )
        layout = self.record["chunks"]
        n_points, n_seeds = len(self.points), len(self.seeds)
        out = {}
        for k in keys:
            if k == "seeds":
                out[k] = np.empty(n_seeds, np.uint32)
                continue
            spec = self.record["arrays"][k]
            out[k] = np.empty((n_points, n_seeds, *spec["shape"]), dtype or spec["dtype"])
        wanted = sorted({"seeds", "points", *keys})
        for i in range(store.n_chunks):
            chunk = store.read_chunk(i, wanted)
            block, part = divmod(i, layout["n_seed_chunks"])
            s0 = part * layout["chunk_seeds"]
            n = len(chunk["seeds"])
            points = chunk["points"]
            if s0 + n > n_seeds or points.min(initial=0) < 0 or points.max(initial=0) >= n_points:
                raise StoreError(f"chunk {i} of {self.directory} does not fit the sweep's layout")
            for k in keys:
                if k == "seeds":
                    out[k][s0 : s0 + n] = chunk["seeds"]
                else:
                    out[k][points, s0 : s0 + n] = chunk[k]
        return out

    def to_xarray(self, keys: Sequence[str] | None = None):
        """The stored arrays (``keys``, default all) as an ``xarray.Dataset`` with dimensions
        ``grid`` (each grid parameter a coordinate), ``seed``, ``bin`` and, where they apply,
        ``component`` and ``leg`` (:func:`ridax.analysis.to_xarray`)."""
        from ridax.runner import analysis

        arrays = self._arrays(keys)
        return analysis.to_xarray(
            arrays, self.seeds, self.points, self.record["components"], self.record["bin_steps"]
        ).assign_attrs(task=self.task or "", steps=self.steps, directory=str(self.directory))

    def to_dataframe(self, keys: Sequence[str] | None = None):
        """One row per (grid point, seed): the grid parameters, ``seed``, and each stored array
        summed over its bins (``collisions``, ``control[DA]``, ...; :func:`ridax.analysis.to_dataframe`)."""
        from ridax.runner import analysis

        return analysis.to_dataframe(self._arrays(keys), self.seeds, self.points, self.record["components"])

    def _arrays(self, keys) -> dict:
        from ridax.runner import analysis

        analysis._need("pandas")  # before reading anything
        return {k: v for k, v in self.load(keys).items() if k != "seeds"}

    def totals(self) -> np.ndarray:
        """int32 [G, S]: collisions per seed over the whole run, summed chunk by chunk (memory
        O(G x S), not O(G x S x B))."""
        from ridax.io.store import StoreError

        store = self.store
        if store.missing():
            raise StoreError(f"sweep {self.directory} is incomplete; rerun the sweep to complete it")
        layout = self.record["chunks"]
        out = np.zeros((len(self.points), len(self.seeds)), np.int32)
        for i in range(store.n_chunks):
            chunk = store.read_chunk(i, ("collisions_per_bin", "points", "seeds"))
            s0 = (i % layout["n_seed_chunks"]) * layout["chunk_seeds"]
            out[chunk["points"], s0 : s0 + len(chunk["seeds"])] = chunk["collisions_per_bin"].sum(-1, dtype=np.int32)
        return out


def _result_from_record(directory: Path, record: dict) -> SweepResult:
    from ridax.io.store import StoreError

    seeds_info = record["seeds"]
    if seeds_info.get("range"):
        start, stop = seeds_info["range"]
        seeds = np.arange(start, stop, dtype=np.uint32)
    else:
        seeds = _read_seeds(directory, seeds_info)
    if hashlib.sha256(np.ascontiguousarray(seeds, "<u4").tobytes()).hexdigest() != seeds_info["sha256"]:
        raise StoreError(f"the seeds of {directory} do not match the manifest's checksum")
    grid = {name: list(values) for name, values in record["grid"]}
    return SweepResult(
        directory=Path(directory),
        task=record.get("task"),
        steps=int(record["steps"]),
        seeds=seeds,
        grid=grid,
        points=grid_points(grid),
        record=record,
    )


def open_sweep(directory) -> SweepResult:
    """A :class:`SweepResult` for an existing sweep directory (complete or not)."""
    from ridax.io.store import StoreError, SweepStore

    store = SweepStore.open(directory)
    if store.config.get("kind") != SWEEP_KIND:
        raise StoreError(f"{directory} is a sweep store but not a ridax.sweep directory")
    return _result_from_record(Path(directory), store.config)


def _read_seeds(directory: Path, info: dict) -> np.ndarray:
    from ridax.io.files import NpzReader
    from ridax.io.store import StoreError

    path = Path(directory) / SEEDS_FILE
    if not path.is_file():
        raise StoreError(f"{path} is missing (the sweep's explicit seed list)")
    with NpzReader(path, StoreError, SEEDS_FORMAT, (1,)) as reader:
        seeds = reader.read_all()["seeds"]
    if len(seeds) != info["count"]:
        raise StoreError(f"{path} holds {len(seeds)} seeds, the manifest {info['count']}")
    return seeds.astype(np.uint32)


def _write_seeds(directory: Path, seed_array: np.ndarray, info: dict) -> None:
    from ridax.io.files import write_npz
    from ridax.io.store import StoreError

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
