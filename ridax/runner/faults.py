"""Fault schedules: a component or a sensor that fails at a given step, inside the compiled run.

Graceful degradation (thesis 1.7 claim 3, 3.3.7 fig. 3-15, 8.2). 3.4.1: "If the DA fails
completely, the RI is capable of controlling the system in a degraded state. This is also the
case when the RI is disabled. A trained DA will continue to issue control signals."

    config = ridax.tasks.task1().replace(faults=(Fault("remove", "collision", at=200),))
    result = ridax.run(config, seeds=1024, steps=400, record="bins")
    ridax.sweep(config, seeds=1024, steps=400, grid={"faults.remove-collision.at": [100, 200, 300]}, out=...)

A :class:`Fault` is static in its ``kind`` and ``target`` and traced in ``at`` and ``scale``
(``Params.faults``), so a grid over them is one compiled program. It applies to every step
that starts with at least ``at`` steps taken (``state.t >= at``): ``at=200`` leaves steps
0..199 (bins 0..19 of 10) intact and faults steps 200 on; ``at=0`` faults the whole run.
Pretraining phases (``VehicleConfig.pretrain``) run with their own configs' faults.

Kinds, on a component (``target`` "DA" or an RI's name):

- ``remove``: the DA: it proposes the world's forward action (the grid's F, the task-0 DA of
  7.3.2; the walker's full ahead), so the RIs control a vehicle that goes straight on, and learns
  nothing more: ``final.learner`` is its state at
  step ``at`` (held in ``VehicleState.faults``). The cut-off DA's arithmetic still runs unseen,
  as selecting its carried state would change XLA's floats before the fault. An RI: it is
  never active again (it neither overrides nor reinforces). A DA fault on a vehicle whose DA
  is ``Forward`` (task 0) is allowed and changes nothing: it has no weights and goes forward.
- ``damage``: the DA: once, at step ``at``, each entry of its weight matrices (the floating
  arrays of rank >= 2 of its state; traces, optimiser state and stored examples excepted) is
  cut to 0 with probability ``scale`` (default 0.5); it keeps learning afterwards. An RI: its
  activation fails with probability ``scale`` (default 0.5) at each step (an intermittent RI).

and on a sensor (``target`` a key of the world's senses: "sonar", "sonar_near", "whiskers",
"light", "light_intensity", ...), as every component that reads it sees it (the DA's inputs,
the RIs, the shaping reflexes):

- ``stuck``: the reading freezes at what the sensor read at step ``at`` (the whiskers: their
  contacts for a forward move at that step). Held in ``VehicleState.faults``.
- ``zeroed``: the reading is all 0 (False): a dead sensor. The sonar then reports no level
  in any direction, the whiskers never touch.
- ``noisy``: each unit of a binary reading (the one-hot sonar and light levels, the whiskers)
  flips with probability ``scale`` (default 0.1) at each step; the continuous
  ``light_intensity`` gets uniform noise in [-scale, scale), clipped to [0, 1].

The world itself is not a sensor: a collision is counted (and punished by
``collision_reinforcement`` when the DA moved) whether or not the whiskers felt it.
"""

from __future__ import annotations

import dataclasses
import re

import jax
import jax.numpy as jnp
from flax import struct

from ridax import _validate
from ridax.learners.base import signed
from ridax.runner import rng
from ridax.core.types import Proposal

#: Component kinds (the DA and the RIs) and sensor kinds.
COMPONENT_KINDS = ("remove", "damage")
SENSOR_KINDS = ("stuck", "zeroed", "noisy")
FAULT_KINDS = COMPONENT_KINDS + SENSOR_KINDS
#: The DA's target name (an RI's target is its ``name``).
DA = "DA"
#: ``scale`` where a kind uses it and none is given; the other kinds take no scale (0).
DEFAULT_SCALE = {"damage": 0.5, "noisy": 0.1}
#: Readings that are continuous (noise is added); the others are binary (units flip).
CONTINUOUS_SENSES = frozenset({"light_intensity"})
#: Learner-state paths holding these are not weights (a ``damage`` leaves them).
NOT_WEIGHTS = ("trace", "opt", "examples")
#: Random streams of fault i: STREAM_FAULT + 64 * i (+ a leaf index), apart from ridax.rng's.
STREAM_FAULT = 1 << 21
_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_:+-]*$")


@struct.dataclass
class FaultParams:
    at: jnp.ndarray  # int32 [], the first step (steps taken) the fault applies to
    scale: jnp.ndarray  # float32 [], the kind's probability or noise amplitude


