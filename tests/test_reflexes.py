"""ridax.reflexes: the collision RI (turn away, -1, sustain) and user RIs from functions."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.stats import binomtest

import ridax
from ridax.runner import rng
from ridax.worlds.grid.arena import ACTIONS
from ridax.worlds.grid.reflexes import CollisionReflex, Proposal, from_function

from helpers import N_SEEDS, STEPS, assert_physical_trajectory, blocked_of, run_small

L, R, F = ACTIONS.index("L"), ACTIONS.index("R"), ACTIONS.index("F")
NO_U = jnp.zeros(1, jnp.float32)


def touch(left: bool, right: bool):
    return {"whiskers": jnp.array([left, right])}


def propose(reflex, state, senses, u=NO_U, params=None):
    return reflex.propose(params if params is not None else reflex.params(), state, senses, jnp.int32(F), u)


def run_sequence(reflex, contacts, params=None):
    """Feed whisker readings (a list of (left, right)) step by step; returns the proposals."""
    state = reflex.init()
    out = []
    for left, right in contacts:
        proposal, state = propose(reflex, state, touch(left, right), params=params)
        out.append(jax.tree.map(lambda v: np.asarray(v).item(), proposal))
    return out


@pytest.mark.parametrize("left, right, action", [(True, False, R), (False, True, L)])
def test_collision_ri_turns_away_from_the_touched_side(left, right, action):
    reflex = CollisionReflex()
    proposal, _ = propose(reflex, reflex.init(), touch(left, right))
    assert bool(proposal.active) and int(proposal.action) == action
    assert float(proposal.reinforcement) == -1.0
    assert not bool(proposal.preempts)


def test_collision_ri_is_inactive_without_contact():
    reflex = CollisionReflex()
    proposal, state = propose(reflex, reflex.init(), touch(False, False))
    assert not bool(proposal.active) and float(proposal.reinforcement) == 0.0
    assert int(state.hold) == 0


def test_head_on_turns_left_or_right_with_probability_one_half():
    """Over the engine's own noise stream for the RI, head-on contact picks R about half the time."""
    reflex = CollisionReflex()
    n = 4000
    seeds = jnp.arange(n, dtype=jnp.uint32)
    u = jax.vmap(lambda s: rng.uniform("hash", s, 1, rng.STREAM_REFLEX + reflex.rank, (reflex.n_noise,)))(seeds)
    actions = jax.vmap(lambda u: propose(reflex, reflex.init(), touch(True, True), u)[0].action)(u)
    actions = np.asarray(actions)
    assert set(np.unique(actions)) == {L, R}
    assert binomtest(int((actions == R).sum()), n, 0.5).pvalue > 1e-3


def test_reinforcement_only_on_the_contact_step_and_sustain_holds_control():
    reflex = CollisionReflex(sustain=3)
    out = run_sequence(reflex, [(True, False), (False, False), (False, False), (False, False), (False, False)])
    assert [p.active for p in out] == [True, True, True, False, False]
    assert [p.reinforcement for p in out] == [-1.0, 0.0, 0.0, 0.0, 0.0]
    assert [p.preempts for p in out] == [False, True, True, False, False]
    assert [p.action for p in out[:3]] == [R, R, R]  # repeats the turn it chose


def test_contact_while_holding_does_not_refire_and_fires_again_after_release():
    reflex = CollisionReflex(sustain=3)
    out = run_sequence(reflex, [(False, True), (True, False), (True, False), (True, False), (False, False)])
    assert [p.reinforcement for p in out] == [-1.0, 0.0, 0.0, -1.0, 0.0]
    assert [p.preempts for p in out] == [False, True, True, False, True]
    assert [p.action for p in out] == [L, L, L, R, R]  # the held turn, then the new one


def test_sustain_one_never_holds():
    out = run_sequence(CollisionReflex(), [(True, False), (False, False), (True, True)])
    assert [p.active for p in out] == [True, False, True]
    assert not any(p.preempts for p in out)


