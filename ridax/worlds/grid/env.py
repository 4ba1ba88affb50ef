"""The grid arena as a gymnax-protocol environment, for any JAX training loop.

    env = ridax.ArenaEnv(ridax.tasks.task1())
    obs, state = env.reset(key, env.default_params)
    obs, state, reward, done, info = env.step(key, state, action, env.default_params)

The observation is the vehicle's DA input (by default the 15 one-hot sonar units); the reward
is ``collision_reinforcement`` (-1) for a move into a wall, else 0: what the thesis's DA-only
vehicle learns from (7.4.3). An episode lasts ``max_steps_in_episode`` steps, after which the
environment resets itself, as gymnax's do. The world's senses and its whisker probe are
offered to :class:`ridax.ReflexWrapper`, so the grid reflexes can stand in front of any policy.

It is the bare world, not the RIDA vehicle of ``ridax.run``: a blocked move keeps the pose
(the vehicle's reflex turns turn in place even when blocked, 7.3.3), and a collision is a
blocked applied move (the vehicle also counts a tried move an RI then replaced).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import struct

from ridax.worlds import spaces
from ridax.worlds.grid.arena import N_ACTIONS
from ridax.worlds.grid.world import INPUTS, Pose


@struct.dataclass
class EnvState:
    pose: Pose
    time: jnp.ndarray  # int32 [], steps taken in this episode


@struct.dataclass
class EnvParams:
    collision_reinforcement: float = -1.0
    max_steps_in_episode: int = 100


class ArenaEnv:
    """A grid vehicle's world (from a :class:`ridax.VehicleConfig`) speaking gymnax's protocol.

    Args:
      config: the vehicle whose world, start and DA inputs to use (default ``tasks.task1()``).
        With ``start=None`` each reset draws a free pose from its key.
      inputs: the observation's input groups (default the config's ``da_inputs``).
    """

    def __init__(self, config=None, inputs=None):
        from ridax import tasks  # the default vehicle; tasks imports the engine, which imports worlds

        config = config if config is not None else tasks.task1()
        if not hasattr(config, "world"):
            raise ValueError(f"config: expected a ridax.VehicleConfig, got {type(config).__name__}")
        self.config = config
        self.world = config.world
        self.inputs = tuple(inputs if inputs is not None else config.da_inputs)
        unknown = [name for name in self.inputs if name not in INPUTS]
        if not self.inputs or unknown:
            raise ValueError(f"inputs: {self.inputs!r}; each must be one of {sorted(INPUTS)}")
        if "light" in self.inputs and self.world.light_cell is None:
            raise ValueError("inputs: 'light' needs a light in the arena")

    @property
    def name(self) -> str:
        return f"ArenaEnv-{self.config.arena.name}"

    @property
    def num_actions(self) -> int:
        return N_ACTIONS

    @property
    def default_params(self) -> EnvParams:
        return EnvParams(
            collision_reinforcement=float(self.config.collision_reinforcement),
            max_steps_in_episode=int(self.config.protocol_steps),
        )

    def action_space(self, params=None) -> spaces.Discrete:
        return spaces.Discrete(N_ACTIONS)

    def observation_space(self, params=None) -> spaces.Box:
        return spaces.Box(0.0, 1.0, (sum(INPUTS[name] for name in self.inputs),), jnp.float32)

    def get_obs(self, state: EnvState, params=None, key=None):
        return self.world.inputs(self.world.sense(state.pose), self.inputs)

    def senses(self, state: EnvState, params=None) -> dict:
        """The world's readings at the state's pose, for reflexes."""
        return self.world.sense(state.pose)

    def probe(self, state: EnvState, params=None):
        """``probe(action) -> {"whiskers": bool [2]}``: the contacts a move would make."""
        return self.world.probe(state.pose)

    def reset_env(self, key, params: EnvParams):
        state = EnvState(pose=self.world.start_pose(jax.random.uniform(key)), time=jnp.int32(0))
        return self.get_obs(state), state

    def step_env(self, key, state: EnvState, action, params: EnvParams):
        pose, blocked = self.world.move(state.pose, jnp.asarray(action, jnp.int32))
        new = EnvState(pose=pose, time=state.time + 1)
        reward = jnp.where(blocked, jnp.float32(params.collision_reinforcement), jnp.float32(0.0))
        done = new.time >= params.max_steps_in_episode
        return self.get_obs(new), new, reward, done, {"collided": blocked, "discount": 1.0 - done}

    def reset(self, key, params: EnvParams | None = None):
        return self.reset_env(key, self.default_params if params is None else params)

    def step(self, key, state: EnvState, action, params: EnvParams | None = None):
        """One step, resetting at the end of an episode (gymnax's auto-reset)."""
        params = self.default_params if params is None else params
        key_step, key_reset = jax.random.split(key)
        obs, state_st, reward, done, info = self.step_env(key_step, state, action, params)
        obs_re, state_re = self.reset_env(key_reset, params)
        state = jax.tree.map(lambda a, b: jax.lax.select(done, a, b), state_re, state_st)
        obs = jax.lax.select(done, obs_re, obs)
        return obs, state, reward, done, info
