"""ridax.core.arbitration: precedence masking (eqs. 3-2, 3-3, 3-11 .. 3-13) as a pure function over pytree actions."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from hypothesis.extra import numpy as hnp

from ridax.core import Proposal
from ridax.core.arbitration import arbitrate, inhibitions


def arbitrate_arrays(da, active, actions, rewards):
    """arbitrate with the p proposals given as arrays with a trailing rank axis."""
    p = np.shape(active)[-1]
    return arbitrate(
        da,
        [
            Proposal(jnp.asarray(active)[..., k], jnp.asarray(actions)[..., k], jnp.asarray(rewards)[..., k])
            for k in range(p)
        ],
    )


# Compiled once per shape; op-by-op eager dispatch of many shapes is what would be slow.
arbitrate_jit = jax.jit(arbitrate_arrays)
arbitrate_vmap = jax.jit(jax.vmap(arbitrate_arrays))
inhibitions_jit = jax.jit(inhibitions)


@st.composite
def proposals(draw, min_batch_dims=0):
    """(da_action [...], active [..., p], actions [..., p], reinforcements [..., p])."""
    p = draw(st.integers(1, 6))
    batch = tuple(draw(st.lists(st.integers(1, 4), min_size=min_batch_dims, max_size=2)))
    da = draw(hnp.arrays(np.int32, batch, elements=st.integers(0, 4)))
    active = draw(hnp.arrays(np.bool_, batch + (p,)))
    actions = draw(hnp.arrays(np.int32, batch + (p,), elements=st.integers(0, 4)))
    rewards = draw(hnp.arrays(np.float32, batch + (p,), elements=st.floats(-10, 10, width=32, allow_subnormal=False)))
    return da, active, actions, rewards


def reference(da, active, actions, rewards):
    """Eqs. 3-2 .. 3-13 one vehicle at a time: the highest-ranked active RI, else the DA."""
    batch, p = active.shape[:-1], active.shape[-1]
    out = {k: np.zeros(batch, t) for k, t in (("action", np.int32), ("reward", np.float32), ("winner", np.int32))}
    inhibited = np.zeros(active.shape, bool)
    for idx in np.ndindex(*batch):
        for k in range(p):
            inhibited[idx + (k,)] = active[idx][k + 1 :].any()
        top = [k for k in range(p) if active[idx][k]]
        if top:
            k = max(top)
            out["action"][idx], out["reward"][idx], out["winner"][idx] = actions[idx][k], rewards[idx][k], k + 1
        else:
            out["action"][idx], out["reward"][idx], out["winner"][idx] = da[idx], 0.0, 0
    return out, inhibited


def check(result, da, active, actions, rewards):
    expected, inhibited = reference(da, active, actions, rewards)
    np.testing.assert_array_equal(result.inhibited, inhibited)
    np.testing.assert_array_equal(result.winner, expected["winner"])
    np.testing.assert_array_equal(result.action, expected["action"])
    np.testing.assert_array_equal(result.reinforcement, expected["reward"])
    assert result.action.dtype == jnp.int32 and result.winner.dtype == jnp.int32
    assert result.reinforcement.dtype == jnp.float32 and result.inhibited.dtype == jnp.bool_
    # exactly one winner: at most one RI is active and uninhibited, and it is the winner
    uninhibited = np.asarray(active) & ~np.asarray(result.inhibited)
    assert (uninhibited.sum(-1) <= 1).all()
    np.testing.assert_array_equal(uninhibited.any(-1), np.asarray(result.winner) > 0)
    winner = np.asarray(result.winner)
    picked = np.take_along_axis(uninhibited, np.maximum(winner - 1, 0)[..., None], -1)[..., 0]
    assert picked[winner > 0].all()


@settings(max_examples=60, deadline=None)
@given(proposals())
def test_highest_ranked_active_ri_wins_else_the_da(case):
    check(arbitrate_jit(*case), *case)


@settings(max_examples=25, deadline=None)
@given(proposals(min_batch_dims=1))
def test_vmap_over_the_leading_axis_gives_each_vehicle_its_own_outcome(case):
    check(arbitrate_vmap(*case), *case)


@settings(max_examples=40, deadline=None)
@given(hnp.arrays(np.bool_, hnp.array_shapes(min_dims=1, max_dims=3, max_side=6)))
def test_inhibitions_definition(active):
    got = np.asarray(inhibitions_jit(active))
    expected = np.zeros_like(active)
    for idx in np.ndindex(*active.shape):
        expected[idx] = active[idx[:-1]][idx[-1] + 1 :].any()
    np.testing.assert_array_equal(got, expected)


def test_eager_call_on_plain_arrays_with_batch_axes():
    """No jit needed, and plain Python/NumPy inputs work: two vehicles, three RIs."""
    result = arbitrate_arrays(
        np.array([1, 2]),
        np.array([[True, False, True], [False, False, False]]),
        np.array([[0, 3, 4], [1, 1, 1]]),
        np.array([[-1.0, 2.0, 0.5], [3.0, 3.0, 3.0]]),
    )
    np.testing.assert_array_equal(result.winner, [3, 0])
    np.testing.assert_array_equal(result.action, [4, 2])
    np.testing.assert_array_equal(result.reinforcement, [0.5, 0.0])
    np.testing.assert_array_equal(result.inhibited, [[True, True, False], [False, False, False]])


def test_agreeing_ri_leaves_the_action_but_sends_its_reinforcement():
    """7.5.1: an RI proposing the DA's own action changes nothing on the actuators."""
    result = arbitrate_arrays(jnp.int32(3), jnp.array([True]), jnp.array([3]), jnp.array([1.0]))
    assert int(result.action) == 3 and int(result.winner) == 1 and float(result.reinforcement) == 1.0


