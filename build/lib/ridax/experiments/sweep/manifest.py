"""What the manifest records: the stored fields, a stable description of the static config
(functions by qualified name and a hash of their code), the seeds, the versions, the bins'
dtype and the record itself (:func:`_record`)."""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import sys
import types
from typing import Mapping

import numpy as np

from ridax.runner.params import grid_points

#: Per-bin arrays of a Result, stored for every sweep.
BIN_FIELDS = ("collisions_per_bin", "control_per_bin", "positive_per_bin", "negative_per_bin", "overrides_per_bin")
#: Per-seed outcome arrays, stored when the run returns them: the per-leg arrays of a legs
#: protocol, the step each seed's DA went non-finite, and the step an action outside the world's
#: range first reached its actuators (-1: never).
EXTRA_FIELDS = ("steps_to_light", "leg_collisions", "light_found", "nonfinite_at", "invalid_action_at")
SWEEP_KIND = "ridax.sweep"
#: 2: a vehicle is described as its world, agent and protocol (``vehicle.world.arena``,
#: ``vehicle.agent.learner``); format 1 described the flat fields of ridax 0.x's VehicleConfig.
SWEEP_FORMAT = 2
#: Why a sweep of an older format cannot be resumed, by format.
OLDER_FORMATS = {
    1: "it was written before a vehicle was split into a world, an agent and a protocol (its vehicle is "
    "described by the flat fields arena, learner, reflexes, ...), so its config cannot be matched to a new one",
}


#: Values a function's identity includes verbatim (defaults, closure cells, globals it names).
_PLAIN = (bool, int, float, complex, str, bytes, type(None))


def _function_name(fn) -> str:
    return f"{getattr(fn, '__module__', '?')}.{getattr(fn, '__qualname__', type(fn).__name__)}"


def _code_names(code: types.CodeType) -> set[str]:
    """The global and attribute names `code` and the code objects nested in it use."""
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= _code_names(const)
    return names


def _feed(h, value, seen: set, depth: int) -> None:
    """Add `value` to the hash `h`: code objects by their bytecode, constants and names
    (recursively), functions by their code, defaults and closure, plain numbers and strings
    (also in tuples) by value, anything else by its type only."""
    if depth > 20:
        h.update(b"<deep>")
    elif isinstance(value, types.CodeType):
        h.update(b"code(")
        for part in (value.co_argcount, value.co_posonlyargcount, value.co_kwonlyargcount, value.co_flags):
            h.update(repr(part).encode() + b",")
        h.update(value.co_code)
        h.update(repr(value.co_names).encode())
        h.update(repr(value.co_freevars).encode())
        for const in value.co_consts:
            _feed(h, const, seen, depth + 1)
        h.update(b")")
    elif isinstance(value, _PLAIN):
        h.update(f"{type(value).__name__}:{value!r};".encode())
    elif isinstance(value, np.generic) and isinstance(value.item(), _PLAIN):
        h.update(f"{type(value).__name__}:{value.item()!r};".encode())
    elif isinstance(value, (tuple, frozenset)):
        items = sorted(value, key=repr) if isinstance(value, frozenset) else value
        h.update(f"{type(value).__name__}(".encode())
        for item in items:
            _feed(h, item, seen, depth + 1)
        h.update(b")")
    elif isinstance(value, functools.partial):
        h.update(b"partial(")
        for part in (value.func, value.args, tuple(sorted(value.keywords.items()))):
            _feed(h, part, seen, depth + 1)
        h.update(b")")
    elif isinstance(value, types.MethodType):
        h.update(b"method(")
        _feed(h, value.__func__, seen, depth + 1)
        h.update(f"{type(value.__self__).__module__}.{type(value.__self__).__qualname__})".encode())
    elif isinstance(value, types.FunctionType):
        h.update(f"function {_function_name(value)}(".encode())
        if id(value) in seen:  # met before (recursion through a closure, a shared helper)
            h.update(b"<again>)")
            return
        seen.add(id(value))
        _feed(h, value.__code__, seen, depth + 1)
        _feed(h, value.__defaults__, seen, depth + 1)
        _feed(h, tuple(sorted((value.__kwdefaults__ or {}).items())), seen, depth + 1)
        for cell in value.__closure__ or ():
            try:
                contents = cell.cell_contents
            except ValueError:  # an empty cell
                h.update(b"<empty cell>;")
                continue
            _feed(h, contents, seen, depth + 1)
        module_globals = getattr(value, "__globals__", {})
        for name in sorted(_code_names(value.__code__)):
            if name in module_globals and isinstance(module_globals[name], _PLAIN):
                h.update(f"global {name}=".encode())
                _feed(h, module_globals[name], seen, depth + 1)
        h.update(b")")
    elif getattr(value, "__wrapped__", None) is not None and callable(value):  # jax.jit, functools.wraps
        h.update(f"wrapped {type(value).__qualname__}(".encode())
        _feed(h, value.__wrapped__, seen, depth + 1)
        h.update(b")")
    else:
        h.update(f"<{type(value).__module__}.{type(value).__qualname__}>;".encode())


