"""Task-1 throughput of two source trees side by side, in one sitting: this checkout and another
revision (e.g. a ``git worktree`` of an older commit), alternating A B A B so drifts in the
machine's load fall on both.

    git worktree add /tmp/base <commit>
    python benchmarks/revisions.py --base /tmp/base --sizes 1024,4096,16384 --rounds 2

Each measurement is a fresh process importing ridax from one tree: the task-1 run (record="bins",
1 device) is compiled first (compile seconds), then called ``--repeats`` times, each timed with
``jax.block_until_ready``; the best call counts. Prints a table with the ratio this / base and
writes JSON (``--out``, default benchmarks/results/revisions.json).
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
sys.path.insert(0, sys.argv[1])
import jax, numpy as np, ridax
config, steps, repeats = ridax.tasks.task1(), int(sys.argv[3]), int(sys.argv[4])
run_fn = ridax.make_run(config, steps, record="bins")
run_fn = ridax.jit(run_fn) if hasattr(ridax, "jit") else run_fn   # older trees returned a jitted function
out = {"ridax_file": ridax.__file__}
for n in map(int, sys.argv[2].split(",")):
    seeds = jax.device_put(np.arange(n, dtype=np.uint32))
    params = config.params()
    start = time.perf_counter()
    compiled = run_fn.lower(seeds, params).compile()
    compile_s = time.perf_counter() - start
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        jax.block_until_ready(compiled(seeds, params))
        best = min(best, time.perf_counter() - start)
    out[str(n)] = {"compile_s": compile_s, "run_s": best, "steps_per_s": n * steps / best}
print(json.dumps(out))
"""


def measure(tree: Path, sizes: str, steps: int, repeats: int) -> dict:
    proc = subprocess.run(
        [sys.executable, "-c", HARNESS, str(tree), sizes, str(steps), str(repeats)],
        capture_output=True,
        text=True,
        check=True,
        env={"PATH": "/usr/bin:/bin", "XLA_FLAGS": ""},
    )
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--base", required=True, help="the other source tree (a checkout with ridax/ inside)")
    parser.add_argument("--sizes", default="1024,4096,16384")
    parser.add_argument("--steps", type=int, default=1000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--rounds", type=int, default=2, help="A B rounds; the best of each tree counts")
    parser.add_argument("--out", default=str(HERE / "results" / "revisions.json"))
    args = parser.parse_args(argv)
    trees = {"this": HERE.parent, "base": Path(args.base).resolve()}
    if not (trees["base"] / "ridax" / "__init__.py").exists():
        print(f"--base: {trees['base']} holds no ridax/ package", file=sys.stderr)
        return 2
    before = loadavg()
    runs = {name: [] for name in trees}
    for r in range(args.rounds):
        for name in ("base", "this") if r % 2 == 0 else ("this", "base"):
            print(f"round {r + 1}: {name}", file=sys.stderr, flush=True)
            runs[name].append(measure(trees[name], args.sizes, args.steps, args.repeats))
    sizes = args.sizes.split(",")
    best = {
        name: {n: max((run[n] for run in runs[name]), key=lambda row: row["steps_per_s"]) for n in sizes}
        for name in trees
    }
    lines = [
        f"task 1, {args.steps} steps, 1 device, best of {args.rounds} rounds x {args.repeats} calls",
        "| N | base M steps/s | this M steps/s | this / base | base compile s | this compile s |",
        "|---|---|---|---|---|---|",
    ]
    for n in sizes:
        b, t = best["base"][n], best["this"][n]
        lines.append(
            f"| {n} | {b['steps_per_s'] / 1e6:.2f} | {t['steps_per_s'] / 1e6:.2f} | "
            f"{t['steps_per_s'] / b['steps_per_s']:.2f} | {b['compile_s']:.2f} | {t['compile_s']:.2f} |"
        )
    text = "\n".join(lines + [f"load average before/after: {before} / {loadavg()}"])
    print(text)
    report = dict(machine=machine(), base=str(trees["base"]), steps=args.steps, runs=runs, best=best, table=text)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(report, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
