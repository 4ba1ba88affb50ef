"""The ``ridax`` command line.

    ridax run task1 --seeds 1000 --steps 100 --out results/task1

Bad input is one line on stderr and exit status 2, raised before anything is compiled or
written; output files are written only once every run has finished, each atomically.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

TASKS = ("task0", "task1")
#: Comparison variants per task: (label, builder name, ri flag, thesis collisions per 100).
VARIANTS = {
    "task0": [("RI-only", "task0", True, 37)],
    "task1": [("RIDA", "task1", True, 11), ("RI-only", "task0", True, 37), ("DA-only", "task1", False, 64)],
}
NO_RI_VARIANTS = {
    "task0": [("no-RI", "task0", False, None)],
    "task1": [("DA-only", "task1", False, 64)],
}


class UsageError(ValueError):
    pass


def _parser() -> argparse.ArgumentParser:
    import ridax

    parser = argparse.ArgumentParser(
        prog="ridax", description="The Reflexive Instructor with Deliberate Apprentice architecture in JAX."
    )
    parser.add_argument("--version", action="version", version=f"ridax {ridax.__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser(
        "run", help="run a thesis task over many seeds and compare it with the thesis",
        description="Run a thesis task (and, for task1, its RI-only and DA-only comparison vehicles) "
                    "over many seeds as one compiled program; print collisions per 100 steps with "
                    "95%% confidence intervals next to the thesis's figures.",
    )
    run.add_argument("task", choices=TASKS, help="task0: collision RI alone; task1: RRNN DA + collision RI")
    run.add_argument("--no-ri", action="store_true", help="run only the vehicle without reflexive instructors")
    run.add_argument("--seeds", type=int, default=256, help="number of seeds (0..N-1), default 256")
    run.add_argument("--steps", type=int, default=100, help="time steps per vehicle, default 100 (the thesis)")
    run.add_argument("--arena", default=None, help="an ASCII map file (default: the thesis arena)")
    run.add_argument("--sustain", type=int, default=1, help="steps the collision RI keeps control, default 1")
    run.add_argument("--out", default=None, help="directory for summary.json, per-seed arrays (.npz) and pictures")
    cmp = sub.add_parser(
        "compare", help="compare the learning speed of two or more tasks or sweep grid points",
        description="Compare the learning speed of two or more variants: the named tasks, run over "
                    "--seeds seeds for --steps steps, or every grid point of --sweeps directories. "
                    "For total collisions, the area under the collision curve and the steps to the "
                    "first collision-free window: means with 95%% CIs, bootstrap CIs of the mean and "
                    "the IQM, and against the baseline the probability of improvement, Mann-Whitney U, "
                    "Welch's t, Cohen's d and the seeds needed for 80%% power.",
    )
    cmp.add_argument("tasks", nargs="*", metavar="TASK", help="task names (e.g. task1 task1-no-ri task0)")
    cmp.add_argument("--sweeps", nargs="+", metavar="DIR", default=None,
                     help="sweep directories to compare instead of tasks; each grid point is a variant")
    cmp.add_argument("--seeds", type=int, default=256, help="number of seeds (0..N-1), at least 2, default 256")
    cmp.add_argument("--steps", type=int, default=100, help="time steps per vehicle, default 100")
    cmp.add_argument("--reps", type=int, default=1000, help="bootstrap resamples, default 1000")
    cmp.add_argument("--seed", type=int, default=0, help="seed of the bootstrap resamples, default 0")
    cmp.add_argument("--window-bins", type=int, default=3,
                     help="bins in the collision-free window of the criterion, default 3 (30 steps)")
    cmp.add_argument("--baseline", default=None, help="the variant the others are compared with (default: the first)")
    cmp.add_argument("--out", default=None,
                     help="directory for report.md, results.csv, results.json and learning_curves.png")
    return parser


def _variant_configs(args):
    from ridax import arena as arena_lib, tasks

    arena = arena_lib.load(args.arena) if args.arena else arena_lib.thesis()
    table = NO_RI_VARIANTS if args.no_ri else VARIANTS
    configs = []
    for label, builder, ri, thesis in table[args.task]:
        if builder == "task0":
            config = tasks.task0(arena=arena, sustain=args.sustain)
            if not ri:
                config = config.replace(name="task0-no-ri", reflexes=())
        else:
            config = tasks.task1(ri=ri, arena=arena, sustain=args.sustain)
        configs.append((label, config, thesis))
    return configs


def _summary(result, steps: int) -> dict:
    from ridax.stats import mean_ci

    collisions = np.asarray(result.collisions)
    third = max(steps // 3, 1)
    per_100 = collisions.sum(1) * 100.0 / steps

    def stat(x):
        mean, lo, hi = mean_ci(np.asarray(x, np.float64))
        return {"mean": float(mean), "ci95": [float(lo), float(hi)]}

    return {
        "collisions_per_100": stat(per_100),
        "first_third": stat(collisions[:, :third].sum(1)),
        "last_third": stat(collisions[:, steps - third:].sum(1)),
        "collisions_per_10_mean": np.asarray(result.collisions_per_bin).mean(0).round(3).tolist(),
    }


def _fmt(stat: dict) -> str:
    lo, hi = stat["ci95"]
    return f"{stat['mean']:6.2f} [{lo:6.2f}, {hi:6.2f}]"


def _write_outputs(out: Path, args, runs, summaries):
    from ridax import _io, playback
    from ridax.plots import plot_learning_curves
    import ridax
    import jax

    out.mkdir(parents=True, exist_ok=True)
    record = {
        "task": args.task, "no_ri": args.no_ri, "seeds": args.seeds, "steps": args.steps,
        "arena": runs[0][1].arena.name, "sustain": args.sustain,
        "versions": {"ridax": ridax.__version__, "jax": jax.__version__},
        "variants": summaries,
    }
    _io.atomic_write(out / "summary.json", lambda f: f.write(json.dumps(record, indent=2).encode()))
    for label, config, result in runs:
        arrays = {
            "seeds": np.asarray(result.seeds), "collisions": np.asarray(result.collisions),
            "winner": np.asarray(result.winner), "reinforcement": np.asarray(result.reinforcement),
            "collisions_per_bin": np.asarray(result.collisions_per_bin), "poses": np.asarray(result.poses),
        }
        _io.atomic_write(out / f"{label}.npz", lambda f, a=arrays: np.savez_compressed(f, **a))
        poses = arrays["poses"][0].astype(np.int64)
        playback.save_gif(
            out / f"{label}_seed{int(arrays['seeds'][0])}.gif", config.arena.walls, poses[:, 0], poses[:, 1],
            poses[:, 2], collided=arrays["collisions"][0], winner=arrays["winner"][0], light=config.arena.light,
        )
    curves = {label: np.asarray(result.collisions_per_bin) for label, _, result in runs}
    plot_learning_curves(curves, out / "collisions_per_10.png", title=f"{args.task}: {args.seeds} seeds")


def cmd_run(args) -> int:
    import ridax

    if args.seeds < 1:
        raise UsageError(f"--seeds: must be at least 1, got {args.seeds}")
    if args.steps < 1:
        raise UsageError(f"--steps: must be at least 1, got {args.steps}")
    configs = _variant_configs(args)
    out = Path(args.out) if args.out else None
    if out is not None and out.exists() and not out.is_dir():
        raise UsageError(f"--out: {out} exists and is not a directory")

    runs, summaries = [], {}
    print(f"ridax run {args.task}: {args.seeds} seeds x {args.steps} steps, arena {configs[0][1].arena.name!r}")
    print(f"{'vehicle':<9} {'collisions/100 [95% CI]':<28} {'first third':<26} {'last third':<26} thesis/100")
    for label, config, thesis in configs:
        result = ridax.run(config, seeds=args.seeds, steps=args.steps)
        summary = _summary(result, args.steps)
        summary["thesis_collisions_per_100"] = thesis
        summaries[label] = summary
        runs.append((label, config, result))
        print(f"{label:<9} {_fmt(summary['collisions_per_100']):<28} {_fmt(summary['first_third']):<26} "
              f"{_fmt(summary['last_third']):<26} {thesis if thesis is not None else '-'}")
    if out is not None:
        _write_outputs(out, args, runs, summaries)
        print(f"wrote {out}/summary.json, per-seed arrays (.npz), GIFs and collisions_per_10.png")
    return 0


def cmd_compare(args) -> int:
    from ridax import compare as compare_lib, tasks as tasks_lib

    if args.tasks and args.sweeps:
        raise UsageError("compare: give task names or --sweeps, not both")
    if not args.tasks and not args.sweeps:
        raise UsageError("compare: give two or more task names, or --sweeps DIR [DIR ...]")
    if args.reps < 1:
        raise UsageError(f"--reps: must be at least 1, got {args.reps}")
    if args.seed < 0:
        raise UsageError(f"--seed: must be non-negative, got {args.seed}")
    if args.window_bins < 1:
        raise UsageError(f"--window-bins: must be at least 1, got {args.window_bins}")
    out = Path(args.out) if args.out else None
    if out is not None and out.exists() and not out.is_dir():
        raise UsageError(f"--out: {out} exists and is not a directory")
    if args.sweeps:
        variants = compare_lib.variants_from_sweeps(args.sweeps)
        bin_steps = compare_lib.sweeps_bin_steps(args.sweeps)
        source = f"{len(args.sweeps)} sweep(s)"
    else:
        if len(args.tasks) < 2:
            raise UsageError(f"compare: need at least two variants, got {len(args.tasks)} ({args.tasks[0]})")
        configs = [tasks_lib.get(name) for name in args.tasks]  # unknown names fail here
        if args.seeds < 2:
            raise UsageError(f"--seeds: need at least 2 seeds to compare, got {args.seeds}")
        if args.steps < 1:
            raise UsageError(f"--steps: must be at least 1, got {args.steps}")
        if args.baseline is not None and args.baseline not in args.tasks:
            raise UsageError(f"--baseline: {args.baseline!r} is not one of the tasks ({', '.join(args.tasks)})")
        bin_steps = configs[0].bin_steps
        print(f"ridax compare: running {', '.join(args.tasks)}: {args.seeds} seeds x {args.steps} steps", flush=True)
        variants = compare_lib.variants_from_run(args.tasks, args.seeds, args.steps)
        source = "runs"
    report = compare_lib.compare_variants(variants, out_dir=out, bin_steps=bin_steps, window_bins=args.window_bins,
                                          reps=args.reps, seed=args.seed, baseline=args.baseline)
    print(compare_lib.format_table(report))
    if out is not None:
        print(f"wrote {out}/report.md, results.csv, results.json and learning_curves.png ({source})")
    return 0


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        return {"run": cmd_run, "compare": cmd_compare}[args.command](args)
    except ValueError as error:  # configuration and input errors, raised before compiling
        print(f"ridax: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
