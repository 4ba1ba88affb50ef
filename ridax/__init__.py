"""ridax: the Reflexive Instructor with Deliberate Apprentice architecture in JAX.

Every public name is imported on first use (PEP 562), so ``import ridax.experiments.stats`` or
``ridax --help`` does not load jax, brax or mujoco; ``from ridax import run`` and
``ridax.tasks.task1()`` work as usual.
"""

from __future__ import annotations

import importlib
import sys

from ridax._version import __version__  # noqa: F401

#: Submodules reached as ``ridax.NAME``: the layers (``core``, ``learners``, ``worlds``, ``runner``,
#: ``experiments``, ``io``, ``views``, ``wrappers``, ``cli``) and, by their short names, the
#: modules a user reaches most (``ridax.tasks``, ``ridax.engine``, ``ridax.sweep``, ...).
_MODULES = {
    **{
        name: f"ridax.{name}"
        for name in ("cli", "core", "experiments", "io", "learners", "runner", "views", "worlds", "wrappers")
    },
    "arena": "ridax.worlds.grid.arena",
    "sensors": "ridax.worlds.grid.sensors",
    "reflexes": "ridax.worlds.grid.reflexes",
    **{
        name: f"ridax.runner.{name}"
        for name in ("analysis", "devices", "engine", "faults", "params", "protocols", "rng")
    },
    **{
        name: f"ridax.experiments.{name}"
        for name in ("compare", "emma", "readings", "reports", "reproduce", "stats", "sweep", "tasks")
    },
    **{name: f"ridax.io.{name}" for name in ("checkpoint", "store", "telemetry")},
    **{name: f"ridax.views.{name}" for name in ("playback", "plots")},
}
#: Names reached as ``ridax.NAME``, and the module each comes from.
_NAMES = {
    "Agent": "ridax.runner.engine",
    "GridWorld": "ridax.worlds.grid.world",
    "Params": "ridax.runner.engine",
    "Result": "ridax.runner.engine",
    "VehicleConfig": "ridax.runner.engine",
    "jit": "ridax.runner.engine",
    "make_run": "ridax.runner.engine",
    "run": "ridax.runner.engine",
    "compare_variants": "ridax.experiments.compare",
    "ArenaEnv": "ridax.wrappers.arena_env",
    "make": "ridax.wrappers.arena_env",
    "ReflexWrapper": "ridax.wrappers.reflex",
    "BraxReflexWrapper": "ridax.wrappers.brax_reflex",
}

__all__ = sorted([*_MODULES, *_NAMES])


def __getattr__(name: str):
    if name in _MODULES:
        value = importlib.import_module(_MODULES[name])
    elif name in _NAMES:
        value = getattr(importlib.import_module(_NAMES[name]), name)
    else:
        raise AttributeError(f"module 'ridax' has no attribute {name!r}")
    globals()[name] = value
    return value


def __dir__():
    return sorted({*globals(), *__all__})


# gymnax.make("Arena-thesis") finds ridax's ids once both are imported: now, if gymnax is, else
# when ridax.ArenaEnv or ridax.make is first used.
if "gymnax" in sys.modules:
    importlib.import_module("ridax.wrappers.arena_env")
