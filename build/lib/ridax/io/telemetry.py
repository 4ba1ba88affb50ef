"""Telemetry files: every step of chosen seeds, for playback (thesis 7.2.4, App. A).

    result = ridax.run(config, seeds=[0, 7], record="telemetry")
    ridax.telemetry.save("RIDA.telemetry.npz", config, result, label="RIDA")
    recording = ridax.telemetry.load("RIDA.telemetry.npz")
    recording.seeds            # uint32 [K]
    recording.steps(7)         # {"poses": [T+1, 3], "collided": [T], "winner": [T], ...}

The file is a NumPy ``.npz`` (no pickles) holding:

``meta``: a JSON string: ``{"format": "ridax-telemetry", "version": 1, "label", "vehicle",
  "arena", "light": [row, col] or null, "components": ["DA", RI names by rank...], "steps",
  "senses": [names], "ridax"}``;
``walls``: bool [H, W], the map (True = wall);
``seeds``: uint32 [K], the recorded seeds; and, each with a leading [K]:
``poses``: int8 [K, T + 1, 3], (row, col, heading) from the start pose on;
``collided``: bool [K, T]; ``winner``: int8 [K, T] (0 the DA, k the k-th RI by rank, -1 a
  stopped vehicle); ``reinforcement``: float32 [K, T], the R the DA received;
``da_action``, ``action``: int32 [K, T], the DA's proposal and the move that was made
  (0..4: L, LF, F, RF, R, and the reflex-only 5 STAY, 6 FLASH: :data:`ACTION_NAMES`);
  ``ri_active``: bool [K, T, p], ``ri_action``: int32 [K, T, p]: each RI's activation and
  proposal; ``whiskers``: bool [K, T, 2], the whiskers testing the
  DA's proposal; ``sense_<name>``: float32 [K, T, n], the readings each step started from.

Step t's readings, proposals and decision lead from pose t to pose t + 1.
"""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ridax.io.files import atomic_write
from ridax.worlds.grid.arena import ACTIONS
from ridax.worlds.grid.world import REFLEX_ACTIONS

FORMAT = "ridax-telemetry"
VERSION = 1
#: The per-step arrays every file holds (besides ``sense_*``).
STEP_ARRAYS = (
    "poses",
    "collided",
    "winner",
    "reinforcement",
    "da_action",
    "action",
    "ri_active",
    "ri_action",
    "whiskers",
)
#: The grid world's actions by index (7.2.2): a turn of -2..+2 eighths, then a move; then the
#: reflex-only actions of the EMMA RIs (App. B).
ACTION_NAMES = ACTIONS + REFLEX_ACTIONS


class TelemetryError(ValueError):
    """A file that is not a complete ridax telemetry file, or a seed it does not hold."""


@dataclass(frozen=True)
class Recording:
    """A loaded telemetry file: the run's metadata and its per-seed arrays (see the module)."""

    path: Path
    meta: dict
    walls: np.ndarray
    seeds: np.ndarray
    arrays: dict

    @property
    def label(self) -> str:
        return self.meta["label"]

    @property
    def components(self) -> list[str]:
        return list(self.meta["components"])

    @property
    def light(self):
        return tuple(self.meta["light"]) if self.meta.get("light") is not None else None

    def index(self, seed: int) -> int:
        """Position of ``seed`` in the file; TelemetryError naming the recorded seeds if absent."""
        hits = np.flatnonzero(self.seeds == seed)
        if not hits.size:
            raise TelemetryError(
                f"{self.path}: seed {seed} was not recorded; recorded: {', '.join(str(int(s)) for s in self.seeds)}"
            )
        return int(hits[0])

    def steps(self, seed: int) -> dict:
        """{array name: that seed's per-step array}, cut where the vehicle stopped (after a
        legs protocol's last leg, ``winner`` -1), so pose t + 1 follows step t throughout."""
        k = self.index(seed)
        n = int((self.arrays["winner"][k] >= 0).sum())
        out = {name: a[k, :n] for name, a in self.arrays.items() if name != "poses"}
        out["poses"] = self.arrays["poses"][k, : n + 1].astype(np.int64)
        return out


def save(path, config, result, label: str | None = None) -> Path:
    """Write ``result`` (a :class:`ridax.engine.Result` of ``config`` run with
    ``record="telemetry"``) to ``path`` atomically; returns the path."""
    from ridax._version import __version__

    telemetry = result.telemetry
    if telemetry is None:
        raise ValueError("result: it holds no telemetry; run it with record='telemetry'")
    meta = {
        "format": FORMAT,
        "version": VERSION,
        "label": label or config.name,
        "vehicle": config.name,
        "arena": config.arena.name,
        "light": list(config.light_cell) if config.light_cell is not None else None,
        "components": list(config.components),
        "steps": int(np.asarray(result.winner).shape[1]),
        "senses": sorted(telemetry.senses),
        "ridax": __version__,
    }
    arrays = {
        "meta": np.array(json.dumps(meta)),
        "walls": np.asarray(config.arena.walls, bool),
        "seeds": np.asarray(result.seeds, np.uint32),
        "poses": np.asarray(result.poses, np.int8),
        "collided": np.asarray(result.collisions, bool),
        "winner": np.asarray(result.winner, np.int8),
        "reinforcement": np.asarray(result.reinforcement, np.float32),
        "da_action": np.asarray(telemetry.da_action, np.int32),
        "action": np.asarray(telemetry.action, np.int32),
        "ri_active": np.asarray(telemetry.ri_active, bool),
        "ri_action": np.asarray(telemetry.ri_action, np.int32),
        "whiskers": np.asarray(telemetry.whiskers, bool),
        **{f"sense_{name}": np.asarray(v, np.float32) for name, v in telemetry.senses.items()},
    }
    return atomic_write(Path(path), lambda f: np.savez_compressed(f, **arrays))


