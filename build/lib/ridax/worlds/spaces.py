"""Action and observation spaces with gymnax's interface (``n`` / ``shape``, ``dtype``,
``sample(key)``, ``contains(x)``), so code written for gymnax reads ridax's worlds unchanged."""

from __future__ import annotations

import jax
import jax.numpy as jnp


class Discrete:
    """Integers 0 .. n - 1."""

    def __init__(self, num_categories: int):
        self.n = int(num_categories)
        self.shape = ()
        self.dtype = jnp.int32

    def sample(self, key):
        return jax.random.randint(key, self.shape, 0, self.n).astype(self.dtype)

    def contains(self, x):
        return jnp.logical_and(x >= 0, x < self.n)

    def __repr__(self):
        return f"Discrete({self.n})"


class Box:
    """Arrays of ``shape`` with every element in [low, high]."""

    def __init__(self, low, high, shape: tuple, dtype=jnp.float32):
        self.low, self.high, self.shape, self.dtype = low, high, tuple(shape), dtype

    def sample(self, key):
        return jax.random.uniform(key, self.shape, minval=self.low, maxval=self.high).astype(self.dtype)

    def contains(self, x):
        return jnp.logical_and(jnp.all(x >= self.low), jnp.all(x <= self.high))

    def __repr__(self):
        return f"Box({self.low}, {self.high}, {self.shape}, {jnp.dtype(self.dtype).name})"


def action_spec(space):
    """A ShapeDtypeStruct pytree for one action of ``space`` (a Discrete, a Box, or any space
    with ``shape`` and ``dtype``)."""
    if hasattr(space, "spaces") and isinstance(space.spaces, dict):  # a Dict space
        return {name: action_spec(s) for name, s in space.spaces.items()}
    if hasattr(space, "spaces") and isinstance(space.spaces, (tuple, list)):  # a Tuple space
        return tuple(action_spec(s) for s in space.spaces)
    return jax.ShapeDtypeStruct(tuple(getattr(space, "shape", ())), jnp.dtype(space.dtype))
