"""The ``ridax`` command line.

    ridax run task1 --seeds 1000 --steps 100 --out results/task1

Bad input is one line on stderr and exit status 2, raised before anything is compiled or
written; output files are written only once every run has finished, each atomically.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from pathlib import Path

import numpy as np

from ridax.io import files as _io
from ridax._version import versions

#: The tasks ``ridax run`` reports (``ridax.tasks.REGISTRY`` entries with variants or a report).
TASKS = ("task0", "task1", "task2", "task3", "task4")


class UsageError(ValueError):
    pass


class _Parser(argparse.ArgumentParser):
    """argparse with its errors as one line (``ridax run: error: ... (see --help)``), exit 2."""

    def error(self, message):
        print(f"{self.prog}: error: {message} (see {self.prog} --help)", file=sys.stderr)
        sys.exit(2)


def _parser() -> argparse.ArgumentParser:
    import ridax

    parser = _Parser(
        prog="ridax", description="The Reflexive Instructor with Deliberate Apprentice architecture in JAX."
    )
    parser.add_argument("--version", action="version", version=f"ridax {ridax.__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser(
        "run",
        help="run a thesis task over many seeds and compare it with the thesis",
        description="Run a thesis task (and, for task1, its RI-only and DA-only comparison vehicles) "
        "over many seeds as one compiled program; print collisions per 100 steps with "
        "95% confidence intervals next to the thesis's figures.",
    )
    run.add_argument(
        "task",
        choices=TASKS,
        help="task0: collision RI alone; task1: RRNN DA + collision RI; "
        "task2: find the light (Table 7-1); task3: avoid the light; task4: the cascade",
    )
    run.add_argument("--no-ri", action="store_true", help="run only the vehicle without reflexive instructors")
    run.add_argument("--seeds", type=int, default=256, help="number of seeds (0..N-1), default 256")
    run.add_argument(
        "--steps",
        type=int,
        default=None,
        help="time steps per vehicle, default 100 (the thesis); task2: default every leg's "
        "cap (5 x --leg-steps); task4: the whole run, training then performance, default 300",
    )
    run.add_argument(
        "--leg-steps", type=int, default=None, help="task2: the step cap of each of Table 7-1's five legs, default 400"
    )
    run.add_argument(
        "--performance-steps",
        type=int,
        default=None,
        help="task4: the last steps of the run, with no RI (the performance phase), default 100",
    )
    run.add_argument("--arena", default=None, help="an ASCII map file (default: the thesis arena)")
    run.add_argument(
        "--sustain", type=int, default=None, help="task0, task1: steps the collision RI keeps control, default 1"
    )
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    _add_reading_arg(run)
    _add_learner_arg(run, "task1's learning vehicles")
    _add_fault_arg(run, "task0's and task1's vehicles (a vehicle without the target is not run)")
    run.add_argument(
        "--record",
        default=None,
        metavar="SEED[,SEED...]",
        help="store every step of these seeds (pose, readings, proposals, winner, action, R) as "
        "LABEL.telemetry.npz in --out, for ridax playback",
    )
    run.add_argument("--out", default=None, help="directory for summary.json, per-seed arrays (.npz) and pictures")
    run.add_argument(
        "--save-da",
        default=None,
        metavar="FILE",
        help="save the trained DAs to FILE (tasks 1, 2: the RIDA vehicle's; 3: RIDA's after task 3; "
        "4: the perceptrons after training)",
    )
    run.add_argument(
        "--load-da",
        default=None,
        metavar="FILE",
        help="start the DAs from FILE (tasks 1-3; task 3 then skips its task-2 training)",
    )
    run.add_argument(
        "--load-teacher",
        default=None,
        metavar="FILE",
        help="task4: the instructor is the task-1 DA in FILE (saved by ridax run task1 --save-da) "
        "instead of one trained 500 steps on task 1 in the run",
    )
    run.add_argument(
        "--jog",
        choices=("nudge", "replace"),
        default=None,
        help="tasks 2, 3: the light RI nudges the DA's action one heading unit (default) "
        "or replaces it with a quarter turn",
    )
    run.add_argument(
        "--reinforce",
        choices=("own-move", "light-change"),
        default=None,
        help="task 3: the light-avoiding RI reinforces the DA's own move (default) or the light change over 2 steps",
    )
    run.add_argument(
        "--own-history",
        action="store_true",
        help="task 3: the no-RI vehicle starts from a DA trained on task 2 without RIs",
    )
    cmp = sub.add_parser(
        "compare",
        help="compare the learning speed of two or more tasks or sweep grid points",
        description="Compare the learning speed of two or more variants: the named tasks, run over "
        "--seeds seeds for --steps steps, or every grid point of --sweeps directories. "
        "For total collisions, the area under the collision curve and the steps to the "
        "first collision-free window: means with 95% CIs, bootstrap CIs of the mean and "
        "the IQM, and against the baseline the probability of improvement, Mann-Whitney U, "
        "Welch's t, Cohen's d and the seeds needed for 80% power.",
    )
    cmp.add_argument("tasks", nargs="*", metavar="TASK", help="task names (e.g. task1 task1-no-ri task0)")
    cmp.add_argument(
        "--sweeps",
        nargs="+",
        metavar="DIR",
        default=None,
        help="sweep directories to compare instead of tasks; each grid point is a variant",
    )
    cmp.add_argument("--seeds", type=int, default=256, help="number of seeds (0..N-1), at least 2, default 256")
    cmp.add_argument(
        "--steps",
        type=int,
        default=None,
        help="time steps per vehicle, default the tasks' own length (100; task2: every leg's cap)",
    )
    cmp.add_argument("--reps", type=int, default=1000, help="bootstrap resamples, default 1000")
    cmp.add_argument("--seed", type=int, default=0, help="seed of the bootstrap resamples, default 0")
    cmp.add_argument(
        "--window-bins",
        type=int,
        default=None,
        help="bins in the collision-free window of the criterion, default 3 (30 steps), or the whole run when it "
        "is shorter; a window longer than the run is refused",
    )
    cmp.add_argument("--baseline", default=None, help="the variant the others are compared with (default: the first)")
    cmp.add_argument("--no-progress", action="store_true", help="no progress bar")
    _add_reading_arg(cmp)
    _add_learner_arg(cmp, "every task compared")
    cmp.add_argument(
        "--out",
        default=None,
        help="directory for report.md, results.csv, results.json, learning_curves.png, score_distributions.png "
        "and intervals.png",
    )
    rep = sub.add_parser(
        "reproduce",
        help="regenerate every table and figure of chapter 7 into one markdown report",
        description="Run every chapter-7 vehicle over --seeds seeds and write DIR/report.md (each thesis "
        "number beside the distribution over seeds, each claim with its test, the figures as PNGs, and a "
        "sensitivity table: every claim under each alternative reading) and DIR/report.json.",
    )
    rep.add_argument("--seeds", type=int, default=128, help="seeds 0..N-1, default 128")
    rep.add_argument("--out", required=True, metavar="DIR", help="the report's folder")
    rep.add_argument("--no-sensitivity", action="store_true", help="skip the alternative readings (faster)")
    rep.add_argument(
        "--walker-seeds",
        type=int,
        default=4,
        help="seeds per driver of the walker's Tables 5-1..5-5, default 4 (16 walkers a strategy); 0 leaves it out",
    )
    rep.add_argument("--no-progress", action="store_true", help="no progress lines")
    _add_reading_arg(rep)
    play = sub.add_parser(
        "playback",
        help="draw a recorded run (ridax run --record) as a PNG or an animated GIF",
        description="Draw one seed of a telemetry file written by ridax run --record: a PNG of its whole "
        "path with the collisions marked (figs. 7-5, 7-8), or a GIF that also shows, step by step, the "
        "sensor read-outs and which component is in control. Two files are drawn side by side.",
    )
    play.add_argument("files", nargs="+", metavar="FILE", help="one or two LABEL.telemetry.npz files")
    play.add_argument("--seed", type=int, default=None, help="the recorded seed to draw, default the first")
    play.add_argument("--out", required=True, metavar="PATH", help="the picture to write: PATH.png or PATH.gif")
    play.add_argument("--max-frames", type=int, default=400, help="GIF: at most this many frames, default 400")
    play.add_argument("--fps", type=float, default=8, help="GIF: frames per second, default 8")
    _add_sweep_parser(sub)
    from ridax.cli import walker as walker_command

    walker_command.add_parser(sub)
    return parser


#: ``sorted(ridax.learners.LEARNERS)`` less "forward", spelled out so that building the parser
#: (``ridax --help``) imports no jax (tests/test_cli.py holds it to the registry).
LEARNER_CHOICES = ("arp", "mlp", "perceptron", "rrnn")


def _add_learner_arg(parser, which: str) -> None:
    parser.add_argument(
        "--learner",
        choices=LEARNER_CHOICES,
        default=None,
        help=f"the DA of {which} (default: each task's own; 3.3.3.1 compares the four), "
        "with its default hyperparameters; a vehicle whose DA goes straight (task 0) keeps it",
    )


def _add_fault_arg(parser, which: str) -> None:
    parser.add_argument(
        "--fault",
        action="append",
        default=[],
        metavar="KIND:TARGET@STEP",
        help=f"a fault scheduled inside the run of {which} (repeatable; 1.7 claim 3): KIND is remove or damage "
        "(TARGET the DA or an RI, e.g. collision), or stuck, zeroed or noisy (a sensor: sonar, whiskers, light, "
        "...); options ,scale=S and ,name=N; e.g. remove:collision@200, noisy:sonar@300,scale=0.2",
    )


def _with_faults(config, faults: tuple):
    """`config` with ``faults`` (parsed ``--fault`` texts) added; ValueError names a bad one."""
    return config.replace(faults=config.faults + faults) if faults else config


def _parse_faults(texts) -> tuple:
    from ridax.runner.faults import parse_fault

    return tuple(parse_fault(text) for text in texts)


def _add_reading_arg(parser) -> None:
    parser.add_argument(
        "--reading",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a reading of the thesis where its text is open (repeatable), e.g. collision_turn=slight; "
        "see the README's Readings table",
    )


def _add_sweep_parser(sub) -> None:
    swp = sub.add_parser(
        "sweep",
        help="run a task over many seeds x a grid of hyperparameters into a resumable directory",
        description="Run a task over --seeds seeds x the cartesian product of the --grid values, in "
        "chunks (each one call of one compiled program; the whole sweep compiles once), "
        "sharded over the local devices, storing every chunk atomically with a checksum in "
        "--out. Rerunning the same command after a crash or Ctrl-C resumes from the stored "
        "chunks with identical results; a different config in the same directory is refused. "
        "Bad input is one line on stderr and exit status 2, before anything is compiled or "
        "written.",
        epilog="example: ridax sweep task1 --seeds 100000 --steps 1000 --grid learner.action_rate=0.3,0.5 "
        "--grid collision.sustain=1,3 --out runs/lr_sustain. Hyperparameters of task1: "
        "learner.{feature_rate,action_rate,feature_trace,action_trace,discount,critic_rate,"
        "feature_noise,action_noise}, collision.{sustain,reinforcement}, collision_reinforcement "
        "(ridax.sweep.param_names(config) lists any vehicle's). Multi-host (GPU cluster, TPU pod): "
        "run the same command on every host with --distributed (or --coordinator/--num-processes/"
        "--process-id) and --out on a shared filesystem (this needs `import ridax` not to start the XLA "
        "backend; where it does, the command says so: use jax.distributed.initialize() and then "
        "ridax.sweep(...) from Python, README 'On a GPU cluster or a TPU pod').",
    )
    swp.add_argument("task", help="a task name (ridax.tasks.REGISTRY: task0, task1, task1-no-ri, ...)")
    swp.add_argument("--seeds", required=True, help="number of seeds (0..N-1)")
    swp.add_argument(
        "--steps", default=None, help="time steps per vehicle, default the task's own length (100; task2: 2000)"
    )
    swp.add_argument(
        "--grid",
        action="append",
        default=[],
        metavar="NAME=V1,V2,...",
        help="a hyperparameter and its values (repeat for a cartesian product)",
    )
    _add_fault_arg(swp, "every grid point; sweep its step as faults.NAME.at (NAME: KIND-TARGET by default)")
    swp.add_argument("--out", required=True, help="the sweep directory (created, or resumed)")
    swp.add_argument(
        "--chunk-seeds", default=None, help="seeds per chunk (default: from the sizes, or the stored chunking)"
    )
    swp.add_argument("--devices", default=None, help="shard over the first N local devices (default: all)")
    swp.add_argument("--no-progress", action="store_true", help="no progress bar")
    swp.add_argument(
        "--repair",
        action="store_true",
        help="delete corrupted chunk files and recompute them (default: refuse, changing nothing)",
    )
    swp.add_argument(
        "--allow-version-change",
        action="store_true",
        help="resume a sweep that another ridax (source hash), jax or numpy version wrote (default: refuse: "
        "its chunks and the new ones could differ in their bits)",
    )
    swp.add_argument(
        "--distributed",
        action="store_true",
        help="call jax.distributed.initialize() first (cluster auto-detection: SLURM, TPU pods, ...)",
    )
    swp.add_argument(
        "--coordinator",
        default=None,
        metavar="HOST:PORT",
        help="jax.distributed coordinator address (with --num-processes and --process-id)",
    )
    swp.add_argument("--num-processes", default=None, help="jax.distributed: number of processes")
    swp.add_argument("--process-id", default=None, help="jax.distributed: this process's index")


def _variant_configs(args):
    from ridax.experiments import tasks
    from ridax.worlds.grid import arena as arena_lib

    arena = arena_lib.load(args.arena) if args.arena else arena_lib.thesis()
    entry = tasks.task(args.task)
    faults = _parse_faults(args.fault)
    configs, lacking = [], []
    for label, name in entry.no_ri_variants if args.no_ri else entry.variants:
        variant = tasks.task(name)
        config = tasks.with_learner(
            variant.config(arena=arena, sustain=args.sustain, readings=args.readings), args.learner
        )
        present = {"DA", *(r.name for r in config.reflexes), *config.world.senses_spec()}
        missing = sorted({f.target for f in faults} - present)
        if missing:  # e.g. DA-only has no collision RI to remove
            lacking.append((label, config, missing))
            continue
        configs.append((label, _with_faults(config, faults), variant.thesis_values.get("collisions_per_100")))
    if lacking and not configs:
        _with_faults(lacking[0][1], faults)  # raises the vehicle's own error, naming the fault
    return configs, [f"{label}: not run (it has no {', '.join(map(repr, missing))})" for label, _, missing in lacking]


#: What the task-0/1 table's vehicle names mean.
_VEHICLES = {
    "RIDA": "the RRNN DA with the collision RI",
    "RI-only": "the collision RI over a DA that goes straight (task 0)",
    "DA-only": "the RRNN DA alone, punished by its collisions",
    "no-RI": "the vehicle without its RI",
}


def _summary(result, steps: int) -> dict:
    """The task-0/1 table's numbers over the seeds whose DA stayed finite (their count beside)."""
    from ridax.experiments.stats import mean_summary

    def stat(x):
        return mean_summary(x, lower=0.0)

    finite = np.asarray(result.healthy)  # a DA that went non-finite, or an action out of range, stops a vehicle
    invalid = int((~np.asarray(result.valid_actions)).sum())
    if finite.sum() < 2:
        raise UsageError(
            f"{int((~finite).sum())} of {finite.size} seeds' DAs went non-finite (NaN or inf)"
            + (f" or took an action out of range ({invalid})" if invalid else "")
            + "; nothing to report"
        )
    collisions = np.asarray(result.collisions)[finite]
    third = max(steps // 3, 1)
    per_100 = collisions.sum(1) * 100.0 / steps

    return {
        "collisions_per_100": stat(per_100),
        "first_third_per_100": stat(collisions[:, :third].sum(1) * 100.0 / third),
        "last_third_per_100": stat(collisions[:, steps - third :].sum(1) * 100.0 / third),
        "collisions_per_10_mean": np.asarray(result.collisions_per_bin)[finite].mean(0).round(3).tolist(),
        "nonfinite_seeds": int((~np.asarray(result.finite)).sum()),
        "invalid_action_seeds": invalid,
    }


def _fmt(stat: dict) -> str:
    from ridax.experiments.stats import format_ci

    return format_ci(stat["mean"], stat["ci95"], 2, width=6, n=stat.get("n"))


def _write_outputs(out: Path, args, runs, summaries, recorder=None):
    from ridax.io import files as _io
    from ridax.views.plots import plot_learning_curves

    record = {
        "task": args.task,
        "no_ri": args.no_ri,
        "seeds": args.seeds,
        "steps": args.steps,
        "arena": runs[0][1].arena.name,
        "sustain": args.sustain,
        "readings": dataclasses.asdict(args.readings),
        "versions": versions(),
        "variants": summaries,
    }
    with _io.staged_directory(out) as stage:
        _io.atomic_write(stage / "summary.json", lambda f: f.write(json.dumps(record, indent=2).encode()))
        for label, config, result in runs:
            _write_vehicle(stage, label, config.arena, result)
        curves = {label: np.asarray(result.collisions_per_bin) for label, _, result in runs}
        plot_learning_curves(curves, stage / "collisions_per_10.png", title=f"{args.task}: {args.seeds} seeds")
        if recorder is not None:
            recorder.write(stage)


def _write_vehicle(out: Path, label: str, arena, result) -> None:
    """LABEL.npz (every per-seed array of the result) and a GIF of its first seed."""
    from ridax.io import files as _io
    from ridax.views import playback

    arrays = {
        field: np.asarray(value) for field, value in vars(result).items() if field != "final" and value is not None
    }
    _io.atomic_write(out / f"{label}.npz", lambda f: np.savez_compressed(f, **arrays))
    if "poses" in arrays:
        steps = int((arrays["winner"][0] >= 0).sum())  # a legs protocol's vehicle stops after its last leg (-1)
        poses = arrays["poses"][0, : steps + 1].astype(np.int64)
        playback.save_gif(
            out / f"{label}_seed{int(arrays['seeds'][0])}.gif",
            arena.walls,
            poses[:, 0],
            poses[:, 1],
            poses[:, 2],
            collided=arrays["collisions"][0, :steps],
            winner=arrays["winner"][0, :steps],
            light=arena.light,
        )


def _check_output_paths(args) -> None:
    """--save-da and --out must be writable where they point, checked before anything runs."""
    if args.save_da:
        path = Path(args.save_da)
        if path.is_dir():
            raise UsageError(f"--save-da: {path} is a directory")
        if not path.parent.is_dir():
            raise UsageError(f"--save-da: {path.parent} is not a directory")
        from ridax.io import files as _io

        _io.check_output_file(path, "--save-da")  # tried: a probe file is made and removed there
    if args.out:
        from ridax.io import files as _io

        out = Path(args.out)
        _io.check_output_dir(out)
        summary = out / "summary.json"
        if summary.is_file():  # another run's outputs would mix with this one's
            try:
                earlier = json.loads(summary.read_text())
            except (OSError, ValueError):
                raise UsageError(
                    f"--out: {summary} is unreadable (not JSON); give another folder, or remove that file"
                ) from None
            if not isinstance(earlier, dict):
                raise UsageError(f"--out: {summary} is not a ridax summary; give another folder")
            task = earlier.get("task") or (earlier.get("run") or {}).get("task")  # tasks 0-1, tasks 2-4
            same = task == args.task and bool(earlier.get("no_ri")) == bool(getattr(args, "no_ri", False))
            if not same:
                what = f"task {task!r}" + (" --no-ri" if earlier.get("no_ri") else "")
                raise UsageError(
                    f"--out: {out} holds the outputs of {what}; give another folder, so the two runs' files do not mix"
                )
        if args.save_da and Path(args.save_da).absolute() == out.absolute():
            raise UsageError(f"--save-da: {args.save_da} is also the --out directory")


def _record_arg(args) -> list[int] | None:
    """--record SEED[,SEED...]: the seeds (each one of the run's 0..N-1); needs --out."""
    if args.record is None:
        return None
    if not args.out:
        raise UsageError("--record: the telemetry is written into --out DIR; give --out")
    seeds = []
    for part in args.record.split(","):
        seed = _int_arg("--record", part, lo=0)
        if seed >= args.seeds:
            raise UsageError(f"--record: seed {seed} is not run (--seeds {args.seeds} runs seeds 0..{args.seeds - 1})")
        if seed in seeds:
            raise UsageError(f"--record: seed {seed} is given twice")
        seeds.append(seed)
    return seeds


def cmd_reproduce(args) -> int:
    import time

    from ridax.experiments import readings as readings_lib
    from ridax.experiments import reproduce

    if args.seeds < 8:
        raise UsageError(f"--seeds: the claims' tests need at least 8 seeds, got {args.seeds}")
    if args.walker_seeds < 0:
        raise UsageError(f"--walker-seeds: must be 0 or more, got {args.walker_seeds}")
    readings = readings_lib.parse(args.reading)
    started = time.perf_counter()

    def progress(message: str) -> None:
        if not args.no_progress:
            print(f"  [{time.perf_counter() - started:5.0f} s] {message}", file=sys.stderr, flush=True)

    print(f"ridax reproduce: chapter 7 over {args.seeds} seeds into {args.out}", flush=True)
    measured, rows = reproduce.write_report(
        args.out,
        seeds=args.seeds,
        readings=readings,
        progress=progress,
        with_sensitivity=not args.no_sensitivity,
        walker_seeds=args.walker_seeds,
    )
    holding = sum(c["holds"] for c in measured["claims"])
    print(
        f"{holding} of {len(measured['claims'])} claims hold; objective {measured['objective']:.3f}; "
        f"{len(rows)} alternative readings measured; wrote {args.out}/report.md, report.json and "
        f"{len(reproduce.FIGURES)} figures ({time.perf_counter() - started:.0f} s)"
    )
    return 0


def cmd_playback(args) -> int:
    from ridax.io import files as _io
    from ridax.views import playback
    from ridax.io import telemetry

    if len(args.files) > 2:
        raise UsageError(f"playback: one or two telemetry files, got {len(args.files)}")
    if args.max_frames < 1:
        raise UsageError(f"--max-frames: must be at least 1, got {args.max_frames}")
    if not (args.fps > 0 and np.isfinite(args.fps)):
        raise UsageError(f"--fps: must be a positive number, got {args.fps}")
    out = playback.check_image_path(args.out)
    _io.check_output_file(out, "--out")
    recordings = [telemetry.load(path) for path in args.files]
    seed = int(recordings[0].seeds[0]) if args.seed is None else args.seed
    for recording in recordings:
        recording.index(seed)  # a seed not recorded: one line, before drawing
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise UsageError(f"--out: cannot make the folder {out.parent} ({error.strerror or error})") from None
    if not os.access(out.parent, os.W_OK | os.X_OK):
        raise UsageError(f"--out: {out.parent} is not writable")
    playback.save_recording(out, recordings, seed, fps=args.fps, max_frames=args.max_frames)
    labels = " and ".join(r.label for r in recordings)
    print(f"wrote {out} ({labels}, seed {seed}, {recordings[0].steps(seed)['winner'].shape[0]} steps)")
    return 0


def _progress(header: str, bar: bool = False):
    """A progress callback for the reports: prints `header` before the first message; ``bar``:
    each run shows a progress bar on stderr too."""
    printed = []

    def progress(message: str) -> None:
        if not printed:
            print(header, flush=True)
            printed.append(True)
        print(f"  {message}", flush=True)

    progress.bar = bar
    return progress


def _history(args, earlier=()):
    """What this run's DAs were trained on, for --save-da: the `earlier` phases, then this run."""
    if args.task == "task4":
        return [{"task": "task4-training", "steps": args.steps - args.performance_steps}]
    return list(earlier) + [{"task": args.task, "steps": args.steps}]


def cmd_light_task(args) -> int:
    from ridax.io import files as _io
    from ridax.runner import engine
    from ridax.experiments import reports
    from ridax.experiments import tasks as tasks_lib
    from ridax.worlds.grid import arena as arena_lib

    arena = arena_lib.load(args.arena) if args.arena else arena_lib.thesis()
    seeds = engine.seeds_array(args.seeds)
    _check_output_paths(args)
    load, loaded_history = None, []
    if args.load_da:
        if args.task == "task4":
            raise UsageError("--load-da: task4 trains its own instructor and apprentice")
        if args.own_history:
            raise UsageError(
                "--load-da: a checkpoint holds one set of task-2 DAs; it cannot give each "
                "vehicle its own history (--own-history)"
            )
        path = args.load_da
        load = lambda config: reports.load_da(path, config, seeds)[0]  # noqa: E731
        loaded_history = reports.load_da(path, reports.REPORTS_CONFIG[args.task](arena, args.readings), seeds)[1].get(
            "history", []
        )
    elif args.task == "task3":
        loaded_history = [{"task": "task2", "steps": tasks_lib.TASK3_PRETRAIN_STEPS}]
    teacher, teacher_history = None, None
    if args.load_teacher:
        lesson = tasks_lib.task2 if args.readings.teacher == "task2" else tasks_lib.task1
        teacher, metadata = reports.load_da(
            args.load_teacher, lesson(arena=arena, readings=args.readings), seeds, "--load-teacher"
        )
        teacher_history = metadata.get("history", [])
    kwargs = {"steps": args.steps} if args.task in ("task2", "task3") else {}
    if args.task == "task2" and args.leg_steps is not None:
        kwargs["leg_steps"] = args.leg_steps
    if args.task == "task4":
        kwargs = {"training_steps": args.steps - args.performance_steps, "performance_steps": args.performance_steps}
    report_kwargs = {"instructor": teacher} if teacher is not None else {}
    report_kwargs["readings"] = args.readings
    if args.jog is not None:
        kwargs["jog"] = args.jog
    if args.reinforce is not None:
        kwargs["reinforce"] = args.reinforce
    if args.own_history:
        kwargs["own_history"] = True
    header = f"ridax run {args.task}: {len(seeds)} seeds, arena {arena.name!r}"
    if args.load_da:
        header += f"; DAs from {args.load_da} ({reports.describe_history(loaded_history)})"
    if args.load_teacher:
        header += f"; instructor from {args.load_teacher} ({reports.describe_history(teacher_history)})"
    from ridax.io.telemetry import Recorder

    progress = _progress(header, bar=not args.no_progress)
    progress.recorder = Recorder(args.record) if args.record else None
    lines, summary, results = reports.REPORTS[tasks_lib.task(args.task).report](
        seeds, arena, load, progress=progress, **kwargs, **report_kwargs
    )
    print("\n".join(lines))
    summary["run"] = {
        "task": args.task,
        "seeds": args.seeds,
        "arena": arena.name,
        "load_da": args.load_da,
        "load_teacher": args.load_teacher,
        "versions": versions(),
        "readings": dataclasses.asdict(args.readings),
        **kwargs,
    }
    if args.save_da:
        config = reports.REPORTS_CONFIG[args.task](arena, args.readings)
        first_label = next(iter(results))
        history = _history(args, loaded_history)
        reports.save_da(args.save_da, config, results[first_label], history)
        print(f"wrote {args.save_da} (the {first_label} vehicle's DAs: {reports.describe_history(history)})")
    if args.out:
        from ridax.views.plots import plot_learning_curves

        out = Path(args.out)
        with _io.staged_directory(out) as stage:
            _io.atomic_write(stage / "summary.json", lambda f: f.write(json.dumps(summary, indent=2).encode()))
            for label, result in results.items():
                _write_vehicle(stage, label, arena, result)
            for name, (curves, ylabel, title) in reports.figures(args.task, results).items():
                plot_learning_curves(curves, stage / name, ylabel=ylabel, title=f"{title}, {len(seeds)} seeds")
            if progress.recorder is not None:
                progress.recorder.write(stage)
        print(
            f"wrote {out}/summary.json, per-seed arrays (.npz), GIFs and "
            f"{', '.join(reports.figures(args.task, results))}"
        )
    return 0


def cmd_run(args) -> int:
    import ridax
    from ridax.experiments import tasks as tasks_lib

    for flag, value, allowed in (
        ("--jog", args.jog, ("task2", "task3")),
        ("--reinforce", args.reinforce, ("task3",)),
        ("--own-history", args.own_history or None, ("task3",)),
        ("--leg-steps", args.leg_steps, ("task2",)),
        ("--performance-steps", args.performance_steps, ("task4",)),
        ("--load-teacher", args.load_teacher, ("task4",)),
        ("--sustain", args.sustain, ("task0", "task1")),
        ("--no-ri", args.no_ri or None, ("task0", "task1")),
        ("--learner", args.learner, ("task1",)),
        ("--fault", args.fault or None, ("task0", "task1")),
    ):
        if value is not None and args.task not in allowed:
            raise UsageError(f"{flag}: only for {' and '.join(allowed)}, not {args.task}")
    if args.seeds < 1:
        raise UsageError(f"--seeds: must be at least 1, got {args.seeds}")
    args.record = _record_arg(args)
    from ridax.experiments import readings as readings_lib

    args.readings = readings_lib.parse(args.reading)
    if args.no_ri and args.sustain is not None:
        raise UsageError("--sustain: with --no-ri there is no collision RI to keep control")
    if args.sustain is None:
        args.sustain = 1
    if args.task == "task2" and args.leg_steps is not None and args.leg_steps < 1:
        raise UsageError(f"--leg-steps: must be at least 1, got {args.leg_steps}")
    if args.steps is None:
        args.steps = {
            "task2": len(tasks_lib.TABLE_7_1_STARTS) * (args.leg_steps or tasks_lib.LEG_STEPS),
            "task4": tasks_lib.TASK4_TRAINING_STEPS + tasks_lib.TASK4_PERFORMANCE_STEPS,
        }.get(args.task, 100)
    if args.steps < 1:
        raise UsageError(f"--steps: must be at least 1, got {args.steps}")
    if args.task == "task4":
        performance = tasks_lib.TASK4_PERFORMANCE_STEPS if args.performance_steps is None else args.performance_steps
        if performance < 1:
            raise UsageError(f"--performance-steps: must be at least 1, got {performance}")
        if performance >= args.steps:
            raise UsageError(
                f"--performance-steps: the performance phase ({performance} steps) must be shorter "
                f"than the run (--steps {args.steps}), which starts with the training phase"
            )
        args.performance_steps = performance
    if tasks_lib.task(args.task).report is not None:
        return cmd_light_task(args)
    from ridax.io.telemetry import Recorder

    recorder = Recorder(args.record) if args.record else None
    if args.task == "task0" and (args.save_da or args.load_da):
        raise UsageError(f"{'--save-da' if args.save_da else '--load-da'}: task0's vehicle has no learning DA")
    _check_output_paths(args)
    configs, not_run = _variant_configs(args)
    out = Path(args.out) if args.out else None
    from ridax.runner import engine as engine_lib
    from ridax.runner import faults as faults_lib

    for (
        _,
        config,
        _,
    ) in configs:  # too many seeds for this machine, a fault past the end: one line, before anything runs
        engine_lib.check_memory(config, args.seeds, args.steps)
        faults_lib.check_schedule(config, args.steps)
    for line in not_run:
        print(line, flush=True)
    learners, loaded_history = {}, []
    if args.load_da:
        from ridax.runner import engine
        from ridax.experiments import reports

        seeds = engine.seeds_array(args.seeds)
        for label, config, _ in configs:  # fails before any run
            if config.learner.name == "rrnn":
                learners[label], metadata = reports.load_da(args.load_da, config, seeds)
                loaded_history = metadata.get("history", [])

    runs, summaries = [], {}
    loaded = f"; DAs from {args.load_da} ({reports.describe_history(loaded_history)})" if args.load_da else ""
    need = sum(engine_lib.bytes_per_seed(config, args.steps) for _, config, _ in configs) * args.seeds
    print(
        f"ridax run {args.task}: {args.seeds} seeds x {args.steps} steps, arena {configs[0][1].arena.name!r}"
        f"{loaded} (about {_io.human_size(need)} of results)"
    )
    print("collisions per 100 steps, mean over seeds [95% CI]")
    print(f"{'vehicle':<9} {'whole run':<28} {'first third':<26} {'last third':<26} thesis (1 trial)")
    for label, config, thesis in configs:
        result = ridax.run(
            config, seeds=args.seeds, steps=args.steps, learner=learners.get(label), progress=not args.no_progress
        )
        if recorder is not None:
            recorder.add(label, config, np.arange(args.seeds), args.steps, learners.get(label))
        summary = _summary(result, args.steps)
        summary["thesis_collisions_per_100"] = thesis
        summaries[label] = summary
        runs.append((label, config, result))
        print(
            f"{label:<9} {_fmt(summary['collisions_per_100']):<28} {_fmt(summary['first_third_per_100']):<26} "
            f"{_fmt(summary['last_third_per_100']):<26} {thesis if thesis is not None else '-'}"
        )
        if summary["nonfinite_seeds"]:
            print(f"{'':<9} ({summary['nonfinite_seeds']} of {args.seeds} seeds' DAs went non-finite and are left out)")
        if summary["invalid_action_seeds"]:
            print(
                f"{'':<9} ({summary['invalid_action_seeds']} of {args.seeds} seeds took an action outside the "
                "world's range, stopped, and are left out)"
            )
    third = max(args.steps // 3, 1)
    da = {None: "RRNN", "perceptron": "perceptron"}.get(args.learner, str(args.learner).upper())
    legend = [f"{label}: {_VEHICLES[label].replace('RRNN', da)}" for label, _, _ in runs if label in _VEHICLES]
    print("; ".join(legend + [f"thirds: steps 1-{third} and {args.steps - third + 1}-{args.steps}"]) + ".")
    if args.save_da:
        from ridax.experiments import reports

        label, config, result = next((lab, c, r) for lab, c, r in runs if c.learner.name == "rrnn")
        history = _history(args, loaded_history)
        reports.save_da(args.save_da, config, result, history)
        print(f"wrote {args.save_da} (the {label} vehicle's DAs: {reports.describe_history(history)})")
    if out is not None:
        _write_outputs(out, args, runs, summaries, recorder)
        recorded = ", telemetry (.telemetry.npz)" if recorder is not None else ""
        print(f"wrote {out}/summary.json, per-seed arrays (.npz){recorded}, GIFs and collisions_per_10.png")
    return 0


def cmd_compare(args) -> int:
    from ridax.experiments import compare as compare_lib
    from ridax.experiments import tasks as tasks_lib

    if args.tasks and args.sweeps:
        raise UsageError("compare: give task names or --sweeps, not both")
    if not args.tasks and not args.sweeps:
        raise UsageError("compare: give two or more task names, or --sweeps DIR [DIR ...]")
    if args.reps < 1:
        raise UsageError(f"--reps: must be at least 1, got {args.reps}")
    if args.reps > compare_lib.MAX_REPS:
        raise UsageError(f"--reps: at most {compare_lib.MAX_REPS} bootstrap resamples, got {args.reps}")
    if args.seed < 0:
        raise UsageError(f"--seed: must be non-negative, got {args.seed}")
    if args.window_bins is not None and args.window_bins < 1:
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
        from ridax.experiments import readings as readings_lib

        readings = readings_lib.parse(args.reading)
        configs = [  # unknown names fail here
            tasks_lib.with_learner(tasks_lib.task(name).config(readings=readings), args.learner) for name in args.tasks
        ]
        if args.seeds < 2:
            raise UsageError(f"--seeds: need at least 2 seeds to compare, got {args.seeds}")
        if args.steps is None:
            lengths = {name: config.protocol_steps for name, config in zip(args.tasks, configs)}
            if len(set(lengths.values())) > 1:
                raise UsageError(
                    "--steps: the tasks run for different lengths ("
                    + ", ".join(f"{k} {v}" for k, v in lengths.items())
                    + "); give --steps to compare them over the same steps"
                )
            args.steps = next(iter(lengths.values()))
        if args.steps < 1:
            raise UsageError(f"--steps: must be at least 1, got {args.steps}")
        if args.baseline is not None and args.baseline not in args.tasks:
            raise UsageError(f"--baseline: {args.baseline!r} is not one of the tasks ({', '.join(args.tasks)})")
        bin_steps = configs[0].bin_steps
        bins = -(-args.steps // bin_steps)
        if args.window_bins is not None and args.window_bins > bins:  # refused before the runs, not after
            raise UsageError(
                f"--window-bins: {args.window_bins} bins ({args.window_bins * bin_steps} steps) is longer than the "
                f"run's {bins} bins; the criterion could never be reached"
            )
        from ridax.runner import engine

        for config in configs:  # too many seeds for this machine: one line, before anything runs
            engine.check_memory(config, args.seeds, args.steps, "bins")
        need = sum(engine.bytes_per_seed(c, args.steps, "bins") for c in configs) * args.seeds
        print(
            f"ridax compare: running {', '.join(args.tasks)}: {args.seeds} seeds x {args.steps} steps "
            f"(about {_io.human_size(need)} of results)",
            flush=True,
        )
        variants = compare_lib.variants_from_run(
            args.tasks, args.seeds, args.steps, progress=not args.no_progress, readings=readings, learner=args.learner
        )
        source = "runs"
    report = compare_lib.compare_variants(
        variants,
        bin_steps=bin_steps,
        window_bins=args.window_bins,
        reps=args.reps,
        seed=args.seed,
        baseline=args.baseline,
    )
    print(compare_lib.format_table(report), flush=True)  # shown before writing, so never lost
    if out is not None:
        compare_lib.write_or_keep(report, variants, out)
        print(
            f"wrote {out}/report.md, results.csv, results.json and the plots "
            f"({', '.join(compare_lib.FILES[3:])}; {source})"
        )
    return 0


def _int_arg(flag: str, text, lo: int | None = 1):
    if text is None:
        return None
    try:
        value = int(str(text).strip().replace("_", ""), 10)
    except ValueError:
        raise UsageError(f"{flag}: expected an integer, got {text!r}") from None
    if lo is not None and value < lo:
        raise UsageError(f"{flag}: must be at least {lo}, got {value}")
    return value


def _grid_arg(items) -> dict:
    grid = {}
    for item in items:
        name, eq, values = item.partition("=")
        name = name.strip()
        if not eq or not name:
            raise UsageError(f"--grid: expected NAME=V1,V2,..., got {item!r}")
        if name in grid:
            raise UsageError(f"--grid: {name} given twice")
        parts = [v.strip() for v in values.split(",")]
        if not values.strip() or any(not v for v in parts):
            raise UsageError(f"--grid {name}: empty value in {values!r}")
        grid[name] = parts
    return grid


def cmd_sweep(args) -> int:
    from ridax.experiments import sweep as sweep_lib
    from ridax.experiments import tasks as tasks_lib

    tasks_lib.task(args.task)  # unknown names fail here (building the config would start JAX's backend)
    seeds, steps = _int_arg("--seeds", args.seeds), _int_arg("--steps", args.steps)
    chunk_seeds, devices = _int_arg("--chunk-seeds", args.chunk_seeds), _int_arg("--devices", args.devices)
    grid = _grid_arg(args.grid)
    explicit = [args.coordinator, args.num_processes, args.process_id]
    if any(v is not None for v in explicit) or args.distributed:
        kwargs = {}
        if any(v is not None for v in explicit):
            if any(v is None for v in explicit):
                raise UsageError("--coordinator, --num-processes and --process-id go together")
            n = _int_arg("--num-processes", args.num_processes)
            pid = _int_arg("--process-id", args.process_id, lo=0)
            if pid >= n:
                raise UsageError(f"--process-id: must be below --num-processes ({n}), got {pid}")
            kwargs = dict(coordinator_address=args.coordinator, num_processes=n, process_id=pid)
        import jax
        from jax._src import xla_bridge

        if xla_bridge.backends_are_initialized():
            raise UsageError(
                "--distributed: the XLA backend was started while importing ridax, and "
                "jax.distributed.initialize() must come first; call jax.distributed.initialize() "
                "and then ridax.sweep(...) from Python (README, 'On a GPU cluster or a TPU pod')"
            )
        jax.distributed.initialize(**kwargs)
    task = _with_faults(tasks_lib.get(args.task), _parse_faults(args.fault)) if args.fault else args.task
    try:
        result = sweep_lib.sweep(
            task,
            seeds,
            steps,
            grid=grid,
            out=args.out,
            chunk_seeds=chunk_seeds,
            progress=not args.no_progress,
            devices=devices,
            repair=args.repair,
            allow_version_change=args.allow_version_change,
        )
    except (KeyboardInterrupt, ValueError) as error:
        # An interrupt inside a file write can surface as the writer's ValueError ("I/O
        # operation on closed file") with the KeyboardInterrupt as its context.
        if isinstance(error, ValueError) and not isinstance(error.__context__, KeyboardInterrupt):
            raise
        print(
            f"ridax sweep: interrupted; the chunks stored in {args.out} are kept: rerun the same command to resume",
            file=sys.stderr,
        )
        return _interrupt_status(error if isinstance(error, KeyboardInterrupt) else error.__context__)
    import jax

    if jax.process_index() != 0:
        return 0
    from ridax.experiments.stats import mean_ci

    totals = result.totals()
    healthy = np.ones(totals.shape, bool)  # a DA gone NaN or inf, or an action out of range: left out
    for field in ("nonfinite_at", "invalid_action_at"):
        if field in result.fields:
            healthy &= result.load([field])[field] < 0
    print(
        f"ridax sweep {args.task}: {seeds} seeds x {steps} steps x {len(result.points)} grid point(s) "
        f"in {result.directory}"
    )
    print(f"{'grid point':<48} collisions/100 steps [95% CI]   left out (non-finite DA, invalid action)")
    for point, total, ok in zip(result.points, totals, healthy):
        label = ", ".join(f"{k}={v}" for k, v in point.items()) or "(defaults)"
        if ok.sum() == 0:
            print(f"{label:<48} {'-':>24}   {int((~ok).sum())} of {ok.size}: all")
            continue
        mean, lo, hi = mean_ci(total[ok].astype(np.float64) * 100.0 / steps)
        print(f"{label:<48} {mean:7.2f} [{lo:7.2f}, {hi:7.2f}]   {int((~ok).sum())} of {ok.size}")
    return 0


def cmd_walker(args) -> int:
    from ridax.cli import walker as walker_command

    return walker_command.run(args)


def _warning_line(message, category, filename, lineno, file=None, line=None):
    print(f"ridax: warning: {message}", file=sys.stderr)


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP, raised where the process is, so it unwinds as Ctrl-C does: staged
    outputs are dropped, stored sweep chunks kept. ``status``: 128 + the signal's number."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.status = 128 + int(signum)


def _raise_terminated(signum, frame):
    raise Terminated(signum)


def _interrupt_status(error: KeyboardInterrupt) -> int:
    """The exit status of an interrupt: 130 for Ctrl-C, 143 for SIGTERM, 129 for SIGHUP."""
    return error.status if isinstance(error, Terminated) else 130


#: The path arguments: an empty one would be the current folder (or no file), never what was meant.
_PATH_ARGS = ("out", "arena", "save_da", "load_da", "load_teacher", "sweeps")


def _check_paths(args) -> None:
    for name in _PATH_ARGS:
        value = getattr(args, name, None)
        for path in value if isinstance(value, list) else [value]:
            if path is not None and not str(path).strip():
                raise UsageError(f"--{name.replace('_', '-')}: an empty path; give a file or folder")


def main(argv=None) -> int:
    import signal
    import threading
    import warnings

    if threading.current_thread() is threading.main_thread():  # signal handlers live on the main thread
        for signum in (signal.SIGTERM, signal.SIGHUP):
            signal.signal(signum, _raise_terminated)
    try:
        from ridax import _env

        _env.check()  # XLA_FLAGS / JAX_PLATFORMS, before anything imports jax (XLA aborts on a bad flag)
        args = _parser().parse_args(argv)
    except ValueError as error:
        print(f"ridax: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as error:  # while importing, before anything ran
        print("ridax: interrupted", file=sys.stderr)
        return _interrupt_status(error)
    warnings.showwarning = _warning_line  # a known-divergent setting is one line on stderr
    try:
        _check_paths(args)
        if getattr(args, "out", None) and args.command != "playback":  # a folder, before anything is computed
            _io.check_output_dir(args.out)
        commands = {
            "run": cmd_run,
            "compare": cmd_compare,
            "sweep": cmd_sweep,
            "walker": cmd_walker,
            "playback": cmd_playback,
            "reproduce": cmd_reproduce,
        }
        return commands[args.command](args)
    except ValueError as error:  # configuration and input errors, raised before compiling
        print(f"ridax: error: {error}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `ridax run ... | head`: the reader left; say nothing more
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1
    except KeyboardInterrupt as error:  # outputs are staged and moved in only when complete
        print(f"ridax {args.command}: interrupted; no output was written", file=sys.stderr)
        return _interrupt_status(error)
    except MemoryError:
        print(
            f"ridax {args.command}: error: out of memory; use fewer seeds, or ridax sweep, which runs them in chunks",
            file=sys.stderr,
        )
        return 2
    except OSError as error:  # a full disk, a folder removed under us: nothing half-written is left
        from ridax.experiments.compare import ResultsKept

        if isinstance(error, ResultsKept):
            print(f"ridax {args.command}: error: {error.strerror}", file=sys.stderr)
            return 2
        where = f" ({error.filename})" if error.filename else ""
        print(f"ridax {args.command}: error: {error.strerror or error}{where}; no output was written", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
