"""ridax.core: the cascade, the RIDA step and reflex validation, on no world in particular."""

from __future__ import annotations

import dataclasses
import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import ridax
from ridax import core
from ridax.core import Proposal, Teacher
from ridax.worlds.grid.reflexes import CollisionReflex, from_function


def _override_when(threshold, rank, to):
    """A stateless RI over a float action: active when below's first entry exceeds threshold."""

    def fn(params, senses, below, u):
        return Proposal(
            active=below[0] > threshold, action=jnp.full(2, to, jnp.float32), reinforcement=jnp.float32(-rank)
        )

    return from_function(f"ri{rank}", rank=rank, fn=fn)


def test_each_ri_sees_the_action_from_below():
    """RI_2 fires on RI_1's action, not on phi_DA: the cascade (each RI tests the move from below)."""
    ri1 = _override_when(0.5, 1, 2.0)  # phi_DA 1.0 > 0.5: RI_1 proposes 2.0
    ri2 = _override_when(1.5, 2, -3.0)  # only RI_1's 2.0 exceeds 1.5
    senses, da = {}, jnp.array([1.0, 1.0])
    proposals, _, _ = core.cascade(
        (ri1, ri2), ({}, {}), (ri1.init(), ri2.init()), senses, da, (jnp.zeros(0), jnp.zeros(0))
    )
    assert bool(proposals[0].active) and bool(proposals[1].active)
    decision, _ = core.decide((ri1, ri2), ({}, {}), (ri1.init(), ri2.init()), senses, da, (jnp.zeros(0),) * 2)
    np.testing.assert_array_equal(decision.action, [-3.0, -3.0])
    assert int(decision.winner) == 2 and float(decision.reinforcement) == -2.0 and bool(decision.overrode)
    alone, _ = core.decide((ri2,), ({},), (ri2.init(),), senses, da, (jnp.zeros(0),))
    assert int(alone.winner) == 0 and not bool(alone.overrode)  # without RI_1, RI_2 never sees 2.0


def test_probe_senses_test_the_action_from_below():
    seen = []

    def probe(action):
        seen.append(action)
        return {"touch": action > 2}

    def pusher(params, senses, below, u):
        return Proposal(active=jnp.bool_(True), action=jnp.int32(4), reinforcement=jnp.float32(0.0))

    def guard(params, senses, below, u):
        return Proposal(active=senses["touch"], action=jnp.int32(0), reinforcement=jnp.float32(-1.0))

    ris = (from_function("push", 1, pusher), from_function("guard", 2, guard))
    decision, _ = core.decide(ris, ({}, {}), tuple(r.init() for r in ris), {}, jnp.int32(1), (jnp.zeros(0),) * 2, probe)
    assert [int(a) for a in seen] == [1, 4]  # RI_1 probed phi_DA, RI_2 probed RI_1's action
    assert int(decision.action) == 0 and int(decision.winner) == 2
    assert [bool(p["touch"]) for p in decision.probes] == [False, True]


class _Counter:
    """A tiny learner: proposes its step count mod 5 and records what it was taught."""

    name, n_noise = "counter", 0

    def n_init(self, n_inputs):
        return 0

    def params(self):
        return {}

    def init(self, params, n_inputs, u_init):
        return {"t": jnp.int32(0), "last_r": jnp.float32(0.0), "taught": jnp.bool_(False), "target": jnp.int32(-1)}

    def step(self, params, state, x, reinforcement, u, teacher: Teacher):
        new = {"t": state["t"] + 1, "last_r": reinforcement, "taught": teacher.taught, "target": teacher.action}
        return (state["t"] % 5).astype(jnp.int32), new

    def act(self, state, x):
        return jnp.int32(0)

    def end_phase(self, params, state):
        return state


