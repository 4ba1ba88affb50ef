"""The grid arena as a gymnax ``Environment``, for any JAX training loop.

    env, params = ridax.make("Arena-thesis")            # or ridax.ArenaEnv(ridax.tasks.task1())
    obs, state = env.reset(key, params)
    obs, state, reward, terminated, truncated, info = env.step(key, state, action, params)

It is a subclass of gymnax's ``Environment`` (gymnax's own ``step`` with its auto-reset, its
``spaces``, ``EnvState`` / ``EnvParams`` dataclasses), so gymnax's wrappers (``LogWrapper``,
``FlattenObservationWrapper``) and a PureJaxRL loop take it unchanged. ``gymnax.make`` finds
the registered ids (:data:`ENV_IDS`) once this module is imported: by ``import ridax`` when
gymnax was imported first, else by the first use of ``ridax.make`` or ``ridax.ArenaEnv``.

- The observation is the vehicle's DA input, float32 [n]: by default the 15 one-hot sonar
  units (``Arena-thesis``), with the 15 light units after them on ``ArenaLight-thesis``.
- The action is an int32 [] index into ``ridax.arena.ACTIONS`` (L, LF, F, RF, R). Each turns
  the heading and moves one cell (7.2.1).
- The reward is ``collision_reinforcement`` (-1) for a collision, else 0: what the thesis's
  DA-only vehicle learns from (7.4.3).
- ``terminated`` is always False (the arena has no terminal state); ``truncated`` marks
  ``max_steps_in_episode``, and ``info["final_observation"]`` is the last observation then.
- ``reset(key)`` draws a free pose (cell and heading) from the key unless
  ``params.fixed_start`` is set; then every episode starts at ``params.start``: the config's
  start, by default the thesis's "row 2 column 2 and orientation 0" (7.3.3), which the default
  heading reading (``ridax.readings``) makes the pose (2, 2, 6)
  (``ridax.make("Arena-thesis", fixed_start=True)``).

A blocked move follows the rule of the vehicle in ``ridax.run``. A reflex's blocked turn turns
in place (7.3.3); a policy's blocked move does what ``params.turn_if_blocked`` says. The
default ``True`` turns in place like the reflex's move (the reading ``blocked_da_move="turn"``);
``False`` keeps cell and heading (``"stay"``). Under ``"stay"`` a corner entered diagonally
blocks all five moves, and a random policy stays there for good (47 % of 100-step episodes).

In front of a policy, :class:`ridax.ReflexWrapper` reads the arena's ``senses`` and its
whisker ``probe``, and hands its choice back through :meth:`ArenaEnv.applied_action`. That
action code marks a reflex's move, and whether the move it replaced touched a wall. The
wrapped arena then turns and counts collisions as the vehicle does: a collision is a blocked
applied move, or a contact the policy's move made before a reflex took over (7.3).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from flax import struct
from gymnax import registration as gymnax_registration
from gymnax.environments import environment, spaces

from ridax import core
from ridax.worlds.grid import arena as arena_lib
from ridax.worlds.grid.arena import ACTIONS, N_ACTIONS
from ridax.worlds.grid.world import FLASH, INPUTS, REFLEX_ACTIONS, Pose

#: Flags ``applied_action`` adds to an action code (its low byte is the move, 0..6): a
#: reflex chose the move (blocked, it still turns in place) ...
BY_REFLEX = 256
#: ... and the policy's move it replaced was tried and touched a wall (a collision).
REPLACED_CONTACT = 512
_MOVE_BITS = 255
_CODES = 1024  # every valid code is below this


@struct.dataclass
class EnvState(environment.EnvState):
    """time: int32 [], steps taken in this episode; pose: the vehicle's (row, col, heading);
    objects: the world's moving objects (a predator's state), None without any."""

    pose: Pose
    objects: Any = None


@struct.dataclass
class EnvParams(environment.EnvParams):
    """Traced, so a batch of settings is one program.

    max_steps_in_episode: steps until ``truncated``.
    collision_reinforcement: the reward of a collision.
    fixed_start: every episode starts at ``start`` instead of a pose drawn from the key.
    start: int32 [3], (row, col, heading), used when ``fixed_start``.
    turn_if_blocked: a policy's blocked move turns in place (a reflex's always does).
    """

    max_steps_in_episode: int = 100
    collision_reinforcement: float = -1.0
    fixed_start: bool = False
    start: Any = dataclasses.field(default_factory=lambda: jnp.array([2, 2, 0], jnp.int32))
    turn_if_blocked: bool = True


class ArenaEnv(environment.Environment):
    """A grid vehicle's world (from a :class:`ridax.VehicleConfig`) as a gymnax environment.

    Args:
      config: the vehicle whose world (arena, light, sensors, predator) and DA inputs to use
        (default ``tasks.task1()``); its ``start`` (or the map's ``S``) is ``params.start``.
      inputs: the observation's input groups (default the config's ``da_inputs``).
      fixed_start: the default params' ``fixed_start``.
      blocked_da_move: the default params' rule for a policy's blocked move, ``"turn"`` or
        ``"stay"`` (``ridax.readings``' ``blocked_da_move``).
      max_steps_in_episode: the default params' episode length (default the config's protocol
        length, 100 steps for task 1).

    Raises ValueError, naming the argument, for a config that is not a VehicleConfig, an
    unknown input group, light inputs on a map without a light, or an unknown blocked rule.
    """

    def __init__(
        self,
        config=None,
        inputs=None,
        fixed_start: bool = False,
        blocked_da_move: str = "turn",
        max_steps_in_episode: int | None = None,
    ):
        from ridax.experiments import tasks  # the default vehicle; tasks imports the engine, which imports worlds

        config = config if config is not None else tasks.task1()
        if not hasattr(config, "world") or not hasattr(config, "da_inputs"):
            raise ValueError(f"config: expected a ridax.VehicleConfig, got {type(config).__name__}")
        self.config = config
        self.world = config.world
        self._drawn = dataclasses.replace(self.world, start=None)  # its start_pose draws a free pose
        self.inputs = tuple(inputs if inputs is not None else config.da_inputs)
        unknown = [name for name in self.inputs if name not in INPUTS]
        if not self.inputs or unknown:
            raise ValueError(f"inputs: {self.inputs!r}; each must be one of {sorted(INPUTS)}")
        if "light" in self.inputs and self.world.light_cell is None:
            raise ValueError("inputs: 'light' needs a light in the arena")
        if not isinstance(fixed_start, bool):
            raise ValueError(f"fixed_start: {fixed_start!r}; expected True or False")
        if blocked_da_move not in ("turn", "stay"):
            raise ValueError(f"blocked_da_move: {blocked_da_move!r}; expected 'turn' or 'stay'")
        steps = int(config.protocol_steps) if max_steps_in_episode is None else max_steps_in_episode
        if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or not 1 <= steps < 2**31:
            raise ValueError(f"max_steps_in_episode: {steps!r}; expected a positive int")
        start = config.start if config.start is not None else tasks.start_of(config.arena)
        self._defaults = dict(
            max_steps_in_episode=int(steps),
            collision_reinforcement=float(config.collision_reinforcement),
            fixed_start=fixed_start,
            start=tuple(int(v) for v in start),
            turn_if_blocked=blocked_da_move == "turn",
        )

    # Hashable by value, so gymnax's jit (``self`` static) reuses one program per arena.
    def _key(self):
        return (self.config, self.inputs, tuple(sorted(self._defaults.items())))

    def __hash__(self):
        return hash(self._key())

    def __eq__(self, other):
        return type(other) is type(self) and other._key() == self._key()

    @property
    def name(self) -> str:
        return f"Arena-{self.config.arena.name}"

    @property
    def num_actions(self) -> int:
        return N_ACTIONS

    @property
    def default_params(self) -> EnvParams:
        d = self._defaults
        return EnvParams(
            max_steps_in_episode=d["max_steps_in_episode"],
            collision_reinforcement=d["collision_reinforcement"],
            fixed_start=d["fixed_start"],
            start=jnp.array(d["start"], jnp.int32),
            turn_if_blocked=d["turn_if_blocked"],
        )

    def action_space(self, params: EnvParams | None = None) -> spaces.Discrete:
        return spaces.Discrete(N_ACTIONS)

    def observation_space(self, params: EnvParams | None = None) -> spaces.Box:
        return spaces.Box(0.0, 1.0, (sum(INPUTS[name] for name in self.inputs),), jnp.float32)

    def state_space(self, params: EnvParams | None = None) -> spaces.Dict:
        rows, cols = self.config.arena.shape
        steps = (params or self.default_params).max_steps_in_episode
        return spaces.Dict(
            {
                "time": spaces.Discrete(int(steps) + 1),
                "row": spaces.Discrete(rows),
                "col": spaces.Discrete(cols),
                "heading": spaces.Discrete(arena_lib.N_HEADINGS),
            }
        )

    # -- the arena's own hooks, read by ridax.ReflexWrapper --------------------------------
    def senses(self, state: EnvState, params: EnvParams | None = None) -> dict:
        """The world's readings at the state's pose (sonar, light, ...), for reflexes."""
        return self.world.sense(state.pose, state.objects)

    def probe(self, state: EnvState, params: EnvParams | None = None):
        """``probe(action) -> {"whiskers": bool [2]}``: the contacts a move would make."""
        return self.world.probe(state.pose)

    def applied_action(self, decision: core.Decision):
        """int32 []: the code this arena is stepped with for a reflex layer's decision: the
        move, plus :data:`BY_REFLEX` when an RI chose it and :data:`REPLACED_CONTACT` when the
        move below the winner was tried and touched a wall (``core.tried_below``)."""
        won = decision.winner > 0
        code = jnp.asarray(decision.action, jnp.int32) + jnp.where(won, BY_REFLEX, 0)
        if decision.probes:
            touched = jnp.stack([probed["whiskers"].any() for probed in decision.probes])
            code = code + jnp.where(core.tried_below(decision, touched), REPLACED_CONTACT, 0)
        return code.astype(jnp.int32)

    # -- gymnax's methods --------------------------------------------------------------------
    def observe(self, key, state: EnvState, action, params: EnvParams):
        return self.world.inputs(self.world.sense(state.pose, state.objects), self.inputs)

    def get_obs(self, state: EnvState, params=None, key=None):
        return self.observe(key, state, None, params)

    def is_terminated(self, state: EnvState, params: EnvParams):
        return jnp.bool_(False)

    def reset_env(self, key, params: EnvParams):
        drawn = self._drawn.start_pose(jax.random.uniform(key))
        start = jnp.asarray(params.start, jnp.int32)
        fixed = jnp.asarray(params.fixed_start, bool)
        pose = Pose(
            row=jnp.where(fixed, start[0], drawn.row),
            col=jnp.where(fixed, start[1], drawn.col),
            heading=jnp.where(fixed, start[2], drawn.heading),
        )
        state = EnvState(time=jnp.int32(0), pose=pose, objects=self.world.init_objects())
        return self.observe(key, state, None, params), state

    def step_env(self, key, state: EnvState, action, params: EnvParams):
        code = jnp.asarray(action, jnp.int32)
        move = code & _MOVE_BITS
        by_reflex = (code & BY_REFLEX) > 0
        turn = by_reflex | jnp.asarray(params.turn_if_blocked, bool)
        pose, blocked = self.world.move_pose(state.pose, move, turn_if_blocked=turn)
        collided = blocked | ((code & REPLACED_CONTACT) > 0)
        objects = self.world.advance(state.objects, state.pose, move, pose)
        new = EnvState(time=state.time + 1, pose=pose, objects=objects)
        reward = jnp.where(collided, jnp.float32(params.collision_reinforcement), jnp.float32(0.0))
        terminated = jnp.bool_(False)
        info = {"collided": collided, "discount": jnp.float32(1.0)}
        return self.observe(key, new, move, params), new, reward, terminated, info

    def reset(self, key, params: EnvParams | None = None):
        _check_key(key)
        self._check_params(params)
        return super().reset(key, params)

    def step(self, key, state: EnvState, action, params: EnvParams | None = None):
        """gymnax's step (auto-reset, ``truncated`` at the time limit). Raises ValueError for a
        key that is not a PRNG key, params that are not :class:`EnvParams`, a state that is not an
        :class:`EnvState`, or an action that is not an int32 [] move: its dtype and shape always,
        its value when it is concrete."""
        _check_key(key)
        self._check_params(params)
        _check_action(action)
        if not isinstance(state, EnvState):
            raise ValueError(f"state: expected the EnvState that reset or step returned, got {type(state).__name__}")
        return super().step(key, state, action, params)

    def _check_params(self, params) -> None:
        if params is None:
            return
        if not isinstance(params, EnvParams):
            raise ValueError(
                f"params: expected ridax's ArenaEnv EnvParams (env.default_params), got {type(params).__name__}"
            )
        if not isinstance(params.start, jax.core.Tracer) and bool(np.all(np.asarray(params.fixed_start))):
            for row, col, heading in np.asarray(params.start, np.int64).reshape(-1, 3):
                if not (self.config.arena.is_free(int(row), int(col)) and 0 <= heading < arena_lib.N_HEADINGS):
                    raise ValueError(
                        f"params.start: ({row}, {col}, {heading}) is not a free cell of arena "
                        f"{self.config.arena.name!r} with a heading 0..7"
                    )


def _check_key(key) -> None:
    if isinstance(key, jax.Array) and jax.dtypes.issubdtype(key.dtype, jax.dtypes.prng_key):
        return
    shape, dtype = np.shape(key), getattr(key, "dtype", None)
    if dtype is not None and jnp.dtype(dtype) == jnp.uint32 and shape[-1:] == (2,):
        return  # a raw key, jax.random.PRNGKey(0)
    raise ValueError(f"key: expected a PRNG key (jax.random.key(0)), got {type(key).__name__} {shape}")


def _check_action(action) -> None:
    dtype = jnp.result_type(action) if not isinstance(action, (list, tuple)) else None
    if dtype is None or jnp.issubdtype(dtype, jnp.bool_) or not jnp.issubdtype(dtype, jnp.integer):
        raise ValueError(
            f"action: expected an integer move of Discrete({N_ACTIONS}) ({', '.join(ACTIONS)}), "
            f"got {type(action).__name__} of dtype {dtype}"
        )
    if jnp.ndim(action) != 0:
        raise ValueError(f"action: expected one move, shape (), got shape {jnp.shape(action)}; vmap over a batch")
    if isinstance(action, jax.core.Tracer):
        return
    code = int(action)
    if not (0 <= code < _CODES and (code & _MOVE_BITS) <= FLASH):
        raise ValueError(
            f"action: {code} is not a move of Discrete({N_ACTIONS}) (0..{N_ACTIONS - 1}: {', '.join(ACTIONS)}), "
            f"nor a reflex's {' / '.join(f'{n} ({N_ACTIONS + i})' for i, n in enumerate(REFLEX_ACTIONS))}"
        )


def _light_config():
    from ridax.experiments import tasks

    return tasks.task2()


#: The registered ids: each builds ``(env, env.default_params)`` through :func:`make`, and
#: ``gymnax.make`` finds them too once ``ridax`` is imported. Keyword arguments go to
#: :class:`ArenaEnv` (e.g. ``fixed_start=True``).
ENV_IDS = {
    "Arena-thesis": lambda **kwargs: ArenaEnv(**kwargs),
    "ArenaLight-thesis": lambda **kwargs: ArenaEnv(**{"config": _light_config(), **kwargs}),
}


def make(env_id: str, **kwargs):
    """``(env, env.default_params)`` for a registered id (:data:`ENV_IDS`), as ``gymnax.make``."""
    if env_id not in ENV_IDS:
        raise ValueError(f"env_id: {env_id!r} is not a ridax environment; expected one of {sorted(ENV_IDS)}")
    env = ENV_IDS[env_id](**kwargs)
    return env, env.default_params


for _id, _factory in ENV_IDS.items():
    if _id not in gymnax_registration.registered_envs:
        gymnax_registration.register(_id, _factory)