def test_collision_ri_params_are_traced():
    reflex = CollisionReflex()
    params = reflex.params().replace(sustain=jnp.int32(2), reinforcement=jnp.float32(-0.25))
    out = run_sequence(reflex, [(True, False), (False, False), (False, False)], params=params)
    assert [p.reinforcement for p in out] == [-0.25, 0.0, 0.0]
    assert [p.active for p in out] == [True, True, False]


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"sustain": 0}, "reflex collision.sustain"),
        ({"rank": 0}, "reflex collision.rank"),
        ({"reinforcement": float("nan")}, "reflex collision.reinforcement"),
    ],
)
def test_collision_ri_validation(kwargs, field):
    with pytest.raises(ValueError, match=field):
        CollisionReflex(**kwargs)


# --- in a vehicle --------------------------------------------------------------------------


def test_task0_collision_ri_controls_exactly_the_contact_steps():
    result = run_small(ridax.tasks.task0())
    winner, collided, reward = (np.asarray(a) for a in (result.winner, result.collisions, result.reinforcement))
    assert collided.any()
    np.testing.assert_array_equal(winner == 1, collided)  # sustain 1: it acts on contact only
    np.testing.assert_array_equal(reward, np.where(collided, -1.0, 0.0))


def test_task0_with_sustain_holds_for_the_extra_steps():
    result = run_small(ridax.tasks.task0(sustain=3))
    winner, reward = np.asarray(result.winner), np.asarray(result.reinforcement)
    fired = reward == -1.0
    assert fired.any()
    s, t = np.nonzero(fired[:, :-2])
    assert (winner[s, t + 1] == 1).all() and (winner[s, t + 2] == 1).all()
    assert (reward[s, t + 1] == 0.0).all() and (reward[s, t + 2] == 0.0).all()


def _spinner(params, senses, da_action, u):
    """Always active: turn right, reward `bonus`."""
    return Proposal(active=jnp.bool_(True), action=jnp.int32(R), reinforcement=params["bonus"])


def _with_spinner(rank):
    base = ridax.tasks.task0().replace(start=(0, 0, 0))  # facing out of the map: the DA's F is blocked
    spinner = from_function("spinner", rank, _spinner, bonus=0.25)
    return base.replace(reflexes=base.reflexes + (spinner,))


def test_from_function_ri_wins_when_its_rank_is_highest():
    config = _with_spinner(rank=5)
    assert config.components == ("DA", "collision", "spinner")
    result = run_small(config)
    np.testing.assert_array_equal(result.winner, 2)
    np.testing.assert_array_equal(result.reinforcement, 0.25)
    np.testing.assert_array_equal(result.control_per_bin[..., 2], [[10, 10, 5]] * N_SEEDS)
    np.testing.assert_array_equal(result.positive_per_bin, [[10, 10, 5]] * N_SEEDS)
    # the vehicle did what the spinner said: R on every step (a blocked reflex turn turns in place)
    poses = np.asarray(result.poses, np.int32)
    blocked = blocked_of(config.arena)
    for t in range(STEPS):
        row, col, heading, _ = ridax.arena.move(
            blocked, poses[:, t, 0], poses[:, t, 1], poses[:, t, 2], R, turn_if_blocked=True
        )
        np.testing.assert_array_equal(np.stack([row, col, heading], -1), poses[:, t + 1])
    assert_physical_trajectory(config.arena, poses, result.winner)
    # step 1 faces out of the map: R (to north) is blocked, so it turns in place and collides
    np.testing.assert_array_equal(poses[:, 1], [[0, 0, 2]] * N_SEEDS)
    assert np.asarray(result.collisions)[:, 0].all()


def test_from_function_ri_numeric_params_are_swept_without_recompiling():
    config = _with_spinner(rank=5)
    params = config.params()
    assert set(params.reflexes[1]) == {"bonus"}
    swept = params.replace(reflexes=(params.reflexes[0], {"bonus": jnp.float32(-0.5)}))
    from ridax.runner import engine

    compiled = engine._compiled(config, STEPS, "full")
    result = ridax.run(config, seeds=N_SEEDS, steps=STEPS, params=swept)
    assert engine._compiled(config, STEPS, "full") is compiled and compiled._cache_size() == 1
    np.testing.assert_array_equal(result.reinforcement, -0.5)
    np.testing.assert_array_equal(result.negative_per_bin, [[10, 10, 5]] * N_SEEDS)


