"""Shared file I/O for checkpoints and sweep stores: atomic writes, array hashing,
canonical JSON and a self-describing, pickle-free ``.npz`` container.

Container layout: a zip (as written by ``np.savez``) with one ``<key>.npy`` member per
array and a ``__ridax__.npy`` member, a uint8 array of UTF-8 JSON whose header holds a
``format`` marker, a ``version``, the arrays' ``leaves`` (key, shape, dtype) and the
``sha256`` of their bytes. Reading never unpickles (``allow_pickle=False``).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import secrets
import shutil
import tempfile
import zipfile
import zlib
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import IO, Any

import numpy as np

HEADER_KEY = "__ridax__"
_ZIP_MAGIC = (b"PK\x03\x04", b"PK\x05\x06")
_READ_ERRORS = (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError, KeyError, UnicodeDecodeError, TypeError)


# ---------------------------------------------------------------------------- writes
def temp_path_for(path: Path) -> Path:
    """A fresh hidden temp name next to ``path``: ``.<name>.<random>.tmp``."""
    return path.with_name(f".{path.name}.{secrets.token_hex(6)}.tmp")


def is_temp_for(candidate: Path, name: str) -> bool:
    """Whether ``candidate`` is a temp file made by :func:`atomic_write` for ``name``."""
    n = candidate.name
    return n.startswith(f".{name}.") and n.endswith(".tmp")


def fsync_dir(directory: Path) -> None:
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:  # e.g. Windows: directories cannot be opened
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def staged_directory(out: str | os.PathLike):
    """Yield a hidden staging folder inside ``out`` to write a set of files into. On success
    they move into ``out``; on any exception the staging folder is removed, and so are ``out``
    and its parents where this call created them, so no half-written set of outputs remains
    (files that were in ``out`` before stay as they were)."""
    out = Path(out)
    created = [p for p in [out, *out.absolute().parents] if not p.exists()]
    out.mkdir(parents=True, exist_ok=True)
    stage = Path(tempfile.mkdtemp(prefix=".staging.", suffix=".tmp", dir=out))  # same filesystem as out
    try:
        yield stage
        for item in sorted(stage.iterdir()):
            os.replace(item, out / item.name)
        fsync_dir(out)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        for directory in created:  # deepest first
            try:
                directory.rmdir()
            except OSError:
                break
        raise
    shutil.rmtree(stage, ignore_errors=True)


def check_output_dir(path: str | os.PathLike, flag: str = "--out") -> None:
    """ValueError, naming ``flag``, unless ``path`` is a directory or can be made as one. Tried,
    not inferred (as root, file modes say nothing): a probe folder and file are made and removed
    in ``path``, or in its nearest existing ancestor when ``path`` does not exist yet."""
    _check_path_type(path, flag)
    path = Path(path)
    if os.path.lexists(path) and not os.path.exists(path):
        raise ValueError(f"{flag}: {path} is a symbolic link that leads nowhere (a loop or a missing target)")
    if path.exists() and not path.is_dir():
        raise ValueError(f"{flag}: {path} exists and is not a directory")
    ancestor = path
    while not ancestor.exists() and ancestor != ancestor.parent:
        if os.path.lexists(ancestor):
            raise ValueError(f"{flag}: {path} cannot be made: {ancestor} is a symbolic link that leads nowhere")
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise ValueError(f"{flag}: {path} cannot be made: {ancestor} is not a directory")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise ValueError(f"{flag}: {ancestor} is not writable")
    _probe(ancestor, flag, path)


def _check_path_type(path, flag: str) -> None:
    """ValueError, naming ``flag``, unless ``path`` is a non-empty str or os.PathLike (an empty
    path would be the current folder)."""
    if not isinstance(path, (str, os.PathLike)) or os.fspath(path) in ("", b""):
        raise ValueError(f"{flag}: expected a file path, got {path!r}")


def check_output_file(path: str | os.PathLike, flag: str) -> None:
    """ValueError, naming ``flag``, unless a file can be written at ``path`` (its folder made
    where missing): ``path`` is not a folder, and a probe in its folder (or the nearest existing
    ancestor) is made and removed."""
    _check_path_type(path, flag)
    path = Path(path)
    if path.is_dir():
        raise ValueError(f"{flag}: {path} is a directory; give a file name")
    check_output_dir(path.parent, flag)


def _probe(folder: Path, flag: str, target: Path) -> None:
    try:
        probe = Path(tempfile.mkdtemp(prefix=".ridax-probe-", dir=folder))
        try:
            with open(probe / "probe", "wb") as f:
                f.write(b"ridax")
            os.unlink(probe / "probe")
        finally:
            os.rmdir(probe)
    except OSError as error:
        what = f"cannot write to {target}" if folder == target else f"cannot make the folder {target} (in {folder})"
        raise ValueError(f"{flag}: {what}: {error.strerror or error}") from None


def atomic_write(path: str | os.PathLike, write: Callable[[IO[bytes]], Any]) -> Path:
    """Write a file via ``write(fileobj)`` so that ``path`` is either untouched or complete.

    Writes to a temp file in the same directory, flushes and fsyncs it, then
    ``os.replace``-s it onto ``path`` and fsyncs the directory. On any exception
    (including KeyboardInterrupt) the temp file is removed and ``path`` is unchanged.
    """
    path = Path(path)
    while True:
        tmp = temp_path_for(path)
        try:  # O_EXCL: never clobber; mode 0o666 so the umask applies as for open()
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_BINARY", 0), 0o666)
            break
        except FileExistsError:
            continue
    try:
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    fsync_dir(path.parent)
    return path


# ---------------------------------------------------------------------------- hashing / json
def canonical_json(obj: Any) -> str:
    """Deterministic JSON (sorted keys, no whitespace); raises TypeError if not JSON-able."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True)