def test_inactive_ri_reinforcement_never_leaks():
    result = arbitrate_arrays(
        jnp.int32(2), jnp.array([False, True, False]), jnp.array([0, 4, 1]), jnp.array([-5.0, 0.5, 7.0])
    )
    assert int(result.winner) == 2 and int(result.action) == 4 and float(result.reinforcement) == 0.5
    none = arbitrate_arrays(jnp.int32(2), jnp.array([False, False]), jnp.array([0, 4]), jnp.array([-5.0, 7.0]))
    assert int(none.winner) == 0 and int(none.action) == 2 and float(none.reinforcement) == 0.0


def test_no_reflexes_pass_the_da_action_through():
    result = arbitrate({"left": jnp.float32(0.5), "right": jnp.float32(-1.0)}, [])
    assert float(result.action["left"]) == 0.5 and float(result.action["right"]) == -1.0
    assert int(result.winner) == 0 and float(result.reinforcement) == 0.0 and result.inhibited.shape == (0,)


@settings(max_examples=40, deadline=None)
@given(
    st.lists(
        st.tuples(st.booleans(), st.floats(-2, 2, width=32), st.floats(-2, 2, width=32), st.floats(-1, 1, width=32)),
        min_size=1,
        max_size=5,
    ),
    st.floats(-2, 2, width=32),
    st.floats(-2, 2, width=32),
)
def test_pytree_actions_two_drive_commands(bids, da_left, da_right):
    """A walker-like action, a pair of signed drive speeds: the highest active RI's pair wins
    whole, never a mix of two RIs' commands."""
    da = (jnp.float32(da_left), jnp.float32(da_right))
    proposals = [
        Proposal(jnp.bool_(a), (jnp.float32(lft), jnp.float32(rgt)), jnp.float32(r)) for a, lft, rgt, r in bids
    ]
    result = jax.jit(arbitrate)(da, proposals)
    top = [k for k, bid in enumerate(bids) if bid[0]]
    want = (
        (bids[top[-1]][1], bids[top[-1]][2], bids[top[-1]][3], len(top) and top[-1] + 1)
        if top
        else (da_left, da_right, 0.0, 0)
    )
    got = (float(result.action[0]), float(result.action[1]), float(result.reinforcement), int(result.winner))
    assert got == (np.float32(want[0]), np.float32(want[1]), np.float32(want[2]), want[3])


