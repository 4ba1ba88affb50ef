"""The learner comparison of thesis 3.3.3.1: RIDA's benefit for each of the four candidate DAs.

    python scripts/learners.py                  # 1000 seeds per vehicle, ~2 min on 2 CPU cores
    python scripts/learners.py --seeds 64 --calibration-seeds 32 --out /tmp/learners   # a smoke run

The thesis examined four learning components (3.3.3.1.2-5: the perceptron, the multi-layer
perceptron, A_R-P and the RRNN) and built RIDA on the RRNN. Here each is the DA of the task-1
vehicle (7.4) and of task 2's (7.5), in the two conditions the thesis compares: "RIDA" (the DA
behind the collision RI, and in task 2 the light-seeking RI; the RI's override is the DA's
reinforcement) and "DA-only" (the same DA with no RI: a collision punishes it, and in task 2
the light RI only shapes its reward, ``tasks.task1(ri=False)``, ``tasks.task2(ri=False)``).

1. Calibration. Each DA gets a grid of the same size (9 points: two of its hyperparameters,
   three values each, its defaults among them), run on calibration seeds 10000.. that are
   disjoint from the reported ones. The objective, the same for every DA and blind to the
   condition: the mean over both conditions of the mean task-1 collisions in the trial. The
   point with the lowest objective is used for everything reported (task 2 included: no DA is
   tuned on task 2).
2. Report, seeds 0..N-1: task 1 (``--steps`` steps, 200 by default: twice the thesis's trial,
   so the slower learners get time to learn) and task 2 (Table 7-1's five legs, each capped at
   400 steps). Per DA and condition the mean with its Student-t 95 % CI
   (``ridax.stats.mean_summary``); per DA, RIDA against DA-only (``ridax.stats.compare``): the
   probability of improvement P(RIDA better than DA-only) for a random pair of seeds with its
   bootstrap 95 % CI, and Hedges' g of RIDA - DA-only. Also the share of DA-only vehicles that end
   the trial stuck at a wall (every step of the last bin a collision: a DA move into a wall keeps the
   pose, 7.4.3, and the arena has poses where all five moves are blocked).

Seeds whose DA went non-finite are left out (counted in the JSON). Writes
``OUT/learners.json`` and ``OUT/learners.png`` (task-1 learning curves) and prints the tables.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

import ridax
from ridax.experiments import stats
from ridax.experiments import tasks
from ridax.learners import LEARNERS
from ridax.experiments.sweep import grid_points, set_param

DAS = ("perceptron", "mlp", "arp", "rrnn")
#: 3 x 3 per DA, each holding the DA's defaults.
GRIDS = {
    "perceptron": {"learner.rate": [0.1, 0.5, 1.0], "learner.action_noise": [0.01, 0.1, 0.3]},
    "mlp": {"learner.learning_rate": [0.1, 0.3, 1.0], "learner.momentum": [0.0, 0.5, 0.9]},
    "arp": {"learner.rate": [0.1, 0.5, 1.0], "learner.beta": [1.0, 3.0, 10.0]},
    "rrnn": {"learner.feature_rate": [0.01, 0.05, 0.2], "learner.action_rate": [0.2, 0.5, 1.0]},
}
CONDITIONS = ("RIDA", "DA-only")
CALIBRATION_FIRST_SEED = 10_000
#: Seeds per compiled call: calibration and report batches share one program per vehicle.
CHUNK = 256


def default_learner(name: str):
    """The DA with its defaults; the RRNN as the task builders make it (the readings' feature rate)."""
    return tasks.task1().learner if name == "rrnn" else LEARNERS[name]()


def vehicles(task: int, learner) -> dict:
    """{condition: VehicleConfig}: the task's RIDA vehicle and its DA-only comparison vehicle."""
    build = {1: tasks.task1, 2: tasks.task2}[task]
    return {"RIDA": build(ri=True, learner=learner), "DA-only": build(ri=False, learner=learner)}


def params_at(config, point: dict):
    """config.params() with the grid point's values (traced: every point runs one program)."""
    params = config.params()
    for name, value in point.items():
        params = set_param(config, params, name, value)
    return jax.tree.map(jnp.asarray, params)


def run(config, seeds, steps, point):
    params = params_at(config, point)
    return ridax.run(config, seeds=seeds, steps=steps, params=params, record="bins", chunk_seeds=CHUNK)


def task1_measures(result) -> dict:
    """Per finite seed: collisions in the trial, in its first and second half, and whether the
    vehicle ended stuck (every step of the last bin a collision)."""
    finite = np.asarray(result.finite)
    bins = np.asarray(result.collisions_per_bin)[finite].astype(float)
    half = bins.shape[1] // 2
    return {
        "collisions": bins.sum(1),
        "first_half": bins[:, :half].sum(1),
        "second_half": bins[:, half:].sum(1),
        "stuck": bins[:, -1] >= ridax.tasks.task1().bin_steps,
        "curve": bins,
        "nonfinite": int((~finite).sum()),
    }


def task2_measures(result) -> dict:
    """Per finite seed: collisions per 100 steps over the five legs, and the legs that found the light."""
    finite = np.asarray(result.finite)
    hits = np.asarray(result.leg_collisions)[finite].sum(1)
    taken = np.maximum(np.asarray(result.steps_to_light)[finite], 0).sum(1)
    return {
        "collision_rate": hits * 100.0 / np.maximum(taken, 1),
        "lights_found": np.asarray(result.light_found)[finite].sum(1).astype(float),
        "nonfinite": int((~finite).sum()),
    }


def calibrate(name: str, seeds: np.ndarray, steps: int, log) -> dict:
    """Every grid point's objective on the calibration seeds, and the chosen point."""
    learner = default_learner(name)
    configs = vehicles(1, learner)
    rows = []
    for point in grid_points(GRIDS[name]):
        means, nonfinite = {}, 0
        for condition, config in configs.items():
            measured = task1_measures(run(config, seeds, steps, point))
            means[condition] = float(measured["collisions"].mean())
            nonfinite += measured["nonfinite"]
        objective = float(np.mean(list(means.values())))
        rows.append({"point": point, "collisions": means, "nonfinite": nonfinite, "objective": objective})
        log(f"  {name} {point}: RIDA {means['RIDA']:.2f}, DA-only {means['DA-only']:.2f} -> {objective:.2f}")
    finite_rows = [r for r in rows if r["nonfinite"] == 0] or rows
    best = min(finite_rows, key=lambda r: r["objective"])
    return {"grid": GRIDS[name], "points": rows, "chosen": best["point"], "objective": best["objective"]}


def summary(x) -> dict:
    return stats.mean_summary(x, lower=0.0)


def versus(rida, da_only, lower_is_better: bool, reps: int, seed: int) -> dict:
    """RIDA against DA-only (ridax.stats.compare, x = RIDA): P(RIDA better) [CI], Hedges' g, ..."""
    out = stats.compare(rida, da_only, lower_is_better=lower_is_better, reps=reps, seed=seed)
    return {
        "probability_of_improvement": out["probability_of_improvement"],
        "hedges_g": out["welch"]["hedges_g"],
        "cohen_d": out["welch"]["cohen_d"],
        "mean_difference": out["mean_difference"],
        "welch_p": out["welch"]["p_value"],
        "mann_whitney_p": out["mann_whitney"]["p_value"],
    }


def report_da(name: str, point: dict, seeds: np.ndarray, steps: int, reps: int, log) -> dict:
    learner = default_learner(name)
    out = {"hyperparameters": point}
    t1 = {c: task1_measures(run(config, seeds, steps, point)) for c, config in vehicles(1, learner).items()}
    log(f"  {name}: task 1 done")
    t2 = {c: task2_measures(run(config, seeds, None, point)) for c, config in vehicles(2, learner).items()}
    log(f"  {name}: task 2 done")
    out["task1"] = {
        "conditions": {
            c: {
                "collisions": summary(m["collisions"]),
                "first_half": summary(m["first_half"]),
                "second_half": summary(m["second_half"]),
                "stuck_at_end": stats.proportion_summary(m["stuck"]),
                "curve_mean": m["curve"].mean(0).tolist(),
                "nonfinite_seeds": m["nonfinite"],
            }
            for c, m in t1.items()
        },
        "rida_vs_da_only": versus(t1["RIDA"]["collisions"], t1["DA-only"]["collisions"], True, reps, 1),
    }
    out["task2"] = {
        "conditions": {
            c: {
                "collision_rate": summary(m["collision_rate"]),
                "lights_found": summary(m["lights_found"]),
                "nonfinite_seeds": m["nonfinite"],
            }
            for c, m in t2.items()
        },
        "rida_vs_da_only": versus(t2["RIDA"]["collision_rate"], t2["DA-only"]["collision_rate"], True, reps, 2),
        "lights_rida_vs_da_only": versus(t2["RIDA"]["lights_found"], t2["DA-only"]["lights_found"], False, reps, 3),
    }
    return out


def _ci(s: dict, digits: int = 2) -> str:
    return stats.format_ci(s["mean"], s["ci95"], digits, n=s["n"])


def _poi(v: dict) -> str:
    p = v["probability_of_improvement"]
    return stats.format_ci(p["point"], (p["lo"], p["hi"]), 3)


def _point(point: dict) -> str:
    return ", ".join(f"{k.split('.', 1)[1]}={v:g}" for k, v in point.items())


def tables(results: dict, steps: int, ri_only: dict) -> str:
    lines = [
        f"Task 1 ({steps} steps): collisions per trial, mean [95 % CI]; P = P(RIDA < DA-only) [95 % CI]; "
        "g = Hedges' g (negative: RIDA fewer)",
        "",
        "| DA | hyperparameters | RIDA | DA-only | RIDA 2nd half | DA-only 2nd half | DA-only stuck | P | g |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in results.items():
        c, v = r["task1"]["conditions"], r["task1"]["rida_vs_da_only"]
        lines.append(
            f"| {name} | {_point(r['hyperparameters'])} | {_ci(c['RIDA']['collisions'])} | "
            f"{_ci(c['DA-only']['collisions'])} | {_ci(c['RIDA']['second_half'])} | "
            f"{_ci(c['DA-only']['second_half'])} | {100 * c['DA-only']['stuck_at_end']['share']:.0f} % | "
            f"{_poi(v)} | {v['hedges_g']:.2f} |"
        )
    lines += [
        "",
        f"RI-only reference (task 0: the collision RI over a DA that always goes forward): {_ci(ri_only)}",
        "",
        "Task 2 (Table 7-1's five legs, <= 400 steps each): collisions per 100 steps and legs that found the light "
        "(of 5), mean [95 % CI]; P = P(RIDA better) [95 % CI]; g = Hedges' g of RIDA - DA-only (collisions: "
        "negative is better, lights: positive)",
        "",
        "| DA | RIDA collisions/100 | DA-only collisions/100 | P | g | RIDA lights | DA-only lights | P | g |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, r in results.items():
        c, v, w = r["task2"]["conditions"], r["task2"]["rida_vs_da_only"], r["task2"]["lights_rida_vs_da_only"]
        lines.append(
            f"| {name} | {_ci(c['RIDA']['collision_rate'])} | {_ci(c['DA-only']['collision_rate'])} | {_poi(v)} | "
            f"{v['hedges_g']:.2f} | {_ci(c['RIDA']['lights_found'])} | {_ci(c['DA-only']['lights_found'])} | "
            f"{_poi(w)} | {w['hedges_g']:.2f} |"
        )
    return "\n".join(lines)


def plot(results: dict, path: Path, bin_steps: int) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(10, 6.5))
    FigureCanvasAgg(figure)
    axes = figure.subplots(2, 2, sharex=True, sharey=True)
    for ax, (name, r) in zip(axes.flat, results.items()):
        for condition, conditions in r["task1"]["conditions"].items():
            curve = np.asarray(conditions["curve_mean"])
            ax.plot((np.arange(curve.size) + 0.5) * bin_steps, curve, label=condition)
        ax.set_title(f"{name} ({_point(r['hyperparameters'])})", fontsize=9)
        ax.grid(alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time step")
    for ax in axes[:, 0]:
        ax.set_ylabel(f"collisions per {bin_steps} steps")
    axes[0, 0].legend()
    figure.suptitle("Task 1: mean collisions per bin, each DA with (RIDA) and without (DA-only) the collision RI")
    figure.tight_layout()
    figure.savefig(path, dpi=110)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=1000, help="reported seeds 0..N-1 per vehicle")
    parser.add_argument("--calibration-seeds", type=int, default=256)
    parser.add_argument("--steps", type=int, default=200, help="task-1 steps")
    parser.add_argument("--reps", type=int, default=1000, help="bootstrap resamples")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results"))
    args = parser.parse_args()
    start = time.time()

    def log(message):
        print(f"[{time.time() - start:6.1f} s] {message}", flush=True)

    calibration_seeds = CALIBRATION_FIRST_SEED + np.arange(args.calibration_seeds)
    seeds = np.arange(args.seeds)
    calibration, results = {}, {}
    for name in DAS:
        log(f"{name}: calibrating on seeds {calibration_seeds[0]}..{calibration_seeds[-1]}")
        calibration[name] = calibrate(name, calibration_seeds, args.steps, log)
        log(f"{name}: reporting {_point(calibration[name]['chosen'])} on seeds 0..{args.seeds - 1}")
        results[name] = report_da(name, calibration[name]["chosen"], seeds, args.steps, args.reps, log)
    task0 = tasks.task0()
    ri_only = summary(task1_measures(run(task0, seeds, args.steps, {}))["collisions"])

    text = tables(results, args.steps, ri_only)
    print(text)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    bin_steps = tasks.task1().bin_steps
    plot(results, out / "learners.png", bin_steps)
    document = {
        "format": "ridax-learners",
        "settings": {
            "seeds": f"0..{args.seeds - 1}",
            "calibration_seeds": f"{calibration_seeds[0]}..{calibration_seeds[-1]}",
            "task1_steps": args.steps,
            "task2_leg_cap": tasks.LEG_STEPS,
            "bin_steps": bin_steps,
            "reps": args.reps,
            "objective": "mean over RIDA and DA-only of the mean task-1 collisions per trial (calibration seeds)",
            "confidence": 0.95,
            "ridax": ridax.__version__,
            "jax": jax.__version__,
            "seconds": round(time.time() - start, 1),
        },
        "calibration": calibration,
        "ri_only_task1": ri_only,
        "results": results,
        "table": text,
    }
    (out / "learners.json").write_text(json.dumps(document, indent=1, default=float) + "\n")
    log(f"wrote {out / 'learners.json'} and {out / 'learners.png'}")


if __name__ == "__main__":
    main()