@dataclasses.dataclass(frozen=True)
class Fault:
    """One scheduled fault (module docstring). Static: ``kind`` (:data:`FAULT_KINDS`),
    ``target`` ("DA", an RI's name, or a sensor); traced: ``at`` (steps taken before it
    strikes, >= 0) and ``scale`` (in [0, 1]; default :data:`DEFAULT_SCALE`, 0 for kinds that
    take none). ``name``: its sweep name ``faults.<name>.at``, default "<kind>-<target>"."""

    kind: str
    target: str
    at: int = 0
    scale: float | None = None
    name: str | None = None

    def __post_init__(self):
        if not isinstance(self.target, str) or not self.target:
            raise ValueError(f"fault target: expected a component or sensor name, got {self.target!r}")
        _validate.choice(f"fault {self.target}.kind", self.kind, FAULT_KINDS)
        if self.name is None:
            object.__setattr__(self, "name", f"{self.kind}-{self.target}")
        if not isinstance(self.name, str) or not _NAME.match(self.name):
            raise ValueError(
                f"fault name: {self.name!r}; use letters, digits and _ : + - (it is swept as faults.<name>.at)"
            )
        _validate.integer(f"fault {self.name}.at", self.at, lo=0, hi=2**31 - 1)
        if self.kind in DEFAULT_SCALE:
            scale = DEFAULT_SCALE[self.kind] if self.scale is None else self.scale
            object.__setattr__(self, "scale", _validate.number(f"fault {self.name}.scale", scale, 0.0, 1.0))
        elif self.scale not in (None, 0, 0.0):
            raise ValueError(f"fault {self.name}.scale: kind {self.kind!r} takes no scale, got {self.scale!r}")
        else:
            object.__setattr__(self, "scale", 0.0)
        object.__setattr__(self, "at", int(self.at))

    @property
    def on_sensor(self) -> bool:
        return self.kind in SENSOR_KINDS

    def params(self) -> FaultParams:
        return FaultParams(at=jnp.int32(self.at), scale=jnp.float32(self.scale))

    @property
    def text(self) -> str:
        """The :func:`parse_fault` form, e.g. ``remove:collision@200``."""
        out = f"{self.kind}:{self.target}@{self.at}"
        if self.kind in DEFAULT_SCALE and self.scale != DEFAULT_SCALE[self.kind]:
            out += f",scale={self.scale:g}"
        if self.name != f"{self.kind}-{self.target}":
            out += f",name={self.name}"
        return out


FAULT_SYNTAX = "KIND:TARGET[@STEP][,scale=S][,name=N]"


def parse_fault(text: str) -> Fault:
    """A :class:`Fault` from ``KIND:TARGET[@STEP][,scale=S][,name=N]``, e.g.
    ``remove:collision@200``, ``noisy:sonar@200,scale=0.2``, ``damage:DA@150,name=lesion``
    (STEP defaults to 0). ValueError quotes the text and names the bad part. Whether the
    target exists is checked by the vehicle (``VehicleConfig(faults=...)``)."""
    if not isinstance(text, str):
        raise ValueError(f"fault: expected text like remove:collision@200, got {type(text).__name__}")
    where = f"fault {text!r}"
    head, *options = [part.strip() for part in text.strip().split(",")]
    if ":" not in head:
        raise ValueError(f"{where}: expected {FAULT_SYNTAX}, e.g. remove:collision@200")
    kind, _, rest = head.partition(":")
    kind = kind.strip()
    if kind not in FAULT_KINDS:
        raise ValueError(f"{where}: kind {kind!r} is not one of {', '.join(FAULT_KINDS)}")
    target, _, step = rest.partition("@")
    target = target.strip()
    if not target:
        raise ValueError(f"{where}: no target; give DA, an RI's name or a sensor (e.g. {kind}:sonar@200)")
    at = 0
    if "@" in rest:
        try:
            at = int(step.strip().replace("_", ""), 10)
        except ValueError:
            raise ValueError(f"{where}: the step {step.strip()!r} is not an integer") from None
    fields: dict = {}
    for option in options:
        key, eq, value = (s.strip() for s in option.partition("="))
        if not eq or key not in ("scale", "name"):
            raise ValueError(f"{where}: {option!r} is not scale=S or name=N")
        if key in fields:
            raise ValueError(f"{where}: {key} is given twice")
        if key == "scale":
            try:
                fields["scale"] = float(value)
            except ValueError:
                raise ValueError(f"{where}: scale {value!r} is not a number") from None
        else:
            fields["name"] = value
    try:
        return Fault(kind=kind, target=target, at=at, **fields)
    except ValueError as error:
        raise ValueError(f"{where}: {error}") from None


