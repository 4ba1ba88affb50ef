"""The task-1 vehicle as a plain NumPy loop: what a user would write instead of the engine.

One Python loop over time; every step is a handful of NumPy operations over the arena axis
(N vehicles side by side, arrays [N, ...]). It is the same vehicle as ``ridax.make_vehicle``
for an RRNN DA ("conventional" critic) with at most one :class:`ridax.reflexes.CollisionReflex`:

    sonar levels (precomputed table) -> one-hot x
    RRNN step: update for the previous step, then act, then the traces (as ``RRNN.step``)
    whiskers test the DA's move; the collision RI fires or holds (sustain)
    arbitration (the RI wins when active); move (a reflex's blocked move still turns)
    R = R_RI if the RI won, else collision_reinforcement if the step collided, else 0

Random numbers are the engine's counter hash (``ridax.rng``, generator "hash") re-done in
NumPy uint32 arithmetic, with the same streams and step numbering, and all arithmetic is
float32, so a seed follows the engine's trajectory; it can leave it only where float
rounding (XLA's and NumPy's dot sums and tanh differ in the last bit) flips a near-tie in the
DA's argmax. ``tests/test_numpy_reference.py`` checks the collision counts agree.

    result = run_numpy(ridax.tasks.task1(), seeds=np.arange(1024), steps=1000)
"""

from __future__ import annotations

import numpy as np

from ridax import arena as arena_lib, sensors
from ridax.runner import rng
from ridax.learners.rrnn import RRNN
from ridax.worlds.grid.reflexes import CollisionReflex

_U32 = np.uint32
_F32 = np.float32


def _mix(x):
    """ridax.rng._mix in NumPy uint32 arithmetic (wraps modulo 2**32)."""
    x = x ^ (x >> _U32(16))
    x = x * _U32(0x7FEB352D)
    x = x ^ (x >> _U32(15))
    x = x * _U32(0x846CA68B)
    return x ^ (x >> _U32(16))


def uniform(seeds, step: int, stream: int, size: int):
    """float32 [N, size]: ``ridax.rng.uniform("hash", seed, step, stream, (size,))`` per seed."""
    salt = _U32((step * 0x85EBCA6B + stream * 0xC2B2AE35) % 2**32)
    base = _mix(_mix(seeds ^ _U32(0x9E3779B9)) ^ salt)
    counters = np.arange(size, dtype=_U32) * _U32(0x27D4EB2F)
    bits = _mix(base[:, None] + counters[None, :])
    return (bits >> _U32(8)).astype(_F32) * _F32(2.0**-24)


def signed(u, scale):
    return (_F32(2.0) * u - _F32(1.0)) * _F32(scale)


def _check(config):
    learner = config.learner
    if not isinstance(learner, RRNN) or learner.critic != "conventional":
        raise ValueError("numpy_vehicle: only an RRNN learner with the conventional critic")
    if config.rng != "hash" or config.da_inputs != ("sonar",):
        raise ValueError("numpy_vehicle: only rng='hash' and da_inputs=('sonar',)")
    if len(config.reflexes) > 1 or any(not isinstance(r, CollisionReflex) for r in config.reflexes):
        raise ValueError("numpy_vehicle: at most one CollisionReflex")


