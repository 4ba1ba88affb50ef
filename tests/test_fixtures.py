"""Regression: every task's results, the compare report and a sweep's arrays are bit-identical
to the fixtures recorded from the engine before the RIDA core moved out of it
(``tests/fixtures/record.py`` says which fields were renamed or removed, and why)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent / "fixtures"


def _recorder():
    spec = importlib.util.spec_from_file_location("ridax_fixture_recorder", HERE / "record.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_results_are_bit_identical_to_the_recorded_fixtures():
    record = _recorder()
    stored = dict(np.load(HERE / "results.npz"))
    n, bad = record.compare_with(stored, record.results())
    assert n > 400
    assert not bad, f"{len(bad)} of {n} arrays differ, e.g. {bad[:5]}"