def test_rida_step_routes_one_reinforcement_and_the_teacher_back_to_the_da():
    learner = _Counter()
    assert isinstance(learner, core.Learner)
    ri = from_function("stop-at-3", 1, lambda p, s, below, u: Proposal(below == 3, jnp.int32(0), jnp.float32(-1.0)))
    state = core.init_state(learner.init({}, 0, None), (ri.init(),), jnp.int32(0))
    rewards, winners = [], []
    for t in range(6):
        decision, state = core.rida_step(
            learner, (ri,), {}, ({},), state, jnp.zeros(1), {}, jnp.zeros(0), (jnp.zeros(0),)
        )
        winners.append(int(decision.winner))
        state = core.reinforce(state, decision, reward=jnp.float32(0.5))  # the world's reward for the DA's move
        rewards.append(float(state.reinforcement))
    assert winners == [0, 0, 0, 1, 0, 0]
    assert rewards == [0.5, 0.5, 0.5, -1.0, 0.5, 0.5]  # the RI's R when it won, else the world's
    # the DA saw, at step 5, the signals of step 4: the RI's -1 and its action 0 as the target
    decision, state = core.rida_step(learner, (ri,), {}, ({},), state, jnp.zeros(1), {}, jnp.zeros(0), (jnp.zeros(0),))
    assert bool(state.teacher.taught) is False  # reinforce() has not run for this step yet


@settings(max_examples=30, deadline=None)
@given(st.lists(st.integers(1, 50), min_size=1, max_size=5, unique=True), st.data())
def test_check_reflexes_sorts_by_rank_and_refuses_clashes(ranks, data):
    ris = tuple(CollisionReflex(rank=r, name=f"c{r}") for r in ranks)
    spec = {"whiskers": jax.ShapeDtypeStruct((2,), bool)}
    ordered = core.check_reflexes(ris, spec, jax.ShapeDtypeStruct((), jnp.int32))
    assert [r.rank for r in ordered] == sorted(ranks)
    clash = data.draw(st.sampled_from(ranks))
    with pytest.raises(ValueError, match="share rank"):
        core.check_reflexes(
            ris + (CollisionReflex(rank=clash, name="again"),), spec, jax.ShapeDtypeStruct((), jnp.int32)
        )


def test_check_reflexes_names_a_reflex_with_the_wrong_action_structure():
    drive = {"left": jax.ShapeDtypeStruct((), jnp.float32), "right": jax.ShapeDtypeStruct((), jnp.float32)}
    with pytest.raises(ValueError, match="reflex 'collision' proposes actions"):
        core.check_reflexes((CollisionReflex(),), {"whiskers": jax.ShapeDtypeStruct((2,), bool)}, drive)
    with pytest.raises(ValueError, match="reflex 'collision' failed on this world's senses"):
        core.check_reflexes((CollisionReflex(),), {}, jax.ShapeDtypeStruct((), jnp.int32))  # no whiskers
    with pytest.raises(ValueError, match="is not a reflex"):
        core.check_reflexes(("x",), {}, jax.ShapeDtypeStruct((), jnp.int32))


def test_vehicle_config_refuses_a_reflex_whose_actions_do_not_fit_the_grid():
    vector = from_function("vector", 3, lambda p, s, b, u: Proposal(jnp.bool_(True), jnp.zeros(2), jnp.float32(0)))
    with pytest.raises(ValueError, match="reflex 'vector'"):
        ridax.run(ridax.tasks.task1().replace(reflexes=(CollisionReflex(), vector)), seeds=2, steps=5)


def _decided(winner: int, preempts: tuple):
    """A Decision won by RI ``winner`` (0: the DA) over RIs that preempt as given."""
    proposals = tuple(Proposal(jnp.bool_(True), jnp.int32(0), jnp.float32(-1.0), jnp.bool_(p)) for p in preempts)
    zero = jnp.int32(0)
    return core.Decision(zero, zero, jnp.float32(0.0), jnp.int32(winner), jnp.bool_(False), proposals, ())


