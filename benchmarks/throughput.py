"""Vehicle-steps per second of the full task-1 step (or another task's, ``--config``): the
engine on one device, the engine sharded over all local devices, the streaming ceiling of
its carried state, gymnax FourRooms's bare env step, and the plain NumPy loop
(benchmarks/numpy_vehicle.py), all in one run.

    python benchmarks/throughput.py                 # N = 1 .. 65536 arenas x 1000 steps
    python benchmarks/throughput.py --quick         # a smoke run: small sizes, few steps
    python benchmarks/throughput.py --sizes 1024,4096 --steps 500 --markdown table.md

One process sees one device count, so the sharded measurement runs this script again in a
subprocess with ``--devices D``, which sets ``XLA_FLAGS=--xla_force_host_platform_device_count=D``
before importing jax, and hands its numbers back as JSON on stdout.

Engine timings: ``ridax.make_run(config, steps, record="bins")`` is lowered and compiled
first (the compile column), then called on the compiled executable until ``repeats`` calls
or ``--budget`` seconds are spent, each timed with ``jax.block_until_ready``; the best call
counts. The ceiling and gymnax are timed the same way.

Bytes per vehicle-step, by design (from the engine, per leaf, in the JSON): the carried
VehicleState (``jax.eval_shape`` of ``make_vehicle(config)[0]``, every leaf) read once and
written once, plus what the "bins" path writes: each step's StepRecord (every leaf, written
once into the bin's stacked records; the bin reduction's re-read of it is not counted) and
the BinRecord outputs (``Result.*_per_bin``) once per ``bin_steps`` steps. Outputs written
once per run (the final state, seeds, ...) are listed but not counted per step.

Ceiling (benchmarks/ceiling.py): a pytree with the carried state's exact leaf shapes and
dtypes, vmapped over N, scanned in the engine's scan structure (read off its jaxpr: bins of
``bin_steps`` steps, the engine's unroll) with one elementwise update per leaf, jitted with
``ridax.jit``. At unroll 2 XLA fuses the two unrolled steps' updates into one pass over the
state, so that kernel streams half the bytes per step; the strict ceiling (inner unroll 1,
the state materialised every step) streams all of them, and both are reported.

NumPy runs each size for as many of the steps as fit in ``--numpy-budget`` seconds (at least
``--numpy-min-steps``), its measured rate is reported with the steps it ran, and a size where
even that would overrun is marked not run: nothing is extrapolated. Its N=1 rate is the
per-vehicle loop's.

Results go to benchmarks/results/throughput.json (``--out``): machine information, per-size
numbers, the bytes per step and the memory per arena; a markdown table on stdout
(``--markdown PATH`` writes it to a file too).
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
FULL_SIZES = (1, 1024, 4096, 16384, 65536)
QUICK_SIZES = (1, 64, 1024)
CONFIGS = ("task0", "task1", "task2", "task3", "task4")
GYMNAX_ENV = "FourRooms-misc"
GYMNAX_N = 16384


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="small sizes and few steps (a smoke run)")
    parser.add_argument("--sizes", type=str, default=None, help="comma-separated arena counts N")
    parser.add_argument("--steps", type=int, default=None, help="steps per run (default 1000, --quick 100)")
    parser.add_argument("--config", choices=CONFIGS, default="task1", help="the vehicle: ridax.tasks.<NAME>()")
    parser.add_argument("--repeats", type=int, default=3, help="timed calls per size (best counts)")
    parser.add_argument("--budget", type=float, default=60.0, help="seconds of timed calls per size at most")
    parser.add_argument("--numpy-budget", type=float, default=5.0, help="seconds of NumPy loop per size at most")
    parser.add_argument("--numpy-min-steps", type=int, default=5)
    parser.add_argument("--no-numpy", action="store_true")
    parser.add_argument("--no-sharded", action="store_true")
    parser.add_argument("--no-ceiling", action="store_true", help="skip the streaming-ceiling kernels")
    parser.add_argument("--no-gymnax", action="store_true", help="skip gymnax FourRooms")
    parser.add_argument(
        "--gymnax-n", type=int, default=None, help=f"gymnax envs (default {GYMNAX_N}; --quick: the largest size)"
    )
    parser.add_argument("--markdown", type=str, default=None, help="also write the markdown table to this path")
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
    if args.gymnax_n is None:
        args.gymnax_n = max(args.sizes) if args.quick else GYMNAX_N
    if args.quick:
        args.budget, args.numpy_budget = min(args.budget, 10.0), min(args.numpy_budget, 1.0)
    return args


ARGS = parse_args()
force_host_devices(ARGS.devices)  # must precede the first jax import

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import ridax  # noqa: E402
from ridax.runner.devices import shard_seeds  # noqa: E402

sys.path.insert(0, str(HERE))
import ceiling  # noqa: E402
import numpy_vehicle  # noqa: E402


def get_config(name):
    return getattr(ridax.tasks, name)()


def engine_rows(config, args, sharded: bool):
    rows = {}
    params = config.params()
    run_fn = ridax.jit(ridax.make_run(config, args.steps, record="bins"))
    for n in args.sizes:
        host_seeds = np.arange(n, dtype=np.uint32)
        seeds = shard_seeds(host_seeds) if sharded else jax.device_put(host_seeds, jax.devices()[0])
        compile_s, best, calls = ceiling.time_compiled(run_fn, (seeds, params), args.repeats, args.budget)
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


def run_rows(config, args):
    """``ridax.run(config, seeds=N, record="bins")`` as a user calls it: on one device, cut into
    cache-sized chunks beyond twice ``ridax.sweep``'s arenas per chunk, results back on the
    host. The first call compiles (not timed); the best of the next ``repeats`` counts."""
    rows = {}
    device = jax.devices()[:1]
    for n in args.sizes:
        jax.block_until_ready(ridax.run(config, seeds=n, steps=args.steps, record="bins", devices=device))
        best, calls, spent = float("inf"), 0, 0.0
        while calls < args.repeats and (calls == 0 or spent < args.budget):
            start = time.perf_counter()
            jax.block_until_ready(ridax.run(config, seeds=n, steps=args.steps, record="bins", devices=device))
            took = time.perf_counter() - start
            best, calls, spent = min(best, took), calls + 1, spent + took
        rows[n] = dict(run_s=best, calls=calls, steps_per_s=n * args.steps / best)
        print(f"  ridax.run 1-dev N={n}: {rows[n]['steps_per_s'] / 1e6:.3f} M steps/s", file=sys.stderr, flush=True)
    return rows


def ceiling_rows(config, args, structure):
    """{N: {"engine_unroll": row, "strict": row or None}}: the ceiling kernels, one device."""
    template = ceiling.state_template(config)
    state_bytes = ceiling.tree_bytes(template)
    variants = {"engine_unroll": structure}
    if structure["unroll"] != 1:
        variants["strict"] = dict(structure, unroll=1)
    scalars = (jnp.float32(1.0), jnp.float32(0.0))  # traced arguments: x * 1 + 0 keeps every value as it is
    rows = {}
    for n in args.sizes:
        seeds = jax.device_put(np.arange(n, dtype=np.uint32), jax.devices()[0])
        rows[n] = dict(engine_unroll=None, strict=None)
        for name, variant in variants.items():
            fn = ridax.jit(ceiling.make_ceiling(template, args.steps, variant))
            compile_s, best, calls = ceiling.time_compiled(fn, (seeds, *scalars), args.repeats, args.budget)
            rate = n * args.steps / best
            rows[n][name] = dict(
                unroll=variant["unroll"],
                compile_s=compile_s,
                run_s=best,
                calls=calls,
                steps_per_s=rate,
                state_gb_per_s_if_streamed_every_step=2 * state_bytes * rate / 1e9,
            )
            print(
                f"  ceiling ({name}, unroll {variant['unroll']}) N={n}: {rate / 1e6:.3f} M steps/s "
                f"(best of {calls}, {best:.3f} s; compile {compile_s:.2f} s; "
                f"{2 * state_bytes * rate / 1e9:.1f} GB/s if the state streamed every step)",
                file=sys.stderr,
                flush=True,
            )
    return rows


def gymnax_row(args):
    """gymnax FourRooms's bare env step under a uniform random policy: vmap over N envs, a
    lax.scan over the steps (gymnax's step auto-resets), random actions drawn inside the scan;
    jax.jit. The step's obs, reward and done flags are summed so none is dead code."""
    import gymnax

    env, env_params = gymnax.make(GYMNAX_ENV)
    n, steps = args.gymnax_n, args.steps
    step = jax.vmap(env.step, in_axes=(0, 0, 0, None))

    def rollout(key):
        key, reset_key = jax.random.split(key)
        _, state = jax.vmap(env.reset, in_axes=(0, None))(jax.random.split(reset_key, n), env_params)

        def body(carry, _):
            state, key, total = carry
            key, action_key, step_key = jax.random.split(key, 3)
            actions = jax.random.randint(action_key, (n,), 0, env.num_actions)
            # (obs, state, reward, done, info); gymnax >= 1.1: (obs, state, reward, terminated, truncated, info)
            obs, state, reward, *flags, _ = step(jax.random.split(step_key, n), state, actions, env_params)
            total = total + reward.sum() + obs.sum() + sum(flag.sum() for flag in flags)
            return (state, key, total), None

        (state, _, total), _ = jax.lax.scan(body, (state, key, jnp.float32(0)), None, length=steps)
        return state, total

    compile_s, best, calls = ceiling.time_compiled(jax.jit(rollout), (jax.random.key(0),), args.repeats, args.budget)
    row = dict(
        env=GYMNAX_ENV,
        policy="uniform random (jax.random inside the scan)",
        N=n,
        steps=steps,
        compile_s=compile_s,
        run_s=best,
        calls=calls,
        steps_per_s=n * steps / best,
    )
    print(
        f"  gymnax {GYMNAX_ENV} N={n}: {row['steps_per_s'] / 1e6:.3f} M steps/s "
        f"(best of {calls}, {best:.3f} s; compile {compile_s:.2f} s)",
        file=sys.stderr,
        flush=True,
    )
    return row


def sharded_check(config, n=256, steps=50):
    """Do the sharded and the one-device runs of the same seeds give the same bins?"""
    a = ridax.run(config, seeds=n, steps=steps, record="bins")
    b = ridax.run(config, seeds=n, steps=steps, record="bins", devices=jax.devices()[:1])
    return bool(np.array_equal(np.asarray(a.collisions_per_bin), np.asarray(b.collisions_per_bin)))


def numpy_rows(config, args):
    """{N: row} for N = 1 (the per-vehicle loop) and every size."""
    rows, seeds_fit = {}, True
    sizes = sorted({1, *args.sizes})
    for n in sizes:
        if not seeds_fit:
            rows[n] = dict(run=False, reason="a smaller size already needed more than the budget")
            continue
        seeds = np.arange(n, dtype=np.uint32)
        probe_steps = min(args.numpy_min_steps, args.steps)
        start = time.perf_counter()
        try:
            numpy_vehicle.run_numpy(config, seeds, probe_steps)
        except ValueError as error:  # a vehicle the NumPy loop does not implement
            return {m: dict(run=False, reason=str(error)) for m in sizes}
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


def step_bytes(config, steps, structure):
    """Bytes read and written per vehicle-step by design, with the per-leaf breakdown."""
    _, step = ridax.engine.make_vehicle(config)
    params = config.params()
    state = ceiling.state_template(config)
    record = jax.eval_shape(step, state, params)[1]
    result = jax.eval_shape(ridax.make_run(config, steps, record="bins"), jax.ShapeDtypeStruct((1,), np.uint32), params)
    per_bin, once = {}, {}
    for path, leaf in jax.tree_util.tree_flatten_with_path(result)[0]:
        key = jax.tree_util.keystr(path)
        entry = dict(leaf=key, shape=list(leaf.shape[1:]), dtype=str(np.dtype(leaf.dtype)))
        entry["bytes"] = ceiling.nbytes(jax.ShapeDtypeStruct(leaf.shape[1:], leaf.dtype))
        (per_bin if key.endswith("_per_bin") else once)[key] = entry
    state_b, record_b = ceiling.tree_bytes(state), ceiling.tree_bytes(record)
    bins_b = sum(e["bytes"] for e in per_bin.values())
    bins_per_step = bins_b / steps
    return dict(
        total_bytes_per_step=2 * state_b + record_b + bins_per_step,
        state_read_bytes=state_b,
        state_written_bytes=state_b,
        step_record_written_bytes=record_b,
        bin_record_written_bytes_per_step=bins_per_step,
        counted=(
            "carried VehicleState read once and written once per step; every StepRecord leaf written once per "
            "step (into the bin's stacked records; the bin reduction's re-read not counted); the *_per_bin "
            f"outputs ({bins_b} B per run of {steps} steps) spread over the steps. Outputs written once per run "
            "(run_outputs_once) are not counted."
        ),
        state_leaves=ceiling.leaf_breakdown(state),
        step_record_leaves=ceiling.leaf_breakdown(record),
        bin_outputs_per_run=list(per_bin.values()),
        run_outputs_once=list(once.values()),
        scan_structure=structure,
    )


def memory(config, steps):
    """Bytes per arena: the carried VehicleState, and a "bins" run's outputs."""
    params = config.params()
    state = ceiling.state_template(config)
    state_bytes = ceiling.tree_bytes(state)
    result = jax.eval_shape(ridax.make_run(config, steps, record="bins"), jax.ShapeDtypeStruct((1,), np.uint32), params)
    out_bytes = ceiling.tree_bytes(result)
    bins_bytes = out_bytes - ceiling.tree_bytes(result.final)
    learner = {
        e["leaf"].removeprefix(".learner."): e["bytes"]
        for e in ceiling.leaf_breakdown(state)
        if e["leaf"].startswith(".learner")
    }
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
        "--config",
        args.config,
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


def mrate(rate):
    return "-" if rate is None else f"{rate / 1e6:.3f}"


def machine_lines(report):
    mach = report["machine"]
    return [
        f"machine: {mach['cpu_model']}, {mach['cpu_count']} cores ({mach.get('cpus_available')} available), "
        f"{mach.get('memory_gib', '?')} GiB; {mach['platform']}",
        f"python {mach['python']}, jax {mach['jax']} ({mach['backend']}), numpy {mach['numpy']}, "
        f"ridax {mach['ridax']}; "
        f"XLA_FLAGS={mach['xla_flags']!r}",
        f"load average before/after: {report['loadavg_before']} / {report['loadavg_after']}",
        f"config {report['config']}, {report['steps']} steps per run (record='bins'); "
        f"pretraining steps not counted: {report['pretrain_steps']}",
    ]


def markdown(report):
    """The markdown table, with the machine above and gymnax, NumPy and notes below."""
    b = report["bytes_per_step"]
    header = (
        "N",
        "engine 1 dev (M steps/s)",
        "engine sharded (M steps/s)",
        "ridax.run 1 dev (M steps/s)",
        "bytes/step",
        "ceiling (M/s)",
        "engine/ceiling",
        "compile s",
    )
    rows = []
    for row in report["sizes"]:
        one, sh, ceil = row["engine_1dev"], row.get("engine_sharded"), row.get("ceiling")
        ceil_rate = ceil["engine_unroll"]["steps_per_s"] if ceil else None
        rows.append(
            (
                str(row["N"]),
                mrate(one["steps_per_s"]),
                mrate(sh["steps_per_s"] if sh else None),
                mrate(row["ridax_run_1dev"]["steps_per_s"]),
                f"{b['total_bytes_per_step']:.0f}",
                mrate(ceil_rate),
                f"{one['steps_per_s'] / ceil_rate:.3f}" if ceil_rate else "-",
                f"{one['compile_s']:.2f}",
            )
        )
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    lines = machine_lines(report) + [""]
    lines.append("| " + " | ".join(h.rjust(w) for h, w in zip(header, widths)) + " |")
    lines.append("|" + "|".join("-" * (w + 1) + ":" for w in widths) + "|")
    lines.extend("| " + " | ".join(c.rjust(w) for c, w in zip(r, widths)) + " |" for r in rows)
    lines.append("")
    by_n = {row["N"]: row for row in report["sizes"]}
    gym = report.get("gymnax")
    if gym:
        same, ratio = by_n.get(gym["N"]), ""
        if same:
            engine_rate = same["engine_1dev"]["steps_per_s"]
            ratio = f"; engine 1 dev / gymnax at N={gym['N']}: {engine_rate / gym['steps_per_s']:.2f}"
            if same.get("engine_sharded"):
                ratio += f", sharded / gymnax: {same['engine_sharded']['steps_per_s'] / gym['steps_per_s']:.2f}"
        lines.append(
            f"- gymnax {gym['env']} bare env step, random policy @{gym['N']}: {mrate(gym['steps_per_s'])} M steps/s "
            f"(jax.jit, {gym['steps']} steps, compile {gym['compile_s']:.2f} s)" + ratio
        )
    npv = report.get("numpy_per_vehicle")
    if npv and npv.get("run"):
        ratios = ", ".join(f"N={n}: {by_n[n]['engine_1dev']['steps_per_s'] / npv['steps_per_s']:.0f}x" for n in by_n)
        lines.append(
            f"- per-vehicle NumPy loop (benchmarks/numpy_vehicle.py, N=1, {npv['steps']} steps): "
            f"{mrate(npv['steps_per_s'])} M steps/s; engine 1 dev / NumPy: {ratios}"
        )
    elif npv:
        lines.append(f"- per-vehicle NumPy loop: not run ({npv.get('reason', '-')})")
    batched = [
        f"N={row['N']}: {mrate(row['numpy']['steps_per_s'])} M ({row['numpy']['steps']} st)"
        for row in report["sizes"]
        if row.get("numpy") and row["numpy"].get("run") and row["N"] != 1
    ]
    if batched:
        lines.append("- NumPy loop batched over N arenas: " + ", ".join(batched))
    strict = [
        f"N={row['N']}: {mrate(row['ceiling']['strict']['steps_per_s'])} M "
        f"(engine/strict {row['engine_1dev']['steps_per_s'] / row['ceiling']['strict']['steps_per_s']:.3f})"
        for row in report["sizes"]
        if row.get("ceiling") and row["ceiling"].get("strict")
    ]
    s = b["scan_structure"]
    if any(row.get("ceiling") for row in report["sizes"]):
        lines.append(
            f"- ceiling: the carried state's {len(b['state_leaves'])} leaves ({b['state_read_bytes']} B) "
            "vmapped over N, "
            f"x*a+b / x+1 / ~x per leaf per step, scan of {s['bins']} bins x scan of {s['bin_steps']} steps "
            f"unroll {s['unroll']} (as the engine; {s['source']}), ridax.jit, one device"
            + (
                f"; at unroll {s['unroll']} XLA can fuse the unrolled steps' updates into one pass over the state. "
                "Strict ceiling (unroll 1, the state streamed every step): " + ", ".join(strict)
                if strict
                else ""
            )
        )
    lines.append(
        "- engine: one jitted ``make_run`` over all N arenas at once; ridax.run: the same program as a user "
        "calls it, in chunks of the sweep's arenas per chunk beyond twice that, results fetched to the host"
    )
    lines.append(
        f"- bytes/step = state read {b['state_read_bytes']} + written {b['state_written_bytes']} "
        f"+ step record {b['step_record_written_bytes']} + bin outputs {b['bin_record_written_bytes_per_step']:.1f} "
        "(per-leaf breakdown in the JSON)"
    )
    if report.get("sharded_devices"):
        lines.append(
            f"- sharded: {report['sharded_devices']} forced host devices in a subprocess "
            f"(results equal to one device: {report.get('sharded_equals_one_device')}); compile s: engine on 1 device "
            "(sharded, ceiling and gymnax compiles in the JSON)"
        )
    return "\n".join(lines)


def main(args):
    config = get_config(args.config)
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
    structure = ceiling.scan_structure(config, args.steps)
    report = dict(
        benchmark=f"{config.name} vehicle steps per second",
        config=config.name,
        steps=args.steps,
        pretrain_steps=[int(s) for _, s in config.pretrain],
        quick=args.quick,
        machine=machine(),
        loadavg_before=loadavg(),
        memory=memory(config, args.steps),
        bytes_per_step=step_bytes(config, args.steps, structure),
    )
    print(f"engine on {jax.device_count()} device ({jax.devices()[0].platform}), {args.steps} steps", file=sys.stderr)
    one = engine_rows(config, args, sharded=False)
    user = run_rows(config, args)
    ceil = None
    if not args.no_ceiling:
        print(f"streaming ceiling, scan structure {structure}", file=sys.stderr, flush=True)
        ceil = ceiling_rows(config, args, structure)
    sharded = None
    if not args.no_sharded:
        n_devices = max(os.cpu_count() or 1, 2)
        print(f"engine sharded over {n_devices} host devices (subprocess)", file=sys.stderr, flush=True)
        child = run_sharded_subprocess(args, n_devices)
        sharded = {int(k): v for k, v in child["rows"].items()}
        report.update(sharded_devices=child["devices"], sharded_equals_one_device=child["sharded_equals_one_device"])
    if not args.no_gymnax:
        print("gymnax", file=sys.stderr, flush=True)
        report["gymnax"] = gymnax_row(args)
    numpy_result = None
    if not args.no_numpy:
        print("NumPy loop", file=sys.stderr, flush=True)
        numpy_result = numpy_rows(config, args)
        report["numpy_per_vehicle"] = dict(N=1, **numpy_result[1])
    report["loadavg_after"] = loadavg()
    per_step = report["bytes_per_step"]["total_bytes_per_step"]
    report["sizes"] = [
        dict(
            N=n,
            engine_1dev=one[n],
            engine_sharded=sharded[n] if sharded else None,
            ridax_run_1dev=user[n],
            ceiling=ceil[n] if ceil else None,
            engine_over_ceiling=one[n]["steps_per_s"] / ceil[n]["engine_unroll"]["steps_per_s"] if ceil else None,
            engine_over_strict_ceiling=(
                one[n]["steps_per_s"] / ceil[n]["strict"]["steps_per_s"] if ceil and ceil[n]["strict"] else None
            ),
            engine_gb_per_s_by_design=per_step * one[n]["steps_per_s"] / 1e9,
            numpy=numpy_result[n] if numpy_result else None,
        )
        for n in args.sizes
    ]
    text = markdown(report)
    print(text)
    if args.markdown:
        Path(args.markdown).parent.mkdir(parents=True, exist_ok=True)
        Path(args.markdown).write_text(text + "\n")
        print(f"\nwrote {args.markdown}")
    out = args.out or (None if args.quick else str(HERE / "results" / "throughput.json"))
    if out:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        report["table"] = text
        Path(out).write_text(json.dumps(report, indent=2) + "\n")
        print(f"\nwrote {out}")


if __name__ == "__main__":
    main(ARGS)