def json_normalize(obj: Any) -> Any:
    """``obj`` as it will read back from JSON (tuples become lists, etc.)."""
    return json.loads(canonical_json(obj))


def sha256_json(obj: Any) -> str:
    return hashlib.sha256(canonical_json(obj).encode()).hexdigest()


def dtype_to_str(dt: np.dtype) -> str:
    """A dtype string that round-trips through :func:`dtype_from_str` (bfloat16 etc. included)."""
    dt = np.dtype(dt)
    try:
        if np.dtype(dt.name) == dt:
            return dt.name  # "float32", "bool", "bfloat16", ...
    except TypeError:
        pass
    return dt.str  # "<U5", ">f4", ...


def dtype_from_str(s: str) -> np.dtype:
    try:
        return np.dtype(s)
    except TypeError:
        import ml_dtypes  # extension dtypes (bfloat16, float8_*) that numpy knows only once imported

        try:
            return np.dtype(getattr(ml_dtypes, s))
        except AttributeError:
            raise TypeError(f"unknown dtype {s!r}") from None


def _raw_bytes(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a).reshape(-1).view(np.uint8)


def sha256_arrays(items: Iterable[tuple[str, np.ndarray]]) -> str:
    """SHA-256 over each array's key, dtype, shape and raw bytes, in the given order."""
    h = hashlib.sha256()
    for key, a in items:
        h.update(canonical_json([key, dtype_to_str(a.dtype), list(a.shape)]).encode())
        h.update(_raw_bytes(a))
    return h.hexdigest()


# ---------------------------------------------------------------------------- npz container
def _leaf_entries(arrays: Mapping[str, np.ndarray]) -> list[dict]:
    """Each array's key, shape, dtype and own SHA-256 (so that one can be read and checked alone)."""
    return [
        {"key": k, "shape": list(a.shape), "dtype": dtype_to_str(a.dtype), "sha256": sha256_arrays([(k, a)])}
        for k, a in arrays.items()
    ]


