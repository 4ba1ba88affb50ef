"""Shared fixtures: the thesis arena and task configurations, and their runs, computed once."""

from __future__ import annotations

import pytest

import ridax
from helpers import N_SEEDS, STEPS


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
    from ridax import engine

    def refuse(*args, **kwargs):
        raise AssertionError("make_run was reached: validation did not come first")

    for name in ("make_run", "_compiled", "_compiled_grid"):
        monkeypatch.setattr(engine, name, refuse)
