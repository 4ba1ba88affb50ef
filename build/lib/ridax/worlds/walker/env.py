"""SOLENODON IV as a Brax environment on the MJX pipeline (thesis 5.3.2).

    env = WalkerEnv()                        # the thesis's course (Course())
    state = jax.jit(env.reset)(jax.random.key(0))
    state = jax.jit(env.step)(state, jnp.array([1.0, 1.0]))   # both drive trains forward

The action is the two drive commands, float32 [2] (left, right), each a signed speed in
[-1, 1]: forward, stop (0) or reverse; ``step`` clips it to that range. The gait generator
(:mod:`.gait`) turns them into the twelve leg servo targets; the physics steps ``n_frames``
times per control step.

``state.obs`` is float32 [9]: the whiskers (left, right; 1 touching), the light sensors
(left, right), three rangefinder closenesses (left 30 degrees, ahead, right 30 degrees; 0
nothing within ``max_range``, 1 touching), and the walker's position along the course
(arc length / length, lateral offset in lane half-widths). ``state.info["walker"]`` holds
what the reflexes, drivers and trials read (a :class:`WalkerInfo`; see :meth:`senses`), and
``state.info["walker_reset"]`` the same as ``reset`` left it (see below). ``state.reward`` is
the progress along the course centre line in metres this step. ``state.done`` is 1 once the
walker has reached the course's end or tipped over.
``state.metrics`` (float32 scalars, from ``reset`` on, as brax's trainers need): ``progress``
(m along the course this step, the reward), ``whisker_touches`` (whiskers touching now, 0-2)
and ``collisions`` (obstacles a non-whisker part touches now); brax's ``EpisodeWrapper`` sums
them over an episode.

Brax's trainers (``brax.training.agents.ppo.train`` and the others) run it as it is:
``observation_size`` and ``action_size`` are constants, and importing this package puts back
the ``jax.device_put_replicated`` they call (:mod:`ridax._brax_compat`). Brax's
``AutoResetWrapper`` ends an episode by swapping the reset's pipeline state and observation
back in and leaves ``state.info`` alone; ``step`` and :meth:`~WalkerEnv.senses` then read the
reset's readings (``info["walker_reset"]``, picked whenever the pipeline state's time is 0),
so the first step of each new episode is the first step of a fresh reset. The lights are the
reset's too: set them with :meth:`~WalkerEnv.with_lights`, which sets both.

Collisions and pylon displacement come from MJX's contacts and positions. The whiskers,
the rangefinders and the light sensors are computed from the simulated poses in plain jnp
(each whisker geom's segment against each pylon's circle and the wall, see
:func:`whisker_touch`; a ray against each pylon's circle and the wall; light falling on two
photo-resistor banks behind blinders).
"""

from __future__ import annotations

import math
import warnings

import jax
import jax.numpy as jnp
import numpy as np

from ridax import _brax_compat as brax_compat  # noqa: F401  (before brax: jax's missing names, mjx's quiet import)

from brax.envs.base import PipelineEnv, State
from brax.io import mjcf
from flax import struct

from ridax.worlds.spaces import Box
from ridax.worlds.walker import gait
from ridax.worlds.walker.course import Course, half_width, locate
from ridax.worlds.walker.scene import Scene, check_options, load

RANGE_ANGLES = (math.radians(30.0), 0.0, math.radians(-30.0))
N_OBS = 9
N_ACTIONS = 2
#: ``state.metrics``' keys (float32 [] each).
METRICS = ("progress", "whisker_touches", "collisions")


@struct.dataclass
class LightParams:
    """Light sources and the photo-resistor banks (traced)."""

    xy: jnp.ndarray  # float32 [n_lights, 2]
    intensity: jnp.ndarray  # float32 [n_lights]; 0 switches a light off
    falloff: jnp.ndarray  # float32 [], distance (m) at which a reading halves
    field: jnp.ndarray  # float32 [], half-angle (rad) each bank sees, from straight ahead
    blinder: jnp.ndarray  # float32 [], half-angle (rad) ahead that the blinders hide from both


def no_lights(n: int = 1) -> LightParams:
    return LightParams(
        xy=jnp.zeros((n, 2), jnp.float32),
        intensity=jnp.zeros((n,), jnp.float32),
        falloff=jnp.float32(0.5),
        field=jnp.float32(math.radians(90.0)),
        blinder=jnp.float32(math.radians(8.0)),
    )


