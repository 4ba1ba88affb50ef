"""Deliberate Apprentices: the learners that RIs instruct."""

from ridax.learners.base import Forward
from ridax.learners.rrnn import RRNN, RRNNParams, RRNNState

__all__ = ["Forward", "RRNN", "RRNNParams", "RRNNState"]
