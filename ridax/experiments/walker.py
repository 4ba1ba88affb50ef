"""The SOLENODON trials (Tables 5-1 to 5-5): strategies x drivers x seeds, next to the thesis.

    results = run_trials(strategies=(1, 2, 3, 4, 5), drivers=4, seeds=8)
    print(format_table(table(results)))

Every (driver, seed) pair walks the course once under each strategy with the same seed, so
the strategies are compared on the same driver noise (paired). All walkers of a run share
one compiled program; they run in chunks of ``chunk`` walkers (MJX on the CPU is fastest
near 16), sharded over the local devices.
"""

from __future__ import annotations

import math
from typing import Sequence

import jax
import jax.numpy as jnp
import numpy as np
import scipy.stats

from ridax.runner import devices as devices_lib
from ridax.runner import engine
from ridax.experiments.stats import format_ci, mean_summary
from ridax.worlds.walker import drivers as drivers_lib
from ridax.worlds.walker.env import WalkerEnv
from ridax.worlds.walker.reflexes import STRATEGIES, Readings, check_strategy
from ridax.runner.walker_trial import TrialSpec, default_params, make_trial

METRICS = ("sensor_contacts", "collisions", "time_s")
#: Tables 5-1..5-5, one value per driver (drivers 1-4); strategy 1 had no sensors.
THESIS = {
    1: {"sensor_contacts": None, "collisions": (7, 11, 15, 12), "time_s": (47, 45, 47, 50)},
    2: {"sensor_contacts": (28, 24, 24, 27), "collisions": (2, 2, 6, 5), "time_s": (55, 50, 67, 60)},
    3: {"sensor_contacts": (31, 25, 21, 27), "collisions": (5, 4, 8, 7), "time_s": (67, 70, 61, 64)},
    4: {"sensor_contacts": (29, 26, 24, 23), "collisions": (2, 2, 3, 2), "time_s": (41, 47, 43, 48)},
    5: {"sensor_contacts": (27, 27, 25, 31), "collisions": (5, 6, 9, 8), "time_s": (63, 58, 65, 60)},
}
NAMES = {1: "none", 2: "shunted, short", 3: "shunted, long", 4: "cross-connected, short", 5: "cross, long"}
_FIELDS = ("sensor_contacts", "collisions", "time_s", "finished", "fell", "overrides", "progress")


def check_counts(n_drivers, n_seeds) -> tuple[int, int]:
    """ValueError for a driver or seed count that is not a positive int (drivers at most the
    number of profiles)."""
    for name, n in (("drivers", n_drivers), ("seeds", n_seeds)):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise ValueError(f"{name}: {n!r}; expected a positive int")
    if n_drivers > len(drivers_lib.PROFILES):
        raise ValueError(f"drivers: {n_drivers}; there are {len(drivers_lib.PROFILES)} driver profiles")
    return int(n_drivers), int(n_seeds)


def run_trials(
    strategies: Sequence[int] = (1, 2, 3, 4, 5),
    drivers: int = 4,
    seeds: int = 4,
    spec: TrialSpec = TrialSpec(),
    env: WalkerEnv | None = None,
    first_seed: int = 0,
    chunk: int = 16,
    devices=None,
    progress: bool = True,
    keep_paths: bool = True,
    readings: Readings | None = None,
) -> dict:
    """Run every strategy x driver x seed once. Returns numpy arrays [strategies, drivers,
    seeds] of the :class:`TrialResult` counts (``path`` and ``events`` add their time axis
    when ``keep_paths``), with ``strategies``, ``drivers`` (profile names) and ``seeds``."""
    strategies = tuple(check_strategy(s) for s in strategies)
    if not strategies:
        raise ValueError("strategies: none given; expected some of 1 to 5")
    n_drivers, n_seeds = check_counts(drivers, seeds)
    if isinstance(chunk, bool) or not isinstance(chunk, int) or chunk < 1:
        raise ValueError(f"chunk: {chunk!r}; expected a positive int")
    devs = devices_lib.resolve(devices)
    env = env or WalkerEnv()
    names = list(drivers_lib.PROFILES)[:n_drivers]
    params, seed_values = [], []
    for s in strategies:
        for d, name in enumerate(names):
            for j in range(n_seeds):
                params.append(default_params(env, drivers_lib.PROFILES[name], s, readings=readings))
                seed_values.append(first_seed + d * n_seeds + j)
    trial = engine.jit(jax.vmap(make_trial(env, spec)))
    outputs = run_batches(trial, seed_values, params, chunk, devs, progress)
    shape = (len(strategies), n_drivers, n_seeds)
    fields = _FIELDS + (("path", "events", "displacement") if keep_paths else ())
    out = {k: outputs[k].reshape(shape + outputs[k].shape[1:]) for k in fields}
    out["strategies"], out["drivers"] = np.asarray(strategies), np.asarray(names)
    out["seeds"] = np.asarray(seed_values[: n_drivers * n_seeds]).reshape(n_drivers, n_seeds)
    out["dt"] = np.float32(env.control_dt)
    out["max_time"] = np.float32(spec.max_time)
    readings = readings or Readings()
    out["sustain_s"] = np.asarray([readings.sustain(s) for s in strategies], np.float32)
    out["backup"] = np.float32(readings.backup)
    return out


