"""The one device-mesh helper: which devices to use and how the seed axis is laid over them."""

from __future__ import annotations

import math
import numbers

import jax
import numpy as np


def resolve(devices=None) -> list:
    """None (all local devices), a count N (the first N local devices) or a non-empty list of
    devices, as a list; ValueError names the problem."""
    local = jax.local_devices()
    if devices is None:
        return local
    if isinstance(devices, numbers.Integral) and not isinstance(devices, bool):
        if not 1 <= int(devices) <= len(local):
            raise ValueError(f"devices: {devices} asked for, {len(local)} local devices available")
        return local[: int(devices)]
    if isinstance(devices, (str, bytes)) or not hasattr(devices, "__iter__"):
        raise ValueError(f"devices: expected None, a count or a list of devices, got {devices!r}")
    devices = list(devices)
    if not devices:
        raise ValueError("devices: empty list")
    if not all(isinstance(d, jax.Device) for d in devices):
        raise ValueError(f"devices: expected jax devices, got {devices!r}")
    return devices


def shard_seeds(tree, devices=None):
    """Place a pytree with a leading seed axis on a 1-D mesh ("seeds") over `devices`, padding
    the seed axis to a multiple of the device count by repeating the last seed.

    The caller slices the padding off the results again, so results are those of the given
    seeds alone. One device: plain ``device_put``, no padding.
    """
    devices = resolve(devices)
    if len(devices) == 1:
        return jax.tree.map(lambda a: jax.device_put(np.asarray(a), devices[0]), tree)
    n = len(devices)
    mesh = jax.sharding.Mesh(np.array(devices), ("seeds",))
    sharding = jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("seeds"))

    def place(a):
        a = np.asarray(a)
        padded = int(math.ceil(len(a) / n)) * n
        a = np.concatenate([a, np.repeat(a[-1:], padded - len(a), axis=0)])
        return jax.device_put(a, sharding)

    return jax.tree.map(place, tree)


#: What the chunk sizing aims at: arenas (seeds x grid points) per chunk and device. On the
#: project's 2-core CPU, with the RRNN's lean 2.3 KB state, task 1 ran at 2.3, 3.0 and 3.5 M
#: steps/s at 1024, 4096 and 16384 arenas and 2.4 at 65536 (benchmarks/revisions.py,
#: benchmarks/throughput.py); accelerators want large batches.
TARGET_ARENAS_PER_DEVICE = {"cpu": 16384}
TARGET_ARENAS_ACCELERATOR = 65536


def arenas_per_chunk(platform: str = "cpu", n_devices: int = 1) -> int:
    """Arenas a chunk aims at on `n_devices` devices of `platform` (``ridax.run`` chunks as well)."""
    return TARGET_ARENAS_PER_DEVICE.get(platform, TARGET_ARENAS_ACCELERATOR) * max(1, n_devices)