def write_npz(path: str | os.PathLike, arrays: Mapping[str, np.ndarray], header: Mapping[str, Any]) -> Path:
    """Atomically write ``arrays`` plus ``header`` (augmented with leaves and sha256) to ``path``.

    ``path`` is used exactly as given (no ``.npz`` suffix is appended). Arrays are stored
    uncompressed, in the same format as ``np.savez``; object arrays are refused.
    """
    arrays = {str(k): np.asarray(a) for k, a in arrays.items()}
    for k, a in arrays.items():
        if k == HEADER_KEY:
            raise ValueError(f"array key {HEADER_KEY!r} is reserved")
        if a.dtype.hasobject:
            raise ValueError(f"array {k!r} has dtype {a.dtype}; object arrays cannot be stored")
    full = dict(header)
    full["leaves"] = _leaf_entries(arrays)
    full["sha256"] = sha256_arrays(arrays.items())
    head = np.frombuffer(canonical_json(full).encode(), dtype=np.uint8)

    def write(f: IO[bytes]) -> None:
        # Same layout as np.savez; written by hand so that any key is allowed (np.savez
        # reserves "file"/"allow_pickle" as keywords) and pickling is never used.
        with zipfile.ZipFile(f, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
            for k, a in [(HEADER_KEY, head), *arrays.items()]:
                with zf.open(k + ".npy", "w", force_zip64=True) as m:
                    np.lib.format.write_array(m, a, allow_pickle=False)

    return atomic_write(path, write)


def _valid_leaf(e: Any) -> bool:
    if not (
        isinstance(e, dict)
        and isinstance(e.get("key"), str)
        and isinstance(e.get("dtype"), str)
        and isinstance(e.get("shape"), list)
        and all(isinstance(n, int) and not isinstance(n, bool) and n >= 0 for n in e["shape"])
    ):
        return False
    try:
        dtype_from_str(e["dtype"])
    except TypeError:
        return False
    return True


class NpzReader:
    """Open a ridax ``.npz`` container, raising ``err`` (a ValueError subclass) with a clear
    message on any problem. Use as a context manager; ``header`` is read on open, arrays on
    :meth:`read_all`."""

    def __init__(self, path: str | os.PathLike, err: type[ValueError], marker: str, versions: Iterable[int]):
        self.path, self.err, self.marker = Path(path), err, marker
        versions = tuple(versions)
        p = self.path
        if not p.exists():
            raise err(f"{marker} file not found: {p}")
        if not p.is_file():
            raise err(f"{marker} path is not a file: {p}")
        with open(p, "rb") as f:
            magic = f.read(4)
        if magic not in _ZIP_MAGIC:
            raise err(f"{p} is not a {marker} file (not a zip/.npz archive)")
        try:
            self._zf = zipfile.ZipFile(p, "r")
        except _READ_ERRORS as e:
            raise err(f"{p} is truncated or corrupted (cannot open the zip archive: {e})") from e
        try:
            self.header = self._read_header()
            v = self.header.get("version")
            if v not in versions:
                raise err(
                    f"{p}: unsupported {marker} format version {v!r} "
                    f"(this ridax reads version(s) {', '.join(map(str, versions))})"
                )
        except BaseException:
            self._zf.close()
            raise

    def __enter__(self) -> "NpzReader":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    def close(self) -> None:
        self._zf.close()

    def _member(self, key: str) -> np.ndarray:
        with self._zf.open(key + ".npy") as m:
            return np.lib.format.read_array(m, allow_pickle=False)

    def _read_header(self) -> dict:
        p, err = self.path, self.err
        if HEADER_KEY + ".npy" not in self._zf.namelist():
            raise err(f"{p} is not a {self.marker} file (an .npz without a {HEADER_KEY!r} entry)")
        try:
            raw = self._member(HEADER_KEY)
            if raw.dtype != np.uint8 or raw.ndim != 1:
                raise ValueError(f"header has dtype {raw.dtype} and shape {raw.shape}")
            header = json.loads(raw.tobytes().decode("utf-8"))
        except _READ_ERRORS as e:
            raise err(f"{p} is truncated or corrupted (unreadable {HEADER_KEY!r} header: {e})") from e
        if not isinstance(header, dict) or header.get("format") != self.marker:
            found = header.get("format") if isinstance(header, dict) else None
            raise err(f"{p} is not a {self.marker} file (format marker {found!r})")
        leaves = header.get("leaves")
        if not (isinstance(leaves, list) and all(map(_valid_leaf, leaves)) and isinstance(header.get("sha256"), str)):
            raise err(f"{p} is truncated or corrupted (malformed header)")
        return header

    @property
    def leaves(self) -> list[dict]:
        return self.header["leaves"]

    def read(self, keys: Iterable[str]) -> dict[str, np.ndarray]:
        """Read only the arrays ``keys``, each checked against its own SHA-256 (files written
        before per-array checksums are read whole and checked as :meth:`read_all` does)."""
        keys = list(keys)
        entries = {e["key"]: e for e in self.leaves}
        unknown = [k for k in keys if k not in entries]
        if unknown:
            raise self.err(f"{self.path} holds no arrays {unknown}")
        if not all(isinstance(entries[k].get("sha256"), str) for k in keys):
            everything = self.read_all()
            return {k: everything[k] for k in keys}
        out = self._read_entries([entries[k] for k in keys])
        for k in keys:
            if sha256_arrays([(k, out[k])]) != entries[k]["sha256"]:
                raise self.err(f"{self.path} is corrupted: SHA-256 checksum mismatch in array {k!r}")
        return out

    def read_all(self) -> dict[str, np.ndarray]:
        """Read every array, checking shapes, dtypes, the member list and the SHA-256."""
        p, err = self.path, self.err
        keys = [e["key"] for e in self.leaves]
        members = {n[:-4] for n in self._zf.namelist() if n.endswith(".npy")} - {HEADER_KEY}
        if members != set(keys) or len(keys) != len(set(keys)):
            raise err(f"{p} is corrupted: its arrays do not match the header's list")
        out = self._read_entries(self.leaves)
        if sha256_arrays(out.items()) != self.header["sha256"]:
            raise err(f"{p} is corrupted: SHA-256 checksum mismatch in its array data")
        return out

    def _read_entries(self, entries) -> dict[str, np.ndarray]:
        p, err = self.path, self.err
        out: dict[str, np.ndarray] = {}
        for e in entries:
            k = e["key"]
            try:
                a = self._member(k)
                want = dtype_from_str(e["dtype"])
                if a.dtype != want and a.dtype.kind == "V" and a.dtype.itemsize == want.itemsize:
                    a = a.view(want)  # extension dtypes (bfloat16, ...) are stored as raw void
            except _READ_ERRORS as e_:
                raise err(f"{p} is truncated or corrupted (cannot read array {k!r}: {e_})") from e_
            if list(a.shape) != list(e["shape"]) or a.dtype != want:
                raise err(
                    f"{p} is corrupted: array {k!r} has shape {a.shape} dtype {a.dtype}, "
                    f"header says {tuple(e['shape'])} {e['dtype']}"
                )
            out[k] = a
        return out


def human_size(nbytes: int) -> str:
    """A byte count for people: 512 bytes, 12.0 KiB, 3.4 MiB, 1.2 GiB."""
    for unit, scale in (("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if nbytes >= scale:
            return f"{nbytes / scale:.1f} {unit}"
    return f"{nbytes} bytes"