def run_batches(trial, seeds, params, chunk: int = 16, devices=None, progress: bool = False) -> dict:
    """Run ``trial`` (a jitted, vmapped :func:`make_trial`) over ``seeds[i], params[i]`` in
    full chunks of ``chunk`` walkers (rounded up to a multiple of the devices; the last chunk
    padded by repeating its last walker, so the program compiles once), sharded over
    ``devices``. Returns {TrialResult field: numpy array [len(seeds), ...]}."""
    devs = devices_lib.resolve(devices)
    total = len(params)
    chunk = int(math.ceil(min(chunk, total) / len(devs)) * len(devs))
    outputs = []
    bar = _progress(total, progress)
    for start in range(0, total, chunk):
        idx = list(range(start, min(start + chunk, total)))
        idx += [idx[-1]] * (chunk - len(idx))
        batch = jax.tree.map(lambda *a: jnp.stack(a), *[params[i] for i in idx])
        seeds_arr = np.asarray([seeds[i] for i in idx], np.uint32)
        batch, seeds_arr = devices_lib.shard_seeds((batch, seeds_arr), devs)
        result = jax.device_get(trial(seeds_arr, batch))
        n_real = min(chunk, total - start)
        outputs.append({k: np.asarray(v)[:n_real] for k, v in vars(result).items()})
        if bar is not None:
            bar.update(n_real)
    if bar is not None:
        bar.close()
    return {k: np.concatenate([o[k] for o in outputs]) for k in outputs[0]}


def _progress(total: int, enabled: bool):
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, desc="walker trials", unit="walker", leave=False)


def table(results: dict) -> dict:
    """Per strategy: each metric's mean and 95% CI over drivers x seeds, the thesis's values
    and their mean, the pylons displaced (more than 1 cm), and the share of walkers that
    finished."""
    rows = {}
    for i, s in enumerate(results["strategies"].tolist()):
        sustain = float(results["sustain_s"][i]) if "sustain_s" in results else STRATEGIES[s][1]
        row = {"name": NAMES[s], "wiring": STRATEGIES[s][0], "sustain_s": sustain}
        for m in METRICS:
            row[m] = mean_summary(results[m][i].reshape(-1).astype(np.float64), lower=0.0)
            thesis = THESIS[s][m]
            row[m]["thesis"] = list(thesis) if thesis is not None else None
            row[m]["thesis_mean"] = float(np.mean(thesis)) if thesis is not None else None
        if "displacement" in results:  # pylons pushed more than 1 cm from where they stood
            row["pylons_displaced"] = mean_summary((results["displacement"][i] > 0.01).sum(-1).reshape(-1), lower=0.0)
        row["finished"] = float(results["finished"][i].mean())
        row["fell"] = float(results["fell"][i].mean())
        row["n"] = int(results["collisions"][i].size)
        rows[str(s)] = row
    return rows


def ordering(results: dict) -> list[dict]:
    """The thesis's ordering claims (5.3.5-5.3.6), each with whether our means bear it out and
    a paired one-sided Wilcoxon test over (driver, seed) (p < 0.05: significant). Claims
    needing a strategy that was not run are left out."""
    have = {s: i for i, s in enumerate(results["strategies"].tolist())}

    def get(metric, s):
        return results[metric][have[s]].reshape(-1).astype(np.float64)

    def claim(text, metric, better, worse):
        if better not in have or worse not in have:
            return None
        x, y = get(metric, better), get(metric, worse)
        diff = y - x
        p = 1.0 if np.all(diff == 0) else float(scipy.stats.wilcoxon(diff, alternative="greater").pvalue)
        return {
            "claim": text,
            "metric": metric,
            "better": better,
            "worse": worse,
            "holds": bool(x.mean() < y.mean()),
            "p": p,
            "means": [float(x.mean()), float(y.mean())],
        }

    claims = []
    for other in (1, 2, 3, 5):
        claims.append(claim(f"strategy 4 has fewer collisions than {other}", "collisions", 4, other))
        claims.append(claim(f"strategy 4 is faster than {other}", "time_s", 4, other))
    claims.append(claim("short sustain beats long, shunted (2 < 3 collisions)", "collisions", 2, 3))
    claims.append(claim("short sustain beats long, cross-connected (4 < 5 collisions)", "collisions", 4, 5))
    claims.append(claim("short sustain is faster, shunted (2 < 3 s)", "time_s", 2, 3))
    claims.append(claim("short sustain is faster, cross-connected (4 < 5 s)", "time_s", 4, 5))
    for s in (2, 3, 4, 5):
        claims.append(claim(f"strategy {s} has fewer collisions than none", "collisions", s, 1))
    return [c for c in claims if c is not None]


