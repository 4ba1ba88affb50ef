"""What brax's trainers need from jax that jax 0.10 no longer has.

brax 0.14.2 (the newest release) calls ``jax.device_put_replicated`` to lay the training
state out over the devices (``brax.training.agents.{ppo,sac,apg}.train``,
``brax.training.pmap.bcast_local_devices``). jax 0.10 removed it (``AttributeError:
jax.device_put_replicated is deprecated``), and no brax release works with jax 0.10, while
ridax relies on jax 0.10's numerics (the bit-exact fixtures of tests/test_fixtures.py). So
:func:`install` puts back an equivalent, :func:`device_put_replicated`, built on
``jax.device_put`` with a sharding over the devices, and only where jax lacks the function.
Importing this module installs it (:mod:`ridax.worlds.walker.env` and
:mod:`ridax.wrappers.brax_reflex` import it before brax). It also imports ``mujoco.mjx`` with its
stdout silenced: mjx prints "Failed to import warp" when the optional GPU backend is absent
(always, on a CPU install), which would land in our commands' output.

Nothing else in brax's ``ppo``/``sac``/``apg`` training paths needs a shim with these pins
(tests/test_brax_clients.py runs them).
"""

from __future__ import annotations

import contextlib
import io
from typing import Any, Sequence

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

_AXIS = "replica"


def device_put_replicated(x: Any, devices: Sequence) -> Any:
    """``x`` (a pytree of arrays) stacked ``len(devices)`` times along a new leading axis,
    slice i on ``devices[i]``: each leaf of shape S becomes [len(devices), *S], as the
    removed ``jax.device_put_replicated`` gave (what ``jax.pmap`` takes as a replicated
    argument)."""
    devices = list(devices)
    if not devices:
        raise ValueError("devices: expected a non-empty sequence of devices")
    sharding = NamedSharding(Mesh(np.asarray(devices), (_AXIS,)), PartitionSpec(_AXIS))

    def put(leaf):
        leaf = jnp.asarray(leaf)
        return jax.device_put(jnp.broadcast_to(leaf[None], (len(devices), *leaf.shape)), sharding)

    return jax.tree.map(put, x)


def missing() -> list[str]:
    """The names brax needs that this jax lacks."""
    return [name for name in ("device_put_replicated",) if not _has(name)]


def install() -> list[str]:
    """Give ``jax`` what :func:`missing` lists; returns the names installed (none when jax
    has them all, so an older or a future jax is left alone)."""
    names = missing()
    if "device_put_replicated" in names:
        jax.device_put_replicated = device_put_replicated
    return names


def _has(name: str) -> bool:
    try:
        getattr(jax, name)
    except AttributeError:  # jax's deprecation getattr raises it for a removed name
        return False
    return True


with contextlib.redirect_stdout(io.StringIO()):
    from mujoco import mjx  # noqa: F401
install()
