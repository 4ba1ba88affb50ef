"""The walker's open readings, measured: how short is "short", and how hard the cross-connection backs up.

    python scripts/walker_readings.py --seeds 4

The thesis gives the short sustain as "< 1 sec" (an RC constant) and the cross-connection as
"force the other side's legs to back-up" with power from the vehicle's own supply. ridax
reads them as 0.5 s and full reverse (``backup=1``). This script runs the shunted and the
cross-connected RI at short sustains of 0.25 and 0.5 s, and the cross-connection at backup
0.5 and 1.0, over the four driver profiles x ``--seeds`` seeds (the same seeds for every
reading), and prints collisions, whisker touches, time and the share finished with 95% CIs.
JSON: ``scripts/results/walker_readings.json``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from ridax.runner import engine
from ridax.experiments.stats import format_ci, mean_summary
from ridax.worlds.walker import drivers
from ridax.worlds.walker.env import WalkerEnv
from ridax.experiments.walker import run_batches
from ridax.runner.walker_trial import TrialSpec, default_params, make_trial

READINGS = [
    ("shunted", 0.25, 1.0),
    ("shunted", 0.5, 1.0),
    ("cross", 0.25, 1.0),
    ("cross", 0.5, 1.0),
    ("cross", 0.25, 0.5),
    ("cross", 0.5, 0.5),
]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--max-time", type=float, default=90.0)
    parser.add_argument("--chunk", type=int, default=16)
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "walker_readings.json"))
    args = parser.parse_args()
    env = WalkerEnv()
    spec = TrialSpec(max_time=args.max_time, record_every=50)
    trial = engine.jit(jax.vmap(make_trial(env, spec)))
    names = list(drivers.PROFILES)
    items = []
    for wiring, sustain, backup in READINGS:
        strategy = 2 if wiring == "shunted" else 4
        for d, name in enumerate(names):
            for j in range(args.seeds):
                p = default_params(env, drivers.PROFILES[name], strategy)
                p = p.replace(whiskers=p.whiskers.replace(sustain=jnp.float32(sustain), backup=jnp.float32(backup)))
                items.append((args.first_seed + d * args.seeds + j, p))
    started = time.time()
    out = run_batches(trial, [s for s, _ in items], [p for _, p in items], args.chunk)
    keys = ("collisions", "sensor_contacts", "time_s", "finished")
    data = {k: out[k].reshape(len(READINGS), -1) for k in keys}
    report = {"seeds_per_driver": args.seeds, "drivers": names, "max_time_s": args.max_time, "readings": []}
    header = ("collisions", "whisker touches", "time s")
    print(f"{'wiring':<9}{'sustain s':>10}{'backup':>8}" + "".join(f"{h:>24}" for h in header) + f"{'finished':>10}")
    for i, (wiring, sustain, backup) in enumerate(READINGS):
        row = {"wiring": wiring, "sustain_s": sustain, "backup": backup}
        cells = []
        for m in ("collisions", "sensor_contacts", "time_s"):
            row[m] = mean_summary(data[m][i].astype(np.float64))
            cells.append(format_ci(row[m]["mean"], row[m]["ci95"], 1))
        row["finished"] = float(data["finished"][i].mean())
        report["readings"].append(row)
        print(
            f"{wiring:<9}{sustain:>10.2f}{backup:>8.1f}"
            + "".join(f"{c:>24}" for c in cells)
            + f"{row['finished']:>10.0%}"
        )
    report["wall_s"] = time.time() - started
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {args.out} ({report['wall_s']:.0f} s)")


if __name__ == "__main__":
    main()
