"""Precedence masking (thesis 3.2, eqs. 3-2, 3-3, 3-11 .. 3-13).

p reflexive instructors RI_1 .. RI_p, ranked by trust (RI_p the most trusted), over one DA:

- i_k, the inhibition of RI_k, is active iff some higher-ranked RI is active (3-2);
- C_k = alpha_k iff i_k is inactive (3-3), and R_k is emitted iff RI_k is active and
  uninhibited (3-11, 3-12);
- i_DA is active iff any RI is active, and C_DA = phi_DA iff i_DA is inactive (3-13).

So exactly one control and one reinforcement leave each step: those of the highest-ranked
active component. Actions are any pytree; everything is a pure function of arrays that
jits and vmaps.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Sequence

import jax
import jax.numpy as jnp

from ridax.core.types import Proposal


class Arbitration(NamedTuple):
    """The outcome of one step's masking.

    action: the one control signal reaching the actuators (the action pytree).
    reinforcement: float32 [], the one reinforcement signal from the RIs (0 when the DA acts).
    winner: int32 [], 0 for the DA, k for RI_k (1-based, by rank order).
    inhibited: bool [p], i_k for each RI.
    """

    action: Any
    reinforcement: Any
    winner: Any
    inhibited: Any


def inhibitions(active):
    """i_k for each RI (eq. 3-2). active: bool [..., p] ordered by rank, lowest first."""
    active = jnp.asarray(active, bool)
    # i_k = OR of active_j for j > k: a reversed cumulative OR, shifted by one.
    above = jnp.flip(jnp.cumsum(jnp.flip(active, -1), -1), -1) - active
    return above > 0


def select(condition, if_true, if_false):
    """``jnp.where`` leaf by leaf over two pytrees of one structure, keeping if_false's dtypes;
    ``condition`` bool [...] broadcasts against each leaf's leading axes."""

    def pick(a, b):
        a, b = jnp.asarray(a), jnp.asarray(b)
        c = jnp.reshape(condition, jnp.shape(condition) + (1,) * (b.ndim - jnp.ndim(condition)))
        return jnp.where(c, a, b).astype(b.dtype)

    return jax.tree.map(pick, if_true, if_false)


def _kind(dtype) -> str:
    kind = jnp.dtype(dtype).kind
    return "int" if kind in "iu" else {"f": "float", "b": "bool", "c": "complex"}.get(kind, kind)


def _dtype(x):
    """x's dtype: an array's (traced or not) or a Python scalar's; "O" for anything else (text)."""
    if hasattr(x, "dtype"):
        return x.dtype
    if isinstance(x, (bool, int, float)):
        return jnp.result_type(x)
    return jnp.dtype("O")


def _check_proposals(da_action, proposals) -> tuple:
    """The proposals as a tuple, each checked against phi_DA's layout (static: structure, shapes
    and dtype kinds; ``active`` a bool, ``reinforcement`` shaped as ``active``). ValueError
    naming the proposal and the field; nothing here looks at a traced value."""
    if isinstance(proposals, (str, bytes)) or not isinstance(proposals, Sequence):
        raise ValueError(f"proposals: expected a sequence of Proposal, got {type(proposals).__name__}")
    out = []
    want = jax.tree.structure(da_action)
    da_leaves = jax.tree.leaves(da_action)
    for k, p in enumerate(proposals, start=1):
        if not isinstance(p, tuple) or not 3 <= len(p) <= 4:
            raise ValueError(f"proposals[{k - 1}]: expected a Proposal(active, action, reinforcement), got {p!r}")
        p = Proposal(*p)
        if jax.tree.structure(p.action) != want:
            raise ValueError(
                f"proposals[{k - 1}].action: structure {jax.tree.structure(p.action)} differs from the DA "
                f"action's {want}"
            )
        for leaf, da in zip(jax.tree.leaves(p.action), da_leaves):
            if jnp.shape(leaf) != jnp.shape(da) or _kind(jnp.result_type(leaf)) != _kind(jnp.result_type(da)):
                raise ValueError(
                    f"proposals[{k - 1}].action: {_kind(jnp.result_type(leaf))} {list(jnp.shape(leaf))}, but the DA "
                    f"action is {_kind(jnp.result_type(da))} {list(jnp.shape(da))}; an RI proposes an action of the "
                    "DA's kind and shape"
                )
        if _kind(jnp.result_type(p.active)) != "bool":
            raise ValueError(
                f"proposals[{k - 1}].active: expected a bool, got {_kind(jnp.result_type(p.active))} "
                "(compare explicitly, e.g. x > 0.2)"
            )
        if _kind(_dtype(p.reinforcement)) not in ("float", "int", "bool"):
            raise ValueError(
                f"proposals[{k - 1}].reinforcement: expected a number (float32 R_k), "
                f"got {type(p.reinforcement).__name__}"
            )
        if _kind(_dtype(p.preempts)) != "bool":
            raise ValueError(f"proposals[{k - 1}].preempts: expected a bool, got {type(p.preempts).__name__}")
        if jnp.shape(p.reinforcement) != jnp.shape(p.active):
            raise ValueError(
                f"proposals[{k - 1}].reinforcement: expected shape {list(jnp.shape(p.active))} (one R per activation), "
                f"got {list(jnp.shape(p.reinforcement))}"
            )
        out.append(p)
    return tuple(out)


def arbitrate(da_action, proposals: Sequence[Proposal]) -> Arbitration:
    """Mask the proposals of p RIs, ordered by rank (lowest first), over the DA's action.

    Args:
      da_action: phi_DA, any pytree (leaves may carry leading batch axes).
      proposals: p :class:`Proposal`, each ``action`` with ``da_action``'s structure. With
        none, the DA's action passes unchanged.
    Returns:
      :class:`Arbitration`.
    """
    proposals = _check_proposals(da_action, proposals)
    if not proposals:
        return Arbitration(
            action=da_action, reinforcement=jnp.float32(0.0), winner=jnp.int32(0), inhibited=jnp.zeros((0,), bool)
        )
    active = jnp.stack([jnp.asarray(p.active, bool) for p in proposals], -1)
    action, reinforcement, winner = (
        da_action,
        jnp.zeros(active.shape[:-1], jnp.float32),
        jnp.zeros(active.shape[:-1], jnp.int32),
    )
    for k, p in enumerate(proposals, start=1):  # a higher rank overrides what is below it
        action = select(p.active, p.action, action)
        reinforcement = jnp.where(p.active, jnp.asarray(p.reinforcement, jnp.float32), reinforcement)
        winner = jnp.where(p.active, jnp.int32(k), winner)
    return Arbitration(action=action, reinforcement=reinforcement, winner=winner, inhibited=inhibitions(active))