@pytest.mark.parametrize(
    "winner, preempts, touched, expected",
    [
        (0, (False, False), (True, True), False),  # the DA acted: its own move is the world's to count
        (1, (False, False), (True, False), True),  # RI_1 replaced the DA's move, which touched
        (1, (False, False), (False, True), False),  # ... which did not touch (RI_2's below did)
        (2, (False, False), (False, True), True),  # RI_2 replaced RI_1's move, which touched
        (2, (False, False), (True, False), False),
        (2, (False, True), (False, True), False),  # RI_2 preempted: the move below was never tried
        (1, (True, False), (True, True), False),
    ],
)
def test_tried_below_counts_the_replaced_move_that_touched(winner, preempts, touched, expected):
    decision = _decided(winner, preempts)
    assert bool(core.tried_below(decision, jnp.asarray(touched))) is expected


@dataclasses.dataclass(frozen=True)
class _Ranked:
    """A reflex of any rank, constant proposal ``action`` (None: it passes ``below`` on)."""

    rank: object = 1
    name: str = "r"
    n_noise: int = 0
    action: object = None

    def params(self):
        return ()

    def init(self):
        return jnp.int32(0)

    def propose(self, params, state, senses, below, u):
        action = below if self.action is None else jax.tree.map(jnp.int32, self.action)
        return Proposal(jnp.bool_(True), action, jnp.float32(0.0)), state


@pytest.mark.parametrize("rank", [True, 0, -1, 1.5, "1"])
def test_check_ranks_refuses_what_is_not_a_positive_int(rank):
    with pytest.raises(ValueError, match=rf"reflex 'r' has rank {re.escape(repr(rank))}; ranks are positive integers"):
        core.check_ranks((_Ranked(rank),))
    core.check_ranks((_Ranked(1), _Ranked(7, name="s")))  # the control


@pytest.mark.parametrize("action, refused", [(-1, True), (0, False), (4, False), (5, True)])
def test_check_actions_refuses_a_constant_action_outside_the_range(action, refused):
    """(lo, hi) = (0, 5): the edges belong (0, 4) or not (-1, 5), for a scalar action and for
    the second leaf of a pair (so the check reads the action's leaves, not active's or R's)."""
    scalar, pair = jax.ShapeDtypeStruct((), jnp.int32), (jax.ShapeDtypeStruct((), jnp.int32),) * 2
    for spec, constant in ((scalar, action), (pair, (2, action)), (pair, (action, 2))):
        call = lambda: core.check_actions((_Ranked(action=constant),), {}, spec, action_range=(0, 5))  # noqa: E731
        if refused:
            with pytest.raises(ValueError, match=rf"reflex 'r' always proposes action {action}, outside .* 0..4"):
                call()
        else:
            call()
    core.check_actions((_Ranked(),), {}, scalar, action_range=(0, 5))  # a traced action: the engine's to check


def test_check_ranks_refuses_two_reflexes_of_one_name():
    with pytest.raises(ValueError, match=r"two components are named 'c'; names must be unique"):
        core.check_ranks((_Ranked(1, name="c"), _Ranked(2, name="c"), _Ranked(3, name="d")))


def test_check_actions_refuses_an_action_of_the_right_shape_and_the_wrong_kind():
    """A float action for a world of int actions (same structure, same shape) is refused."""
    floating = from_function(
        "floating", 1, lambda p, s, b, u: Proposal(jnp.bool_(True), jnp.float32(2), jnp.float32(0))
    )
    with pytest.raises(ValueError, match="reflex 'floating' proposes actions"):
        core.check_actions((floating,), {}, jax.ShapeDtypeStruct((), jnp.int32))
    core.check_actions((_Ranked(),), {}, jax.ShapeDtypeStruct((), jnp.int32))  # the control


def test_a_fresh_rida_state_has_nothing_pending():
    """No reinforcement, no teacher: the teacher's action is -1 in the world's action layout."""
    state = core.init_state(jnp.zeros(3), (jnp.int32(0),), action_like=(jnp.int32(0), jnp.zeros(2)))
    assert float(state.reinforcement) == 0.0 and not bool(state.teacher.taught)
    assert [np.asarray(a).tolist() for a in state.teacher.action] == [-1, [-1.0, -1.0]]
