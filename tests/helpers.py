"""Shared helpers for the ridax tests: small maps, bitwise comparison, jitted moves."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

import ridax
from ridax import arena as arena_lib

#: Steps and seeds shared by the engine-level tests, so `ridax.make_run` (lru-cached per
#: config, steps, record) and jit (per seed count) compile each configuration once.
STEPS = 25  # bins of 10: two full bins and one of 5, so the short-bin path runs too
N_SEEDS = 4
N_BINS = 3
BIN_LENGTHS = (10, 10, 5)


def arena_from(*rows: str, name: str = "test") -> arena_lib.Arena:
    """An Arena from map lines."""
    return arena_lib.from_ascii("\n".join(rows), name=name)


def arena_from_walls(walls) -> arena_lib.Arena:
    """An Arena from a bool [H, W] wall mask."""
    walls = np.asarray(walls, bool)
    return arena_lib.Arena(rows=tuple("".join("#" if w else "." for w in row) for row in walls))


def blocked_of(arena: arena_lib.Arena):
    return jnp.asarray(arena.tables.blocked)


def leaves_with_paths(tree):
    return [
        (jax.tree_util.keystr(path), np.asarray(leaf)) for path, leaf in jax.tree_util.tree_flatten_with_path(tree)[0]
    ]


def assert_trees_bitwise_equal(a, b) -> None:
    """Same structure, and every leaf the same dtype, shape and bytes."""
    assert jax.tree.structure(a) == jax.tree.structure(b)
    for (path, x), (_, y) in zip(leaves_with_paths(a), leaves_with_paths(b)):
        assert x.dtype == y.dtype and x.shape == y.shape, path
        assert x.tobytes() == y.tobytes(), f"{path} differs"


def seed_slice(result, index: int):
    """The result of one seed (keeping the seed axis, length 1)."""
    return jax.tree.map(lambda a: a[index : index + 1], result)


@functools.partial(jax.jit)
def walk(blocked, row, col, heading, actions):
    """Apply a sequence of actions with ``arena.move``; returns the poses [T + 1, 3] and
    collisions [T]."""

    def body(pose, action):
        r, c, h, hit = arena_lib.move(blocked, pose[0], pose[1], pose[2], action)
        new = jnp.stack([r, c, h])
        return new, (new, hit)

    start = jnp.stack([row, col, heading]).astype(jnp.int32)
    _, (poses, hits) = jax.lax.scan(body, start, actions)
    return jnp.concatenate([start[None], poses]), hits


def assert_physical_trajectory(arena: arena_lib.Arena, poses, winner=None) -> None:
    """Poses [..., T + 1, 3] stay on free cells, and each step turns at most two heading units
    and then either moves one cell along its new heading or stays put (blocked).

    A blocked move keeps the heading, except that a reflex's blocked move still turns in
    place: pass the recorded ``winner`` [..., T] to allow that on steps a reflex won; without
    it every blocked move must keep the heading (plain ``arena.move``).
    """
    poses = np.asarray(poses, np.int64)
    poses = poses.reshape(-1, poses.shape[-2], 3)
    h, w = arena.shape
    rows, cols, heads = poses[..., 0], poses[..., 1], poses[..., 2]
    assert ((rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)).all(), "a pose left the arena"
    assert not arena.walls[rows, cols].any(), "a pose is inside a wall"
    assert ((heads >= 0) & (heads < arena_lib.N_HEADINGS)).all()
    d_row, d_col = np.diff(rows, axis=-1), np.diff(cols, axis=-1)
    stayed = (d_row == 0) & (d_col == 0)
    turn = (heads[..., 1:] - heads[..., :-1]) % arena_lib.N_HEADINGS
    assert np.isin(turn, [6, 7, 0, 1, 2]).all(), "a step turned more than 90 degrees"
    by_da = np.ones_like(stayed) if winner is None else (np.asarray(winner).reshape(stayed.shape) == 0)
    assert (turn[stayed & by_da] == 0).all(), "a blocked move of the DA changed the heading"
    moved = ~stayed
    deltas = arena_lib.DELTAS[heads[..., 1:]]
    assert (deltas[..., 0][moved] == d_row[moved]).all() and (deltas[..., 1][moved] == d_col[moved]).all(), (
        "a move did not go one cell along the new heading"
    )


def run_small(config, seeds=N_SEEDS, steps=STEPS, **kwargs):
    return ridax.run(config, seeds=seeds, steps=steps, **kwargs)
