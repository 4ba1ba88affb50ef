"""The RIDA step (thesis 3.2): the DA proposes, the RIs cascade, arbitration decides, and the
one reinforcement (and the teacher signal) goes back to the DA.

    phi_DA, learner  = DA.step(x, R_{t-1}, teacher_{t-1})     learn from step t-1, then act
    proposals        = cascade(RI_1 .. RI_p, senses, phi_DA)  each RI sees the action from below
    action, R_RI, k  = arbitrate(phi_DA, proposals)           eqs. 3-2, 3-3, 3-11 .. 3-13
    ... the world applies `action` and rewards the DA's own move ...
    R_t = R_RI if an RI won, else the world's reward           (:func:`reinforce`)

Every function is pure and world-agnostic: a world supplies the senses, an optional
``probe(action) -> senses`` for senses that test a candidate move (the grid's whiskers), and
the uniforms each component consumes.
"""

from __future__ import annotations

from typing import Any, Callable, NamedTuple, Sequence

import jax
import jax.numpy as jnp
from flax import struct

from ridax.core.arbitration import _check_proposals, arbitrate, select
from ridax.core.types import Learner, Proposal, Reflex, Teacher


class Decision(NamedTuple):
    """What one RIDA step decided.

    action: the action reaching the actuators. da_action: phi_DA.
    reinforcement: float32 [], the winning RI's R_k (0 when the DA acts).
    winner: int32 [], 0 the DA, k RI_k. overrode: bool [], ``action`` differs from phi_DA.
    proposals: the p proposals, by rank. probes: the probe senses each RI saw, by rank.
    """

    action: Any
    da_action: Any
    reinforcement: Any
    winner: Any
    overrode: Any
    proposals: tuple
    probes: tuple


@struct.dataclass
class RidaState:
    """The DA's and the RIs' state, and the signals awaiting the DA's next step."""

    learner: Any
    reflexes: tuple
    reinforcement: jnp.ndarray  # float32 [], R for the last step, not yet learned from
    teacher: Teacher  # the winning RI's action at the last step


def init_state(learner_state, reflex_states: Sequence, action_like) -> RidaState:
    """A RidaState with no reinforcement pending; ``action_like``: the world's action pytree."""
    no_action = jax.tree.map(lambda a: jnp.full(jnp.shape(a), -1, jnp.asarray(a).dtype), action_like)
    return RidaState(
        learner=learner_state,
        reflexes=tuple(reflex_states),
        reinforcement=jnp.float32(0.0),
        teacher=Teacher(taught=jnp.bool_(False), action=no_action),
    )


def cascade(
    reflexes: Sequence[Reflex],
    params: Sequence,
    states: Sequence,
    senses: dict,
    da_action,
    noise: Sequence,
    probe: Callable | None = None,
):
    """Each RI's proposal in rank order (lowest first). RI_k sees ``below``, the action that
    would reach the actuators without it, and ``probe(below)``'s senses merged into its own.

    Returns (proposals, new states, probes), tuples by rank.
    """
    proposals, new_states, probes = [], [], []
    below = da_action
    for reflex, reflex_params, state, u in zip(reflexes, params, states, noise):
        probed = probe(below) if probe is not None else {}
        proposal, state = reflex.propose(reflex_params, state, {**senses, **probed}, below, u)
        proposal = Proposal(*(jax.tree.map(jnp.asarray, field) for field in proposal))
        proposals.append(proposal)
        new_states.append(state)
        probes.append(probed)
        below = select(proposal.active, proposal.action, below)
    return tuple(proposals), tuple(new_states), tuple(probes)


def decide(
    reflexes: Sequence[Reflex],
    params: Sequence,
    states: Sequence,
    senses: dict,
    da_action,
    noise: Sequence,
    probe: Callable | None = None,
):
    """Cascade then arbitrate: (:class:`Decision`, new reflex states)."""
    proposals, states, probes = cascade(reflexes, params, states, senses, da_action, noise, probe)
    arb = arbitrate(da_action, proposals)
    differs = [jnp.any(a != b) for a, b in zip(jax.tree.leaves(arb.action), jax.tree.leaves(da_action))]
    overrode = jnp.stack(differs).any() if differs else jnp.bool_(False)
    return Decision(
        action=arb.action,
        da_action=da_action,
        reinforcement=arb.reinforcement,
        winner=arb.winner,
        overrode=overrode,
        proposals=proposals,
        probes=probes,
    ), states


