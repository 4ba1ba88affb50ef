"""Save and load learner states (JAX pytrees) with JSON metadata, never executing code on load.

A checkpoint is one ``.npz`` file: one array per pytree leaf, keyed by
``jax.tree_util.keystr`` of its path, plus a ``__ridax__`` entry holding UTF-8 JSON with
the format marker ``"ridax-checkpoint"``, the format version, the user metadata, each
leaf's key/shape/dtype and a SHA-256 of the leaf bytes.

    path = checkpoint.save("rrnn.npz", state, {"learner": "rrnn", "hidden": 64})
    state, meta = checkpoint.load(path, like=template_state, expect={"learner": "rrnn"})

Typed PRNG key leaves (``jax.random.key``) are stored as their key data and re-wrapped
on load; legacy ``PRNGKey`` uint32 arrays are plain arrays.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np

from ridax.io.files import NpzReader, check_output_file, dtype_from_str, json_normalize, write_npz

__all__ = ["CheckpointError", "FORMAT", "VERSION", "save", "load", "read_metadata"]

FORMAT = "ridax-checkpoint"
VERSION = 1


class CheckpointError(ValueError):
    """A checkpoint cannot be written or read as asked; the message names the problem."""


def _is_key_dtype(dtype: Any) -> bool:
    try:
        return jax.dtypes.issubdtype(dtype, jax.dtypes.prng_key)
    except TypeError:
        return False


def _flatten(tree: Any) -> tuple[list[tuple[str, Any]], Any]:
    flat, treedef = jax.tree_util.tree_flatten_with_path(tree)
    items = [(jax.tree_util.keystr(p), leaf) for p, leaf in flat]
    keys = [k for k, _ in items]
    if len(set(keys)) != len(keys):
        dup = sorted({k for k in keys if keys.count(k) > 1})
        raise CheckpointError(f"pytree has leaves whose paths print identically: {dup[:5]}")
    return items, treedef


def _fmt_keys(keys: list[str], limit: int = 8) -> str:
    shown = ", ".join(keys[:limit])
    return f"[{shown}{', ...' if len(keys) > limit else ''}] ({len(keys)})"


def save(path: str | os.PathLike, tree: Any, metadata: dict) -> Path:
    """Write ``tree`` and JSON-able ``metadata`` to ``path`` (used exactly as given) atomically.

    Returns the path. A crash mid-write leaves ``path`` as it was (absent or the old file).
    """
    if not isinstance(metadata, dict):
        raise CheckpointError(f"metadata must be a dict, got {type(metadata).__name__}")
    try:
        check_output_file(path, "path")
    except ValueError as error:
        raise CheckpointError(str(error)) from None
    try:
        meta = json_normalize(metadata)
    except (TypeError, ValueError) as e:
        raise CheckpointError(f"metadata is not JSON-serialisable: {e}") from e
    _check_strict(meta, "metadata")
    items, _ = _flatten(tree)
    arrays: dict[str, np.ndarray] = {}
    prng_keys: dict[str, str] = {}
    for key, leaf in items:
        if _is_key_dtype(getattr(leaf, "dtype", None)):
            prng_keys[key] = str(jax.random.key_impl(leaf))
            leaf = jax.random.key_data(leaf)
        array = np.asarray(leaf)
        if array.dtype.kind in "USO":
            raise CheckpointError(
                f"tree leaf {key}: a {type(leaf).__name__} of dtype {array.dtype}; a checkpoint holds numeric, "
                "bool and PRNG-key arrays (keep text in metadata)"
            )
        arrays[key] = array
    from ridax._version import __version__

    header = {"format": FORMAT, "version": VERSION, "ridax": __version__, "metadata": meta, "prng_keys": prng_keys}
    try:
        return write_npz(path, arrays, header)
    except ValueError as e:  # e.g. object arrays
        raise CheckpointError(f"cannot save checkpoint to {path}: {e}") from e


def _check_strict(value, where: str) -> None:
    """CheckpointError naming the key of a NaN or inf in ``value``: the header is strict JSON
    (another reader would refuse it), and a NaN never equals itself on load's ``expect``."""
    if isinstance(value, float) and not math.isfinite(value):
        raise CheckpointError(f"{where}: {value} is not JSON; store None or a string in its place")
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
    for key, item in items:
        _check_strict(item, f"{where}[{key!r}]")


def _check_expect(path: Path, meta: dict, expect: dict | None) -> None:
    for k, want in (expect or {}).items():
        if k not in meta:
            raise CheckpointError(f"{path}: metadata has no key {k!r} (expected {want!r}); it has {sorted(meta)}")
        found = meta[k]
        try:
            ok = found == want or found == json_normalize(want)
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise CheckpointError(f"{path}: metadata {k!r} mismatch: expected {want!r}, found {found!r}")