def objective_terms(results: dict, claims: Sequence[dict] | None = None) -> dict:
    """The walker objective's two terms (:func:`objective`), each a mean:

    - ``distance``: over the strategies run and :data:`METRICS`, |log((1 + ridax's mean) / (1 +
      the thesis's mean over its 4 drivers))|, skipping a metric the thesis gives none of
      (strategy 1's whisker contacts);
    - ``claims``: the share of the thesis's ordering claims (:func:`ordering`, or ``claims``
      when given) that fail on the means (0 when none can be tested).
    """
    distances = []
    for i, s in enumerate(results["strategies"].tolist()):
        for m in METRICS:
            if THESIS[s][m] is not None:
                ours = float(np.mean(results[m][i], dtype=np.float64))
                distances.append(abs(math.log((1.0 + ours) / (1.0 + float(np.mean(THESIS[s][m]))))))
    claims = ordering(results) if claims is None else claims
    return {
        "distance": float(np.mean(distances)) if distances else 0.0,
        "claims": float(np.mean([not c["holds"] for c in claims])) if claims else 0.0,
    }


def objective(results: dict, claims: Sequence[dict] | None = None) -> float:
    """How far the walker's trials sit from Tables 5-1 to 5-5, lower better: the sum of
    :func:`objective_terms` (the means' log distances from the thesis's means, and the share of
    its ordering claims failing). ``scripts/choose_walker_readings.py`` minimises it."""
    return float(sum(objective_terms(results, claims).values()))


def format_table(rows: dict, claims: Sequence[dict] = ()) -> str:
    lines = [
        f"{'strategy':<28}{'sensor contacts':>34}{'collisions':>34}{'time (s)':>34}{'finished':>10}",
        f"{'':<28}{'ours [95% CI] / thesis':>34}{'ours [95% CI] / thesis':>34}{'ours [95% CI] / thesis':>34}",
    ]
    for s, row in rows.items():
        cells = []
        for m in METRICS:
            thesis = row[m]["thesis_mean"]
            cells.append(
                f"{format_ci(row[m]['mean'], row[m]['ci95'], 1)} / {'n/a' if thesis is None else f'{thesis:.1f}'}"
            )
        lines.append(f"{s + ' ' + row['name']:<28}" + "".join(f"{c:>34}" for c in cells) + f"{row['finished']:>10.0%}")
    if claims:
        lines.append("")
        lines.append("thesis's ordering (ours: means; p: paired one-sided Wilcoxon):")
        for c in claims:
            verdict = "holds" if c["holds"] else "does not hold"
            lines.append(
                f"  {c['claim']:<62} {verdict:<14} ({c['means'][0]:.1f} vs {c['means'][1]:.1f}, p={c['p']:.3g})"
            )
    return "\n".join(lines)


def plot_course(env: WalkerEnv, path, events, dt: float, record_every: int, out, title: str = "") -> None:
    """A picture of the course with one walker's path, its whisker touches (blue) and its
    collisions (red), written atomically to ``out`` (PNG)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from ridax.io import files as _io

    course = env.course
    fig = Figure(figsize=(11, 3.6))  # the object API: no pyplot, the user's backend left alone
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    centre = course.centre_line()
    ax.plot(centre[:, 0], centre[:, 1], ":", color="0.6", lw=0.8, label="centre line")
    xy = course.pylon_xy()
    ax.scatter(xy[:, 0], xy[:, 1], s=18, color="tab:orange", label="pylons", zorder=2)
    ax.axvline(course.wall_x, color="0.3", lw=3, label="wall")
    path = np.asarray(path)
    events = np.asarray(events)
    ax.plot(path[:, 0], path[:, 1], color="k", lw=0.9, label="walker")
    touch, hit = (events & 1) > 0, (events & 2) > 0
    ax.scatter(path[touch, 0], path[touch, 1], s=14, marker="o", color="tab:blue", label="whisker touch", zorder=3)
    ax.scatter(path[hit, 0], path[hit, 1], s=30, marker="x", color="tab:red", label="collision", zorder=4)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)
    ax.legend(loc="center left", fontsize=7, ncol=1, bbox_to_anchor=(1.0, 0.5))
    fig.tight_layout()
    _io.atomic_write(out, lambda f: fig.savefig(f, format="png", dpi=100))
