"""The RIDA core: world-agnostic reflexes, precedence masking and the RIDA step.

- :mod:`ridax.core.types`: :class:`Proposal`, :class:`Teacher`, the :class:`Reflex` and
  :class:`Learner` interfaces.
- :mod:`ridax.core.arbitration`: :func:`inhibitions` and :func:`arbitrate` (eqs. 3-2, 3-3,
  3-11 .. 3-13) over any pytree action.
- :mod:`ridax.core.step`: :func:`cascade`, :func:`decide`, :func:`rida_step` and
  :func:`reinforce`, and :func:`check_reflexes` to validate RIs before tracing.
"""

from ridax.core.arbitration import Arbitration, arbitrate, inhibitions, select
from ridax.core.step import (
    Decision,
    RidaState,
    cascade,
    check_actions,
    check_ranks,
    check_reflexes,
    decide,
    init_state,
    reinforce,
    rida_step,
    belows,
    tried_below,
)
from ridax.core.types import KnownDivergence, Learner, Proposal, Reflex, Teacher

__all__ = [
    "Arbitration",
    "Decision",
    "KnownDivergence",
    "Learner",
    "Proposal",
    "Reflex",
    "RidaState",
    "Teacher",
    "arbitrate",
    "cascade",
    "check_actions",
    "check_ranks",
    "check_reflexes",
    "decide",
    "init_state",
    "inhibitions",
    "reinforce",
    "rida_step",
    "belows",
    "tried_below",
    "select",
]