def belows(decision: Decision) -> list:
    """The action each RI saw from below, by rank: phi_DA for RI_1, then what the RIs beneath left."""
    below, out = decision.da_action, []
    for proposal in decision.proposals:
        out.append(below)
        below = select(proposal.active, proposal.action, below)
    return out


def tried_below(decision: Decision, touched):
    """bool []: the winning RI replaced an action that was tried and made contact.

    ``touched``: bool [p], by rank, whether the action below RI_k (the one it saw) made
    contact. False when the DA acted, or when the winner preempted (it held control, so the
    action below was never tried). A world that counts contacts of tried moves (the grid's
    collisions, 7.3) counts this beside its own move's.
    """
    index = jnp.maximum(decision.winner - 1, 0)
    preempts = jnp.stack([jnp.asarray(p.preempts, bool) for p in decision.proposals])
    return (decision.winner > 0) & touched[index] & ~preempts[index]


def rida_step(
    learner: Learner,
    reflexes: Sequence[Reflex],
    learner_params,
    reflex_params: Sequence,
    state: RidaState,
    x,
    senses: dict,
    u_learner,
    u_reflexes: Sequence,
    probe: Callable | None = None,
):
    """One RIDA step up to the actuators: (:class:`Decision`, RidaState).

    The DA learns from the signals pending in ``state`` and acts on ``x``; the RIs cascade over
    its action and arbitration picks the one control. Call :func:`reinforce` once the world has
    rewarded the move.
    """
    da_action, learner_state = learner.step(
        learner_params, state.learner, x, state.reinforcement, u_learner, teacher=state.teacher
    )
    decision, reflex_states = decide(reflexes, reflex_params, state.reflexes, senses, da_action, u_reflexes, probe)
    return decision, state.replace(learner=learner_state, reflexes=reflex_states)


def reinforce(state: RidaState, decision: Decision, reward) -> RidaState:
    """The step's one reinforcement to the DA (eq. 3-13): the winning RI's R_k, or, when the DA
    acted, ``reward`` (the world's reward for its own move). The DA learns from it next step."""
    won = decision.winner > 0
    return state.replace(
        reinforcement=jnp.where(won, decision.reinforcement, reward).astype(jnp.float32),
        teacher=Teacher(taught=won, action=decision.action),
    )


def check_reflexes(
    reflexes: Sequence, senses_spec: dict, action_spec, where: str = "reflexes", action_range=None
) -> tuple:
    """Validate RIs before tracing (:func:`check_ranks`, then :func:`check_actions`); returns
    them sorted by rank. ValueError names the reflex."""
    check_ranks(reflexes, where)
    check_actions(reflexes, senses_spec, action_spec, where, action_range)
    return tuple(sorted(reflexes, key=lambda r: r.rank))


def check_ranks(reflexes: Sequence, where: str = "reflexes") -> None:
    """Each implements :class:`Reflex`, and ranks are unique positive integers."""
    if not isinstance(reflexes, (tuple, list)):
        raise ValueError(f"{where}: expected a tuple of reflexes, got {type(reflexes).__name__}")
    for reflex in reflexes:
        if not isinstance(reflex, Reflex):
            raise ValueError(
                f"{where}: {reflex!r} is not a reflex (it needs name, rank, n_noise, params, init and propose)"
            )
        rank = reflex.rank
        if isinstance(rank, bool) or not isinstance(rank, int) or rank < 1:
            raise ValueError(f"{where}: reflex {reflex.name!r} has rank {rank!r}; ranks are positive integers")
    names = [r.name for r in reflexes]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"{where}: two components are named {twice[0]!r}; names must be unique (give one name=...)")
    ranks = [r.rank for r in reflexes]
    clashes = sorted({r for r in ranks if ranks.count(r) > 1})
    if clashes:
        names = [r.name for r in reflexes if r.rank in clashes]
        raise ValueError(f"{where}: components {names} share rank {clashes[0]}; ranks must be unique")