def run_numpy(config, seeds, steps: int):
    """Run `config` for `steps` steps for every seed.

    Returns a dict of NumPy arrays: collisions_per_bin int32 [N, B] (bins of
    ``config.bin_steps``, as ``ridax.Result``), collisions bool [N, T] and winner int8 [N, T].
    """
    _check(config)
    learner = config.learner
    reflex = config.reflexes[0] if config.reflexes else None
    seeds = np.asarray(seeds, dtype=_U32)
    n = len(seeds)
    rows = np.arange(n)
    p, hood = learner.features, learner.neighbourhood

    tables = config.arena.tables
    blocked = tables.blocked
    sonar_levels = sensors.sonar_levels(tables, config.near_max, config.middle_max)  # [H, W, 8, 5]
    turns, deltas = arena_lib.TURNS, arena_lib.DELTAS
    sensor_offsets = np.arange(sensors.N_RING) * sensors.N_LEVELS

    # init: the weights from (seed, step 0, STREAM_INIT); traces zero
    n_in = sensors.SONAR_INPUTS
    weights = signed(uniform(seeds, 0, rng.STREAM_INIT, learner.n_init(n_in)), 1.0)
    v = weights[:, : n_in * p].reshape(n, n_in, p).copy()
    w = weights[:, n_in * p : n_in * p + p * 5].reshape(n, p, 5).copy()
    critic_w = weights[:, n_in * p + p * 5 : -1].copy()
    critic_b = weights[:, -1].copy()
    trace_v, trace_w = np.zeros_like(v), np.zeros_like(w)
    last_g, last_p = np.zeros((n, p), _F32), np.zeros(n, _F32)
    pending = np.zeros(n, bool)
    if config.start is None:
        free = np.array([(r, c, h) for r, c in np.argwhere(~config.arena.walls) for h in range(8)], np.int64)
        u = uniform(seeds, 0, rng.STREAM_START, 1)[:, 0]
        index = np.minimum((u * _F32(len(free))).astype(np.int64), len(free) - 1)
        row, col, heading = free[index].T.copy()
    else:
        row, col, heading = (np.full(n, value, np.int64) for value in config.start)
    reinforcement = np.zeros(n, _F32)
    hold = np.zeros(n, np.int64)
    held_action = np.zeros(n, np.int64)  # L

    f32 = {
        name: _F32(getattr(learner, name))
        for name in (
            "feature_rate",
            "action_rate",
            "feature_trace",
            "action_trace",
            "discount",
            "critic_rate",
            "feature_noise",
            "action_noise",
        )
    }
    collision_r = _F32(config.collision_reinforcement)
    if reflex is not None:
        sustain, reflex_r = reflex.sustain, _F32(reflex.reinforcement)

    collisions = np.zeros((n, steps), bool)
    winners = np.zeros((n, steps), np.int8)
    for t in range(steps):
        t1 = t + 1
        # senses and the DA's input: five sensors, each one-hot over three levels
        active_inputs = sonar_levels[row, col, heading] + sensor_offsets  # [N, 5], increasing
        x = np.zeros((n, n_in), _F32)
        x[rows[:, None], active_inputs] = 1.0
        u = uniform(seeds, t1, rng.STREAM_LEARNER, p + 5)

        # RRNN.step: features of x with the old v (x is one-hot: x @ v sums five rows of v)
        f = v[rows, active_inputs[:, 0]]
        for k in range(1, sensors.N_RING):
            f = f + v[rows, active_inputs[:, k]]
        f = f + signed(u[:, :p], f32["feature_noise"])
        if hood:
            padded = np.pad(f, ((0, 0), (hood, hood)), constant_values=-np.inf)
            hood_max = padded[:, :p]
            for shift in range(1, 2 * hood + 1):
                hood_max = np.maximum(hood_max, padded[:, shift : shift + p])
            g = np.where(f >= hood_max, f, _F32(0.0))
        else:
            g = f
        p_now = np.tanh(np.einsum("np,np->n", g, critic_w) + critic_b)
        internal = np.where(pending, reinforcement + f32["discount"] * p_now - last_p, _F32(0.0))
        critic_w = critic_w + (f32["critic_rate"] * internal)[:, None] * last_g
        critic_b = critic_b + f32["critic_rate"] * internal
        v = v + (f32["feature_rate"] * internal)[:, None, None] * trace_v
        w = w + (f32["action_rate"] * internal)[:, None, None] * trace_w
        a = np.einsum("np,npa->na", g, w) + signed(u[:, p:], f32["action_noise"])
        da_action = np.argmax(a, axis=1)
        chosen = np.zeros((n, 5), _F32)
        chosen[rows, da_action] = 1.0
        trace_v = f32["feature_trace"] * trace_v + (_F32(1.0) - f32["feature_trace"]) * (x[:, :, None] * g[:, None, :])
        trace_w = f32["action_trace"] * trace_w + (_F32(1.0) - f32["action_trace"]) * (
            g[:, :, None] * chosen[:, None, :]
        )
        last_g, last_p, pending = g, p_now, np.ones(n, bool)

        # whiskers test the DA's move
        da_heading = (heading + turns[da_action]) % 8
        contact = blocked[row, col, da_heading]
        left_wall = blocked[row, col, (da_heading - 1) % 8]
        right_wall = blocked[row, col, (da_heading + 1) % 8]
        left = contact & (left_wall | ~right_wall)
        right = contact & (right_wall | ~left_wall)

        # the collision RI and the arbitration
        if reflex is not None:
            u_reflex = uniform(seeds, t1, rng.STREAM_REFLEX + reflex.rank, 1)[:, 0]
            turn_right = np.where(left & right, u_reflex < _F32(0.5), left)
            reflex_action = np.where(turn_right, 4, 0)  # R, L
            holding = hold > 0
            fire = (left | right) & ~holding
            ri_active = fire | holding
            action = np.where(ri_active, np.where(holding, held_action, reflex_action), da_action)
            ri_r = np.where(fire, reflex_r, _F32(0.0))
            hold = np.where(fire, sustain - 1, np.maximum(hold - 1, 0))
            held_action = np.where(fire, reflex_action, held_action)
            preempted = holding
        else:
            ri_active = preempted = np.zeros(n, bool)
            action, ri_r = da_action, np.zeros(n, _F32)

        # move; a blocked move keeps the cell, and keeps the heading unless a reflex moved
        new_heading = (heading + turns[action]) % 8
        blocked_move = blocked[row, col, new_heading]
        row = np.where(blocked_move, row, row + deltas[new_heading, 0])
        col = np.where(blocked_move, col, col + deltas[new_heading, 1])
        heading = np.where(blocked_move & ~ri_active, heading, new_heading)
        collided = blocked_move | ((left | right) & ~preempted)
        reinforcement = np.where(ri_active, ri_r, np.where(collided, collision_r, _F32(0.0))).astype(_F32)
        collisions[:, t] = collided
        winners[:, t] = ri_active

    width = config.bin_steps
    n_bins = -(-steps // width)
    padded = np.zeros((n, n_bins * width), np.int32)
    padded[:, :steps] = collisions
    return dict(
        collisions_per_bin=padded.reshape(n, n_bins, width).sum(-1, dtype=np.int32),
        collisions=collisions,
        winner=winners,
        final=dict(
            v=v,
            w=w,
            trace_v=trace_v,
            trace_w=trace_w,
            critic_w=critic_w,
            critic_b=critic_b,
            row=row,
            col=col,
            heading=heading,
        ),
    )
