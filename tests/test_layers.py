"""The layers' dependencies run one way: read from the imports in ridax's source (``ast``),
function-level imports included, so a lazy import cannot hide a wrong-way dependency."""

from __future__ import annotations

import ast
from pathlib import Path

import ridax

ROOT = Path(ridax.__file__).resolve().parent
RUNNER = "ridax.runner"
#: What the runner may not import: the experiments, the views, the CLI (and the protocol
#: wrappers, which sit on top of the worlds for other libraries' loops).
ABOVE_RUNNER = ("ridax.experiments", "ridax.views", "ridax.cli", "ridax.wrappers", "ridax.io")
WORLDS = ("ridax.worlds.grid", "ridax.worlds.walker")


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(ROOT.rglob("*.py"))}


def imports(path: Path, known: dict) -> set[str]:
    """The ridax modules `path` imports (``from ridax.x import y`` counts ridax.x.y where that is
    a module, else ridax.x)."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.split(".")[0] == "ridax"}
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "ridax":
            assert node.level == 0, f"{path}: a relative import"
            for a in node.names:
                found.add(f"{node.module}.{a.name}" if f"{node.module}.{a.name}" in known else node.module)
    return found


def graph() -> dict[str, set[str]]:
    known = modules()
    return {m: imports(p, known) - {m} for m, p in known.items()}


def under(module: str, *layers: str) -> bool:
    return any(module == layer or module.startswith(layer + ".") for layer in layers)


def violations() -> list[str]:
    wrong = []
    for m, deps in sorted(graph().items()):
        for d in sorted(deps):
            if d == "ridax":  # the facade: only the CLI, on top of everything, uses it
                if not under(m, "ridax.cli") and m != "ridax.__main__":
                    wrong.append(f"{m} imports the facade ridax (import the module itself)")
            elif under(m, "ridax.core") and under(d, "ridax.learners", "ridax.worlds", RUNNER, *ABOVE_RUNNER):
                wrong.append(f"core imports a world, learner or runner: {m} -> {d}")
            elif under(m, "ridax.learners") and under(d, "ridax.worlds", RUNNER, *ABOVE_RUNNER):
                wrong.append(f"a learner imports a world or the runner: {m} -> {d}")
            elif under(m, "ridax.worlds") and (
                under(d, RUNNER, "ridax.learners", *ABOVE_RUNNER)
                or any(under(m, w) and under(d, *(v for v in WORLDS if v != w)) for w in WORLDS)
            ):
                wrong.append(f"a world imports another world, a learner or the runner: {m} -> {d}")
            elif under(m, RUNNER) and under(d, *ABOVE_RUNNER):
                wrong.append(f"the runner imports an experiment, view, CLI, wrapper or file: {m} -> {d}")
    return wrong


def cycles() -> list[list[str]]:
    """Every strongly connected set of more than one module (Tarjan)."""
    g = graph()
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in g.get(v, ()):
            if w not in g:
                continue
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in g:
        if v not in index:
            visit(v)
    return out


def test_the_layers_import_one_way():
    wrong = violations()
    assert not wrong, "\n".join(wrong)


def test_no_import_cycle():
    found = cycles()
    assert not found, "\n".join(" <-> ".join(c) for c in found)


def test_the_rules_catch_a_wrong_way_import(monkeypatch):
    """The control: a learner that imports the grid world, and a cycle, are found."""
    fake = {k: set(v) for k, v in graph().items()}
    fake["ridax.learners.rrnn"].add("ridax.worlds.grid.arena")
    fake["ridax.runner.rng"].add("ridax.runner.engine")
    monkeypatch.setitem(globals(), "graph", lambda: fake)
    assert "a learner imports a world or the runner: ridax.learners.rrnn -> ridax.worlds.grid.arena" in violations()
    assert any("ridax.runner.rng" in c and "ridax.runner.engine" in c for c in cycles())
