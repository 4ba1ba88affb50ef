"""Task 3's claim (7.6.3: RIDA's positive-reinforcement rate is about twice the simple-
reinforcement vehicle's) under every reading of the thesis that ridax offers.

    python scripts/task3_readings.py                       # 256 seeds per reading
    python scripts/task3_readings.py --seeds 1000 --out results/task3_readings.json

The readings (``ridax.tasks.task3``): how the light-avoiding RI jogs (replaces the DA's action
with a quarter turn, or nudges it one heading unit), what it reinforces (the light change over
2 steps, or the DA's own move), whether the no-RI vehicle starts from the RIDA vehicle's task-2
DA or from one trained on task 2 without RIs, and the start (Table 7-1's first, or a random
free pose per seed). Prints a Markdown table of the ratio with its bootstrap 95 % CI and writes
the reports' summaries as JSON.
"""

import argparse
import itertools
import json
from pathlib import Path

import numpy as np

from ridax import arena as arena_lib
from ridax.io import files as _io
from ridax.runner import engine
from ridax.experiments import reports
from ridax.worlds.grid.reflexes import AVOID_REINFORCEMENTS, JOGS

STARTS = {"(3,2,7)": (3, 2, 7), "random": None}


def _fmt(value) -> str:
    return "inf" if value is None else f"{value:.2f}"  # the reports write an unbounded ratio as null


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=256)
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--out", default=None, help="a JSON file for the summaries")
    args = parser.parse_args()
    if args.seeds < 2 or args.steps < 1:
        parser.error("--seeds must be at least 2 and --steps at least 1")
    out = Path(args.out) if args.out else None
    if out is not None and out.is_dir():
        parser.error(f"--out: {out} is a directory")

    seeds, arena = engine.seeds_array(args.seeds), arena_lib.thesis()
    rows = []
    print(f"task 3, {args.seeds} seeds x {args.steps} steps, positive reinforcement per 10 steps")
    print("| jog | reinforce | no-RI's task-2 DA | start | RIDA | no-RI | RIDA / no-RI [95% CI] |")
    print("|---|---|---|---|---|---|---|")
    for jog, reinforce, own_history, start in itertools.product(JOGS, AVOID_REINFORCEMENTS, (False, True), STARTS):
        _, summary, _ = reports.task3_report(
            seeds, arena, steps=args.steps, start=STARTS[start], jog=jog, reinforce=reinforce, own_history=own_history
        )
        summary["readings"]["start_label"] = start
        rows.append(summary)
        ratio, positive = summary["ratio_rida_over_no_ri"], summary["positive_per_10"]
        print(
            f"| {jog} | {reinforce} | {'own (no RI)' if own_history else 'RIDA'} | {start} "
            f"| {positive['RIDA']['mean']:.2f} | {positive['no-RI']['mean']:.2f} "
            f"| {_fmt(ratio['point'])} [{_fmt(ratio['ci95'][0])}, {_fmt(ratio['ci95'][1])}] |",
            flush=True,
        )
    points = np.array(
        [np.inf if r["ratio_rida_over_no_ri"]["point"] is None else r["ratio_rida_over_no_ri"]["point"] for r in rows]
    )
    print(f"ratios range {points.min():.2f} .. {points.max():.2f} (thesis: about 2)")
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        payload = json.dumps({"seeds": args.seeds, "steps": args.steps, "readings": rows}, indent=2).encode()
        _io.atomic_write(out, lambda f: f.write(payload))
        print(f"wrote {out}")


if __name__ == "__main__":
    main()