@struct.dataclass
class WalkerInfo:
    """Per-walker bookkeeping carried in ``state.info["walker"]`` (and, as ``reset`` left it, in
    ``state.info["walker_reset"]``)."""

    phase: jnp.ndarray  # float32 [], gait phase (rad)
    whiskers: jnp.ndarray  # bool [2], touching an obstacle now
    touching: jnp.ndarray  # bool [n_obstacles], a non-whisker part touches obstacle k now (pylons, then wall)
    light: jnp.ndarray  # float32 [2], light bank readings
    ranges: jnp.ndarray  # float32 [3], rangefinder distances (m), max_range when clear
    s: jnp.ndarray  # float32 [], arc length along the course (m)
    lateral: jnp.ndarray  # float32 [], offset left of the centre line (m)
    heading_error: jnp.ndarray  # float32 [], yaw minus the course's direction, in (-pi, pi]
    xy: jnp.ndarray  # float32 [2]
    yaw: jnp.ndarray  # float32 []
    upright: jnp.ndarray  # float32 [], z of the torso's up axis
    displacement: jnp.ndarray  # float32 [n_pylons], each pylon's distance from where it stood (m)
    lights: LightParams


class WalkerEnv(PipelineEnv):
    """The walker on a :class:`Course` (Brax ``Env``: ``reset(rng)``, ``step(state, action)``).

    Args:
      course: the course (default: the thesis's).
      body: path of the body's MJCF (default: the packaged SOLENODON IV).
      n_frames: physics steps (0.01 s each) per control step.
      max_range: rangefinder reach (m).
      start_noise: uniform +- jitter of the start drawn in ``reset``, per seed: metres in x and
        y, radians in yaw (default 0.02: +-2 cm, about the start's clearance, see
        :attr:`Course.start_back`).
      gait_params: :class:`gait.GaitParams` (default :func:`gait.default_params`).
      pylons: "free" (each on two damped slide joints, so a push displaces it) or "static"
        (fixed: 94 fewer DOFs; the body still collides with them and the collisions count,
        but ``displacement`` stays 0). See :mod:`.scene`.
      solver_iterations: the constraint solver's iterations (None: the MJCF's, 4). 1 runs the
        solver's one iteration without a ``while_loop``, so ``step`` can be differentiated in
        reverse mode, as brax's APG (``brax.training.agents.apg``) needs.
      whisker_reach: metres the whisker tips stand beyond the body's sides (None: the body's
        MJCF as it is, 3 mm for the packaged body; see :mod:`.scene`). The thesis's vehicle is
        "16 cm wide (whisker to whisker)" (5.3.5).
      feet_collide: the feet collide with pylons and the wall, and count as collisions (default
        False: they pass through; see :mod:`.scene`). A collision is "any non-sensor contact
        with a vertical surface" (5.3.5).
    """

    def __init__(
        self,
        course: Course | None = None,
        body: str | None = None,
        n_frames: int = 2,
        max_range: float = 0.5,
        start_noise: float = 0.02,
        gait_params: gait.GaitParams | None = None,
        pylons: str = "free",
        solver_iterations: int | None = None,
        whisker_reach: float | None = None,
        feet_collide: bool = False,
    ):
        if isinstance(n_frames, bool) or not isinstance(n_frames, int) or n_frames < 1:
            raise ValueError(f"n_frames: {n_frames!r}; expected a positive int")
        if not (max_range > 0 and math.isfinite(max_range)):
            raise ValueError(f"max_range: {max_range!r}; expected a positive number of metres")
        if not (start_noise >= 0 and math.isfinite(start_noise)):
            raise ValueError(f"start_noise: {start_noise!r}; expected a non-negative number")
        check_options(pylons, whisker_reach, feet_collide)
        if solver_iterations is not None and (
            isinstance(solver_iterations, bool) or not isinstance(solver_iterations, int) or solver_iterations < 1
        ):
            raise ValueError(f"solver_iterations: {solver_iterations!r}; expected a positive int or None")
        self.course = course or Course()
        self.scene: Scene = load(self.course, body, pylons, whisker_reach, feet_collide)
        if solver_iterations is not None:
            self.scene.model.opt.iterations = solver_iterations
        with warnings.catch_warnings():  # brax's note that its own pipelines are unmaintained; we use MJX's
            warnings.filterwarnings("ignore", message="Brax System")
            system = mjcf.load_model(self.scene.model)
        super().__init__(system, backend="mjx", n_frames=n_frames)
        # MJX's physics traced once per walker (tracing it takes ~10 s on 2 cores), then reused
        # by every program that steps it: a trainer's reset, its training unroll, its evaluator.
        self._jit_init = jax.jit(super().pipeline_init)
        self._jit_step = jax.jit(super().pipeline_step)
        self.max_range, self.start_noise = float(max_range), float(start_noise)
        self.gait_params = gait_params or gait.default_params()
        self._contacts = _contact_roles(self.scene)
        self._init_q = jnp.asarray(self.scene.model.qpos0, jnp.float32)
        self._lights = no_lights()

    def pipeline_init(self, q, qd):
        return self._jit_init(q, qd)

    def pipeline_step(self, pipeline_state, action):
        return self._jit_step(pipeline_state, action)

    # -- the gymnax-style spaces the core's checks use ------------------------------------
    def action_space(self, params=None) -> Box:
        return Box(-1.0, 1.0, (N_ACTIONS,), jnp.float32)

    @property
    def action_size(self) -> int:
        return N_ACTIONS

    @property
    def observation_size(self) -> int:
        """float32 [N_OBS] observations (a constant: brax's default runs ``reset`` to find it)."""
        return N_OBS

    @property
    def control_dt(self) -> float:
        """Seconds per control step."""
        return float(self.scene.model.opt.timestep) * self._n_frames

    def with_lights(self, state: State, lights: LightParams) -> State:
        """``state`` with these lights (their readings update from the next step), kept
        through brax's auto-reset (they are set on the reset's readings too)."""
        info = {k: state.info[k].replace(lights=lights) for k in ("walker", "walker_reset")}
        return state.replace(info={**state.info, **info})

    def reset(self, rng, pose=None) -> State:
        """A walker at the course's start (or at ``pose`` (x, y, yaw)), jittered by
        ``start_noise``. The gait phase starts at a random point of its cycle."""
        k_pose, k_phase = jax.random.split(rng)
        x0, y0, yaw0 = self.course.start if pose is None else pose
        jitter = self.start_noise * jax.random.uniform(k_pose, (3,), minval=-1.0, maxval=1.0)
        x, y, yaw = x0 + jitter[0], y0 + jitter[1], yaw0 + jitter[2]
        q = self._init_q.at[0:2].set(jnp.stack([x, y]))
        q = q.at[3:7].set(jnp.stack([jnp.cos(yaw / 2), 0.0, 0.0, jnp.sin(yaw / 2)]))
        pipeline_state = self.pipeline_init(q, jnp.zeros(self.sys.nv))
        phase = jax.random.uniform(k_phase, (), maxval=2 * jnp.pi)
        info = self._read(pipeline_state, phase, self._lights)
        obs = self._obs(info)
        zero = jnp.float32(0.0)
        return State(pipeline_state, obs, zero, zero, _metrics(info, zero), {"walker": info, "walker_reset": info})

    def step(self, state: State, action) -> State:
        """One control step. ``action`` float32 [2] (left, right drive), clipped to [-1, 1];
        ValueError (at trace time) for any other shape: one walker's step takes one action
        (vmap it, or use brax's ``VmapWrapper``, for many)."""
        action = jnp.asarray(action)
        if action.shape != (N_ACTIONS,):
            raise ValueError(
                f"action: shape {action.shape}; expected ({N_ACTIONS},), the (left, right) drive of one walker"
            )
        action = jnp.clip(action.astype(jnp.float32), -1.0, 1.0)
        info = self._current(state)
        ctrl = gait.targets(self.gait_params, info.phase, action)
        pipeline_state = self.pipeline_step(state.pipeline_state, ctrl)
        phase = gait.advance(self.gait_params, info.phase, self.control_dt)
        new = self._read(pipeline_state, phase, info.lights)
        done = (new.s >= self.course.length) | (new.upright < 0.5)
        obs = self._obs(new)
        progress = (new.s - info.s).astype(jnp.float32)
        return state.replace(
            pipeline_state=pipeline_state,
            obs=obs,
            reward=progress,
            done=jnp.maximum(state.done, done.astype(jnp.float32)),
            metrics={**state.metrics, **_metrics(new, progress)},
            info={**state.info, "walker": new},
        )

    def _current(self, state: State) -> WalkerInfo:
        """The readings of ``state.pipeline_state``: ``info["walker"]``, or the reset's
        (``info["walker_reset"]``) when the pipeline state is a reset's (time 0), as after
        brax's ``AutoResetWrapper`` has swapped it back in."""
        fresh = state.pipeline_state.time == 0
        return jax.tree.map(lambda a, b: jnp.where(fresh, a, b), state.info["walker_reset"], state.info["walker"])

    # -- senses ----------------------------------------------------------------------------
    def senses(self, state: State) -> dict:
        """The reflexes' and drivers' view of a state: whiskers bool [2], light float32 [2],
        ranges float32 [3] (m), the course position (s, lateral, heading_error), and bumped
        bool [] (a non-whisker part touches an obstacle: what a driver watching sees)."""
        info = self._current(state)
        return {
            "whiskers": info.whiskers,
            "light": info.light,
            "ranges": info.ranges,
            "s": info.s,
            "lateral": info.lateral,
            "heading_error": info.heading_error,
            "bumped": info.touching.any(),
        }

    def _read(self, data, phase, lights: LightParams) -> WalkerInfo:
        roles, contact = self._contacts, data.contact
        n = len(self.scene.obstacle_geoms)
        g1, g2 = contact.geom1, contact.geom2
        first_is_obstacle = roles["obstacle"][g1] < n
        is_body = roles["body"][jnp.where(first_is_obstacle, g2, g1)]
        obstacle = roles["obstacle"][jnp.where(first_is_obstacle, g1, g2)]
        touch = (contact.dist < 0.0) & (obstacle < n) & (g1 >= 0)
        hits = jnp.zeros((n,), bool).at[jnp.where(touch & is_body, obstacle, n)].set(True, mode="drop")
        pylons = jnp.asarray(self.scene.pylon_xy, jnp.float32)
        if self.scene.pylons == "free":
            shift = data.qpos[self.scene.pylon_qpos]  # [n_pylons, 2]
            pylons, displacement = pylons + shift, jnp.linalg.norm(shift, axis=-1)
        else:
            displacement = jnp.zeros(len(self.scene.pylon_xy))
        whiskers = whisker_touch(self.scene, self.course, data, pylons)
        xy = data.qpos[0:2]
        quat = data.qpos[3:7]
        yaw = jnp.arctan2(2 * (quat[0] * quat[3] + quat[1] * quat[2]), 1 - 2 * (quat[2] ** 2 + quat[3] ** 2))
        upright = 1 - 2 * (quat[1] ** 2 + quat[2] ** 2)
        s, lateral, tangent = locate(self.course, xy)
        return WalkerInfo(
            phase=jnp.asarray(phase, jnp.float32),
            whiskers=whiskers,
            touching=hits,
            light=_light(lights, xy, yaw),
            ranges=self._ranges(xy, yaw, pylons),
            s=s.astype(jnp.float32),
            lateral=lateral.astype(jnp.float32),
            heading_error=_wrap(yaw - tangent).astype(jnp.float32),
            xy=xy.astype(jnp.float32),
            yaw=yaw.astype(jnp.float32),
            upright=upright.astype(jnp.float32),
            displacement=displacement.astype(jnp.float32),
            lights=lights,
        )

    def _ranges(self, xy, yaw, pylons):
        """Distance along three rays from the torso's front to the nearest pylon or wall."""
        angles = yaw + jnp.asarray(RANGE_ANGLES, jnp.float32)
        d = jnp.stack([jnp.cos(angles), jnp.sin(angles)], -1)  # [3, 2]
        origin = xy + 0.09 * jnp.stack([jnp.cos(yaw), jnp.sin(yaw)])
        rel = pylons - origin  # [n, 2]
        along = d @ rel.T  # [3, n]
        miss = jnp.sum(rel**2, -1)[None] - along**2
        r2 = self.course.pylon_radius**2
        # Where a ray misses, sqrt(0)'s infinite derivative makes a NaN gradient; a where drops it
        # (maximum(., 0) passed it on), so gradients through the step (brax's APG) stay finite.
        t = along - jnp.sqrt(jnp.where(miss < r2, r2 - miss, 0.0))
        t = jnp.where((miss <= r2) & (t > 0), t, jnp.inf).min(axis=1)
        t_wall = jnp.where(d[:, 0] > 1e-6, (self.course.wall_x - origin[0]) / jnp.maximum(d[:, 0], 1e-6), jnp.inf)
        return jnp.minimum(jnp.minimum(t, t_wall), self.max_range).astype(jnp.float32)

    def _obs(self, info: WalkerInfo):
        closeness = 1.0 - info.ranges / self.max_range
        where = jnp.stack([info.s / self.course.length, info.lateral / half_width(self.course, info.s)])
        return jnp.concatenate([info.whiskers.astype(jnp.float32), info.light, closeness, where]).astype(jnp.float32)


