"""The streaming ceiling of the engine's step: what the carried state's bytes alone allow.

Every step of a ridax vehicle reads its carried :class:`ridax.engine.VehicleState` and
writes the next one. This module builds the trivial kernel that does only that: a pytree
with exactly the leaf shapes and dtypes of the engine's carried state (derived from
``jax.eval_shape`` of ``make_vehicle(config)[0]``, never written down here), vmapped over N
vehicles, scanned over the steps with one cheap elementwise update per leaf (floats
``x * a + b`` with traced scalars, so XLA cannot fold them away; integers ``x + 1``; bools
``~x``), in the engine's own scan structure (read off the engine's jaxpr: a scan over bins of
a scan over ``bin_steps`` steps with the engine's unroll), jitted with ``ridax.jit`` (the
engine's compile options). Its vehicle-steps per second bound the engine's from above.

    template = state_template(config)
    structure = scan_structure(config, steps)
    fn = ridax.jit(make_ceiling(template, steps, structure))
    fn(seeds, np.float32(1), np.float32(0))

Each step ends in ``jax.lax.optimization_barrier`` on the state (``barrier=True``), so XLA
cannot fuse the unrolled steps' updates into one pass (``(x * a + b) * a + b``) and every
step does read and write the whole state once, as the engine's step must.
"""

from __future__ import annotations

import time

import jax
import jax.numpy as jnp
import numpy as np
from jax.extend import core as jex_core

import ridax
from ridax.runner.engine import make_vehicle


def state_template(config):
    """One vehicle's carried state as a pytree of ShapeDtypeStruct (the engine's init, traced)."""
    init, _ = make_vehicle(config)
    return jax.eval_shape(init, jax.ShapeDtypeStruct((), np.uint32), config.params())


def nbytes(leaf) -> int:
    return int(np.prod(leaf.shape, dtype=np.int64)) * np.dtype(leaf.dtype).itemsize


def leaf_breakdown(tree) -> list[dict]:
    """[{leaf, shape, dtype, bytes}] for every leaf of `tree`, in tree order."""
    return [
        dict(
            leaf=jax.tree_util.keystr(path),
            shape=list(leaf.shape),
            dtype=str(np.dtype(leaf.dtype)),
            bytes=nbytes(leaf),
        )
        for path, leaf in jax.tree_util.tree_flatten_with_path(tree)[0]
    ]


def tree_bytes(tree) -> int:
    return sum(nbytes(leaf) for leaf in jax.tree.leaves(tree))


def _scans(jaxpr):
    """[(length, unroll, nested)] for the scans of `jaxpr` not inside another scan, in order."""
    found = []
    for eqn in jaxpr.eqns:
        subs = [s.jaxpr if hasattr(s, "jaxpr") else s for s in jex_core.jaxprs_in_params(eqn.params)]
        if eqn.primitive.name == "scan":
            nested = [scan for sub in subs for scan in _scans(sub)]
            found.append((int(eqn.params["length"]), eqn.params["unroll"], nested))
        else:
            found.extend(scan for sub in subs for scan in _scans(sub))
    return found


def scan_structure(config, steps: int) -> dict:
    """The engine's scan structure for a ``record="bins"`` run of `steps` steps, read off its
    jaxpr: the last top-level scan over bins (``bins`` of them, unroll ``bins_unroll``) with its
    inner scan over ``bin_steps`` steps (``unroll``), and the ``remainder`` steps after it."""
    run_fn = ridax.make_run(config, steps, record="bins")
    jaxpr = jax.make_jaxpr(run_fn)(jax.ShapeDtypeStruct((1,), np.uint32), config.params()).jaxpr
    nested = [scan for scan in _scans(jaxpr) if scan[2]]
    if nested:
        bins, bins_unroll, inner = nested[-1]
        bin_steps, unroll, _ = inner[0]
        source = "engine jaxpr"
    else:  # fewer steps than one bin, or an engine without the nested scan: one scan of bin_steps
        bins, bins_unroll, bin_steps, unroll = 0, 1, config.bin_steps, 1
        top = _scans(jaxpr)
        if top:
            unroll = top[-1][1]
        source = "engine jaxpr (no scan over bins)" if top else "config.bin_steps (no scan found)"
    if isinstance(unroll, bool):
        unroll = bin_steps if unroll else 1
    if isinstance(bins_unroll, bool):
        bins_unroll = bins if bins_unroll else 1
    return dict(
        bins=int(bins),
        bins_unroll=int(bins_unroll),
        bin_steps=int(bin_steps),
        unroll=int(unroll),
        remainder=int(steps - bins * bin_steps),
        source=source,
    )


def _update(leaf, a, b):
    if leaf.dtype == jnp.bool_:
        return ~leaf
    if jnp.issubdtype(leaf.dtype, jnp.floating):
        return leaf * a.astype(leaf.dtype) + b.astype(leaf.dtype)
    return leaf + jnp.ones((), leaf.dtype)


def make_ceiling(template, steps: int, structure: dict, barrier: bool = True):
    """``fn(seeds: uint32 [N], a: float32 [], b: float32 []) -> state [N, ...]``: the state with
    `template`'s leaves, built from each seed and updated elementwise every step."""
    bin_steps, unroll = structure["bin_steps"], structure["unroll"]
    bins = structure["bins"]
    remainder = steps - bins * bin_steps

    def init_one(seed):
        return jax.tree.map(lambda leaf: jnp.full(leaf.shape, seed, leaf.dtype), template)

    def step_one(state, a, b):
        return jax.tree.map(lambda leaf: _update(leaf, a, b), state)

    def run_one(seed, a, b):
        def step(state, _):
            state = step_one(state, a, b)
            return (jax.lax.optimization_barrier(state) if barrier else state), None

        def run_bin(state, length):
            return jax.lax.scan(step, state, None, length=length, unroll=min(unroll, length))[0]

        state = init_one(seed)
        if bins:
            state = jax.lax.scan(
                lambda s, _: (run_bin(s, bin_steps), None), state, None, length=bins, unroll=structure["bins_unroll"]
            )[0]
        if remainder:
            state = run_bin(state, remainder)
        return state

    def fn(seeds, a, b):
        return jax.vmap(run_one, in_axes=(0, None, None))(seeds, a, b)

    return fn


def time_compiled(jitted, args, repeats: int, budget: float):
    """(compile_s, best_run_s, calls): lower and compile `jitted` on `args` (timed apart), then
    call the executable until `repeats` calls or `budget` seconds, each ended by
    ``jax.block_until_ready``; the best call counts."""
    start = time.perf_counter()
    compiled = jitted.lower(*args).compile()
    compile_s = time.perf_counter() - start
    best, spent, calls = float("inf"), 0.0, 0
    while calls < max(repeats, 1) and (calls == 0 or spent < budget):
        start = time.perf_counter()
        jax.block_until_ready(compiled(*args))
        elapsed = time.perf_counter() - start
        best, spent, calls = min(best, elapsed), spent + elapsed, calls + 1
    return compile_s, best, calls
