"""The world protocol: what the runner (:mod:`ridax.runner.engine`) needs of a world to run RIDA
vehicles in it, and nothing more. The grid (:class:`ridax.worlds.grid.world.GridWorld`) and the
walker (:class:`ridax.worlds.walker.world.WalkerWorld`) implement it.

    state  = world.init(seed, u, params)       a vehicle's first world state (u: float32 [n_start_noise])
    senses = world.sense(state)                {name: array}, what the DA's inputs and the RIs read
    probe  = world.probe(state)                None, or probe(action) -> {name: array}: senses
                                               that test a candidate move (the grid's whiskers)
    x      = world.inputs(senses, names)       float32 [n]: the named input groups, concatenated
    state', moved = world.move(state, decision, noise, healthy, params)
                                               apply the decision's action; ``moved`` (:class:`Moved`)
                                               says whether it collided and what the world pays the
                                               DA's own move; nothing moves where ``healthy`` is False
    world.running(state)                       None (the world never ends a run), or bool []
    world.pose(state)                          a small array per step for ``record="full"``

and the specs, static: ``senses_spec()`` ({name: ShapeDtypeStruct}, the probe's senses
included), ``action_spec`` (the action pytree), ``input_sizes`` ({input group: width}),
``n_actions`` (a discrete world's action count, or None), ``reflex_action_range`` ((lo, hi)
of the integer actions a reflex may propose, or None), ``forward`` (the action a removed DA
proposes), ``n_start_noise``, ``valid_action(action, by_reflex) -> bool []``, ``params()``
(the world's traced numbers, or None) and ``check_vehicle(agent, protocol)`` (ValueError for
an agent or protocol the world cannot run; returns the protocol, normalised).

``noise(stream, shape)``, given to ``move``, draws the vehicle's uniforms for this step on a
stream of the world's own (``ridax.rng``): so a seed's world is the same whatever runs beside it.
"""

from __future__ import annotations

from typing import Any, NamedTuple


class Moved(NamedTuple):
    """What the world reports of one move.

    collided: bool [], a collision (counted in the run's bins; the DA, when its own move
      collided and no RI took control, is told ``collision_reinforcement``).
    reward: float32 [], the world's reward for the DA's own move when it did not collide and
      no shaping reflex spoke (0 in the grid; the walker pays progress along its course).
    """

    collided: Any
    reward: Any


#: The methods and attributes a world gives the runner.
PROTOCOL = (
    "init",
    "sense",
    "probe",
    "inputs",
    "move",
    "running",
    "pose",
    "senses_spec",
    "action_spec",
    "input_sizes",
    "n_actions",
    "reflex_action_range",
    "forward",
    "n_start_noise",
    "valid_action",
    "params",
    "check_vehicle",
)


def missing(world) -> list[str]:
    """The protocol's names that ``world`` lacks."""
    return [name for name in PROTOCOL if not hasattr(world, name)]
