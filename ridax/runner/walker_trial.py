"""Trials on the course (thesis 5.3.5): a driver, the RIs and the walker, stepped in one scan.

    trial = make_trial(env)                        # un-jitted, pure: trial(seed, params)
    result = jax.jit(jax.vmap(trial))(seeds, params)

Each control step a simulated person (:mod:`ridax.worlds.walker.drivers`) proposes the two
drive commands, the RIs (light-seeking rank 1, whiskers rank 2;
:mod:`ridax.worlds.walker.reflexes`) cascade over them, the core's precedence masking
(:func:`ridax.core.decide`) picks the command the gait receives, and the walker steps. Every
number of the driver, the RIs, the lights and the start pose is traced (:class:`TrialParams`),
so all five strategies and all drivers share one compiled program.

These are the thesis's experiments with people at the controls (5.3.5, Tables 5-1..5-5). A RIDA
walker, whose DA learns under the RIs, runs through the runner as any vehicle does
(``ridax.tasks.walker``, :class:`ridax.worlds.walker.world.WalkerWorld`): ``ridax.run``,
``ridax.sweep`` and ``ridax compare``.

What is counted, all from MJX's contacts:

- ``sensor_contacts``: whisker touches, a new one each time a whisker that has been clear
  for ``separation`` seconds touches a pylon or the wall;
- ``collisions``: "any non-sensor contact with a vertical surface", counted as the thesis's
  observer did, each new contact of the body with a pylon or the wall after ``separation``
  seconds clear of it (touching the same pylon again later counts again; the chatter of a
  body pressed against a pylon does not);
- ``time_s``: seconds until the walker's centre passes the course's end; ``max_time`` when it
  does not (``finished`` False), or once it tips over (``fell``). Counting stops at the end.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
from flax import struct

from ridax import core
from ridax.runner import rng
from ridax.worlds.walker import drivers
from ridax.worlds.walker.env import LightParams, WalkerEnv
from ridax.worlds.walker.reflexes import LightSeekingReflex, LightSeekParams, Readings, WhiskerParams, WhiskerReflex

STREAM_DRIVER = 0x57440000


@struct.dataclass
class TrialParams:
    driver: drivers.DriverParams
    whiskers: WhiskerParams
    light: LightSeekParams
    lights: LightParams
    pose: jnp.ndarray  # float32 [3]: start x, y (m), yaw (rad)


@struct.dataclass
class TrialResult:
    sensor_contacts: jnp.ndarray  # int32 []
    collisions: jnp.ndarray  # int32 []
    time_s: jnp.ndarray  # float32 []
    finished: jnp.ndarray  # bool []
    fell: jnp.ndarray  # bool []
    overrides: jnp.ndarray  # int32 [], control steps the whisker RI held control
    light_overrides: jnp.ndarray  # int32 [], control steps the light RI held control
    progress: jnp.ndarray  # float32 [], arc length reached by the end (m)
    displacement: jnp.ndarray  # float32 [n_pylons], each pylon's final displacement (m)
    path: jnp.ndarray  # float32 [T // record_every, 2], the walker's xy (held after the end)
    yaw: jnp.ndarray  # float32 [T // record_every], its heading (rad, wrapped to (-pi, pi])
    events: jnp.ndarray  # int32 [T // record_every], bit 0 a whisker touch began, bit 1 a collision
    light_distance: jnp.ndarray  # float32 [T // record_every], to the nearest lit light (inf: none)


#: The longest trial, seconds of simulated time (5 million control steps).
MAX_TIME = 1e5


@dataclasses.dataclass(frozen=True)
class TrialSpec:
    """Static shape of a trial: its length, how often the path is recorded, and two readings of
    the simulated driver the thesis leaves open (see :mod:`ridax.worlds.walker.drivers`):

    - ``driver_during_override``: what a profile driver does while an RI holds control (any RI
      winning the core's precedence masking): ``"steer"`` (the default) keeps steering,
      ``"hold"`` holds the command it gave the step before the override, ``"release"`` lets go
      (0, 0): "Most drivers learned quickly that they could stop the vehicle by releasing the
      controls" (5.3.5.3).
    - ``erratic``: where the lapses (the erratic turns) act: ``"driver"`` in the driver's
      steering, ``"vehicle"`` (the default for a profile driver, the walker objective's choice)
      added to the executed command after the RIs, so they act during an override too: "Most
      collisions were caused by "unexpected" turns of the vehicle as it walked erratically"
      (5.3.5.1). None picks the default, "vehicle"."""

    max_time: float = 90.0
    record_every: int = 5
    separation: float = 0.25
    driver_during_override: str = "steer"  # one of drivers.DURING_OVERRIDE
    erratic: str | None = None  # one of drivers.ERRATIC; None: "vehicle" for a profile driver, "driver" for RIDA

    def __post_init__(self):
        if isinstance(self.max_time, bool) or not isinstance(self.max_time, (int, float)):
            raise ValueError(f"max_time: {self.max_time!r}; expected a number of seconds")
        if not 0 < self.max_time <= MAX_TIME:
            raise ValueError(f"max_time: {self.max_time!r} s; expected more than 0 and at most {MAX_TIME:g} s")
        if isinstance(self.record_every, bool) or not isinstance(self.record_every, int) or self.record_every < 1:
            raise ValueError(f"record_every: {self.record_every!r}; expected a positive int")
        if not (isinstance(self.separation, (int, float)) and 0 <= self.separation < 1e3):
            raise ValueError(f"separation: {self.separation!r}; expected a non-negative number of seconds")
        if self.driver_during_override not in drivers.DURING_OVERRIDE:
            raise ValueError(
                f"driver_during_override: {self.driver_during_override!r}; expected one of "
                f"{', '.join(drivers.DURING_OVERRIDE)}"
            )
        if self.erratic is None:
            object.__setattr__(self, "erratic", "vehicle")
        if self.erratic not in drivers.ERRATIC:
            raise ValueError(f"erratic: {self.erratic!r}; expected one of {', '.join(drivers.ERRATIC)}")


def reflexes(env: WalkerEnv) -> tuple:
    """The walker's RIs at their ranks: (light-seeking, whiskers)."""
    return (LightSeekingReflex(), WhiskerReflex(dt=env.control_dt))


def default_params(
    env: WalkerEnv, driver: drivers.DriverParams, strategy: int = 4, lights=None, readings: Readings | None = None
) -> TrialParams:
    """A trial's params: ``driver`` under whisker strategy ``strategy`` (with ``readings``),
    lights off unless given."""
    light_ri, _ = reflexes(env)
    return TrialParams(
        driver=driver,
        whiskers=WhiskerReflex.strategy(strategy, readings, dt=env.control_dt).params(),
        light=light_ri.params(),
        lights=lights if lights is not None else env._lights,
        pose=jnp.asarray(env.course.start, jnp.float32),
    )


def n_steps(env: WalkerEnv, spec: TrialSpec) -> int:
    """Control steps of a trial: ``max_time`` in whole stretches of ``record_every`` steps.
    ValueError, naming ``max_time``, when that is not one stretch."""
    steps = int(round(spec.max_time / env.control_dt))
    steps -= steps % spec.record_every
    if steps < 1:
        shortest = spec.record_every * env.control_dt
        raise ValueError(
            f"max_time: {spec.max_time:g} s is shorter than the shortest trial, {shortest:g} s "
            f"({spec.record_every} control steps of {env.control_dt:g} s)"
        )
    return steps


def make_trial(env: WalkerEnv, spec: TrialSpec = TrialSpec()):
    """An un-jitted ``trial(seed, params) -> TrialResult``; ``seed`` uint32 [] fixes the start
    jitter, the gait's phase and the driver's noise, so equal seeds give equal trials."""
    ris = reflexes(env)
    dt = env.control_dt
    steps = n_steps(env, spec)
    n_obstacles = len(env.scene.obstacle_geoms)
    no_noise = tuple(jnp.zeros((0,), jnp.float32) for _ in ris)

    def trial(seed, params: TrialParams) -> TrialResult:
        state = env.reset(jax.random.key(seed), pose=params.pose)
        state = env.with_lights(state, params.lights)
        agent = core.init_state((), tuple(r.init() for r in ris), jnp.zeros(2, jnp.float32))
        zero = jnp.int32(0)
        carry = dict(
            env=state,
            driver=drivers.init(),
            agent=agent,
            whiskers=jnp.full(2, jnp.inf, jnp.float32),
            touching=jnp.full(n_obstacles, jnp.inf, jnp.float32),
            contacts=zero,
            collisions=zero,
            overrides=zero,
            light_overrides=zero,
            end=jnp.int32(steps),
            over=jnp.bool_(False),
            finished=jnp.bool_(False),
            fell=jnp.bool_(False),
            events=zero,
            xy=state.info["walker"].xy,
            yaw=state.info["walker"].yaw,
            progress=state.info["walker"].s,
        )
        if spec.driver_during_override == "hold":
            carry["sent"] = jnp.zeros(2, jnp.float32)

        def step(carry, t):
            senses = env.senses(carry["env"])
            ri_params = (params.light, params.whiskers)
            u = rng.uniform("hash", seed, t, STREAM_DRIVER, (drivers.N_NOISE,))
            command, driver = drivers.drive(params.driver, carry["driver"], senses, u, dt, spec.erratic)
            decision, ri_states = core.decide(ris, ri_params, carry["agent"].reflexes, senses, command, no_noise)
            if spec.driver_during_override != "steer":
                # Whether an RI holds control does not depend on the command below it (the
                # whiskers' touch and hold, the light's threshold): decide again on what the
                # driver gives instead.
                overriding = decision.winner > 0
                held = carry.get("sent", command)
                command = drivers.during_override(spec.driver_during_override, command, held, overriding)
                decision, ri_states = core.decide(ris, ri_params, carry["agent"].reflexes, senses, command, no_noise)
            agent = carry["agent"].replace(reflexes=ri_states)
            action = decision.action
            if spec.erratic == "vehicle":  # the lapses act on the vehicle, after the RIs
                action = drivers.disturb(action, drivers.lapse(params.driver, driver))
            state = env.step(carry["env"], action)
            walker = state.info["walker"]
            live = ~carry["over"]
            # A contact is new when that whisker or obstacle has been clear for `separation` s.
            new_touch = walker.whiskers & (carry["whiskers"] > spec.separation) & live
            new_hits = walker.touching & (carry["touching"] > spec.separation) & live
            arrived, fell = walker.s >= env.course.length, walker.upright < 0.5
            ended = arrived | fell
            events = carry["events"] | new_touch.any().astype(jnp.int32) | (new_hits.any().astype(jnp.int32) << 1)
            carry = dict(
                env=state,
                driver=driver,
                agent=agent,
                whiskers=jnp.where(walker.whiskers, 0.0, carry["whiskers"] + dt),
                touching=jnp.where(walker.touching, 0.0, carry["touching"] + dt),
                contacts=carry["contacts"] + new_touch.sum(dtype=jnp.int32),
                collisions=carry["collisions"] + new_hits.sum(dtype=jnp.int32),
                overrides=carry["overrides"] + (live & (decision.winner == 2)).astype(jnp.int32),
                light_overrides=carry["light_overrides"] + (live & (decision.winner == 1)).astype(jnp.int32),
                end=jnp.where(live & ended, t + 1, carry["end"]),
                over=carry["over"] | ended,
                finished=carry["finished"] | (live & arrived & ~fell),
                fell=carry["fell"] | (live & fell),
                events=events,
                xy=jnp.where(live, walker.xy, carry["xy"]),
                yaw=jnp.where(live, walker.yaw, carry["yaw"]),
                progress=jnp.where(live, walker.s, carry["progress"]),
            )
            if spec.driver_during_override == "hold":
                carry["sent"] = command  # the command the driver gave, held through an override
            record = (t + 1) % spec.record_every == 0
            out = (carry["xy"], carry["yaw"], events, _nearest_light(params.lights, walker.xy))
            carry["events"] = jnp.where(record, 0, events)
            return carry, out

        carry, (xy, yaw, events, light_distance) = jax.lax.scan(step, carry, jnp.arange(steps, dtype=jnp.int32))
        walker = carry["env"].info["walker"]
        keep = slice(spec.record_every - 1, None, spec.record_every)
        return TrialResult(
            sensor_contacts=carry["contacts"],
            collisions=carry["collisions"],
            time_s=jnp.where(carry["finished"], carry["end"] * dt, spec.max_time).astype(jnp.float32),
            finished=carry["finished"],
            fell=carry["fell"],
            overrides=carry["overrides"],
            light_overrides=carry["light_overrides"],
            progress=carry["progress"],
            displacement=walker.displacement,
            path=xy[keep],
            yaw=yaw[keep],
            events=events[keep],
            light_distance=light_distance[keep],
        )

    return trial


def _nearest_light(lights: LightParams, xy):
    d = jnp.linalg.norm(lights.xy - xy, axis=-1)
    return jnp.min(jnp.where(lights.intensity > 0, d, jnp.inf)).astype(jnp.float32)
