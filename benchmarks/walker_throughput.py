"""Walker throughput: SOLENODON IV on the full course (47 pylons and the wall) under MJX, on one
and on two host devices, against native MuJoCo on the same scene.

    python benchmarks/walker_throughput.py                   # MJX 1, 16, 128, 1024 walkers; ~4-6 min on 2 cores
    python benchmarks/walker_throughput.py --quick           # a smoke run: 1 and 16 walkers, few steps, no JSON
    python benchmarks/walker_throughput.py --sizes 16,128 --steps 50 --no-native

MJX: ``WalkerEnv()`` (n_frames physics steps of 0.01 s per control step), one rollout per walker
``reset(key(seed))`` then ``lax.scan`` of T control steps of ``env.step(state, (1, 1))`` (both drive
trains forward), under ``jax.jit(jax.vmap(rollout))`` returning the whole final state. The function
is lowered and compiled first (the compile column: ``lower(...).compile()``, tracing included), then
the executable is called until ``--repeats`` calls or ``--budget`` seconds are spent, each timed with
``jax.block_until_ready``; the best call counts. T defaults to ``8000 // walkers`` clipped to
[10, 2000] (about a few seconds per call on a 2-core CPU); ``--steps`` sets it for every size.

Two devices: one process sees one device count, so the sharded rows run this script again in a
subprocess with ``--devices 2``, which sets ``XLA_FLAGS=--xla_force_host_platform_device_count=2``
before importing jax; the walkers' seeds are laid over a 1-D mesh (``ridax.devices.shard_seeds``)
and the same jitted function runs sharded on them. The child hands its numbers back as JSON.

Native MuJoCo (same ``env.scene.model``, float64): the starts are the MJX resets' poses, and the
gait's servo targets for (1, 1) are precomputed per physics step (held for n_frames steps, as the
env does) into a ctrl array. (a) ``mujoco.rollout.Rollout(nthread=--threads).rollout`` over 16 and
128 walkers, best of ``--repeats``; (b) a plain Python loop ``d.ctrl[:] = ...; mujoco.mj_step(m, d)``
for one walker. The ratio column divides each row's physics steps/s by native rollout's at the same
walker count.

Results go to benchmarks/results/walker_throughput.json (``--out``; none with ``--quick``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
import warnings
from importlib import metadata
from pathlib import Path

from _machine import force_host_devices, loadavg, machine  # benchmarks/_machine.py: this script's own folder

HERE = Path(__file__).resolve().parent
FULL_SIZES, QUICK_SIZES = (1, 16, 128, 1024), (1, 16)
FULL_SHARDED, QUICK_SHARDED = (16, 128), (16,)
FULL_NATIVE, QUICK_NATIVE = (16, 128), (16,)
GOAL_STEPS_PER_S, GOAL_COMPILE_S = 50_000.0, 10.0


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="small sizes and few steps (a smoke run)")
    parser.add_argument("--sizes", type=str, default=None, help="comma-separated MJX walker counts")
    parser.add_argument("--steps", type=int, default=None, help="control steps T per MJX rollout, every size")
    parser.add_argument("--repeats", type=int, default=3, help="timed calls per measurement (best counts)")
    parser.add_argument("--budget", type=float, default=30.0, help="seconds of timed MJX calls per size at most")
    parser.add_argument("--sharded-sizes", type=str, default=None, help="walker counts run on 2 host devices")
    parser.add_argument("--no-sharded", action="store_true")
    parser.add_argument("--native-sizes", type=str, default=None, help="walker counts for native rollout")
    parser.add_argument("--native-steps", type=int, default=None, help="physics steps per native rollout")
    parser.add_argument("--loop-steps", type=int, default=None, help="physics steps of the mj_step loop")
    parser.add_argument("--threads", type=int, default=2, help="native rollout threads")
    parser.add_argument("--no-native", action="store_true")
    parser.add_argument(
        "--out",
        type=str,
        default=None,
        help="JSON path (default benchmarks/results/walker_throughput.json; none with --quick)",
    )
    parser.add_argument(
        "--devices",
        type=int,
        default=None,
        help="internal: run only the sharded MJX rows on this many host devices, print JSON",
    )
    args = parser.parse_args(argv)
    ints = lambda text: tuple(int(s) for s in text.split(",") if s)  # noqa: E731
    args.sizes = ints(args.sizes) if args.sizes else (QUICK_SIZES if args.quick else FULL_SIZES)
    args.sharded_sizes = (
        ints(args.sharded_sizes) if args.sharded_sizes else (QUICK_SHARDED if args.quick else FULL_SHARDED)
    )
    args.native_sizes = ints(args.native_sizes) if args.native_sizes else (QUICK_NATIVE if args.quick else FULL_NATIVE)
    if args.native_steps is None:
        args.native_steps = 200 if args.quick else 1000
    if args.loop_steps is None:
        args.loop_steps = 1000 if args.quick else 10000
    if args.quick:
        args.budget, args.repeats = min(args.budget, 5.0), min(args.repeats, 2)
    return args


ARGS = parse_args()
force_host_devices(ARGS.devices)  # must precede the first jax import

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from mujoco import rollout as mj_rollout  # noqa: E402

from ridax.devices import shard_seeds  # noqa: E402
from ridax.worlds.walker import gait  # noqa: E402
from ridax.worlds.walker.env import WalkerEnv  # noqa: E402

DRIVE = (1.0, 1.0)


def log(text):
    print(text, file=sys.stderr, flush=True)


def cpu_sample():
    """(all CPUs' busy seconds from /proc/stat, this process's CPU seconds, wall seconds); busy None off Linux."""
    try:
        fields = [int(x) for x in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
        busy = (sum(fields[:8]) - fields[3] - fields[4]) / os.sysconf("SC_CLK_TCK")  # less idle and iowait
    except (OSError, ValueError, IndexError):
        busy = None
    times = os.times()
    return busy, times.user + times.system, time.perf_counter()


def other_cpu(before):
    """Cores' worth of CPU that other processes used since `before` (a cpu_sample): contention."""
    after = cpu_sample()
    if before[0] is None or after[0] is None:
        return None
    return max(0.0, (after[0] - before[0]) - (after[1] - before[1])) / (after[2] - before[2])


