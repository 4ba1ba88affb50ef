"""Vehicle-steps per second of the full task-1 step: the engine on one device, the engine
sharded over all local devices, and the plain NumPy loop (benchmarks/numpy_vehicle.py).

    python benchmarks/throughput.py                 # N = 1 .. 65536 arenas x 1000 steps
    python benchmarks/throughput.py --quick         # a smoke run: small sizes, few steps
    python benchmarks/throughput.py --sizes 1024,4096 --steps 500

One process sees one device count, so the sharded measurement runs this script again in a
subprocess with ``--devices D``, which sets ``XLA_FLAGS=--xla_force_host_platform_device_count=D``
before importing jax, and hands its numbers back as JSON on stdout.

Engine timings: ``ridax.make_run(config, steps, record="bins")`` is lowered and compiled
first (the compile column), then called on the compiled executable until ``repeats`` calls
or ``--budget`` seconds are spent, each timed with ``jax.block_until_ready``; the best call
counts. NumPy runs each size for as many of the steps as fit in ``--numpy-budget`` seconds
(at least ``--numpy-min-steps``), its measured rate is reported with the steps it ran, and a
size where even that would overrun is marked not run: nothing is extrapolated.

Results go to benchmarks/results/throughput.json (``--out``): machine information, per-size
numbers and the memory per arena (carried state; output of a "bins" run).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

from _machine import force_host_devices, loadavg, machine  # benchmarks/_machine.py: this script's own folder

HERE = Path(__file__).resolve().parent
FULL_SIZES = (1, 64, 1024, 4096, 16384, 65536)
QUICK_SIZES = (1, 64, 1024)


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="small sizes and few steps (a smoke run)")
    parser.add_argument("--sizes", type=str, default=None, help="comma-separated arena counts N")
    parser.add_argument("--steps", type=int, default=None, help="steps per run (default 1000, --quick 100)")
    parser.add_argument("--repeats", type=int, default=3, help="timed engine calls per size (best counts)")
    parser.add_argument("--budget", type=float, default=60.0, help="seconds of timed engine calls per size at most")
    parser.add_argument("--numpy-budget", type=float, default=5.0, help="seconds of NumPy loop per size at most")
    parser.add_argument("--numpy-min-steps", type=int, default=5)
    parser.add_argument("--no-numpy", action="store_true")
    parser.add_argument("--no-sharded", action="store_true")
    parser.add_argument(
        "--out",
        type=str,
        default=None,
        help="JSON path (default benchmarks/results/throughput.json; none with --quick)",
    )
    parser.add_argument(
        "--devices",
        type=int,
        default=None,
        help="internal: run only the sharded engine on this many host devices, print JSON",
    )
    args = parser.parse_args(argv)
    if args.sizes:
        args.sizes = tuple(int(s) for s in args.sizes.split(","))
    else:
        args.sizes = QUICK_SIZES if args.quick else FULL_SIZES
    if args.steps is None:
        args.steps = 100 if args.quick else 1000
    if args.quick:
        args.budget, args.numpy_budget = min(args.budget, 10.0), min(args.numpy_budget, 1.0)
    return args


ARGS = parse_args()
force_host_devices(ARGS.devices)  # must precede the first jax import

import jax  # noqa: E402
import numpy as np  # noqa: E402

import ridax  # noqa: E402
from ridax.devices import shard_seeds  # noqa: E402
from ridax.engine import make_vehicle  # noqa: E402

sys.path.insert(0, str(HERE))
import numpy_vehicle  # noqa: E402


def time_engine(config, steps, seeds, repeats, budget):
    """(compile_s, best_run_s, calls) for make_run(config, steps, "bins") on placed `seeds`."""
    params = config.params()
    run_fn = ridax.jit(ridax.make_run(config, steps, record="bins"))
    start = time.perf_counter()
    compiled = run_fn.lower(seeds, params).compile()
    compile_s = time.perf_counter() - start
    best, spent, calls = float("inf"), 0.0, 0
    while calls < max(repeats, 1) and (calls == 0 or spent < budget):
        start = time.perf_counter()
        jax.block_until_ready(compiled(seeds, params))
        elapsed = time.perf_counter() - start
        best, spent, calls = min(best, elapsed), spent + elapsed, calls + 1
    return compile_s, best, calls


def engine_rows(config, args, sharded: bool):
    rows = {}
    for n in args.sizes:
        host_seeds = np.arange(n, dtype=np.uint32)
        seeds = shard_seeds(host_seeds) if sharded else jax.device_put(host_seeds, jax.devices()[0])
        compile_s, best, calls = time_engine(config, args.steps, seeds, args.repeats, args.budget)
        rows[n] = dict(
            compile_s=compile_s,
            run_s=best,
            calls=calls,
            steps=args.steps,
            seeds_run=int(seeds.shape[0]),
            steps_per_s=n * args.steps / best,
        )
        print(
            f"  engine {'sharded' if sharded else '1-dev'} N={n}: {rows[n]['steps_per_s'] / 1e6:.3f} M steps/s "
            f"(best of {calls}, {best:.3f} s; compile {compile_s:.2f} s)",
            file=sys.stderr,
            flush=True,
        )
    return rows


def sharded_check(config, n=256, steps=50):
    """Do the sharded and the one-device runs of the same seeds give the same bins?"""
    a = ridax.run(config, seeds=n, steps=steps, record="bins")
    b = ridax.run(config, seeds=n, steps=steps, record="bins", devices=jax.devices()[:1])
    return bool(np.array_equal(np.asarray(a.collisions_per_bin), np.asarray(b.collisions_per_bin)))


def numpy_rows(config, args):
    rows, seeds_fit = {}, True
    for n in args.sizes:
        if not seeds_fit:
            rows[n] = dict(run=False, reason="a smaller size already needed more than the budget")
            continue
        seeds = np.arange(n, dtype=np.uint32)
        probe_steps = min(args.numpy_min_steps, args.steps)
        start = time.perf_counter()
        numpy_vehicle.run_numpy(config, seeds, probe_steps)
        probe_s = time.perf_counter() - start
        if probe_s > args.numpy_budget:
            rows[n] = dict(run=False, reason=f"{probe_steps} steps took {probe_s:.1f} s > budget {args.numpy_budget} s")
            seeds_fit = False
            continue
        steps = int(min(args.steps, max(probe_steps, args.numpy_budget / (probe_s / probe_steps))))
        start = time.perf_counter()
        numpy_vehicle.run_numpy(config, seeds, steps)
        elapsed = time.perf_counter() - start
        rows[n] = dict(run=True, steps=steps, run_s=elapsed, steps_per_s=n * steps / elapsed)
        print(
            f"  numpy N={n}: {rows[n]['steps_per_s'] / 1e6:.3f} M steps/s ({steps} steps, {elapsed:.2f} s)",
            file=sys.stderr,
            flush=True,
        )
    return rows


def memory(config, steps):
    """Bytes per arena: the carried VehicleState, and a "bins" run's outputs."""
    init, _ = make_vehicle(config)
    params = config.params()
    state = jax.eval_shape(init, jax.ShapeDtypeStruct((), np.uint32), params)
    state_bytes = sum(leaf.size * leaf.dtype.itemsize for leaf in jax.tree.leaves(state))
    result = jax.eval_shape(ridax.make_run(config, steps, record="bins"), jax.ShapeDtypeStruct((1,), np.uint32), params)
    out_bytes = sum(leaf.size * leaf.dtype.itemsize for leaf in jax.tree.leaves(result))
    bins_bytes = out_bytes - sum(leaf.size * leaf.dtype.itemsize for leaf in jax.tree.leaves(result.final))
    learner = {name: int(np.prod(leaf.shape)) * leaf.dtype.itemsize for name, leaf in vars(state.learner).items()}
    return dict(
        state_bytes_per_arena=int(state_bytes),
        learner_state_bytes=learner,
        bins_output_bytes_per_arena=int(bins_bytes),
        bins_output_bytes_per_arena_with_final_state=int(out_bytes),
        steps=steps,
    )


