"""The walker as a world of the runner (:mod:`ridax.worlds.base`): RIDA vehicles on the course,
run, swept and compared through ``ridax.run``, ``ridax.sweep`` and ``ridax compare`` as the
grid's are.

    config = ridax.tasks.get("walker")                  # an RRNN DA under the light and whisker RIs
    result = ridax.run(config, seeds=4, steps=500, record="bins")
    result.collisions_per_bin, result.final.world.finished

Each control step (``WalkerEnv.control_dt``, 0.02 s) the DA proposes a drive command, the RIs
cascade over it, the core picks the command the gait receives and the physics steps. The DA is
a discrete learner whose action picks a row of :data:`DA_COMMANDS` (``Tabled(RRNN(),
DA_COMMANDS)``); it reads the input groups of :data:`INPUT_SIZES`.

What the world counts, all from MJX's contacts, as the walker's trials do: a collision is a
new contact of a non-whisker part with a pylon or the wall after ``separation`` seconds clear of
it, and the runner's bins count the steps that began one (``final.world.collisions`` counts
every obstacle, so two pylons touched at once are two). A run ends at the course's end or when
the walker tips over (``running``): from then on the vehicle stops and counts for no component.
The world pays the DA's own move ``progress_reward`` times its speed along the course (1 at
0.3 m/s); a collision of its own move gets the agent's ``collision_reinforcement``.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import jax
import jax.numpy as jnp
from flax import struct

from ridax import _validate
from ridax.worlds.base import Moved
from ridax.worlds.walker.course import Course
from ridax.worlds.walker.env import N_ACTIONS, LightParams, WalkerEnv, no_lights

#: A discrete DA's actions as drive commands (left, right): hard left, left, ahead, right, hard
#: right (a learner picks a row: ``ridax.learners.base.Tabled(RRNN(), DA_COMMANDS)``).
DA_COMMANDS = ((-0.3, 1.0), (0.5, 1.0), (1.0, 1.0), (1.0, 0.5), (1.0, -0.3))
#: The DA's input groups and their widths: the whiskers (1 touching), the three rangefinders'
#: closenesses (0 nothing within range, 1 touching), the place in the lane (lateral offset in
#: half-widths, heading error in units of pi, each clipped to [-1, 1]) and the light sensors.
INPUT_SIZES = {"whiskers": 2, "closeness": 3, "lane": 2, "light": 2}
#: The walker's speed (m/s) whose progress is paid 1 x ``progress_reward`` per step.
FULL_SPEED = 0.3


@struct.dataclass
class WalkerParams:
    """The walker world's traced numbers (``params.world``)."""

    progress_reward: jnp.ndarray  # float32 [], the DA's reward per step at full speed along the course
    pose: jnp.ndarray  # float32 [3], the start (x, y in m, yaw in rad), jittered per seed
    lights: LightParams


@struct.dataclass
class WalkerState:
    """One walker's world: Brax's state and what the world counts."""

    env: Any  # brax.envs.base.State
    whisker_clear: jnp.ndarray  # float32 [2], seconds since each whisker last touched
    obstacle_clear: jnp.ndarray  # float32 [n_obstacles], seconds since the body last touched each
    sensor_contacts: jnp.ndarray  # int32 [], new whisker touches
    collisions: jnp.ndarray  # int32 [], new collisions, each obstacle counted
    steps: jnp.ndarray  # int32 [], control steps taken on the course
    end_step: jnp.ndarray  # int32 [], the step the run ended on (-1: it did not)
    finished: jnp.ndarray  # bool [], the walker passed the course's end
    fell: jnp.ndarray  # bool [], it tipped over first

    @property
    def over(self):
        return self.end_step >= 0