def _key_spec(impl: str, data_shape: tuple[int, ...]) -> Any:
    """The ShapeDtypeStruct of the key array that wraps key data of ``data_shape``."""
    return jax.eval_shape(
        lambda d: jax.random.wrap_key_data(d, impl=impl), jax.ShapeDtypeStruct(data_shape, jnp.uint32)
    )


def load(path: str | os.PathLike, like: Any, expect: dict | None = None) -> tuple[Any, dict]:
    """Read the checkpoint at ``path`` into the structure of the template ``like``.

    ``like``'s leaves may be arrays or ``jax.ShapeDtypeStruct``; each must match the stored
    leaf's shape and dtype. ``expect`` lists metadata items that must be equal. Returns
    ``(tree, metadata)`` with jnp-array leaves (placed on a template leaf's sharding when
    it has one). Raises :class:`CheckpointError` naming the problem otherwise.
    """
    if not isinstance(path, (str, os.PathLike)) or os.fspath(path) in ("", b""):
        raise CheckpointError(f"path: expected a checkpoint file path, got {path!r}")
    path = Path(path)
    with NpzReader(path, CheckpointError, FORMAT, (VERSION,)) as r:
        meta = r.header.get("metadata")
        prng_keys = r.header.get("prng_keys", {})
        if not isinstance(meta, dict) or not isinstance(prng_keys, dict):
            raise CheckpointError(f"{path} is truncated or corrupted (malformed header)")
        _check_expect(path, meta, expect)

        items, treedef = _flatten(like)
        stored = {e["key"]: e for e in r.leaves}
        keys = [k for k, _ in items]
        missing = [k for k in keys if k not in stored]
        extra = [k for k in stored if k not in set(keys)]
        if missing or extra:
            parts = []
            if missing:
                parts.append(f"in the template but not the checkpoint: {_fmt_keys(missing)}")
            if extra:
                parts.append(f"in the checkpoint but not the template: {_fmt_keys(extra)}")
            raise CheckpointError(f"{path}: leaf keys differ from the template; " + "; ".join(parts))

        for key, tmpl in items:
            e = stored[key]
            s_shape, s_dtype = tuple(e["shape"]), e["dtype"]
            if hasattr(tmpl, "shape") and hasattr(tmpl, "dtype"):
                t_shape, t_dtype = tuple(tmpl.shape), tmpl.dtype
            else:
                a = np.asarray(tmpl)
                t_shape, t_dtype = a.shape, a.dtype
            if key in prng_keys:  # compare as the key array it will become
                try:
                    spec = _key_spec(prng_keys[key], s_shape)
                except Exception as ex:
                    raise CheckpointError(
                        f"{path} is corrupted: PRNG key leaf {key} ({prng_keys[key]}, data shape {s_shape}): {ex}"
                    ) from ex
                s_shape, s_dtype, s_name = tuple(spec.shape), spec.dtype, str(spec.dtype)
            else:
                s_dtype = dtype_from_str(s_dtype)
                s_name = s_dtype.name
            if (key in prng_keys) != _is_key_dtype(t_dtype):
                raise CheckpointError(
                    f"{path}: dtype mismatch for leaf {key}: stored {s_name}, template expects {t_dtype}"
                )
            if s_shape != t_shape:
                raise CheckpointError(
                    f"{path}: shape mismatch for leaf {key}: stored {s_shape}, template expects {t_shape}"
                )
            if (str(s_dtype) != str(t_dtype)) if key in prng_keys else (s_dtype != np.dtype(t_dtype)):
                raise CheckpointError(
                    f"{path}: dtype mismatch for leaf {key}: stored {s_name}, template expects {t_dtype}"
                )

        arrays = r.read_all()

    leaves = []
    for key, tmpl in items:
        x = jnp.asarray(arrays[key])
        if key in prng_keys:
            x = jax.random.wrap_key_data(x, impl=prng_keys[key])
        sharding = getattr(tmpl, "sharding", None)
        if sharding is not None:
            x = jax.device_put(x, sharding)
        leaves.append(x)
    return jax.tree_util.tree_unflatten(treedef, leaves), meta


def read_metadata(path: str | os.PathLike) -> dict:
    """The user metadata of the checkpoint at ``path`` (reads the header only; leaf data is
    not checksummed)."""
    path = Path(path)
    with NpzReader(path, CheckpointError, FORMAT, (VERSION,)) as r:
        meta = r.header.get("metadata")
    if not isinstance(meta, dict):
        raise CheckpointError(f"{path} is truncated or corrupted (malformed header)")
    return meta