# ------------------------------------------------------------------ validation (plain Python)
def check_faults(faults, reflex_names, sensor_names) -> tuple:
    """Validate ``VehicleConfig.faults`` against the vehicle's RIs and its world's senses;
    ValueError names ``faults[i]`` and the field."""
    if not isinstance(faults, tuple):
        raise ValueError(f"faults: expected a tuple of ridax.faults.Fault, got {type(faults).__name__}")
    names = set()
    components = (DA,) + tuple(reflex_names)
    for i, fault in enumerate(faults):
        if not isinstance(fault, Fault):
            raise ValueError(f"faults[{i}]: expected a ridax.faults.Fault, got {fault!r}")
        if fault.on_sensor and fault.target not in sensor_names:
            kind = "is a component; its faults are remove or damage" if fault.target in components else "is not"
            raise ValueError(
                f"faults[{i}].target: {fault.target!r} {kind} a sensor of this vehicle's world "
                f"({', '.join(sensor_names)}), as kind {fault.kind!r} needs"
            )
        if not fault.on_sensor and fault.target not in components:
            kind = "is a sensor; its faults are stuck, zeroed or noisy" if fault.target in sensor_names else "is not"
            raise ValueError(
                f"faults[{i}].target: {fault.target!r} {kind} a component of this vehicle "
                f"({', '.join(components)}), as kind {fault.kind!r} needs"
            )
        if fault.name in names:
            raise ValueError(f"faults[{i}].name: two faults are named {fault.name!r}; give them distinct names")
        names.add(fault.name)
    if sum((f.kind, f.target) == ("remove", DA) for f in faults) > 1:
        raise ValueError("faults: the DA is removed twice; schedule one removal")
    return faults


def check_schedule(config, steps: int, params=None) -> None:
    """ValueError when a fault of ``config`` (its ``at`` in ``params.faults``, grid axes
    allowed, else the config's) strikes at or after the run's end (``steps`` steps), so it
    would never apply. Plain Python, before anything is compiled."""
    import numpy as np

    for i, fault in enumerate(config.faults):
        values = np.asarray(params.faults[i].at) if params is not None else np.asarray(fault.at)
        latest = int(values.max()) if values.size else 0
        if latest >= steps:
            raise ValueError(
                f"faults[{i}].at: step {latest} is not before the run's end ({steps} steps), so fault "
                f"{fault.name!r} would never apply; schedule it at 0..{steps - 1}"
            )


# ------------------------------------------------------------------ inside the step (traced)
def init_state(faults, senses_spec, learner_state) -> tuple:
    """Per fault: the held reading of a ``stuck`` sensor (zeros of its shape), the held DA
    state of a removed DA (its first state until it is removed), else None."""

    def held(fault):
        if fault.kind == "stuck":
            return jnp.zeros(senses_spec[fault.target].shape, senses_spec[fault.target].dtype)
        return learner_state if (fault.kind, fault.target) == ("remove", DA) else None

    return tuple(held(f) for f in faults)


def finish(faults, params, state):
    """The vehicle state at the end of a run: a removed DA's state is the one it had at
    removal (``state.t > at``). Called once, after the scan."""
    for i, (fault, p) in enumerate(zip(faults, params)):
        if (fault.kind, fault.target) == ("remove", DA):
            removed = state.t > p.at
            learner = jax.tree.map(lambda held, live: jnp.where(removed, held, live), state.faults[i], state.learner)
            state = state.replace(learner=learner)
    return state


def _on(params: FaultParams, t):
    return t >= params.at


def _struck(params: FaultParams, t):
    return t == params.at


def _sensor_fault(fault: Fault, params: FaultParams, reading, held, on, u):
    """One sensor fault's reading: ``held`` the stuck value, ``on`` bool [], ``u`` uniforms [shape]."""
    if fault.kind == "stuck":
        return jnp.where(on, held, reading)
    if fault.kind == "zeroed":
        return jnp.where(on, jnp.zeros_like(reading), reading)
    if fault.target in CONTINUOUS_SENSES:
        noisy = jnp.clip(reading + signed(u, params.scale), 0.0, 1.0).astype(reading.dtype)
    elif reading.dtype == jnp.bool_:
        noisy = reading ^ (u < params.scale)
    else:
        noisy = jnp.where(u < params.scale, 1 - reading, reading).astype(reading.dtype)
    return jnp.where(on, noisy, reading)


def _lesion(learner_state, params: FaultParams, struck, uniform):
    """The DA state with each weight cut to 0 with probability ``scale``, where ``struck``."""
    leaves, treedef = jax.tree_util.tree_flatten_with_path(learner_state)
    out = []
    for j, (path, leaf) in enumerate(leaves):
        name = jax.tree_util.keystr(path)
        leaf = jnp.asarray(leaf)
        if jnp.issubdtype(leaf.dtype, jnp.floating) and leaf.ndim >= 2 and not any(k in name for k in NOT_WEIGHTS):
            cut = struck & (uniform(j, leaf.shape) < params.scale)
            leaf = jnp.where(cut, jnp.zeros_like(leaf), leaf)
        out.append(leaf)
    return jax.tree.unflatten(treedef, out)


