"""Vehicle-steps per second of the full task-1 step: the engine vs a NumPy loop, side by side.

    python benchmarks/throughput.py                  # N = 1 .. 65536 arenas x 1000 steps
    python benchmarks/throughput.py --quick          # a smoke run

For each N: the engine on one device (compile time separate, run time with
block_until_ready, best of --repeats), the engine with the seed axis sharded over forced
host devices (a subprocess with XLA_FLAGS=--xla_force_host_platform_device_count=D), and
the plain NumPy per-step loop of benchmarks/numpy_vehicle.py (only where it takes seconds;
not run elsewhere, nothing extrapolated). Prints a table; writes benchmarks/results/throughput.json.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _engine(sizes, steps, repeats):
    import jax
    import numpy as np

    import ridax
    from ridax import engine

    config = ridax.tasks.task1()
    params = config.params()
    rows = {}
    for n in sizes:
        fn = ridax.make_run(config, steps, "bins")
        seeds = np.arange(n, dtype=np.uint32)
        placed = engine.shard_seeds(seeds) if jax.local_device_count() > 1 else jax.device_put(seeds)
        start = time.perf_counter()
        compiled = fn.lower(placed, params).compile()
        compile_s = time.perf_counter() - start
        jax.block_until_ready(compiled(placed, params))
        best = float("inf")
        for _ in range(repeats):
            start = time.perf_counter()
            jax.block_until_ready(compiled(placed, params))
            best = min(best, time.perf_counter() - start)
        rows[n] = {"steps_per_s": n * steps / best, "run_s": best, "compile_s": compile_s}
    state = jax.eval_shape(lambda s: engine.make_vehicle(config)[0](s, params), jax.ShapeDtypeStruct((), np.uint32))
    state_bytes = sum(leaf.size * leaf.dtype.itemsize for leaf in jax.tree.leaves(state))
    bins = -(-steps // config.bin_steps)
    out_bytes = bins * (4 * (3 + len(config.reflexes) + 1)) + state_bytes
    return {"rows": rows, "state_bytes_per_arena": int(state_bytes), "bins_output_bytes_per_arena": int(out_bytes),
            "devices": jax.local_device_count(), "jax": jax.__version__}


def _numpy(sizes, steps, budget_s):
    import numpy as np

    import ridax

    spec = importlib.util.spec_from_file_location("numpy_vehicle", HERE / "numpy_vehicle.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    config = ridax.tasks.task1()
    rows = {}
    for n in sizes:
        probe_steps = min(steps, 20)
        start = time.perf_counter()
        module.run_numpy(config, np.arange(n), probe_steps)
        probe = time.perf_counter() - start
        if probe / probe_steps * steps > budget_s:
            run_steps = max(probe_steps, int(budget_s / (probe / probe_steps)))
        else:
            run_steps = steps
        start = time.perf_counter()
        module.run_numpy(config, np.arange(n), run_steps)
        elapsed = time.perf_counter() - start
        rows[n] = {"steps_per_s": n * run_steps / elapsed, "steps_run": run_steps}
        if elapsed > budget_s:
            break
    return rows


def _cpu_model():
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="1,64,1024,4096,16384,65536")
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--devices", type=int, default=2, help="forced host devices for the sharded run")
    parser.add_argument("--numpy-budget", type=float, default=8.0, help="seconds per NumPy measurement at most")
    parser.add_argument("--quick", action="store_true", help="N = 1, 64, 1024 x 100 steps")
    parser.add_argument("--engine-only", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--out", default=str(HERE / "results" / "throughput.json"))
    args = parser.parse_args()
    if args.quick:
        args.sizes, args.steps, args.repeats = "1,64,1024", 100, 2
    sizes = [int(s) for s in args.sizes.split(",")]

    if args.engine_only:  # the sharded measurement, in its own process
        print(json.dumps(_engine(sizes, args.steps, args.repeats)))
        return

    one = _engine(sizes, args.steps, args.repeats)
    env = dict(os.environ, XLA_FLAGS=f"--xla_force_host_platform_device_count={args.devices}")
    child = subprocess.run(
        [sys.executable, __file__, "--engine-only", "--sizes", args.sizes, "--steps", str(args.steps),
         "--repeats", str(args.repeats)], env=env, capture_output=True, text=True, check=True)
    sharded = json.loads(child.stdout.strip().splitlines()[-1])
    numpy_rows = _numpy(sizes, args.steps, args.numpy_budget)

    header = f"{'N':>6} {'engine 1 dev':>14} {'sharded ' + str(args.devices) + ' dev':>14} {'NumPy loop':>12} " \
             f"{'engine/NumPy':>12} {'sharded/1dev':>12} {'compile s':>9}"
    print(f"task-1 vehicle-steps per second, {args.steps} steps, {_cpu_model()}, {os.cpu_count()} cores, jax {one['jax']}")
    print(header)
    table = []
    for n in sizes:
        e1 = one["rows"][n]["steps_per_s"]
        es = sharded["rows"][str(n)]["steps_per_s"]
        npy = numpy_rows.get(n, {}).get("steps_per_s")
        row = {"N": n, "engine_1dev": e1, "engine_sharded": es, "numpy": npy,
               "engine_over_numpy": (max(e1, es) / npy) if npy else None, "sharded_over_1dev": es / e1,
               "compile_s": one["rows"][n]["compile_s"], "numpy_steps_run": numpy_rows.get(n, {}).get("steps_run")}
        table.append(row)
        fmt = lambda x, w: f"{x:>{w}.3g}" if x is not None else f"{'not run':>{w}}"  # noqa: E731
        print(f"{n:>6} {fmt(e1, 14)} {fmt(es, 14)} {fmt(npy, 12)} {fmt(row['engine_over_numpy'], 12)} "
              f"{fmt(row['sharded_over_1dev'], 12)} {row['compile_s']:>9.2f}")
    print(f"memory: {one['state_bytes_per_arena']} bytes of carried state per arena; "
          f"{one['bins_output_bytes_per_arena']} bytes of output per arena with record='bins'")
    record = {"machine": {"cpu": _cpu_model(), "cores": os.cpu_count(), "platform": platform.platform()},
              "jax": one["jax"], "steps": args.steps, "repeats": args.repeats, "sharded_devices": args.devices,
              "table": table, "state_bytes_per_arena": one["state_bytes_per_arena"],
              "bins_output_bytes_per_arena": one["bins_output_bytes_per_arena"]}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(record, indent=2))
    os.replace(tmp, out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