def _metrics(info: WalkerInfo, progress) -> dict:
    """``state.metrics``: float32 [] each, keyed by :data:`METRICS`."""
    return {
        "progress": jnp.asarray(progress, jnp.float32),
        "whisker_touches": info.whiskers.sum().astype(jnp.float32),
        "collisions": info.touching.sum().astype(jnp.float32),
    }


def _wrap(angle):
    return jnp.arctan2(jnp.sin(angle), jnp.cos(angle))


def _light(lights: LightParams, xy, yaw):
    """Readings of the left and right photo-resistor banks: each light's intensity, halved at
    ``falloff`` metres, seen by the left bank when it lies between ``blinder`` and ``field``
    to the left of straight ahead, by the right bank likewise to the right."""
    rel = lights.xy - xy
    bearing = _wrap(jnp.arctan2(rel[:, 1], rel[:, 0]) - yaw)
    strength = lights.intensity / (1.0 + jnp.sum(rel**2, -1) / lights.falloff**2)
    left = (bearing > lights.blinder) & (bearing < lights.field)
    right = (bearing < -lights.blinder) & (bearing > -lights.field)
    return jnp.stack([jnp.sum(jnp.where(left, strength, 0.0)), jnp.sum(jnp.where(right, strength, 0.0))]).astype(
        jnp.float32
    )