@dataclasses.dataclass(frozen=True)
class WalkerWorld:
    """SOLENODON IV on the course: static, hashable. The Brax env (:class:`WalkerEnv`) is built
    once per distinct world, on first use.

    course: the course (None: the thesis's). pylons: "free" or "static" (:class:`WalkerEnv`).
    separation: seconds a whisker or obstacle must be clear before a contact counts again.
    max_time: seconds a run lasts by default (``ridax.run``'s steps). progress_reward: the
    default of ``params.world.progress_reward``. block: the runner vmaps walkers in blocks of
    this many, mapped in turn, on one device: MJX's floats on the CPU differ with the batch
    size (by centimetres after 20 steps, through the contacts), and a fixed block keeps a
    seed's run the same in any batch, sweep chunk or grid.
    """

    course: Course | None = None
    pylons: str = "free"
    separation: float = 0.25
    max_time: float = 90.0
    progress_reward: float = 0.1
    block: int = 8

    name = "walker"
    input_sizes = INPUT_SIZES
    n_actions = None  # the actions are drive commands, float32 [2]
    reflex_action_range = None
    forward = (1.0, 1.0)
    n_start_noise = 0  # the start's jitter and the gait's phase come from the seed's own key
    scan_unroll = 1  # one MJX step per loop iteration: the compile stays short

    def __post_init__(self):
        if self.course is not None and not isinstance(self.course, Course):
            raise ValueError(f"course: expected None or a ridax.worlds.walker.Course, got {type(self.course).__name__}")
        _validate.choice("pylons", self.pylons, ("free", "static"))
        _validate.number("separation", self.separation, 0.0, 1e3)
        _validate.number("max_time", self.max_time, 0.0, 1e5, lo_open=True)
        _validate.number("progress_reward", self.progress_reward, -1e6, 1e6)
        _validate.integer("block", self.block, lo=1, hi=4096)

    def replace(self, **changes) -> "WalkerWorld":
        return dataclasses.replace(self, **changes)

    @functools.cached_property
    def env(self) -> WalkerEnv:
        with jax.ensure_compile_time_eval():  # first used inside a trace, perhaps: build it concretely
            return WalkerEnv(course=self._course, pylons=self.pylons)

    @functools.cached_property
    def _course(self) -> Course:
        with jax.ensure_compile_time_eval():
            return self.course or Course()

    @property
    def default_steps(self) -> int:
        """Control steps in ``max_time``."""
        return max(1, int(round(self.max_time / self.env.control_dt)))

    @property
    def action_spec(self):
        return jax.ShapeDtypeStruct((N_ACTIONS,), jnp.float32)

    def senses_spec(self) -> dict:
        """:meth:`WalkerEnv.senses`' readings (their shapes are the env's, known without building it)."""
        f32, b = jnp.float32, jnp.bool_
        shapes = dict(whiskers=((2,), b), light=((2,), f32), ranges=((3,), f32), s=((), f32))
        shapes.update(lateral=((), f32), heading_error=((), f32), bumped=((), b))
        return {k: jax.ShapeDtypeStruct(shape, dtype) for k, (shape, dtype) in shapes.items()}

    def params(self) -> WalkerParams:
        return WalkerParams(
            progress_reward=jnp.float32(self.progress_reward),
            pose=jnp.asarray(self._course.start, jnp.float32),
            lights=no_lights(),
        )

    def check_vehicle(self, agent, protocol):
        if protocol is not None:
            raise ValueError(
                "protocol: the walker's run is its course (it ends at the end or at a fall); give protocol=None"
            )
        return None

    # -- the step ---------------------------------------------------------------------------
    def init(self, seed, u, params: WalkerParams) -> WalkerState:
        env = self.env
        state = env.with_lights(env.reset(jax.random.key(seed), pose=params.pose), params.lights)
        n_obstacles = len(env.scene.obstacle_geoms)
        return WalkerState(
            env=state,
            whisker_clear=jnp.full(2, jnp.inf, jnp.float32),
            obstacle_clear=jnp.full(n_obstacles, jnp.inf, jnp.float32),
            sensor_contacts=jnp.int32(0),
            collisions=jnp.int32(0),
            steps=jnp.int32(0),
            end_step=jnp.int32(-1),
            finished=jnp.bool_(False),
            fell=jnp.bool_(False),
        )

    def sense(self, state: WalkerState) -> dict:
        return self.env.senses(state.env)

    def probe(self, state: WalkerState):
        return None  # every sense is action-independent

    def inputs(self, senses: dict, names) -> jnp.ndarray:
        """float32 [n]: the named groups of :data:`INPUT_SIZES`, concatenated."""
        env = self.env
        groups = {
            "whiskers": lambda: senses["whiskers"].astype(jnp.float32),
            "closeness": lambda: 1.0 - senses["ranges"] / env.max_range,
            "lane": lambda: jnp.stack(
                [
                    jnp.clip(senses["lateral"] / (env.course.lane_width / 2), -1.0, 1.0),
                    jnp.clip(senses["heading_error"] / jnp.pi, -1.0, 1.0),
                ]
            ),
            "light": lambda: senses["light"].astype(jnp.float32),
        }
        return jnp.concatenate([groups[name]() for name in names]).astype(jnp.float32)

    @staticmethod
    def valid_action(action, by_reflex):
        """bool []: a drive command of finite numbers (``step`` clips it to [-1, 1])."""
        return jnp.isfinite(action).all()

    def move(self, state: WalkerState, decision, noise, healthy, params: WalkerParams):
        env, dt, sep = self.env, self.env.control_dt, self.separation
        stepped = env.step(state.env, jnp.where(healthy, decision.action, 0.0))
        new_env = jax.tree.map(lambda new, old: jnp.where(healthy, new, old), stepped, state.env)
        walker = new_env.info["walker"]
        live = healthy & ~state.over
        new_touch = walker.whiskers & (state.whisker_clear > sep) & live
        new_hits = walker.touching & (state.obstacle_clear > sep) & live
        arrived, fell = walker.s >= env.course.length, walker.upright < 0.5
        ended = live & (arrived | fell)
        new = WalkerState(
            env=new_env,
            whisker_clear=jnp.where(walker.whiskers, 0.0, state.whisker_clear + dt),
            obstacle_clear=jnp.where(walker.touching, 0.0, state.obstacle_clear + dt),
            sensor_contacts=state.sensor_contacts + new_touch.sum(dtype=jnp.int32),
            collisions=state.collisions + new_hits.sum(dtype=jnp.int32),
            steps=state.steps + live.astype(jnp.int32),
            end_step=jnp.where(ended, state.steps + 1, state.end_step).astype(jnp.int32),
            finished=state.finished | (ended & arrived & ~fell),
            fell=state.fell | (ended & fell),
        )
        speed = jnp.clip(stepped.reward / (FULL_SPEED * dt), -1.0, 1.0)
        return new, Moved(collided=new_hits.any(), reward=(params.progress_reward * speed).astype(jnp.float32))

    def running(self, state: WalkerState):
        return ~state.over

    def pose(self, state: WalkerState):
        """float32 [3]: x, y (m) and yaw (rad)."""
        walker = state.env.info["walker"]
        return jnp.concatenate([walker.xy, walker.yaw[None]]).astype(jnp.float32)
