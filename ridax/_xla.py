"""XLA:CPU workarounds that change no number."""

from __future__ import annotations

import jax
import jax.numpy as jnp


def materialize(tree):
    """``tree`` unchanged, each floating leaf computed once where it is made.

    XLA copies cheap elementwise work into every element of the large fusions that read it
    (the random hash and the TD error into each weight's update), and XLA:CPU drops
    ``lax.optimization_barrier`` before fusing. A reduction is never duplicated: x + (-0.0) is x
    for every float (and -0.0 + -0.0 is -0.0), so summing x with -0.0 materialises x bit for bit.
    """

    def one(x):
        x = jnp.asarray(x)
        if not jnp.issubdtype(x.dtype, jnp.floating):
            return x
        return jnp.sum(jnp.stack([x, jnp.full_like(x, -0.0)]), axis=0)

    return jax.tree.map(one, tree)