def _function_identity(fn) -> dict:
    """A function's identity for the manifest: its qualified name and a SHA-256 of its code
    (bytecode, constants and names, recursively into nested functions; default arguments,
    closure cells and the module globals it names where they are plain numbers or strings),
    so that a sweep made with an edited function is not resumed with another one. The
    bytecode, and so the hash, differs between Python versions."""
    h = hashlib.sha256()
    _feed(h, fn, set(), 0)
    return {"function": _function_name(fn), "code_sha256": h.hexdigest()}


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
    if isinstance(obj, (types.FunctionType, types.MethodType, functools.partial)) or (
        callable(obj) and not isinstance(obj, type) and getattr(obj, "__wrapped__", None) is not None
    ):
        return _function_identity(obj)  # e.g. FunctionReflex.fn: the name alone misses an edited body
    if callable(obj):
        return f"{getattr(obj, '__module__', '?')}.{getattr(obj, '__qualname__', type(obj).__name__)}"
    return repr(obj)


def _seed_description(seed_array: np.ndarray) -> dict:
    s = np.ascontiguousarray(seed_array, dtype="<u4")
    is_range = bool(np.all(np.diff(s.astype(np.int64)) == 1)) if len(s) > 1 else True
    return {
        "count": int(len(s)),
        "range": [int(s[0]), int(s[0]) + int(len(s))] if is_range else None,
        "first": int(s[0]),
        "last": int(s[-1]),
        "sha256": hashlib.sha256(s.tobytes()).hexdigest(),
    }


def _versions() -> dict:
    import jax
    import jaxlib

    from ridax._version import __version__

    return {
        "ridax": __version__,
        "jax": jax.__version__,
        "jaxlib": jaxlib.__version__,
        "numpy": np.__version__,
        "python": sys.version.split()[0],
    }


def _bin_dtype(bin_steps: int) -> str:
    for dtype in ("int8", "int16"):
        if bin_steps <= np.iinfo(dtype).max:
            return dtype
    return "int32"


def _record(task_name, config, steps, seed_info, grid, layout, shapes) -> dict:
    dtype = _bin_dtype(config.bin_steps)
    arrays = {f: {"dtype": dtype if f in BIN_FIELDS else "int32", "shape": list(shapes[f])} for f in shapes}
    return {
        "kind": SWEEP_KIND,
        "format": SWEEP_FORMAT,
        "task": task_name,
        "vehicle": _describe(config),
        "steps": int(steps),
        "record": "bins",
        "bin_steps": int(config.bin_steps),
        "components": list(config.components),
        "seeds": seed_info,
        "grid": [[name, list(values)] for name, values in grid.items()],  # a list: JSON keeps its order
        "n_points": len(grid_points(grid)),
        "chunks": layout,
        "arrays": arrays,
    }