def test_vector_actions_keep_their_shape_and_dtype_under_vmap():
    da = jnp.zeros((3, 4), jnp.float32)  # 3 vehicles, a 4-vector action
    active = jnp.array([True, False, True])
    result = jax.vmap(lambda d, a: arbitrate(d, [Proposal(a, jnp.ones(4), jnp.float32(-1.0))]))(da, active)
    assert result.action.shape == (3, 4) and result.action.dtype == jnp.float32
    np.testing.assert_array_equal(result.action, [[1] * 4, [0] * 4, [1] * 4])
    np.testing.assert_array_equal(result.reinforcement, [-1.0, 0.0, -1.0])


@pytest.mark.parametrize(
    "da_action, proposals, match",
    [
        (
            jnp.int32(1),
            [Proposal(jnp.bool_(True), 2.7, -1.0)],
            r"proposals\[0\].action: float \[\], but the DA action is int",
        ),
        (
            jnp.zeros(2),
            [Proposal(jnp.bool_(True), jnp.zeros(3), -1.0)],
            r"action: float \[3\], but the DA action is float \[2\]",
        ),
        ((1, 2), [Proposal(jnp.bool_(True), 3, -1.0)], r"proposals\[0\].action: structure"),
        (jnp.int32(1), "ab", "proposals: expected a sequence of Proposal, got str"),
        (jnp.int32(1), [Proposal(0.2, 3, -1.0)], r"proposals\[0\].active: expected a bool, got float"),
        (jnp.int32(1), [Proposal(True, 3, jnp.zeros(2))], r"proposals\[0\].reinforcement: expected shape \[\]"),
        (jnp.int32(1), [(True,)], r"proposals\[0\]: expected a Proposal"),
        (jnp.int32(1), [(True, 3)], r"proposals\[0\]: expected a Proposal"),
        (jnp.int32(1), [(True, 3, -1.0, False, 0)], r"proposals\[0\]: expected a Proposal"),
        # the index named is the proposal's own (0-based), here the second one
        (jnp.int32(1), [Proposal(True, 3, -1.0), (True, 3)], r"proposals\[1\]: expected a Proposal"),
        (
            jnp.int32(1),
            [Proposal(True, 3, -1.0), Proposal(True, 3, jnp.zeros(2))],
            r"proposals\[1\].reinforcement: expected shape \[\]",
        ),
        (
            jnp.int32(1),
            [Proposal(True, 3, -1.0), Proposal(True, 3, "high")],
            r"proposals\[1\].reinforcement: expected a number",
        ),
        (
            jnp.int32(1),
            [Proposal(True, 3, -1.0), Proposal(True, 3, -1.0, "x")],
            r"proposals\[1\].preempts: expected a bool",
        ),
    ],
)
def test_arbitrate_refuses_proposals_that_do_not_fit_the_da_action(da_action, proposals, match):
    with pytest.raises(ValueError, match=match):
        arbitrate(da_action, proposals)


def test_arbitrate_takes_python_scalars_of_the_right_kind():
    arb = arbitrate(jnp.int32(1), [Proposal(True, 3, -1.0)])
    assert int(arb.action) == 3 and float(arb.reinforcement) == -1.0 and int(arb.winner) == 1
    plain = arbitrate(jnp.int32(1), [(True, 3, -1.0), (True, 4, -0.5, False)])  # plain 3- and 4-tuples
    assert int(plain.action) == 4 and float(plain.reinforcement) == -0.5 and int(plain.winner) == 2
