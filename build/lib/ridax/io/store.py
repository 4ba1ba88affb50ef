"""A chunked, resumable result store for long seed sweeps.

A sweep directory holds ``manifest.json`` (written once, atomically, self-checksummed:
marker ``"ridax-sweep"``, config, config hash, versions, ``n_chunks``) and
``chunks/chunk_00000.npz``, ... one per completed chunk, each written atomically and
carrying an embedded SHA-256 (see :mod:`ridax._io`). A process killed at any moment
(Ctrl-C, ``kill -9``) leaves only complete chunks plus, at worst, a hidden temp file that
is ignored and cleaned up later. One writer per sweep directory: :meth:`SweepStore.lock`
refuses a second process (naming it) and takes over a lock left by a killed one.

    store = SweepStore.create_or_open("runs/sweep1", config, n_chunks=100, versions=vers)
    for i in store.missing():
        store.write_chunk(i, run_chunk(i))
    results = store.read_all()
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import re
import socket
import warnings
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ridax.io.files import NpzReader, atomic_write, fsync_dir, is_temp_for, json_normalize, sha256_json, write_npz

__all__ = [
    "StoreError",
    "CorruptChunkError",
    "LockedError",
    "VersionChangeError",
    "SweepStore",
    "config_hash",
    "FORMAT",
    "VERSION",
]

FORMAT = "ridax-sweep"
CHUNK_FORMAT = "ridax-sweep-chunk"
VERSION = 1
MANIFEST = "manifest.json"
LOCK = ".lock"
CHUNK_DIR = "chunks"
_CHUNK_RE = re.compile(r"chunk_(\d+)\.npz")
#: The config ``kind`` of a :func:`ridax.sweep.sweep` directory (``ridax.sweep.SWEEP_KIND``): its
#: chunks are blocks of a [grid points, seeds, ...] layout (see :meth:`SweepStore.read_all`).
SWEEP_KIND = "ridax.sweep"


class StoreError(ValueError):
    """A sweep directory cannot be used as asked; the message names the problem."""


class VersionChangeError(StoreError):
    """The sweep directory was written by other versions of ridax or its numerics."""


class LockedError(StoreError):
    """Another live process holds the sweep directory's lock."""


class CorruptChunkError(StoreError):
    """One or more chunk files are truncated, corrupted or foreign. ``indices`` and
    ``paths`` name them; the caller may :meth:`SweepStore.remove_chunk` and recompute."""

    def __init__(self, message: str, indices: Iterable[int] = (), paths: Iterable[Path] = ()):
        super().__init__(message)
        self.indices, self.paths = list(indices), list(paths)


def config_hash(config: Mapping[str, Any]) -> str:
    """SHA-256 of the canonical JSON of ``config``."""
    return sha256_json(json_normalize(dict(config)))


def _short(v: Any, n: int = 60) -> str:
    r = repr(v)
    return r if len(r) <= n else r[: n - 3] + "..."


_MISSING = object()


