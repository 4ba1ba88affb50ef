"""Mutation testing: plant one small bug at a time in a module and see whether its tests notice.

    python scripts/mutation.py --module ridax/experiments/stats.py --tests tests/test_stats.py --jobs 2

Each mutant changes one operator or constant of ``--module``: ``<`` <-> ``<=``, ``>`` <-> ``>=``,
``==`` <-> ``!=``, ``+`` <-> ``-``, ``*`` <-> ``/``, ``and`` <-> ``or``, an integer constant
n -> n + 1, or ``not x`` -> ``x``. It is planted in a copy of the ``ridax`` package that the
tests run from (it comes first on ``sys.path``), so the working tree is never touched. ``--tests``
(default: every test file that imports the module) then runs on it: a failure kills the mutant,
a pass lets it survive, ``--timeout`` seconds time it out. The unmutated copy runs first and must
pass. Prints killed / survived / timed out with the surviving mutants' lines, and writes them all
to ``--out`` (JSON). A survivor is not yet a missing test: it may be equivalent (no observable
difference), which only a side-by-side run can tell.

Not part of CI: it takes minutes to hours (one test run per mutant).
"""

from __future__ import annotations

import argparse
import ast
import concurrent.futures
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SWAPS = {
    ast.Lt: ast.LtE,
    ast.LtE: ast.Lt,
    ast.Gt: ast.GtE,
    ast.GtE: ast.Gt,
    ast.Eq: ast.NotEq,
    ast.NotEq: ast.Eq,
    ast.Add: ast.Sub,
    ast.Sub: ast.Add,
    ast.Mult: ast.Div,
    ast.Div: ast.Mult,
    ast.And: ast.Or,
    ast.Or: ast.And,
}


def _targets(tree: ast.AST) -> list[tuple[ast.AST, int, str, str]]:
    """(node, operator index, kind, description) of every place a mutant can be planted, in
    ``ast.walk`` order."""
    out = []
    for node in ast.walk(tree):
        line = getattr(node, "lineno", 0)
        if isinstance(node, ast.Compare):
            for i, op in enumerate(node.ops):
                if type(op) in SWAPS:
                    out.append((node, i, "op", f"line {line}: {type(op).__name__} -> {SWAPS[type(op)].__name__}"))
        elif isinstance(node, (ast.BinOp, ast.BoolOp)) and type(node.op) in SWAPS:
            out.append((node, 0, "op", f"line {line}: {type(node.op).__name__} -> {SWAPS[type(node.op)].__name__}"))
        elif isinstance(node, ast.Constant) and type(node.value) is int:
            out.append((node, 0, "int", f"line {line}: {node.value} -> {node.value + 1}"))
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not):
            out.append((node, 0, "not", f"line {line}: not x -> x"))
    return out


def sites(tree: ast.AST) -> list[tuple[int, str, str]]:
    """(index, kind, description) of every place a mutant can be planted."""
    return [(index, kind, what) for index, (_, _, kind, what) in enumerate(_targets(tree))]


class _DropNot(ast.NodeTransformer):
    def __init__(self, target: ast.UnaryOp):
        self.target = target

    def visit_UnaryOp(self, node):
        node = self.generic_visit(node)
        return node.operand if node is self.target else node


def mutant_source(source: str, target: int) -> str:
    """``source`` with the mutant of site ``target`` (the order of :func:`sites`) planted."""
    tree = ast.parse(source)
    node, i, kind, _ = _targets(tree)[target]
    if isinstance(node, ast.Compare):
        node.ops[i] = SWAPS[type(node.ops[i])]()
    elif kind == "op":
        node.op = SWAPS[type(node.op)]()
    elif kind == "int":
        node.value += 1
    else:
        tree = _DropNot(node).visit(tree)
    return ast.unparse(ast.fix_missing_locations(tree))


