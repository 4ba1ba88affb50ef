"""RIDA (task 1) against the same DA without the collision RI (task1-no-ri), over 10^5 seeds.

    python scripts/task1_rida_vs_nori.py                        # 100000 seeds x 100 steps
    python scripts/task1_rida_vs_nori.py --seeds 1000000 --steps 1000 --out results/big

Each vehicle runs as a resumable sweep (``ridax.sweep``) into ``OUT/sweeps/<task>``: stop it at
any moment and run the same command again to continue. Then ``ridax.compare`` writes
``OUT/report.md``, ``results.csv``, ``results.json`` and ``learning_curves.png`` (total
collisions, area under the collision curve, steps to the first collision-free window; CIs,
bootstrap, probability of improvement, Mann-Whitney, Welch, power).
"""

import argparse
from pathlib import Path

import numpy as np

import ridax
from ridax.experiments import compare

VARIANTS = {"RIDA": "task1", "no-RI": "task1-no-ri"}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=100_000)
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--reps", type=int, default=1000, help="bootstrap resamples")
    parser.add_argument("--out", default="results/task1_rida_vs_nori")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args()
    out = Path(args.out)

    variants = {}
    for label, task in VARIANTS.items():
        print(f"{label}: ridax.sweep({task!r}, seeds={args.seeds}, steps={args.steps})", flush=True)
        result = ridax.sweep(
            task, seeds=args.seeds, steps=args.steps, out=out / "sweeps" / task, progress=not args.no_progress
        )
        variants[label] = result.load(["collisions_per_bin"])["collisions_per_bin"][0].astype(np.int64)  # [S, B]

    for label, bins in variants.items():
        per_100 = bins.sum(1) * 100.0 / args.steps
        print(
            f"{label:<6} collisions/100 steps: mean {per_100.mean():.2f} (sd {per_100.std(ddof=1):.2f}); "
            f"per 10 steps, first bins {np.round(bins.mean(0)[:5], 2).tolist()}"
        )
    report = compare.compare_variants(variants, out_dir=out, bin_steps=ridax.tasks.task1().bin_steps, reps=args.reps)
    print(compare.format_table(report))
    print(f"wrote {out}/report.md, results.csv, results.json, learning_curves.png")


if __name__ == "__main__":
    main()