def load(path) -> Recording:
    """Read and check a telemetry file; TelemetryError (one line naming the file and what is
    wrong) for a missing, truncated or foreign file."""
    path = Path(path)
    if not path.is_file():
        raise TelemetryError(f"{path}: no such telemetry file")
    if not zipfile.is_zipfile(path):
        raise TelemetryError(f"{path}: not a ridax telemetry file (not an .npz archive), or truncated")
    try:
        with np.load(path, allow_pickle=False) as data:
            contents = {name: data[name] for name in data.files}
    except (zipfile.BadZipFile, EOFError, OSError, ValueError) as error:
        raise TelemetryError(f"{path}: a truncated or damaged telemetry file ({error})") from None
    try:
        meta = json.loads(str(contents.pop("meta")))
    except (KeyError, json.JSONDecodeError):
        raise TelemetryError(f"{path}: not a ridax telemetry file (no metadata)") from None
    if not isinstance(meta, dict) or meta.get("format") != FORMAT:
        raise TelemetryError(f"{path}: not a ridax telemetry file (format {meta.get('format')!r})")
    if meta.get("version") != VERSION:
        raise TelemetryError(f"{path}: telemetry version {meta.get('version')!r}; this ridax reads {VERSION}")
    missing = [n for n in ("walls", "seeds", *STEP_ARRAYS) if n not in contents]
    missing += [f"sense_{n}" for n in meta.get("senses", []) if f"sense_{n}" not in contents]
    if missing:
        raise TelemetryError(f"{path}: incomplete telemetry file, missing {', '.join(missing)}")
    walls, seeds = contents.pop("walls"), contents.pop("seeds")
    k, steps, p = seeds.shape[0], meta["steps"], len(meta["components"]) - 1
    expected = {"poses": (k, steps + 1, 3), "ri_active": (k, steps, p), "ri_action": (k, steps, p)}
    expected["whiskers"] = (k, steps, 2)
    for name in STEP_ARRAYS:
        shape = expected.get(name, (k, steps))
        if contents[name].shape != shape:
            raise TelemetryError(f"{path}: {name} has shape {contents[name].shape}, expected {shape}")
    for name in meta.get("senses", []):
        if contents[f"sense_{name}"].shape[:2] != (k, steps):
            raise TelemetryError(f"{path}: sense_{name} does not have {k} seeds x {steps} steps")
    if walls.ndim != 2:
        raise TelemetryError(f"{path}: walls has shape {walls.shape}, expected [H, W]")
    return Recording(path=path, meta=meta, walls=walls.astype(bool), seeds=seeds.astype(np.uint32), arrays=contents)


class Recorder:
    """Records chosen seeds of the runs it is given: each run's chosen seeds are run again
    with ``record="telemetry"``, from the same starting DAs. A seed's results do not depend on
    the seeds run beside it, so its telemetry is the run's own, and the run itself, which
    records nothing, is not slowed."""

    def __init__(self, seeds):
        self.seeds = np.unique(np.asarray(seeds, np.int64)).astype(np.uint32)
        self.recorded: dict = {}  # label -> (config, Result)

    def add(self, label: str, config, run_seeds, steps: int, learner=None, policy_states=None) -> None:
        import jax

        from ridax.runner import engine

        run_seeds = np.asarray(run_seeds, np.uint32)
        missing = np.setdiff1d(self.seeds, run_seeds)
        if missing.size:
            raise ValueError(f"record: seed {int(missing[0])} is not among the run's seeds")
        index = np.array([int(np.flatnonzero(run_seeds == s)[0]) for s in self.seeds])
        pick = lambda tree: None if tree is None else jax.tree.map(lambda a: a[index], tree)  # noqa: E731
        result = engine.run(
            config,
            seeds=run_seeds[index],
            steps=steps,
            learner=pick(learner),
            policy_states=pick(policy_states),
            record="telemetry",
        )
        self.recorded[label] = (config, result)

    def write(self, directory) -> list[Path]:
        """``LABEL.telemetry.npz`` in ``directory`` for every recorded run."""
        return [
            save(Path(directory) / f"{label}.telemetry.npz", config, result, label)
            for label, (config, result) in self.recorded.items()
        ]
