"""Protocol wrappers: ridax inside other libraries' loops.

- :mod:`.reflex`: :class:`ReflexWrapper`, reflexes in front of any gymnax environment's policy.
- :mod:`.brax_reflex`: :class:`BraxReflexWrapper`, its twin for Brax environments.
- :mod:`.arena_env`: :class:`ArenaEnv`, the grid world as a gymnax environment
  (``ridax.make("Arena-thesis")``).

Loaded on first use, so gymnax and brax are imported only when needed.
"""

import importlib

_NAMES = {
    "ReflexWrapper": "ridax.wrappers.reflex",
    "REWARDS": "ridax.wrappers.reflex",
    "BraxReflexWrapper": "ridax.wrappers.brax_reflex",
    "ArenaEnv": "ridax.wrappers.arena_env",
    "make": "ridax.wrappers.arena_env",
}

__all__ = sorted(_NAMES)


def __getattr__(name: str):
    if name in _NAMES:
        value = getattr(importlib.import_module(_NAMES[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'ridax.wrappers' has no attribute {name!r}")


def __dir__():
    return sorted([*globals(), *_NAMES])