class _FaultedLearner:
    """The DA, proposing F where ``removed``; everything else passes through."""

    def __init__(self, learner, removed, forward):
        self.learner, self.removed, self.forward = learner, removed, forward

    def __getattr__(self, name):
        if name in ("learner", "removed", "forward"):
            raise AttributeError(name)
        return getattr(self.learner, name)

    def step(self, params, state, x, reinforcement, u, teacher=None):
        action, new_state = self.learner.step(params, state, x, reinforcement, u, teacher=teacher)
        forward = jnp.asarray(self.forward, jnp.asarray(action).dtype)
        return jnp.where(self.removed, forward, action).astype(jnp.asarray(action).dtype), new_state


class _FaultedReflex:
    """An RI whose activation is masked out where ``off`` (removed, or a damaged RI's failure)."""

    def __init__(self, reflex, off):
        self.reflex, self.off = reflex, off

    def __getattr__(self, name):
        if name in ("reflex", "off"):
            raise AttributeError(name)
        return getattr(self.reflex, name)

    def propose(self, params, state, senses, below, u):
        proposal, state = self.reflex.propose(params, state, senses, below, u)
        proposal = Proposal(*proposal)
        return proposal._replace(active=jnp.asarray(proposal.active, bool) & ~self.off), state


def apply(faults, params, fault_states, t, seed, generator, senses, probe, learner, learner_state, reflexes, forward):
    """The step's faulted view of the vehicle, for step ``t`` (steps taken, int32 []).

    Args:
      faults: the config's :class:`Fault` tuple (static); params: their :class:`FaultParams`;
      fault_states: :func:`init_state`'s tuple; senses: the world's readings {name: [n]};
      probe: None or ``probe(action) -> {name: reading}`` (the grid's whiskers); learner,
      reflexes (by rank): the specs; learner_state: the DA's state; forward: the world's
      action a removed DA proposes.
    Returns:
      (senses, probe, learner, learner_state, reflexes, fault_states), each faulted where a
      fault is on, and each as it was for a vehicle without faults; the world keeps its true
      ``probe`` (it counts collisions with it).
    """
    if not faults:
        return senses, probe, learner, learner_state, reflexes, fault_states
    senses = dict(senses)
    new_states, whisker_faults = list(fault_states), []
    removed_da = jnp.bool_(False)
    off = {reflex.name: jnp.bool_(False) for reflex in reflexes}
    for i, (fault, p) in enumerate(zip(faults, params)):
        on, stream = _on(p, t), STREAM_FAULT + 64 * i
        if fault.on_sensor and fault.target not in senses:  # a probe sense: faulted when probed
            if fault.kind == "stuck":
                new_states[i] = jnp.where(_struck(p, t), probe(forward)[fault.target], fault_states[i])
            shape = jax.eval_shape(probe, forward)[fault.target].shape
            u = rng.uniform(generator, seed, t, stream, shape) if fault.kind == "noisy" else None
            whisker_faults.append((fault, p, new_states[i], on, u))
        elif fault.on_sensor:
            reading = senses[fault.target]
            if fault.kind == "stuck":
                new_states[i] = jnp.where(_struck(p, t), reading, fault_states[i])
            u = rng.uniform(generator, seed, t, stream, reading.shape) if fault.kind == "noisy" else None
            senses[fault.target] = _sensor_fault(fault, p, reading, new_states[i], on, u)
        elif fault.target == DA and fault.kind == "remove":
            removed_da = removed_da | on
            new_states[i] = jax.tree.map(lambda a, b: jnp.where(_struck(p, t), a, b), learner_state, fault_states[i])
        elif fault.target == DA:
            learner_state = _lesion(
                learner_state,
                p,
                _struck(p, t),
                lambda j, shape, stream=stream: rng.uniform(generator, seed, t, stream + 1 + j, shape),
            )
        elif fault.kind == "remove":
            off[fault.target] = off[fault.target] | on
        else:
            fails = rng.uniform(generator, seed, t, stream, (1,))[0] < p.scale
            off[fault.target] = off[fault.target] | (on & fails)

    sensed_probe = probe
    if whisker_faults:

        def sensed_probe(action):
            probed = dict(probe(action))
            for fault, p, held, on, u in whisker_faults:
                probed[fault.target] = _sensor_fault(fault, p, probed[fault.target], held, on, u)
            return probed

    component_faults = [f for f in faults if not f.on_sensor]
    if any(f.target == DA and f.kind == "remove" for f in component_faults):
        learner = _FaultedLearner(learner, removed_da, forward)
    faulted_ris = {f.target for f in component_faults if f.target != DA}
    reflexes = tuple(_FaultedReflex(r, off[r.name]) if r.name in faulted_ris else r for r in reflexes)
    return senses, sensed_probe, learner, learner_state, reflexes, tuple(new_states)
