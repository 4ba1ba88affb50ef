"""Task protocols around a vehicle: what happens between its steps, not inside them.

:class:`Legs` is task 2's (7.5.3): successive starts, each leg ending at the light or at a
cap, the same DA learning on across legs, and the vehicle stopping after the last leg.
A protocol is static (hashable) and has pure methods over its own state:

    state = protocol.init()
    state, pose = protocol.advance(state, pose, collided, light_cell)  after the world's move
    protocol.running(state)                                            False once it is over

A vehicle whose protocol is over stops: nothing moves, learns or counts (``ridax.engine``).
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np
from flax import struct

from ridax import _validate
from ridax.worlds.grid.world import Pose


@struct.dataclass
class LegsState:
    leg: jnp.ndarray  # int32 [], the current leg (n_legs once the last one is over)
    leg_t: jnp.ndarray  # int32 [], steps taken in the current leg
    steps_to_light: jnp.ndarray  # int32 [n_legs], steps each leg took (leg_steps if not found; -1 unfinished)
    leg_collisions: jnp.ndarray  # int32 [n_legs]
    light_found: jnp.ndarray  # bool [n_legs], the leg ended on the light


@dataclasses.dataclass(frozen=True)
class Legs:
    """Successive legs from ``starts`` ((row, col, heading) poses). A leg ends when the vehicle
    comes within ``goal_radius`` (Chebyshev distance) of the light, or after ``leg_steps``
    steps (a cap of ours: the thesis gives none); the vehicle is then placed at the next start.
    """

    starts: tuple
    leg_steps: int = 400
    goal_radius: int = 0

    def __post_init__(self):
        if not isinstance(self.starts, tuple) or not self.starts:
            raise ValueError("legs.starts: expected a non-empty tuple of (row, col, heading) poses")
        _validate.integer("legs.leg_steps", self.leg_steps, lo=1)
        _validate.integer("legs.goal_radius", self.goal_radius, lo=0)

    @property
    def n_legs(self) -> int:
        return len(self.starts)

    @property
    def steps(self) -> int:
        """The protocol's length: every leg at its cap."""
        return self.n_legs * self.leg_steps

    def validated(self, arena) -> "Legs":
        """This protocol with each start checked against (and normalised for) ``arena``."""
        starts = tuple(arena.validate_pose(pose, f"legs.starts[{i}]") for i, pose in enumerate(self.starts))
        return dataclasses.replace(self, starts=starts)

    def init(self) -> LegsState:
        n = self.n_legs
        return LegsState(
            leg=jnp.int32(0),
            leg_t=jnp.int32(0),
            steps_to_light=jnp.full((n,), -1, jnp.int32),
            leg_collisions=jnp.zeros((n,), jnp.int32),
            light_found=jnp.zeros((n,), bool),
        )

    def running(self, state: LegsState):
        return state.leg < self.n_legs

    def advance(self, state: LegsState, pose: Pose, collided, light_cell) -> tuple[LegsState, Pose]:
        """Count the step into the current leg; end the leg at the light or its cap, placing the
        vehicle at the next start."""
        n_legs = self.n_legs
        starts = jnp.asarray(np.array(self.starts, np.int32).reshape(-1, 3))
        row, col, heading = pose.row, pose.col, pose.heading
        leg_t = state.leg_t + 1
        running = state.leg < n_legs
        on_leg = jnp.arange(n_legs) == state.leg
        leg_collisions = state.leg_collisions + (on_leg & collided & running)
        reached = jnp.maximum(jnp.abs(row - light_cell[0]), jnp.abs(col - light_cell[1])) <= self.goal_radius
        leg_over = running & (reached | (leg_t >= self.leg_steps))
        steps_to_light = jnp.where(on_leg & leg_over, jnp.where(reached, leg_t, self.leg_steps), state.steps_to_light)
        light_found = state.light_found | (on_leg & leg_over & reached)
        leg = jnp.where(leg_over, state.leg + 1, state.leg)
        next_start = starts[jnp.minimum(leg, n_legs - 1)]
        row = jnp.where(leg_over & (leg < n_legs), next_start[0], row)
        col = jnp.where(leg_over & (leg < n_legs), next_start[1], col)
        heading = jnp.where(leg_over & (leg < n_legs), next_start[2], heading)
        leg_t = jnp.where(leg_over, 0, leg_t)
        new = LegsState(
            leg=leg, leg_t=leg_t, steps_to_light=steps_to_light, leg_collisions=leg_collisions, light_found=light_found
        )
        return new, Pose(row=row, col=col, heading=heading)
