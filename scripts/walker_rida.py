"""The walker's RIDA driver: does its RRNN DA learn to drive the course under a whisker RI?

    python scripts/walker_rida.py --seeds 32 --max-time 60

For each strategy given, the same seeds run twice: the RIDA driver learning (the RRNN's
defaults) and the same DA frozen (feature, action and critic rates 0: it keeps its random
initial weights and noise). Printed and written to ``scripts/results/walker_rida.json``:
progress along the course, share finished, collisions, whisker touches, and the share of
1-second windows with a whisker touch in the first and second half of the trial, with 95%
CIs and a paired one-sided Wilcoxon test (learning better than frozen).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import scipy.stats

from ridax.runner import engine
from ridax.experiments.stats import format_ci, mean_summary
from ridax.worlds.walker import drivers
from ridax.worlds.walker.env import WalkerEnv
from ridax.experiments.walker import run_batches
from ridax.runner.walker_trial import TrialSpec, default_params, make_trial


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=32)
    parser.add_argument("--first-seed", type=int, default=5000)
    parser.add_argument("--max-time", type=float, default=60.0)
    parser.add_argument("--strategies", default="4,2")
    parser.add_argument("--chunk", type=int, default=16)
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "walker_rida.json"))
    args = parser.parse_args()
    env = WalkerEnv()
    window = int(round(1.0 / env.control_dt))
    spec = TrialSpec(max_time=args.max_time, driver="rida", record_every=window)
    trial = engine.jit(jax.vmap(make_trial(env, spec)))
    strategies = [int(s) for s in args.strategies.split(",")]
    seeds = np.arange(args.first_seed, args.first_seed + args.seeds, dtype=np.uint32)
    report = {"seeds": [int(seeds[0]), int(seeds[-1])], "max_time_s": args.max_time, "strategies": {}}
    started = time.time()
    for strategy in strategies:
        learning = default_params(env, drivers.PROFILES["steady"], strategy)
        frozen = learning.replace(
            learner=learning.learner.replace(
                feature_rate=jnp.float32(0.0), action_rate=jnp.float32(0.0), critic_rate=jnp.float32(0.0)
            )
        )
        out = {}
        for name, p in (("learning", learning), ("frozen", frozen)):
            out[name] = run_batches(trial, seeds.tolist(), [p] * len(seeds), args.chunk)
        rows = {}
        for name, r in out.items():
            touched = (r["events"] & 1) > 0
            half = touched.shape[1] // 2
            rows[name] = {
                "progress_m": r["progress"].astype(np.float64),
                "finished": r["finished"].astype(np.float64),
                "collisions": r["collisions"].astype(np.float64),
                "sensor_contacts": r["sensor_contacts"].astype(np.float64),
                "touch_windows_first_half": touched[:, :half].mean(axis=1),
                "touch_windows_second_half": touched[:, half:].mean(axis=1),
            }
        better = {
            "progress_m": "greater",
            "finished": "greater",
            "collisions": "less",
            "sensor_contacts": "less",
            "touch_windows_first_half": "less",
            "touch_windows_second_half": "less",
        }
        entry = {}
        print(f"strategy {strategy}: RIDA driver learning vs frozen, {len(seeds)} paired seeds, {args.max_time:g} s")
        for metric, side in better.items():
            a, b = rows["learning"][metric], rows["frozen"][metric]
            diff = a - b
            p = 1.0 if np.all(diff == 0) else float(scipy.stats.wilcoxon(a, b, alternative=side).pvalue)
            entry[metric] = {"learning": mean_summary(a), "frozen": mean_summary(b), "p_learning_better": p}
            la, fa = mean_summary(a), mean_summary(b)
            print(
                f"  {metric:<28} learning {format_ci(la['mean'], la['ci95'], 2)}   "
                f"frozen {format_ci(fa['mean'], fa['ci95'], 2)}   p={p:.3g}"
            )
        report["strategies"][str(strategy)] = entry
    report["wall_s"] = time.time() - started
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {args.out} ({report['wall_s']:.0f} s)")


if __name__ == "__main__":
    main()