def check_actions(
    reflexes: Sequence, senses_spec: dict, action_spec, where: str = "reflexes", action_range=None
) -> None:
    """Each ``propose``, traced abstractly (``jax.make_jaxpr``) on ``senses_spec`` and
    ``action_spec`` (pytrees of ShapeDtypeStruct or arrays), runs and proposes actions of the
    world's structure, shapes and dtype kinds. ``action_range``: (lo, hi), the integer actions
    the world takes (lo <= a < hi); an action leaf that is a constant of the trace (a reflex
    that always proposes 9) must lie in it. A traced action is the engine's to check, step by
    step (``invalid_action_at``)."""
    want = jax.tree.map(
        lambda a: (
            a if isinstance(a, jax.ShapeDtypeStruct) else jax.ShapeDtypeStruct(jnp.shape(a), jnp.asarray(a).dtype)
        ),
        action_spec,
    )
    for reflex in reflexes:
        try:
            closed, (proposal, _) = jax.make_jaxpr(
                lambda p, s, senses, below, u, r=reflex: r.propose(p, s, senses, below, u), return_shape=True
            )(
                reflex.params(),
                reflex.init(),
                senses_spec,
                want,
                jax.ShapeDtypeStruct((reflex.n_noise,), jnp.float32),
            )
        except Exception as error:  # noqa: BLE001 - reported with the reflex's name
            raise ValueError(
                f"{where}: reflex {reflex.name!r} failed on this world's senses and actions: "
                f"{type(error).__name__}: {error}"
            ) from None
        got = Proposal(*proposal).action
        if not _same_layout(got, want):
            raise ValueError(
                f"{where}: reflex {reflex.name!r} proposes actions shaped {_layout(got)}, but this "
                f"world's actions are {_layout(want)}"
            )
        try:
            jax.eval_shape(lambda a, p: _check_proposals(a, [p]), want, Proposal(*proposal))
        except ValueError as error:
            raise ValueError(f"{where}: reflex {reflex.name!r} failed: {error}".replace("proposals[0].", "")) from None
        if action_range is not None:
            _check_constant_actions(closed, proposal, reflex.name, where, action_range)


def _check_constant_actions(closed, proposal, name: str, where: str, action_range) -> None:
    """The action leaves of ``propose``'s trace that are constants (literals or closed-over
    arrays) hold only integers in ``action_range``; ValueError names the reflex and the value."""
    import numpy as np

    lo, hi = action_range
    n_active = len(jax.tree.leaves(proposal[0]))
    n_action = len(jax.tree.leaves(proposal[1]))
    consts = dict(zip(closed.jaxpr.constvars, closed.consts))
    for var in closed.jaxpr.outvars[n_active : n_active + n_action]:
        if isinstance(var, jax.extend.core.Literal):
            value = np.asarray(var.val)
        elif var in consts:
            value = np.asarray(consts[var])
        else:
            continue  # traced: checked as the vehicle runs
        if value.dtype.kind not in "iu":
            continue
        bad = value[(value < lo) | (value >= hi)]
        if bad.size:
            raise ValueError(
                f"{where}: reflex {name!r} always proposes action {int(bad.flat[0])}, outside this world's "
                f"actions {lo}..{hi - 1}"
            )


def _layout(tree) -> str:
    leaves = [f"{jnp.dtype(leaf.dtype).kind}{list(leaf.shape)}" for leaf in jax.tree.leaves(tree)]
    return f"{jax.tree.structure(tree)} {leaves}"


def _same_layout(a, b) -> bool:
    """Same structure, shapes and dtype kinds (int, float, bool) leaf by leaf."""
    if jax.tree.structure(a) != jax.tree.structure(b):
        return False
    kind = lambda x: "i" if jnp.dtype(x.dtype).kind in "iu" else jnp.dtype(x.dtype).kind  # noqa: E731
    return all(
        tuple(x.shape) == tuple(y.shape) and kind(x) == kind(y) for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b))
    )
