"""A grid of RRNN learning rates x trace decays x collision-RI sustain lengths on task 1.

    python scripts/sweep_grid.py                                   # 4 x 3 x 3 points x 2000 seeds
    python scripts/sweep_grid.py --rates 0.1,0.5 --traces 0,0.5 --sustains 1,3 --seeds 10000
    python scripts/sweep_grid.py --rate-param learner.feature_rate --trace-param learner.feature_trace

The whole grid is one ``ridax.sweep`` call: every point's hyperparameters are traced, so the
grid compiles once, and the sweep resumes where it stopped when run again with the same
arguments. Prints the points ranked by mean collisions per 100 steps (95 % CI) with the
first-third / last-third split, and writes ``OUT/grid.csv``.
"""

import argparse
import csv
from pathlib import Path

import numpy as np

import ridax
from ridax.experiments.stats import mean_ci


def floats(text):
    return [float(v) for v in text.split(",")]


def ints(text):
    return [int(v) for v in text.split(",")]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="task1")
    parser.add_argument("--seeds", type=int, default=2000)
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--rate-param", default="learner.action_rate")
    parser.add_argument("--rates", type=floats, default=[0.1, 0.3, 0.5, 0.7])
    parser.add_argument("--trace-param", default="learner.action_trace")
    parser.add_argument("--traces", type=floats, default=[0.0, 0.5, 0.9])
    parser.add_argument("--sustain-param", default="collision.sustain")
    parser.add_argument("--sustains", type=ints, default=[1, 2, 4])
    parser.add_argument("--out", default="results/sweep_grid")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args()
    out = Path(args.out)

    grid = {args.rate_param: args.rates, args.trace_param: args.traces, args.sustain_param: args.sustains}
    result = ridax.sweep(
        args.task, seeds=args.seeds, steps=args.steps, grid=grid, out=out / "sweep", progress=not args.no_progress
    )
    bins = result.load(["collisions_per_bin"])["collisions_per_bin"].astype(np.int64)  # [G, S, B]
    n_bins = bins.shape[-1]
    third = max(n_bins // 3, 1)
    rows = []
    for point, b in zip(result.points, bins):
        mean, lo, hi = mean_ci(b.sum(1) * 100.0 / args.steps)
        rows.append(
            {
                **point,
                "collisions_per_100": float(mean),
                "ci_lo": float(lo),
                "ci_hi": float(hi),
                "first_third": float(b[:, :third].sum(1).mean()),
                "last_third": float(b[:, n_bins - third :].sum(1).mean()),
            }
        )
    rows.sort(key=lambda r: r["collisions_per_100"])
    names = list(grid)
    print(
        f"{args.task}: {len(result.points)} grid points x {args.seeds} seeds x {args.steps} steps ({result.directory})"
    )
    print("  ".join(f"{n:>22}" for n in names) + "   collisions/100 [95% CI]       first   last third")
    for r in rows:
        print(
            "  ".join(f"{r[n]:>22}" for n in names)
            + f"   {r['collisions_per_100']:6.2f} [{r['ci_lo']:6.2f}, {r['ci_hi']:6.2f}]   "
            f"{r['first_third']:5.2f}   {r['last_third']:5.2f}"
        )
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "grid.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    print(f"wrote {out}/grid.csv")


if __name__ == "__main__":
    main()
