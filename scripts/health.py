"""The numeric-health sweep: how many seeds' DAs go non-finite (NaN or inf), per setting.

    python scripts/health.py                      # all three parts (about 15 minutes on 2 cores)
    python scripts/health.py --quick              # a smoke run
    python scripts/health.py --parts corners,printed

Parts (each a set of resumable ``ridax.sweep`` calls under ``OUT/<part>/``, so an interrupted
run continues where it stopped):

- ``defaults``: every registered task whose DA learns, at its defaults, for 1000 steps (task 2:
  its 2000-step protocol), with seeds enough for ``--target`` vehicle-steps per task (default
  1.25e8, 10^9 in all; pretraining phases come on top).
- ``corners``: task 1 (1000 steps, ``--corner-seeds`` seeds) with each numeric RRNN
  hyperparameter at either end of its allowed range, the others at their defaults, for both
  critics.
- ``printed``: the App. C form as printed (``RRNN(critic="printed")``) over a grid of its two
  learning rates.

Prints one table per part and writes ``OUT/health.json``: per setting, the seeds, the steps, the
non-finite seeds and their share, and the earliest step at which one appeared.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path


import ridax
from ridax.experiments import tasks
from ridax.learners import RRNN

DEFAULT_TASKS = ("task1", "task1-no-ri", "task2", "task2-no-ri", "task3", "task3-no-ri", "task4", "task4-training")
#: Each RRNN hyperparameter's allowed range (``RRNN.__post_init__``); traces must stay below 1.
CORNERS = {
    "feature_rate": (0.0, 1.0),
    "action_rate": (0.0, 1.0),
    "critic_rate": (0.0, 1.0),
    "feature_trace": (0.0, 0.99),
    "action_trace": (0.0, 0.99),
    "discount": (0.0, 1.0),
    "feature_noise": (0.0, 1000.0),
    "action_noise": (0.0, 1000.0),
}
PRINTED_RATES = (0.001, 0.01, 0.1, 0.5, 1.0)


def _health(result) -> dict:
    arrays = result.load(["nonfinite_at"])
    at = arrays["nonfinite_at"]  # [G, S]
    out = []
    for g, point in enumerate(result.points):
        bad = at[g] >= 0
        out.append(
            {
                "point": point,
                "seeds": int(at.shape[1]),
                "steps": int(result.steps),
                "nonfinite": int(bad.sum()),
                "share": float(bad.mean()),
                "first_step": int(at[g][bad].min()) if bad.any() else None,
            }
        )
    return out


def _sweep(config_or_task, seeds: int, steps: int, out: Path, grid=None, progress=True):
    return ridax.sweep(config_or_task, seeds=seeds, steps=steps, grid=grid, out=out, progress=progress)


def part_defaults(args, out: Path) -> list:
    rows = []
    for name in DEFAULT_TASKS:
        config = tasks.get(name)
        steps = max(config.protocol_steps, args.steps)
        seeds = max(2, math.ceil(args.target / steps))
        print(f"defaults: {name}, {seeds} seeds x {steps} steps", file=sys.stderr, flush=True)
        for row in _health(_sweep(name, seeds, steps, out / name, progress=not args.no_progress)):
            rows.append({"task": name, **row})
    return rows


def part_corners(args, out: Path) -> list:
    rows = []
    for critic in ("conventional", "printed"):
        for field, ends in CORNERS.items():
            config = tasks.task1(learner=RRNN(critic=critic))
            print(f"corners: {critic} {field} {ends}", file=sys.stderr, flush=True)
            result = _sweep(
                config,
                args.corner_seeds,
                args.steps,
                out / f"{critic}-{field}",
                grid={f"learner.{field}": list(ends)},
                progress=not args.no_progress,
            )
            rows += [{"critic": critic, "field": field, **row} for row in _health(result)]
    return rows


def part_printed(args, out: Path) -> list:
    config = tasks.task1(learner=RRNN(critic="printed"))
    print("printed: feature_rate x action_rate", file=sys.stderr, flush=True)
    result = _sweep(
        config,
        args.corner_seeds,
        args.steps,
        out / "grid",
        grid={"learner.feature_rate": list(PRINTED_RATES), "learner.action_rate": list(PRINTED_RATES)},
        progress=not args.no_progress,
    )
    return _health(result)


def _table(title: str, rows: list, keys: tuple) -> str:
    lines = [
        title,
        "| " + " | ".join(keys) + " | seeds | steps | non-finite | share | first step |",
        "|" + "---|" * (len(keys) + 5),
    ]
    for row in rows:
        label = [
            str(row.get(k, row["point"].get(k, "")))
            if k != "point"
            else ", ".join(f"{a}={b}" for a, b in row["point"].items())
            for k in keys
        ]
        lines.append(
            "| " + " | ".join(label) + f" | {row['seeds']} | {row['steps']} | {row['nonfinite']} | "
            f"{row['share']:.1%} | {row['first_step'] if row['first_step'] is not None else '-'} |"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default="results/health")
    parser.add_argument("--parts", default="defaults,corners,printed")
    parser.add_argument("--target", type=float, default=1.25e8, help="vehicle-steps per task in 'defaults'")
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--corner-seeds", type=int, default=2048)
    parser.add_argument("--quick", action="store_true", help="tiny sizes: a smoke run")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    parts = args.parts.split(",")
    unknown = sorted(set(parts) - {"defaults", "corners", "printed"})
    if unknown:
        print(f"--parts: unknown {unknown}", file=sys.stderr)
        return 2
    if args.quick:
        args.target, args.steps, args.corner_seeds = 2e4, 50, 16
    out = Path(args.out)
    report = {"settings": {k: v for k, v in vars(args).items()}, "versions": {"ridax": ridax.__version__}}
    tables = []
    if "defaults" in parts:
        report["defaults"] = part_defaults(args, out / "defaults")
        total = sum(r["seeds"] * r["steps"] for r in report["defaults"])
        tables.append(
            _table(
                f"defaults ({total:.3g} vehicle-steps in all, pretraining not counted)", report["defaults"], ("task",)
            )
        )
    if "corners" in parts:
        report["corners"] = part_corners(args, out / "corners")
        tables.append(_table("RRNN corners, task 1", report["corners"], ("critic", "point")))
    if "printed" in parts:
        report["printed"] = part_printed(args, out / "printed")
        tables.append(_table("RRNN(critic='printed'), task 1", report["printed"], ("point",)))
    text = "\n\n".join(tables)
    print(text)
    out.mkdir(parents=True, exist_ok=True)
    (out / "health.json").write_text(
        json.dumps(dataclasses.asdict(report) if dataclasses.is_dataclass(report) else report, indent=2, default=str)
        + "\n"
    )
    print(f"wrote {out}/health.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
