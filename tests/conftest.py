"""Shared fixtures: the thesis arena and task configurations, and their runs, computed once.

Compiled programs go to JAX's persistent compilation cache (a folder in the temp dir, shared by
the xdist workers and the subprocesses tests start), so a program that several tests build is
compiled once per machine; set ``JAX_COMPILATION_CACHE_DIR`` to move it, or to "" for none."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

# before jax is imported, so the workers' subprocesses inherit it too
os.environ.setdefault("JAX_COMPILATION_CACHE_DIR", str(Path(tempfile.gettempdir()) / f"ridax-tests-xla-{os.getuid()}"))
os.environ.setdefault("JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS", "0.5")

import pytest  # noqa: E402

import jax  # noqa: E402

import ridax  # noqa: E402
from helpers import N_SEEDS, STEPS

if os.environ["JAX_COMPILATION_CACHE_DIR"]:  # in case a plugin imported jax before the variable was set
    jax.config.update("jax_compilation_cache_dir", os.environ["JAX_COMPILATION_CACHE_DIR"])
    jax.config.update(
        "jax_persistent_cache_min_compile_time_secs", float(os.environ["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"])
    )


@pytest.fixture(scope="session")
def thesis_arena():
    return ridax.arena.thesis()


@pytest.fixture(scope="session")
def task1_config():
    return ridax.tasks.task1()


@pytest.fixture(scope="session")
def task1_full(task1_config):
    """task 1, N_SEEDS seeds x STEPS steps, record="full"."""
    return ridax.run(task1_config, seeds=N_SEEDS, steps=STEPS)


@pytest.fixture(scope="session")
def task1_bins(task1_config):
    return ridax.run(task1_config, seeds=N_SEEDS, steps=STEPS, record="bins")


@pytest.fixture
def no_compiling(monkeypatch):
    """Fail loudly if run() gets as far as building the compiled function."""
    from ridax.runner import engine

    def refuse(*args, **kwargs):
        raise AssertionError("make_run was reached: validation did not come first")

    for name in ("make_run", "_compiled", "_compiled_grid"):
        monkeypatch.setattr(engine, name, refuse)


#: The files that take longest (seconds of test time on the project's 2-core machine, cold
#: compilation cache): run first, so pytest-xdist's workers (one file each) finish together.
HEAVY_FILES = {
    "test_light_tasks.py": 230,
    "test_brax_clients.py": 200,
    "test_walker.py": 120,
    "test_readme.py": 115,
    "test_engine.py": 100,
    "test_sweep.py": 85,
    "test_cli.py": 60,
    "test_fixtures.py": 60,
    "test_telemetry.py": 50,
    "test_health.py": 50,
    "test_reproduce.py": 50,
    "test_embedding.py": 40,
}


def pytest_collection_modifyitems(config, items):
    items.sort(key=lambda item: -HEAVY_FILES.get(item.path.name, 0))  # stable: order within a file kept