def importing_tests(module: Path) -> list[str]:
    """The test files that import ``module`` (``ridax/experiments/stats.py``: ``ridax.experiments.stats``
    or ``from ridax.experiments import stats``)."""
    dotted = ".".join(module.with_suffix("").parts)
    parent, _, name = dotted.rpartition(".")
    pattern = re.compile(rf"(\b{re.escape(dotted)}\b|from {re.escape(parent)} import [^\n]*\b{re.escape(name)}\b)")
    return sorted(str(p.relative_to(REPO)) for p in (REPO / "tests").glob("test_*.py") if pattern.search(p.read_text()))


def run_tests(package_root: Path, tests: list[str], timeout: float) -> str:
    env = {**os.environ, "PYTHONPATH": str(package_root), "JAX_PLATFORMS": "cpu"}
    env.pop("XLA_FLAGS", None)
    tests = [str(REPO / t) for t in tests]
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-n", "0", "-p", "no:cacheprovider", "-o", "addopts=", *tests]
    try:  # run from the copy: the working directory comes first on sys.path, before the editable install
        done = subprocess.run(cmd, cwd=package_root, env=env, capture_output=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return "timed out"
    return "survived" if done.returncode == 0 else "killed"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--module", required=True, help="a file of the package, e.g. ridax/experiments/stats.py")
    parser.add_argument("--tests", nargs="*", default=None, help="test files (default: those importing the module)")
    parser.add_argument("--max", type=int, default=0, help="at most this many mutants, spread evenly (0: all)")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--timeout", type=float, default=300.0, help="seconds per test run")
    parser.add_argument("--out", default=None, help="JSON report (default scripts/results/mutation_<module>.json)")
    args = parser.parse_args(argv)
    module = Path(args.module)
    if not (REPO / module).is_file() or module.parts[0] != "ridax" or module.suffix != ".py":
        parser.error(f"--module: {module} is not a Python file of the ridax package")
    tests = args.tests or importing_tests(module)
    if not tests:
        parser.error(f"--tests: no test file imports {module}; name them")
    source = (REPO / module).read_text()
    found = sites(ast.parse(source))
    if args.max and len(found) > args.max:
        step = len(found) / args.max
        found = [found[int(i * step)] for i in range(args.max)]
    out = Path(args.out or REPO / "scripts" / "results" / f"mutation_{module.stem}.json")
    print(f"{module}: {len(found)} mutants, tests {' '.join(tests)}", flush=True)

    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="ridax-mutation-") as tmp:
        base = Path(tmp) / "base"
        shutil.copytree(REPO / "ridax", base / "ridax", ignore=shutil.ignore_patterns("__pycache__"))
        if run_tests(base, tests, args.timeout) != "survived":
            print("the unmutated package fails its tests: nothing to measure", file=sys.stderr)
            return 1

        def one(site):
            index, kind, what = site
            root = Path(tmp) / f"m{index}"
            shutil.copytree(base, root)
            (root / module).write_text(mutant_source(source, index))
            verdict = run_tests(root, tests, args.timeout)
            shutil.rmtree(root, ignore_errors=True)
            return {"site": index, "kind": kind, "mutation": what, "verdict": verdict}

        with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
            rows = []
            for row in pool.map(one, found):
                rows.append(row)
                print(f"  {row['verdict']:<10} {row['mutation']}", flush=True)
    counts = {v: sum(r["verdict"] == v for r in rows) for v in ("killed", "survived", "timed out")}
    score = counts["killed"] / max(len(rows), 1)
    report = {
        "module": str(module),
        "tests": tests,
        "mutants": len(rows),
        **counts,
        "killed_share": score,
        "seconds": round(time.perf_counter() - started, 1),
        "rows": rows,
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(report, indent=1) + "\n")
    print(
        f"{module}: {counts['killed']} killed, {counts['survived']} survived, {counts['timed out']} timed out "
        f"of {len(rows)} ({score:.0%} killed; survivors may be equivalent) in {report['seconds']:.0f} s; wrote {out}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
