"""End-to-end sweep throughput, storage included: ``ridax.sweep`` of task 1 for 10^4, 10^5 (and,
with ``--million``, 10^6) seeds x 1000 steps, on 1 and on 2 forced host devices.

    python benchmarks/sweep_throughput.py                      # 10^4, 10^5 seeds; 1 and 2 devices
    python benchmarks/sweep_throughput.py --million            # adds 10^6 seeds (~10+ min per device count)
    python benchmarks/sweep_throughput.py --sizes 10000 --steps 100 --devices 1   # a quick run

Every (device count, seed count) runs in its own subprocess (``XLA_FLAGS=
--xla_force_host_platform_device_count=D`` must be set before jax is imported), which times one
``ridax.sweep(...)`` call from start to finish into a fresh directory: validation, the one
compile, every chunk's run, the device-to-host copies and the atomic, checksummed chunk writes.
It reports the wall time, vehicle-steps per second with and without the compile, the chunking,
the bytes written and the process's peak resident memory (``ru_maxrss``). The sweep directory
is deleted afterwards unless ``--keep``.

Results go to benchmarks/results/sweep_throughput.json (``--out``) and a table on stdout.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _machine import loadavg, machine  # benchmarks/_machine.py: this script's own folder

HERE = Path(__file__).resolve().parent
REPO = HERE.parent

CHILD = """
import json, os, resource, sys, time
import jax
import ridax
n, steps, out = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
compiles = []
jax.monitoring.register_event_duration_secs_listener(
    lambda event, d, **kw: compiles.append(d) if event == "/jax/core/compile/backend_compile_duration" else None)
start = time.perf_counter()
result = ridax.sweep("task1", seeds=n, steps=steps, out=out, progress=False)
wall = time.perf_counter() - start
size = sum(p.stat().st_size for p in result.directory.rglob("*") if p.is_file())
print(json.dumps(dict(seeds=n, steps=steps, devices=len(jax.local_devices()), wall_s=wall,
                      compile_s=sum(compiles), chunks=result.record["chunks"], bytes_written=size,
                      peak_rss_bytes=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)))
"""


def run_one(n: int, steps: int, devices: int, workdir: Path, keep: bool) -> dict:
    out = workdir / f"sweep_{devices}dev_{n}"
    shutil.rmtree(out, ignore_errors=True)
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    env.update(PYTHONPATH=str(REPO), JAX_PLATFORMS="cpu", XLA_FLAGS=f"--xla_force_host_platform_device_count={devices}")
    before = loadavg()
    done = subprocess.run(
        [sys.executable, "-c", CHILD, str(n), str(steps), str(out)],
        env=env,
        cwd=REPO,
        stdout=subprocess.PIPE,
        text=True,
        check=True,
    )
    row = json.loads(done.stdout.strip().splitlines()[-1])
    row.update(
        loadavg_before=before,
        loadavg_after=loadavg(),
        vehicle_steps_per_s=n * steps / row["wall_s"],
        vehicle_steps_per_s_excluding_compile=n * steps / max(row["wall_s"] - row["compile_s"], 1e-9),
    )
    if not keep:
        shutil.rmtree(out, ignore_errors=True)
    print(
        f"  {devices} device(s), {n} seeds x {steps} steps: {row['wall_s']:.1f} s, "
        f"{row['vehicle_steps_per_s'] / 1e6:.2f} M vehicle-steps/s, peak RSS {row['peak_rss_bytes'] / 2**20:.0f} MiB, "
        f"{row['bytes_written'] / 2**20:.1f} MiB written",
        file=sys.stderr,
        flush=True,
    )
    return row


def table(rows) -> str:
    header = (
        "seeds",
        "devices",
        "chunks x seeds",
        "wall s",
        "compile s",
        "M vehicle-steps/s",
        "excl. compile",
        "vs 1 device",
        "peak RSS MiB",
        "MiB written",
    )
    one = {r["seeds"]: r for r in rows if r["devices"] == 1}
    lines = []
    body = []
    for r in rows:
        base = one.get(r["seeds"])
        body.append(
            (
                f"{r['seeds']:,}",
                str(r["devices"]),
                f"{r['chunks']['n_chunks']} x {r['chunks']['chunk_seeds']}",
                f"{r['wall_s']:.1f}",
                f"{r['compile_s']:.1f}",
                f"{r['vehicle_steps_per_s'] / 1e6:.2f}",
                f"{r['vehicle_steps_per_s_excluding_compile'] / 1e6:.2f}",
                f"{r['vehicle_steps_per_s'] / base['vehicle_steps_per_s']:.2f}" if base else "-",
                f"{r['peak_rss_bytes'] / 2**20:.0f}",
                f"{r['bytes_written'] / 2**20:.1f}",
            )
        )
    widths = [max(len(h), *(len(b[i]) for b in body)) for i, h in enumerate(header)]
    lines.append("  ".join(h.rjust(w) for h, w in zip(header, widths)))
    lines += ["  ".join(c.rjust(w) for c, w in zip(b, widths)) for b in body]
    return "\n".join(lines)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="10000,100000", help="seed counts, comma-separated")
    parser.add_argument("--million", action="store_true", help="add 10^6 seeds")
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--devices", default="1,2", help="forced host device counts, comma-separated")
    parser.add_argument("--workdir", default=None, help="where the sweep directories go (default: a temp dir)")
    parser.add_argument("--keep", action="store_true", help="keep the sweep directories")
    parser.add_argument("--out", default=str(HERE / "results" / "sweep_throughput.json"))
    args = parser.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")] + ([1_000_000] if args.million else [])
    devices = [int(d) for d in args.devices.split(",")]
    workdir = Path(args.workdir) if args.workdir else Path(tempfile.mkdtemp(prefix="ridax_sweep_bench_"))
    workdir.mkdir(parents=True, exist_ok=True)

    rows = []
    for n in sizes:
        for d in devices:
            rows.append(run_one(n, args.steps, d, workdir, args.keep))
    report = dict(
        benchmark="ridax.sweep end to end (storage included), task 1",
        steps=args.steps,
        machine=machine(),
        rows=rows,
        table=table(rows),
        measured=time.strftime("%Y-%m-%d %H:%M:%S"),
    )
    out = Path(args.out)
    if out.exists():  # keep rows of other sizes from earlier runs (e.g. a separate --million run)
        try:
            old = json.loads(out.read_text())
            keys = {(r["seeds"], r["devices"], r["steps"]) for r in rows}
            kept = [r for r in old.get("rows", []) if (r["seeds"], r["devices"], r["steps"]) not in keys]
            if kept:
                report["rows"] = sorted(kept + rows, key=lambda r: (r["steps"], r["seeds"], r["devices"]))
                report["table"] = table(report["rows"])
        except (ValueError, KeyError, TypeError):
            pass
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=2) + "\n")
    print(report["table"])
    print(
        f"machine: {report['machine']['cpu_model']}, {report['machine']['cpu_count']} cores, "
        f"{report['machine']['memory_gib']} GiB; jax {report['machine']['jax']}; wrote {out}"
    )
    if not args.workdir and not args.keep:
        shutil.rmtree(workdir, ignore_errors=True)


if __name__ == "__main__":
    main()
