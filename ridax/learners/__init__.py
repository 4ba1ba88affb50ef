"""Deliberate Apprentices: the learners that RIs instruct (3.3.3.1 compares the four candidates)."""

from ridax.learners.arp import ARP, ARPParams, ARPState
from ridax.learners.base import Forward, Tabled
from ridax.learners.mlp import MLP, MLPParams, MLPState
from ridax.learners.perceptron import Perceptron, PerceptronParams, PerceptronState
from ridax.learners.rrnn import RRNN, RRNNParams, RRNNState

#: Every learner class by its ``name``.
LEARNERS: dict[str, type] = {cls.name: cls for cls in (Forward, Perceptron, RRNN, MLP, ARP)}

__all__ = [
    "ARP",
    "ARPParams",
    "ARPState",
    "Forward",
    "LEARNERS",
    "MLP",
    "MLPParams",
    "MLPState",
    "Perceptron",
    "PerceptronParams",
    "PerceptronState",
    "RRNN",
    "RRNNParams",
    "RRNNState",
    "Tabled",
]