def test_lower_ranked_function_ri_is_overridden_by_the_collision_ri():
    low, high = run_small(_with_spinner(rank=1)), run_small(_with_spinner(rank=5))
    assert _with_spinner(rank=1).components == ("DA", "spinner", "collision")
    # step 1, facing the boundary: the DA's F touches, so the collision RI (now RI_2) wins
    np.testing.assert_array_equal(low.winner[:, 0], 2)
    np.testing.assert_array_equal(low.reinforcement[:, 0], -1.0)
    np.testing.assert_array_equal(high.winner[:, 0], 2)  # the spinner, RI_2 there
    np.testing.assert_array_equal(high.reinforcement[:, 0], 0.25)
    # the DA never acts with an always-active RI, and the collision RI only on contact
    winner = np.asarray(low.winner)
    assert set(np.unique(winner)) <= {1, 2}
    np.testing.assert_array_equal(low.reinforcement, np.where(winner == 2, -1.0, 0.25))


def test_from_function_validation():
    with pytest.raises(ValueError, match="reflex bad.rank"):
        from_function("bad", 0, _spinner)
    with pytest.raises(ValueError, match="reflex bad.fn"):
        from_function("bad", 3, "not a function")
    with pytest.raises(ValueError, match="reflex bad.bonus"):
        from_function("bad", 3, _spinner, bonus=float("nan"))


def test_from_policy_takes_the_inputs_and_learner_of_its_training():
    teacher = ridax.reflexes.from_policy(((ridax.tasks.task2(), 10),))
    assert teacher.inputs == ("sonar", "light") and teacher.n_inputs == 30 and teacher.needs_light


@pytest.mark.parametrize(
    "kwargs,field",
    [
        ({"inputs": ("sonar",)}, "inputs"),  # task 2's DA reads sonar and light
        ({"learner": ridax.learners.RRNN(features=8)}, "learner"),  # not the DA it was trained as
    ],
)
def test_from_policy_refuses_a_teacher_that_does_not_match_its_training(kwargs, field):
    with pytest.raises(ValueError, match=field):
        ridax.reflexes.from_policy(((ridax.tasks.task2(), 10),), **kwargs)


def test_from_policy_without_training_needs_its_learner_and_inputs():
    with pytest.raises(ValueError, match="learner and inputs"):
        ridax.reflexes.from_policy()


def test_a_light_reading_teacher_needs_a_light_in_the_apprentices_arena():
    dark = ridax.arena.from_ascii("....\n....\n....\n", name="dark")
    teacher = ridax.reflexes.from_policy(learner=ridax.learners.RRNN(), inputs=("sonar", "light"))
    with pytest.raises(ValueError, match="light"):
        ridax.tasks.task1(arena=dark).replace(reflexes=(teacher,))


def test_a_teacher_cannot_be_a_critic():
    teacher = ridax.reflexes.from_policy(learner=ridax.learners.RRNN(), inputs=("sonar",))
    with pytest.raises(ValueError, match="shaping"):
        ridax.tasks.task1().replace(shaping=(teacher,))


def test_a_shaping_reflex_and_an_ri_of_the_same_rank_draw_different_noise():
    """Each component's uniforms come from its own stream: a shaping reflex of rank 1 and an
    RI of rank 1 do not share one."""
    import jax.numpy as jnp

    def noise_as_reinforcement(params, senses, below, u):
        return Proposal(active=jnp.bool_(True), action=below, reinforcement=u[0])

    ri = from_function("ri-noise", rank=1, fn=noise_as_reinforcement, n_noise=1)
    shaper = from_function("shaping-noise", rank=1, fn=noise_as_reinforcement, n_noise=1)
    with_ri = ridax.run(ridax.tasks.task0().replace(reflexes=(ri,)), seeds=4, steps=20)
    with_shaping = ridax.run(ridax.tasks.task0().replace(reflexes=(), shaping=(shaper,)), seeds=4, steps=20)
    r_ri, r_shaping = np.asarray(with_ri.reinforcement), np.asarray(with_shaping.reinforcement)
    agree = (r_ri == r_shaping) & ~np.asarray(with_shaping.collisions)
    assert not agree.any()
