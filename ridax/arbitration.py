"""Precedence masking (thesis 3.2, eqs. 3-2, 3-3, 3-11 .. 3-13).

p reflexive instructors RI_1 .. RI_p, ranked by trust (RI_p the most trusted), over one DA:

- i_k, the inhibition of RI_k, is active iff some higher-ranked RI is active (3-2);
- C_k = alpha_k iff i_k is inactive (3-3), and R_k is emitted iff RI_k is active and
  uninhibited (3-11, 3-12);
- i_DA is active iff any RI is active, and C_DA = phi_DA iff i_DA is inactive (3-13).

So exactly one control and one reinforcement leave each step: those of the highest-ranked
active component. Everything here is a pure function of arrays: it jits, vmaps over any
leading batch axes, and works on plain arrays from other JAX code.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp


class Arbitration(NamedTuple):
    """The outcome of one step's masking.

    action: the one control signal reaching the actuators.
    reinforcement: the one reinforcement signal reaching the DA (0 when the DA acts alone).
    winner: 0 for the DA, k for RI_k (1-based, by rank order).
    inhibited: bool [p], i_k for each RI.
    """

    action: jnp.ndarray
    reinforcement: jnp.ndarray
    winner: jnp.ndarray
    inhibited: jnp.ndarray


def inhibitions(active):
    """i_k for each RI (eq. 3-2). active: bool [..., p] ordered by rank, lowest first."""
    active = jnp.asarray(active, bool)
    # i_k = OR of active_j for j > k: a reversed cumulative OR, shifted by one.
    above = jnp.flip(jnp.cumsum(jnp.flip(active, -1), -1), -1) - active
    return above > 0


def arbitrate(da_action, active, actions, reinforcements) -> Arbitration:
    """Mask the proposals of p RIs over the DA's action.

    Args:
      da_action: int [...], phi_DA.
      active: bool [..., p], which RIs are active, ordered by rank (lowest first).
      actions: int [..., p], each RI's alpha_k.
      reinforcements: float [..., p], each RI's R_k.
    Returns:
      :class:`Arbitration`.
    """
    active = jnp.asarray(active, bool)
    p = active.shape[-1]
    inhibited = inhibitions(active)
    controls = active & ~inhibited  # one-hot or all False
    any_active = controls.any(-1)
    ranks = jnp.arange(1, p + 1)
    winner = jnp.where(any_active, jnp.max(jnp.where(controls, ranks, 0), -1), 0)
    action = jnp.where(any_active, jnp.sum(jnp.where(controls, actions, 0), -1), da_action)
    reinforcement = jnp.sum(jnp.where(controls, reinforcements, 0.0), -1)
    return Arbitration(
        action=action.astype(jnp.int32),
        reinforcement=jnp.asarray(reinforcement, jnp.float32),
        winner=winner.astype(jnp.int32),
        inhibited=inhibited,
    )
