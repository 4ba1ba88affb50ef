"""Graceful degradation (thesis 1.7 claim 3, 3.3.7 fig. 3-15, 3.4.1): collisions before and after
a fault, for RIDA, RI-only and DA-only on task 1, over many seeds.

    python scripts/degradation.py                      # 4096 seeds x 400 steps, faults at step 200
    python scripts/degradation.py --seeds 4096 --at 300 --steps 600

Each vehicle (``ridax.tasks.task("task1").variants``: RIDA = task1, RI-only = task0, DA-only =
task1-no-ri) trains from step 0; at step ``--at`` one fault (``ridax.faults``) strikes: the DA
removed or damaged, the collision RI removed or damaged, the sonar stuck, zeroed or noisy, the
whiskers zeroed or noisy. Every (vehicle, fault) pair is one compiled, vmapped run
(``ridax.run(..., record="full")``: the per-bin collisions, and the poses for how much of the
arena the vehicle still covers). The seeds are the same for every pair and a fault changes nothing before
its step, so "before" is the same for all faults of a vehicle and "vs. no fault" is a paired
difference.

Per seed, in collisions per 10 steps: ``before`` the ``--window`` steps before the fault,
``after`` the ``--window`` steps from it; ``change`` = after - before; ``vs. no fault`` = after
- the unfaulted vehicle's after; ``cells`` = distinct cells visited in the ``--window`` steps
from the fault (a vehicle that turns on the spot or circles never collides, and covers little). Means over seeds with
Student-t 95 % CIs (``ridax.stats.mean_summary``). Writes ``OUT/degradation.json`` and
``OUT/degradation.png`` (collision rate per 10 steps over time, per fault and vehicle).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

import ridax
from ridax.experiments import stats
from ridax.experiments import tasks
from ridax.runner.faults import parse_fault
from ridax.experiments.stats import format_ci

#: The faults, as ``ridax.faults.parse_fault`` text without the step (None: no fault).
FAULTS = (
    None,
    "remove:DA",
    "damage:DA",
    "remove:collision",
    "damage:collision",
    "stuck:sonar",
    "zeroed:sonar",
    "noisy:sonar",
    "zeroed:whiskers",
    "noisy:whiskers",
)
LABELS = {
    None: "no fault",
    "remove:DA": "DA removed (goes forward)",
    "damage:DA": "DA damaged (50 % of weights cut)",
    "remove:collision": "collision RI removed",
    "damage:collision": "collision RI damaged (fails 50 %)",
    "stuck:sonar": "sonar stuck",
    "zeroed:sonar": "sonar zeroed",
    "noisy:sonar": "sonar noisy (10 % units flip)",
    "zeroed:whiskers": "whiskers zeroed",
    "noisy:whiskers": "whiskers noisy (10 % flip)",
}


def vehicles() -> dict:
    return {label: tasks.task(name).config() for label, name in tasks.task("task1").variants}


def measure(result, at: int, window: int, bin_steps: int) -> dict:
    """Per-seed arrays [S]: collisions per 10 steps before/after, distinct cells visited after;
    curve [S, B]: collisions per 10 steps in each bin."""
    bins = np.asarray(result.collisions_per_bin, np.float64)  # [S, B]
    first, width = at // bin_steps, window // bin_steps
    per_10 = 10.0 / bin_steps
    poses = np.asarray(result.poses)[:, at : at + window + 1].astype(np.int64)  # [S, window + 1, 3]
    cells = np.sort(poses[..., 0] * 256 + poses[..., 1], axis=1)
    return {
        "before": bins[:, first - width : first].mean(1) * per_10,
        "after": bins[:, first : first + width].mean(1) * per_10,
        "cells": 1.0 + (np.diff(cells, axis=1) != 0).sum(1),
        "curve": bins * per_10,
    }


def run_all(seeds: int, steps: int, at: int, window: int, log) -> dict:
    out = {}
    for label, base in vehicles().items():
        for text in FAULTS:
            key = (label, text)
            if text is None:
                config = base
            else:
                try:
                    config = base.replace(faults=(parse_fault(f"{text}@{at}"),))
                except ValueError as error:  # the vehicle lacks the component
                    out[key] = {"skipped": str(error)}
                    log(f"{label:8s} {text or 'no fault':18s} n/a: {error}")
                    continue
            start = time.perf_counter()
            result = ridax.run(config, seeds=seeds, steps=steps, record="full")
            out[key] = measure(result, at, window, base.bin_steps)
            log(
                f"{label:8s} {text or 'no fault':18s} {time.perf_counter() - start:5.1f} s  "
                f"before {out[key]['before'].mean():.2f}  after {out[key]['after'].mean():.2f}"
            )
    return out


def summarise(measures: dict) -> dict:
    rows = {}
    for (label, text), m in measures.items():
        if "skipped" in m:
            rows[(label, text)] = {"skipped": m["skipped"]}
            continue
        control = measures[(label, None)]
        rows[(label, text)] = {
            "before": stats.mean_summary(m["before"], lower=0),
            "after": stats.mean_summary(m["after"], lower=0),
            "change": stats.mean_summary(m["after"] - m["before"]),
            "vs_no_fault": stats.mean_summary(m["after"] - control["after"]),
            "cells_after": stats.mean_summary(m["cells"], lower=0),
            "curve_mean": m["curve"].mean(0).round(4).tolist(),
        }
    return rows


def _ci(summary: dict) -> str:
    return format_ci(summary["mean"], summary["ci95"], n=summary["n"])


def table(rows: dict, at: int, window: int) -> str:
    head = (
        f"| fault at step {at} | vehicle | before ({at - window}-{at - 1}) | after ({at}-{at + window - 1}) "
        "| change | vs. no fault | cells visited after |"
    )
    lines = [head, "|" + "---|" * 7]
    for text in FAULTS:
        for label in vehicles():
            row = rows[(label, text)]
            if "skipped" in row:
                lines.append(f"| {LABELS[text]} | {label} | n/a (no such component) | | | | |")
                continue
            cells = [_ci(row[k]) for k in ("before", "after", "change", "vs_no_fault")]
            cells.append(
                format_ci(row["cells_after"]["mean"], row["cells_after"]["ci95"], digits=1, n=row["cells_after"]["n"])
            )
            lines.append(f"| {LABELS[text]} | {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot(measures: dict, path: Path, at: int, bin_steps: int) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(18, 7.5))
    FigureCanvasAgg(figure)
    axes = figure.subplots(2, 5, sharex=True, sharey=True)
    colours = {"RIDA": "tab:blue", "RI-only": "tab:orange", "DA-only": "tab:green"}
    for ax, text in zip(axes.flat, FAULTS):
        for label, colour in colours.items():
            m = measures[(label, text)]
            if "skipped" in m:
                continue
            mean, lo, hi = stats.mean_ci(m["curve"], axis=0)
            x = (np.arange(mean.size) + 0.5) * bin_steps
            ax.plot(x, mean, color=colour, label=label, lw=1.3)
            ax.fill_between(x, lo, hi, color=colour, alpha=0.2, lw=0)
        ax.axvline(at, color="k", ls="--", lw=0.8)
        ax.set_title(LABELS[text], fontsize=10)
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("step")
    for ax in axes[:, 0]:
        ax.set_ylabel("collisions per 10 steps")
    axes.flat[0].legend(fontsize=9)
    figure.suptitle(f"Task 1: collision rate (mean, 95 % CI over seeds) with a fault from step {at} (dashed)")
    figure.tight_layout()
    figure.savefig(path, dpi=110)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=4096)
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--at", type=int, default=200, help="the fault's step (a multiple of the bin width)")
    parser.add_argument("--window", type=int, default=100, help="steps before and after the fault compared")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results"))
    args = parser.parse_args()
    bin_steps = tasks.task1().bin_steps
    if args.at % bin_steps or args.window % bin_steps or args.window > args.at or args.at + args.window > args.steps:
        parser.error(f"--at and --window must be multiples of {bin_steps}, window <= at, at + window <= steps")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()

    def log(message):
        print(message, flush=True)

    measures = run_all(args.seeds, args.steps, args.at, args.window, log)
    rows = summarise(measures)
    text = table(rows, args.at, args.window)
    print()
    print(text)
    plot(measures, out / "degradation.png", args.at, bin_steps)
    document = {
        "script": "scripts/degradation.py",
        "thesis": "1.7 claim 3; 3.3.7 fig. 3-15; 3.4.1",
        "settings": {
            "seeds": args.seeds,
            "steps": args.steps,
            "at": args.at,
            "window": args.window,
            "vehicles": {label: name for label, name in tasks.task("task1").variants},
            "faults": {LABELS[t]: (f"{t}@{args.at}" if t else None) for t in FAULTS},
            "measures": "collisions per 10 steps (before, after, change, vs_no_fault); "
            "cells_after: distinct cells visited in the window from the fault",
        },
        "results": [
            {"vehicle": label, "fault": t and f"{t}@{args.at}", "label": LABELS[t], **rows[(label, t)]}
            for t in FAULTS
            for label in vehicles()
        ],
        "table": text,
        "versions": {"ridax": ridax.__version__},
        "seconds": round(time.perf_counter() - start, 1),
    }
    (out / "degradation.json").write_text(json.dumps(document, indent=1, default=float) + "\n")
    print(f"\nwrote {out / 'degradation.json'} and {out / 'degradation.png'} in {document['seconds']} s")


if __name__ == "__main__":
    main()
