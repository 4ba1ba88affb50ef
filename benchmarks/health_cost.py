"""What the numeric-health check costs on the hot path: task 1 with the check as shipped, and with
it patched out, side by side in one sitting (fresh process per measurement, alternating).

    python benchmarks/health_cost.py --sizes 1024,4096,16384 --rounds 2

The check reads the DA's small leaves every step and its whole state after every bin
(``ridax.engine.all_finite`` / ``check_health``). Prints a table and writes JSON
(``--out``, default benchmarks/results/health_cost.json).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from _machine import loadavg, machine

HERE = Path(__file__).resolve().parent
HARNESS = r"""
import json, sys, time
import jax, jax.numpy as jnp, numpy as np, ridax
from ridax import engine
if sys.argv[1] == "off":
    engine.all_finite = lambda tree, max_size=None: jnp.bool_(True)
    engine.check_health = lambda state: state
config, steps = ridax.tasks.task1(), int(sys.argv[3])
run_fn = ridax.jit(ridax.make_run(config, steps, record="bins"))
out = {}
for n in map(int, sys.argv[2].split(",")):
    seeds, params = jax.device_put(np.arange(n, dtype=np.uint32)), config.params()
    start = time.perf_counter()
    compiled = run_fn.lower(seeds, params).compile()
    compile_s, best = time.perf_counter() - start, float("inf")
    for _ in range(3):
        start = time.perf_counter()
        jax.block_until_ready(compiled(seeds, params))
        best = min(best, time.perf_counter() - start)
    out[str(n)] = {"compile_s": compile_s, "steps_per_s": n * steps / best}
print(json.dumps(out))
"""


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sizes", default="1024,4096,16384")
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--out", default=str(HERE / "results" / "health_cost.json"))
    args = parser.parse_args(argv)
    before, runs = loadavg(), {"on": [], "off": []}
    for r in range(args.rounds):
        for variant in ("on", "off") if r % 2 == 0 else ("off", "on"):
            proc = subprocess.run(
                [sys.executable, "-c", HARNESS, variant, args.sizes, str(args.steps)],
                capture_output=True,
                text=True,
                check=True,
                env={"PATH": "/usr/bin:/bin"},
            )
            runs[variant].append(json.loads(proc.stdout.strip().splitlines()[-1]))
    sizes = args.sizes.split(",")
    best = {v: {n: max(run[n]["steps_per_s"] for run in runs[v]) for n in sizes} for v in runs}
    lines = [
        f"task 1, {args.steps} steps, 1 device, best of {args.rounds} rounds x 3 calls",
        "| N | health check on, M steps/s | off, M steps/s | on / off |",
        "|---|---|---|---|",
    ]
    lines += [
        f"| {n} | {best['on'][n] / 1e6:.2f} | {best['off'][n] / 1e6:.2f} | {best['on'][n] / best['off'][n]:.2f} |"
        for n in sizes
    ]
    text = "\n".join(lines + [f"load average before/after: {before} / {loadavg()}"])
    print(text)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(dict(machine=machine(), runs=runs, best=best, table=text), indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