def _config_diff(old: Any, new: Any, prefix: str = "") -> list[str]:
    """Dotted key paths where two JSON-normalised configs differ, with both values (lists of
    one length are compared item by item, their indices in the path)."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for k in sorted(set(old) | set(new), key=str):
            out += _config_diff(old.get(k, _MISSING), new.get(k, _MISSING), f"{prefix}{k}.")
        return out
    if isinstance(old, list) and isinstance(new, list) and len(old) == len(new) and old != new:
        return [line for i, (a, b) in enumerate(zip(old, new)) for line in _config_diff(a, b, f"{prefix}{i}.")]
    if old == new and type(old) is type(new):
        return []
    fmt = lambda v: "<absent>" if v is _MISSING else _short(v)  # noqa: E731
    return [f"{prefix[:-1] or '<root>'} (stored {fmt(old)}, given {fmt(new)})"]


class SweepStore:
    """Handle on a sweep directory; build one with :meth:`create_or_open` or :meth:`open`."""

    def __init__(self, directory: Path, manifest: dict):
        self.directory = Path(directory)
        self.manifest = manifest
        self.config: dict = manifest["config"]
        self.config_hash: str = manifest["config_hash"]
        self.n_chunks: int = manifest["n_chunks"]
        self.versions: dict = manifest["versions"]

    def __repr__(self) -> str:
        return f"SweepStore({str(self.directory)!r}, n_chunks={self.n_chunks}, config_hash={self.config_hash[:12]})"

    # ------------------------------------------------------------------ opening
    @classmethod
    def create_or_open(
        cls,
        directory: str | os.PathLike,
        config: Mapping[str, Any],
        n_chunks: int,
        versions: Mapping[str, Any],
        allow_version_change: bool = False,
    ) -> "SweepStore":
        """Create a sweep in ``directory``, or reopen the one there if its config hash matches.

        Refuses with :class:`StoreError` if the directory holds a sweep of another config or
        chunk count, unrelated files but no manifest, or a corrupted manifest. A sweep written
        under other ``versions`` (ridax's source hash, jax, jaxlib, numpy, Python) is refused
        too, since its chunks and the new ones could differ in their bits; with
        ``allow_version_change`` it only warns.
        """
        d = Path(directory)
        if not isinstance(n_chunks, (int, np.integer)) or isinstance(n_chunks, bool) or n_chunks < 1:
            raise StoreError(f"n_chunks must be a positive int, got {n_chunks!r}")
        try:
            cfg, vers = json_normalize(dict(config)), json_normalize(dict(versions))
        except (TypeError, ValueError) as e:
            raise StoreError(f"config and versions must be JSON-serialisable dicts: {e}") from e
        h = sha256_json(cfg)

        if d.exists() and not d.is_dir():
            raise StoreError(f"sweep path {d} exists and is not a directory")
        if (d / MANIFEST).exists():
            store = cls.open(d)
            if store.config_hash != h:
                diff = _config_diff(store.config, cfg)
                raise StoreError(
                    f"{d} holds a sweep with a different config (hash {store.config_hash[:12]} "
                    f"vs {h[:12]}); differing keys: " + "; ".join(diff or ["<none found>"])
                )
            if store.n_chunks != int(n_chunks):
                raise StoreError(
                    f"{d} holds this config's sweep with n_chunks={store.n_chunks}, asked for n_chunks={n_chunks}"
                )
            if store.versions != vers:
                diff = "; ".join(_config_diff(store.versions, vers))
                if not allow_version_change:
                    raise VersionChangeError(
                        f"{d} was written by other versions ({diff}); resuming would mix chunks made by "
                        "different code: give --allow-version-change (allow_version_change=True) to resume anyway"
                    )
                warnings.warn(f"reopening sweep {d} with different versions: {diff}", stacklevel=2)
            (d / CHUNK_DIR).mkdir(exist_ok=True)
            store._clean_temps()
            return store

        if d.exists():
            entries = list(d.iterdir())
            stray = [e for e in entries if not is_temp_for(e, MANIFEST)]
            if stray:
                names = ", ".join(sorted(e.name for e in stray)[:5])
                raise StoreError(
                    f"{d} is not empty but holds no {MANIFEST} (found: {names}"
                    f"{', ...' if len(stray) > 5 else ''}); refusing to use it as a sweep directory"
                )
            for e in entries:  # leftovers of a creation killed mid-write
                e.unlink(missing_ok=True)
        else:
            d.mkdir(parents=True)
            fsync_dir(d.parent)

        manifest = {
            "format": FORMAT,
            "version": VERSION,
            "config": cfg,
            "config_hash": h,
            "n_chunks": int(n_chunks),
            "versions": vers,
            "created": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
            "chunk_pattern": f"{CHUNK_DIR}/chunk_{{:05d}}.npz",
        }
        manifest["manifest_sha256"] = sha256_json(manifest)
        text = json.dumps(manifest, indent=2, sort_keys=True) + "\n"
        atomic_write(d / MANIFEST, lambda f: f.write(text.encode()))
        (d / CHUNK_DIR).mkdir(exist_ok=True)
        fsync_dir(d)
        return cls(d, manifest)

    @classmethod
    def open(cls, directory: str | os.PathLike) -> "SweepStore":
        """Open an existing sweep without checking its config (e.g. to read results)."""
        d = Path(directory)
        mpath = d / MANIFEST
        if not mpath.is_file():
            raise StoreError(f"{d} holds no sweep ({MANIFEST} not found)")
        try:
            manifest = json.loads(mpath.read_bytes().decode("utf-8"))
        except (ValueError, UnicodeDecodeError) as e:
            raise StoreError(f"manifest {mpath} is truncated or corrupted (invalid JSON: {e})") from e
        if not isinstance(manifest, dict) or manifest.get("format") != FORMAT:
            raise StoreError(
                f"{mpath} is not a ridax sweep manifest (no {FORMAT!r} marker); "
                f"{d} looks like an output directory of something else"
            )
        body = {k: v for k, v in manifest.items() if k != "manifest_sha256"}
        if manifest.get("manifest_sha256") != sha256_json(body):
            raise StoreError(f"manifest {mpath} is corrupted (checksum mismatch)")
        if manifest.get("version") != VERSION:
            raise StoreError(
                f"manifest {mpath} has unsupported format version {manifest.get('version')!r} "
                f"(this ridax reads version {VERSION})"
            )
        return cls(d, manifest)

    # ------------------------------------------------------------------ the writer's lock
    @contextlib.contextmanager
    def lock(self):
        """Hold the directory's writer lock (``.lock``: pid, host, start time) while inside.

        Raises :class:`LockedError` naming the other process when a live one holds it. A lock
        whose process is gone (killed: ``kill -9``, a crash) on this host is taken over."""
        path = self.directory / LOCK
        me = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "started": _dt.datetime.now().isoformat(timespec="seconds"),
        }
        for _ in range(3):
            try:
                fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                holder = _read_lock(path)
                if holder is not None and _alive(holder):
                    raise LockedError(
                        f"{self.directory} is being written by process {holder['pid']} on {holder['host']} "
                        f"(since {holder.get('started', '?')}); one writer per sweep directory"
                    ) from None
                path.unlink(missing_ok=True)  # stale: its process is gone (or the file is unreadable)
                continue
            with os.fdopen(fd, "w") as f:
                json.dump(me, f)
            break
        else:
            raise LockedError(f"{self.directory}: could not take the writer lock {path}")
        try:
            yield self
        finally:
            if _read_lock(path) == me:
                path.unlink(missing_ok=True)

    # ------------------------------------------------------------------ chunks
    @property
    def chunk_dir(self) -> Path:
        return self.directory / CHUNK_DIR

    def chunk_path(self, i: int) -> Path:
        return self.chunk_dir / f"chunk_{i:05d}.npz"

    def _index(self, i: Any) -> int:
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)) or not 0 <= i < self.n_chunks:
            raise StoreError(f"chunk index must be an int in [0, {self.n_chunks}), got {i!r}")
        return int(i)

    def _clean_temps(self) -> None:
        """Remove temp files left by writes that were killed (single-writer assumption)."""
        for base, prefix in ((self.directory, f".{MANIFEST}."), (self.chunk_dir, ".chunk_")):
            if base.is_dir():
                for p in base.iterdir():
                    if p.name.startswith(prefix) and p.name.endswith(".tmp"):
                        p.unlink(missing_ok=True)

    def write_chunk(self, i: int, arrays: Mapping[str, np.ndarray]) -> Path:
        """Atomically write chunk ``i`` (replacing any previous one) from named arrays."""
        i = self._index(i)
        if not isinstance(arrays, Mapping) or not arrays:
            raise StoreError("arrays must be a non-empty dict of name -> array")
        if not all(isinstance(k, str) and k for k in arrays):
            raise StoreError(f"array names must be non-empty strings, got {list(arrays)}")
        header = {"format": CHUNK_FORMAT, "version": VERSION, "chunk": i, "config_hash": self.config_hash}
        self.chunk_dir.mkdir(exist_ok=True)
        try:
            return write_npz(self.chunk_path(i), {k: np.asarray(a) for k, a in arrays.items()}, header)
        except ValueError as e:
            raise StoreError(f"cannot write chunk {i} of {self.directory}: {e}") from e

    def read_chunk(self, i: int, keys: Iterable[str] | None = None) -> dict[str, np.ndarray]:
        """Read and verify chunk ``i`` (only the arrays ``keys``, each against its own
        checksum, if given); :class:`CorruptChunkError` if it is damaged or foreign."""
        i = self._index(i)
        p = self.chunk_path(i)
        if not p.exists():
            raise StoreError(f"chunk {i} of sweep {self.directory} is missing ({p})")
        try:
            with NpzReader(p, StoreError, CHUNK_FORMAT, (VERSION,)) as r:
                if r.header.get("chunk") != i or r.header.get("config_hash") != self.config_hash:
                    raise StoreError(
                        f"{p} belongs to another chunk or sweep (chunk {r.header.get('chunk')!r}, "
                        f"config hash {str(r.header.get('config_hash'))[:12]})"
                    )
                return r.read_all() if keys is None else r.read(keys)
        except CorruptChunkError:
            raise
        except StoreError as e:
            raise CorruptChunkError(f"corrupted chunk file {p}: {e}", [i], [p]) from e

    def completed(self, verify: bool = True) -> list[int]:
        """Indices of chunks present, sorted. With ``verify`` each is read and checksummed and
        a :class:`CorruptChunkError` naming every bad file is raised. Temp files are removed."""
        self._clean_temps()
        if not self.chunk_dir.is_dir():
            return []
        found = []
        for p in self.chunk_dir.iterdir():
            m = _CHUNK_RE.fullmatch(p.name)
            if m and int(m.group(1)) < self.n_chunks and p.name == self.chunk_path(int(m.group(1))).name:
                found.append(int(m.group(1)))
        found.sort()
        if verify:
            bad: list[CorruptChunkError] = []
            for i in found:
                try:
                    self.read_chunk(i)
                except CorruptChunkError as e:
                    bad.append(e)
            if bad:
                raise CorruptChunkError(
                    f"{len(bad)} corrupted chunk file(s) in {self.chunk_dir}: " + "; ".join(str(e) for e in bad),
                    [j for e in bad for j in e.indices],
                    [q for e in bad for q in e.paths],
                )
        return found

    def missing(self, verify: bool = False) -> list[int]:
        """Indices of chunks not yet written, sorted."""
        done = set(self.completed(verify=verify))
        return [i for i in range(self.n_chunks) if i not in done]

    def is_complete(self, verify: bool = False) -> bool:
        return not self.missing(verify=verify)

    def remove_chunk(self, i: int) -> None:
        """Delete chunk ``i`` (e.g. after a :class:`CorruptChunkError`) so it can be recomputed."""
        self.chunk_path(self._index(i)).unlink(missing_ok=True)

    def read_all(self, keys: Iterable[str] | None = None) -> dict[str, np.ndarray]:
        """All chunks' arrays (or just ``keys``), assembled in chunk order.

        A :func:`ridax.sweep.sweep` directory (config ``kind`` ``"ridax.sweep"``) is assembled
        on its grid layout, as :meth:`ridax.sweep.SweepResult.load` does: chunk ``i`` holds the
        seeds of part ``i % n_seed_chunks`` for the grid points of its block, ``seeds`` [n],
        ``points`` [g] and every other array [g, n, ...]; the result has ``seeds`` [S],
        ``points`` [G] and every other array [G, S, ...]. Any other store's arrays are
        concatenated along axis 0.
        """
        missing = self.missing()
        if missing:
            shown = ", ".join(map(str, missing[:10])) + (", ..." if len(missing) > 10 else "")
            raise StoreError(
                f"sweep {self.directory} is incomplete: {len(missing)} of {self.n_chunks} chunks missing ({shown})"
            )
        layout = self._grid_layout()
        want = None if keys is None else list(keys)
        parts: list[dict[str, np.ndarray]] = []
        grid: dict[str, np.ndarray] = {}
        filled = None if layout is None else np.zeros((layout["n_points"], layout["n_seeds"]), bool)
        for i in range(self.n_chunks):
            chunk = self.read_chunk(i)
            if want is None:
                want = list(chunk)
            bad_keys = set(chunk) != set(want) if keys is None else not set(want) <= set(chunk)
            if bad_keys:
                raise StoreError(f"chunk {i} of {self.directory} has arrays {sorted(chunk)}, expected {sorted(want)}")
            if layout is None:
                parts.append({k: chunk[k] for k in want})
            else:
                self._place(i, chunk, want, layout, grid, filled)
        if layout is not None:
            if not filled.all():
                raise StoreError(
                    f"the chunks of {self.directory} do not cover every grid point and seed "
                    f"({int((~filled).sum())} of {filled.size} missing)"
                )
            return {k: grid[k] for k in want}
        out = {}
        for k in want:
            try:
                out[k] = np.concatenate([p[k] for p in parts], axis=0)
            except ValueError as e:
                shapes = sorted({p[k].shape for p in parts})
                raise StoreError(f"cannot concatenate array {k!r} across chunks (shapes {shapes[:5]}): {e}") from e
        return out

    def _grid_layout(self) -> dict | None:
        """The chunk layout of a ridax.sweep directory (None for any other store)."""
        if self.config.get("kind") != SWEEP_KIND:
            return None
        try:
            chunks = self.config["chunks"]
            layout = {
                "chunk_seeds": int(chunks["chunk_seeds"]),
                "n_seed_chunks": int(chunks["n_seed_chunks"]),
                "n_points": int(self.config["n_points"]),
                "n_seeds": int(self.config["seeds"]["count"]),
            }
        except (KeyError, TypeError, ValueError) as e:
            raise StoreError(
                f"{self.directory} is a ridax.sweep directory without a readable chunk layout (manifest config: {e!r})"
            ) from None
        if min(layout.values()) < 1:
            raise StoreError(f"{self.directory}: the manifest's chunk layout is invalid ({layout})")
        return layout

    def _place(self, i: int, chunk: dict, want: list, layout: dict, grid: dict, filled: np.ndarray) -> None:
        """Put chunk `i` of a ridax.sweep directory into `grid` ({name: [G, S, ...]})."""
        if "seeds" not in chunk or "points" not in chunk:
            raise StoreError(
                f"chunk {i} of {self.directory} has no 'seeds' and 'points' arrays "
                f"(has {sorted(chunk)}), so it cannot be placed on the sweep's grid"
            )
        n_points, n_seeds = layout["n_points"], layout["n_seeds"]
        s0 = (i % layout["n_seed_chunks"]) * layout["chunk_seeds"]
        seeds, points = chunk["seeds"], chunk["points"]
        n = len(seeds) if seeds.ndim == 1 else -1
        if (
            n < 1
            or points.ndim != 1
            or not len(points)
            or not np.issubdtype(points.dtype, np.integer)
            or s0 + n > n_seeds
            or points.min() < 0
            or points.max() >= n_points
        ):
            raise StoreError(f"chunk {i} of {self.directory} does not fit the sweep's layout")
        for k in want:
            a = chunk[k]
            if k in ("seeds", "points"):
                shape, where = ((n_seeds,), slice(s0, s0 + n)) if k == "seeds" else ((n_points,), points)
            else:
                if a.shape[:2] != (len(points), n):
                    raise StoreError(
                        f"chunk {i} of {self.directory}: array {k!r} has shape {a.shape}, expected "
                        f"[{len(points)} points, {n} seeds, ...]"
                    )
                shape, where = (n_points, n_seeds, *a.shape[2:]), (points[:, None], np.arange(s0, s0 + n))
            if k not in grid:
                grid[k] = np.zeros(shape, a.dtype)
            if grid[k].shape != shape or grid[k].dtype != a.dtype:
                raise StoreError(
                    f"chunk {i} of {self.directory}: array {k!r} is {a.dtype} {list(a.shape)}, "
                    f"other chunks' are {grid[k].dtype} [..., {list(grid[k].shape[2:])}]"
                )
            grid[k][where] = a
        filled[points[:, None], np.arange(s0, s0 + n)] = True


def _read_lock(path: Path) -> dict | None:
    try:
        holder = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return holder if isinstance(holder, dict) and isinstance(holder.get("pid"), int) else None


def _alive(holder: dict) -> bool:
    """Whether a lock's process still runs. On another host it cannot be checked: assumed alive."""
    if holder.get("host") != socket.gethostname():
        return True
    try:
        os.kill(holder["pid"], 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