def run_sharded_subprocess(args, n_devices):
    command = [
        sys.executable,
        __file__,
        "--devices",
        str(n_devices),
        "--sizes",
        ",".join(map(str, args.sizes)),
        "--steps",
        str(args.steps),
        "--repeats",
        str(args.repeats),
        "--budget",
        str(args.budget),
    ]
    done = subprocess.run(command, stdout=subprocess.PIPE, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def fmt_rate(rate):
    return "not run" if rate is None else f"{rate / 1e6:.3f} M"


def table(report):
    lines = []
    header = (
        "N",
        "engine 1-dev steps/s",
        "engine sharded steps/s",
        "NumPy steps/s",
        "engine/NumPy",
        "sharded/1-dev",
        "compile s (1-dev / sharded)",
    )
    rows = []
    for row in report["sizes"]:
        one, sh, npy = row["engine_1dev"], row.get("engine_sharded"), row.get("numpy")
        np_rate = npy["steps_per_s"] if npy and npy.get("run") else None
        rows.append(
            (
                str(row["N"]),
                fmt_rate(one["steps_per_s"]),
                fmt_rate(sh["steps_per_s"] if sh else None),
                fmt_rate(np_rate) + (f" ({npy['steps']} st)" if np_rate else ""),
                f"{one['steps_per_s'] / np_rate:.1f}x" if np_rate else "-",
                f"{sh['steps_per_s'] / one['steps_per_s']:.2f}" if sh else "-",
                f"{one['compile_s']:.2f}" + (f" / {sh['compile_s']:.2f}" if sh else ""),
            )
        )
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    lines.append("  ".join(h.rjust(w) for h, w in zip(header, widths)))
    lines.extend("  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in rows)
    mem, mach = report["memory"], report["machine"]
    lines.append("")
    lines.append(
        f"steps per run: {report['steps']} (engine); NumPy steps in brackets. "
        f"Sharded: {report.get('sharded_devices', '-')} host devices "
        f"(results equal to one device: {report.get('sharded_equals_one_device', '-')})."
    )
    lines.append(
        f"memory per arena: carried state {mem['state_bytes_per_arena']} B "
        f"(learner {sum(mem['learner_state_bytes'].values())} B: "
        + ", ".join(f"{k} {v}" for k, v in mem["learner_state_bytes"].items())
        + f"); 'bins' output {mem['bins_output_bytes_per_arena']} B per {mem['steps']} steps "
        f"({mem['bins_output_bytes_per_arena_with_final_state']} B with the final state)"
    )
    lines.append(
        f"machine: {mach['cpu_model']}, {mach['cpu_count']} cores; jax {mach['jax']} ({mach['backend']}); "
        f"load average before/after {report['loadavg_before']} / {report['loadavg_after']}"
    )
    return "\n".join(lines)


def main(args):
    config = ridax.tasks.task1()
    if args.devices is not None:
        rows = engine_rows(config, args, sharded=True)
        print(
            json.dumps(
                dict(
                    devices=jax.device_count(),
                    rows={str(k): v for k, v in rows.items()},
                    sharded_equals_one_device=sharded_check(config),
                )
            )
        )
        return
    report = dict(
        benchmark="task-1 vehicle steps per second",
        config=config.name,
        steps=args.steps,
        quick=args.quick,
        machine=machine(),
        loadavg_before=loadavg(),
        memory=memory(config, args.steps),
    )
    print(f"engine on {jax.device_count()} device ({jax.devices()[0].platform}), {args.steps} steps", file=sys.stderr)
    one = engine_rows(config, args, sharded=False)
    sharded = None
    if not args.no_sharded:
        n_devices = max(os.cpu_count() or 1, 2)
        print(f"engine sharded over {n_devices} host devices (subprocess)", file=sys.stderr, flush=True)
        child = run_sharded_subprocess(args, n_devices)
        sharded = {int(k): v for k, v in child["rows"].items()}
        report.update(sharded_devices=child["devices"], sharded_equals_one_device=child["sharded_equals_one_device"])
    numpy_result = None
    if not args.no_numpy:
        print("NumPy loop", file=sys.stderr, flush=True)
        numpy_result = numpy_rows(config, args)
    report["loadavg_after"] = loadavg()
    report["sizes"] = [
        dict(
            N=n,
            engine_1dev=one[n],
            engine_sharded=sharded[n] if sharded else None,
            numpy=numpy_result[n] if numpy_result else None,
        )
        for n in args.sizes
    ]
    text = table(report)
    print(text)
    out = args.out or (None if args.quick else str(HERE / "results" / "throughput.json"))
    if out:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        report["table"] = text
        Path(out).write_text(json.dumps(report, indent=2) + "\n")
        print(f"\nwrote {out}")


if __name__ == "__main__":
    main(ARGS)