def whisker_touch(scene: Scene, course: Course, data, pylons):
    """bool [2] (left, right): each whisker geom, at its simulated pose, overlaps a pylon
    (at its simulated position) or reaches the wall. A whisker is a capsule; in the plane it
    touches a pylon when the distance from the pylon's axis to the whisker's segment is below
    the sum of their radii (the pylons stand taller than the whiskers ride)."""
    g = jnp.asarray(scene.whisker_geoms)
    centre = data.geom_xpos[g]  # [2, 3]
    axis = data.geom_xmat[g][:, :, 2]  # a capsule's axis is its local z
    radius = jnp.asarray(scene.model.geom_size[scene.whisker_geoms, 0], jnp.float32)
    half = jnp.asarray(scene.model.geom_size[scene.whisker_geoms, 1], jnp.float32)
    a = (centre - half[:, None] * axis)[:, :2]
    b = (centre + half[:, None] * axis)[:, :2]
    ab = b - a  # [2, 2]
    rel = pylons[None] - a[:, None]  # [2, n, 2]
    t = jnp.clip(jnp.sum(rel * ab[:, None], -1) / jnp.maximum(jnp.sum(ab**2, -1)[:, None], 1e-12), 0.0, 1.0)
    gap = jnp.linalg.norm(rel - t[..., None] * ab[:, None], axis=-1)  # [2, n]
    on_pylon = jnp.any(gap < (course.pylon_radius + radius)[:, None], axis=1)
    on_wall = jnp.maximum(a[:, 0], b[:, 0]) + radius >= course.wall_x
    return on_pylon | on_wall


def _contact_roles(scene: Scene) -> dict:
    """Lookup tables by geom id (the last entry for id -1, an unused contact slot): whether
    a geom is a body part that counts collisions, and its obstacle index (n_obstacles for
    none). MJX picks the closest candidate pairs each step, so the geoms of a contact slot
    change; they are looked up per step."""
    n_geom = scene.model.ngeom
    body = np.zeros(n_geom + 1, bool)
    body[scene.body_geoms] = True
    obstacle = np.full(n_geom + 1, len(scene.obstacle_geoms), np.int32)
    obstacle[scene.obstacle_geoms] = np.arange(len(scene.obstacle_geoms))
    return {"body": jnp.asarray(body), "obstacle": jnp.asarray(obstacle)}
