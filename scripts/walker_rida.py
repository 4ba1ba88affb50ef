"""The RIDA walker: does its RRNN DA learn to drive the course under the RIs?

    python scripts/walker_rida.py --seeds 32 --max-time 60

The walker as a RIDA vehicle (``ridax.tasks.walker``: an RRNN DA picking one of five drive
commands under the light and whisker RIs), run through ``ridax.run`` like any vehicle. For each
whisker strategy given, the same seeds run twice: the DA learning (the RRNN's defaults) and the
same DA frozen (feature, action and critic rates 0: it keeps its random initial weights and
noise). Printed and written to ``scripts/results/walker_rida.json``: progress along the course,
share finished, collisions, whisker touches, and the share of steps the whisker RI held control
in the first and second half of the run, with 95% CIs and a paired one-sided Wilcoxon test
(learning better than frozen).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import jax
import numpy as np
import scipy.stats

import ridax
from ridax.experiments import tasks
from ridax.experiments.stats import format_ci, mean_summary


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=32)
    parser.add_argument("--first-seed", type=int, default=5000)
    parser.add_argument("--max-time", type=float, default=60.0)
    parser.add_argument("--strategies", default="4,2")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "walker_rida.json"))
    args = parser.parse_args()
    strategies = [int(s) for s in args.strategies.split(",")]
    seeds = np.arange(args.first_seed, args.first_seed + args.seeds, dtype=np.uint32)
    report = {"seeds": [int(seeds[0]), int(seeds[-1])], "max_time_s": args.max_time, "strategies": {}}
    started = time.time()
    for strategy in strategies:
        config = tasks.walker(strategy=strategy, max_time=args.max_time)
        steps = config.world.default_steps
        learning = config.params()
        frozen = learning.replace(learner=tasks.frozen(config.learner.learner).params())
        rows = {}
        for name, params in (("learning", learning), ("frozen", frozen)):
            r = jax.device_get(ridax.run(config, seeds, steps, params=params, record="bins", progress=True))
            whiskers = r.control_per_bin[..., config.components.index("whiskers")]
            half = whiskers.shape[1] // 2
            world = r.final.world
            ran = np.asarray(world.steps)  # a walker that finished or fell stops counting
            first = np.minimum(ran, half * config.bin_steps)
            rows[name] = {
                "progress_m": np.asarray(world.env.info["walker"].s, np.float64),
                "finished": np.asarray(world.finished, np.float64),
                "collisions": np.asarray(world.collisions, np.float64),
                "sensor_contacts": np.asarray(world.sensor_contacts, np.float64),
                "whisker_control_first_half": whiskers[:, :half].sum(1) / np.maximum(first, 1),
                "whisker_control_second_half": whiskers[:, half:].sum(1) / np.maximum(ran - first, 1),
            }
        better = {
            "progress_m": "greater",
            "finished": "greater",
            "collisions": "less",
            "sensor_contacts": "less",
            "whisker_control_first_half": "less",
            "whisker_control_second_half": "less",
        }
        entry = {}
        print(
            f"strategy {strategy}: the RIDA walker learning vs frozen, {len(seeds)} paired seeds, {args.max_time:g} s"
        )
        for metric, side in better.items():
            a, b = rows["learning"][metric], rows["frozen"][metric]
            diff = a - b
            p = 1.0 if np.all(diff == 0) else float(scipy.stats.wilcoxon(a, b, alternative=side).pvalue)
            la, fa = mean_summary(a), mean_summary(b)
            entry[metric] = {"learning": la, "frozen": fa, "p_learning_better": p}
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