def default_steps(n, quick):
    """Control steps T per rollout for `n` walkers: about a few seconds a call on a 2-core CPU."""
    return max(5, min(200, 800 // n)) if quick else max(10, min(2000, 8000 // n // 10 * 10))


def make_env():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return WalkerEnv()


def mjx_rollout_fn(env, steps):
    """jit(vmap(rollout)): seeds uint32 [n] -> the walkers' final States after `steps` control steps."""
    drive = jnp.asarray(DRIVE, jnp.float32)

    def rollout(seed):
        state = env.reset(jax.random.key(seed))
        state, _ = jax.lax.scan(lambda s, _: (env.step(s, drive), None), state, None, length=steps)
        return state

    return jax.jit(jax.vmap(rollout))


def time_mjx(env, n, steps, args, sharded):
    host_seeds = np.arange(n, dtype=np.uint32)
    seeds = shard_seeds(host_seeds) if sharded else jax.device_put(host_seeds, jax.devices()[0])
    fn = mjx_rollout_fn(env, steps)
    compile_sample = cpu_sample()
    start = time.perf_counter()
    lowered = fn.lower(seeds)
    lower_s = time.perf_counter() - start
    compiled = lowered.compile()
    compile_s = time.perf_counter() - start
    others_compile = other_cpu(compile_sample)
    best, spent, calls, final = float("inf"), 0.0, 0, None
    sample = cpu_sample()
    while calls < max(args.repeats, 1) and (calls == 0 or spent < args.budget):
        start = time.perf_counter()
        final = jax.block_until_ready(compiled(seeds))
        elapsed = time.perf_counter() - start
        best, spent, calls = min(best, elapsed), spent + elapsed, calls + 1
    others = other_cpu(sample)
    info = final.info["walker"]
    physics = n * steps * env._n_frames
    row = dict(
        engine="mjx",
        walkers=n,
        devices=len(jax.devices()) if sharded else 1,
        control_steps=steps,
        physics_steps=steps * env._n_frames,
        lower_s=lower_s,
        compile_s=compile_s,
        run_s=best,
        calls=calls,
        physics_steps_per_s=physics / best,
        control_steps_per_s=n * steps / best,
        # sanity: did they walk? arc length (m) per simulated second, and how many tipped or finished
        speed_m_per_s=float(np.mean(np.asarray(info.s))) / (steps * env.control_dt),
        done_fraction=float(np.mean(np.asarray(final.done))),
        finite=bool(np.isfinite(np.asarray(final.pipeline_state.qpos)).all()),
        other_cpu_cores=others,
        other_cpu_cores_compile=others_compile,
    )
    log(
        f"  mjx {row['devices']}-dev walkers={n} T={steps}: {row['physics_steps_per_s']:,.0f} physics steps/s "
        f"(best of {calls}, {best:.2f} s; compile {compile_s:.1f} s)"
    )
    return row


def mjx_rows(env, sizes, args, sharded):
    return [time_mjx(env, n, args.steps or default_steps(n, args.quick), args, sharded) for n in sizes]


def native_inputs(env, n, nstep):
    """Initial FULLPHYSICS states [n, nstate] (the MJX resets' poses) and ctrl [n, nstep, nu] (float64)."""
    model = env.scene.model
    starts = jax.jit(jax.vmap(env.reset))(jax.vmap(jax.random.key)(jnp.arange(n, dtype=jnp.uint32)))
    qpos = np.asarray(starts.pipeline_state.qpos, np.float64)
    phase0 = np.asarray(starts.info["walker"].phase, np.float64)
    n_control = -(-nstep // env._n_frames)
    step = 2 * np.pi * float(env.gait_params.frequency) * env.control_dt
    phases = np.mod(phase0[:, None] + step * np.arange(n_control)[None], 2 * np.pi)
    drive = jnp.asarray(DRIVE, jnp.float32)
    targets = jax.jit(jax.vmap(jax.vmap(lambda p: gait.targets(env.gait_params, p, drive))))(jnp.asarray(phases))
    ctrl = np.repeat(np.asarray(targets, np.float64), env._n_frames, axis=1)[:, :nstep]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    data = mujoco.MjData(model)
    state = np.empty((n, mujoco.mj_stateSize(model, spec)))
    for i in range(n):
        mujoco.mj_resetData(model, data)
        data.qpos[:] = qpos[i]
        mujoco.mj_forward(model, data)
        mujoco.mj_getState(model, data, state[i], spec)
    return np.ascontiguousarray(state), np.ascontiguousarray(ctrl)


def native_rollout_row(env, n, args):
    model, nstep = env.scene.model, args.native_steps
    initial, ctrl = native_inputs(env, n, nstep)
    datas = [mujoco.MjData(model) for _ in range(max(args.threads, 1))]
    nstate = initial.shape[1]
    out = np.empty((n, nstep, nstate))
    sensors = np.empty((n, nstep, model.nsensordata))
    best, calls = float("inf"), 0
    sample = cpu_sample()
    with mj_rollout.Rollout(nthread=args.threads if args.threads > 1 else 0) as pool:
        for calls in range(1, max(args.repeats, 1) + 1):
            start = time.perf_counter()
            pool.rollout(model, datas, initial, ctrl, state=out, sensordata=sensors)
            best = min(best, time.perf_counter() - start)
    others = other_cpu(sample)
    qpos_x = 1  # FULLPHYSICS layout: time, then qpos
    row = dict(
        engine=f"mujoco rollout ({args.threads} threads)",
        walkers=n,
        devices=args.threads,
        physics_steps=nstep,
        compile_s=None,
        run_s=best,
        calls=calls,
        physics_steps_per_s=n * nstep / best,
        control_steps_per_s=n * nstep / env._n_frames / best,
        speed_m_per_s=float(np.mean(out[:, -1, qpos_x] - initial[:, qpos_x])) / (nstep * model.opt.timestep),
        finite=bool(np.isfinite(out).all()),
        other_cpu_cores=others,
    )
    log(f"  native rollout walkers={n}: {row['physics_steps_per_s']:,.0f} physics steps/s (best of {calls})")
    return row


def native_loop_row(env, args):
    model, nstep = env.scene.model, args.loop_steps
    initial, ctrl = native_inputs(env, 1, nstep)
    data = mujoco.MjData(model)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    best, calls = float("inf"), 0
    sample = cpu_sample()
    for calls in range(1, max(args.repeats, 1) + 1):
        mujoco.mj_setState(model, data, initial[0], spec)
        start = time.perf_counter()
        for u in ctrl[0]:
            data.ctrl[:] = u
            mujoco.mj_step(model, data)
        best = min(best, time.perf_counter() - start)
    others = other_cpu(sample)
    row = dict(
        engine="mujoco mj_step loop",
        walkers=1,
        devices=1,
        physics_steps=nstep,
        compile_s=None,
        run_s=best,
        calls=calls,
        physics_steps_per_s=nstep / best,
        control_steps_per_s=nstep / env._n_frames / best,
        speed_m_per_s=float(data.qpos[0] - initial[0, 1]) / (nstep * model.opt.timestep),
        finite=bool(np.isfinite(data.qpos).all()),
        other_cpu_cores=others,
    )
    log(f"  native mj_step loop: {row['physics_steps_per_s']:,.0f} physics steps/s (best of {calls})")
    return row


def run_sharded_subprocess(args, n_devices):
    command = [sys.executable, __file__, "--devices", str(n_devices), "--repeats", str(args.repeats)]
    command += ["--budget", str(args.budget), "--sizes", ",".join(map(str, args.sharded_sizes))]
    command += (["--steps", str(args.steps)] if args.steps else []) + (["--quick"] if args.quick else [])
    done = subprocess.run(command, stdout=subprocess.PIPE, text=True, check=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def versions():
    out = dict(processor=platform.processor(), os_cpu_count=os.cpu_count(), machine=platform.machine())
    for name in ("jax", "jaxlib", "mujoco", "mujoco-mjx", "brax"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def scene_description(env):
    model = env.scene.model
    from mujoco import mjx

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        dx = jax.eval_shape(mjx.make_data, mjx.put_model(model))
    impl = getattr(dx, "_impl", dx)
    return dict(
        nq=model.nq,
        nv=model.nv,
        nu=model.nu,
        ngeom=model.ngeom,
        npair=model.npair,
        n_pylons=len(env.scene.pylon_xy),
        timestep=model.opt.timestep,
        n_frames=env._n_frames,
        solver=mujoco.mjtSolver(model.opt.solver).name,
        iterations=model.opt.iterations,
        ls_iterations=model.opt.ls_iterations,
        mjx_contacts=int(impl.contact.dist.shape[0]),
        mjx_efc_rows=int(impl.efc_J.shape[0]),
    )


def fmt(value, spec):
    return "-" if value is None else format(value, spec)


def table(report):
    native = {
        r["walkers"]: r["physics_steps_per_s"] for r in report["rows"] if r["engine"].startswith("mujoco rollout")
    }
    header = ("engine", "walkers", "devices", "compile_s", "run_s", "physics steps/s", "control steps/s", "x native")
    rows = []
    for r in report["rows"]:
        ref = native.get(r["walkers"])
        rows.append(
            (
                r["engine"] + (f" T={r['control_steps']}" if r["engine"] == "mjx" else f" {r['physics_steps']} st"),
                str(r["walkers"]),
                str(r["devices"]) + (" thr" if r["engine"].startswith("mujoco rollout") else ""),
                fmt(r["compile_s"], ".1f"),
                fmt(r["run_s"], ".2f"),
                fmt(r["physics_steps_per_s"], ",.0f"),
                fmt(r["control_steps_per_s"], ",.0f"),
                fmt(r["physics_steps_per_s"] / ref if ref else None, ".3f"),
            )
        )
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(header, widths))]
    lines.extend("  ".join(c.rjust(w) for c, w in zip(r, widths)) for r in rows)
    sc, mach, goals = report["scene"], report["machine"], report["goals"]
    lines += [
        "",
        f"scene: nv {sc['nv']} ({sc['n_pylons']} pylons x 2 slide dofs), {sc['npair']} contact pairs; MJX "
        f"{sc['mjx_contacts']} contact slots, {sc['mjx_efc_rows']} constraint rows; {sc['solver']} "
        f"{sc['iterations']} iterations / {sc['ls_iterations']} line search; "
        f"{sc['n_frames']} x {sc['timestep']} s physics steps per control step",
        "walk speed (m/s of simulated time, sanity): "
        + ", ".join(f"{r['engine'].split(' (')[0]} {r['walkers']}: {r['speed_m_per_s']:.3f}" for r in report["rows"]),
        "other processes' CPU during the timed calls (cores, contention): "
        + ", ".join(
            f"{r['engine'].split(' (')[0]} {r['walkers']}: {fmt(r['other_cpu_cores'], '.2f')}" for r in report["rows"]
        ),
        f"goals: >= {GOAL_STEPS_PER_S:,.0f} walker steps/s: best MJX {goals['best_mjx_physics_steps_per_s']:,.0f} "
        f"physics / {goals['best_mjx_control_steps_per_s']:,.0f} control steps/s -> "
        f"{'met' if goals['steps_met'] else 'not met'}; compile <= {GOAL_COMPILE_S:.0f} s: "
        f"{goals['min_compile_s']:.1f} - {goals['max_compile_s']:.1f} s -> "
        f"{'met' if goals['compile_met'] else 'not met'}",
        f"machine: {mach['cpu_model']}, {mach['cpu_count']} cores; jax {mach['jax']}, mujoco {mach['mujoco']}, "
        f"brax {mach['brax']}; load average before/after {report['loadavg_before']} / {report['loadavg_after']}",
    ]
    return "\n".join(lines)


def main(args):
    env = make_env()
    if args.devices is not None:
        print(json.dumps(dict(devices=jax.device_count(), rows=mjx_rows(env, args.sizes, args, sharded=True))))
        return
    report = dict(
        benchmark="walker (SOLENODON IV, full course) steps per second: MJX vs native MuJoCo",
        drive=DRIVE,
        quick=args.quick,
        machine={**machine(), **versions()},
        scene=scene_description(env),
        loadavg_before=loadavg(),
    )
    log(f"MJX on {jax.device_count()} device ({jax.devices()[0].platform})")
    rows = mjx_rows(env, args.sizes, args, sharded=False)
    if not args.no_sharded and args.sharded_sizes:
        log("MJX sharded over 2 host devices (subprocess)")
        child = run_sharded_subprocess(args, 2)
        rows += child["rows"]
    if not args.no_native:
        log(f"native MuJoCo rollout ({args.threads} threads) and mj_step loop")
        rows += [native_rollout_row(env, n, args) for n in args.native_sizes]
        rows.append(native_loop_row(env, args))
    report["loadavg_after"] = loadavg()
    report["rows"] = rows
    mjx_only = [r for r in rows if r["engine"] == "mjx"]
    best_phys = max(r["physics_steps_per_s"] for r in mjx_only)
    best_ctrl = max(r["control_steps_per_s"] for r in mjx_only)
    compiles = [r["compile_s"] for r in mjx_only]
    report["goals"] = dict(
        steps_per_s=GOAL_STEPS_PER_S,
        compile_s=GOAL_COMPILE_S,
        best_mjx_physics_steps_per_s=best_phys,
        best_mjx_control_steps_per_s=best_ctrl,
        steps_met=best_phys >= GOAL_STEPS_PER_S,
        min_compile_s=min(compiles),
        max_compile_s=max(compiles),
        compile_met=max(compiles) <= GOAL_COMPILE_S,
    )
    text = table(report)
    print(text)
    out = args.out or (None if args.quick else str(HERE / "results" / "walker_throughput.json"))
    if out:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        report["table"] = text
        Path(out).write_text(json.dumps(report, indent=2) + "\n")
        print(f"\nwrote {out}")


if __name__ == "__main__":
    main(ARGS)
