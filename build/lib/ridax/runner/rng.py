"""Per-seed random numbers that depend only on (seed, step, stream), never on the batch.

Two generators, chosen by static config:

- ``"hash"`` (default): a counter-based integer hash (the "lowbias32" finaliser, applied
  three times) turned into uniform floats. Several times cheaper than threefry on the CPU,
  where random numbers were ~40 % of a step. The thesis gives no
  distribution for its noise terms, so uniform noise is a faithful reading.
- ``"threefry"``: JAX's default PRNG, keyed by ``jax.random.key(seed)`` and folded with the
  step and stream: slower, and a check that results do not hinge on the hash.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

GENERATORS = ("hash", "threefry")

# Stream numbers keep the uses of one (seed, step) apart.
STREAM_INIT = 1
STREAM_LEARNER = 2
STREAM_START = 3
STREAM_REFLEX = 16  # + rank
STREAM_SHAPING = 1 << 20  # + rank: a shaping reflex never shares an RI's stream


def _mix(x):
    x = x ^ (x >> 16)
    x = x * jnp.uint32(0x7FEB352D)
    x = x ^ (x >> 15)
    x = x * jnp.uint32(0x846CA68B)
    return x ^ (x >> 16)


def uniform(generator: str, seed, step, stream: int, shape: tuple[int, ...]):
    """float32 `shape` uniform in [0, 1), a pure function of (seed, step, stream).

    Args:
      generator: "hash" or "threefry" (static).
      seed: uint32 scalar, the vehicle's seed.
      step: int32 scalar, the time step (0 for initialisation).
      stream: static int separating the uses within one step.
    """
    if generator == "threefry":
        key = jax.random.fold_in(jax.random.fold_in(jax.random.key(seed), step), stream)
        return jax.random.uniform(key, shape, dtype=jnp.float32)
    size = 1
    for n in shape:
        size *= n
    base = _mix(
        _mix(jnp.asarray(seed, jnp.uint32) ^ jnp.uint32(0x9E3779B9))
        ^ (jnp.asarray(step, jnp.uint32) * jnp.uint32(0x85EBCA6B) + jnp.uint32(stream) * jnp.uint32(0xC2B2AE35))
    )
    bits = _mix(base + jnp.arange(size, dtype=jnp.uint32) * jnp.uint32(0x27D4EB2F))
    return ((bits >> 8).astype(jnp.float32) * jnp.float32(2.0**-24)).reshape(shape)
