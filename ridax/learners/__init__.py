"""Deliberate Apprentices: the learners that RIs instruct."""

from ridax.learners.base import Forward
from ridax.learners.perceptron import Perceptron, PerceptronParams, PerceptronState
from ridax.learners.rrnn import RRNN, RRNNParams, RRNNState

__all__ = ["Forward", "Perceptron", "PerceptronParams", "PerceptronState", "RRNN", "RRNNParams", "RRNNState"]
