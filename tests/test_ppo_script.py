"""scripts/ppo_with_reflex.py: the PPO's make_train at a tiny size, with and without the reflex."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import jax
import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "ppo_with_reflex.py"
SEEDS = 2
TINY = {
    "NUM_ENVS": 2,
    "NUM_STEPS": 16,
    "TOTAL_TIMESTEPS": 64,
    "NUM_MINIBATCHES": 2,
    "UPDATE_EPOCHS": 1,
    "HIDDEN": 8,
    "BIN_STEPS": 16,
    "EVAL_ENVS": 2,
    "EVAL_STEPS": 40,
    "THRESHOLD": 0.02,
}  # low, so the reflex surely fires within 2 updates of a random policy


@pytest.fixture(scope="module")
def ppo():
    spec = importlib.util.spec_from_file_location("ppo_with_reflex", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # flax's dataclasses look the module up
    spec.loader.exec_module(module)
    return module


RNGS = jax.random.split(jax.random.key(0), SEEDS)
FAST_COMPILE = {"xla_backend_optimization_level": 0}
LOW = np.full(SEEDS, TINY["THRESHOLD"], np.float32)


@pytest.fixture(scope="module")
def compiled(ppo):
    """jit(vmap(train)) per variant, called with (rngs, thresholds): one compile each. XLA's
    backend optimisation is off here (compiles in about 3 s instead of 10; same program)."""
    return {
        reflex: jax.jit(jax.vmap(ppo.make_train({**TINY, "REFLEX": reflex})), compiler_options=FAST_COMPILE)
        for reflex in (True, False)
    }


@pytest.fixture(scope="module")
def runs(compiled):
    return {
        reflex: (jax.block_until_ready(fn(RNGS, LOW)), jax.block_until_ready(fn(RNGS, LOW)))
        for reflex, fn in compiled.items()
    }


def test_shapes_and_finiteness(ppo, runs):
    updates, bins = 2, 2 * 16 * 2 // 16
    assert ppo.num_updates(ppo.config_of(TINY)) == updates and ppo.n_bins(ppo.config_of(TINY)) == bins
    for reflex, (out, _) in runs.items():
        for key in ("falls_per_bin", "cart_out_per_bin", "overrides_per_bin", "ri_wins_per_bin", "episodes_per_bin"):
            assert out[key].shape == (SEEDS, bins) and out[key].dtype == np.int32, key
            assert (np.asarray(out[key]) >= 0).all() and (np.asarray(out[key]) <= TINY["BIN_STEPS"]).all()
        assert out["loss"].shape == (SEEDS, updates, 4)
        assert out["eval_return"].shape == (SEEDS,) and out["eval_falls"].shape == (SEEDS,)
        assert np.isfinite(np.asarray(out["loss"])).all() and np.isfinite(np.asarray(out["eval_return"])).all()
        assert all(np.isfinite(np.asarray(leaf)).all() for leaf in jax.tree.leaves(out["params"]))
        assert ((1 <= np.asarray(out["eval_return"])) & (np.asarray(out["eval_return"]) <= TINY["EVAL_STEPS"])).all()
        assert (np.asarray(out["cart_out_per_bin"]) <= np.asarray(out["falls_per_bin"])).all()


def test_same_rng_same_outputs(runs):
    for first, second in runs.values():
        for a, b in zip(jax.tree.leaves(first), jax.tree.leaves(second)):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_the_reflex_overrides_only_when_present(runs):
    with_ri, without = runs[True][0], runs[False][0]
    assert np.asarray(with_ri["overrides_per_bin"]).sum() > 0
    assert (np.asarray(with_ri["overrides_per_bin"]) <= np.asarray(with_ri["ri_wins_per_bin"])).all()
    assert np.asarray(without["overrides_per_bin"]).sum() == 0 and np.asarray(without["ri_wins_per_bin"]).sum() == 0


def test_threshold_is_traced(compiled, runs):
    out = compiled[True](RNGS, np.full(SEEDS, 10.0, np.float32))  # never fires; no recompile
    assert np.asarray(out["ri_wins_per_bin"]).sum() == 0
    for a, b in zip(jax.tree.leaves(out), jax.tree.leaves(runs[False][0])):  # = no reflex at all
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


@pytest.mark.parametrize(
    "args, message",
    [
        (["--seeds", "1"], "at least 2 seeds"),
        (["--timesteps", "100"], "fewer than one PPO update"),
        (["--timesteps", "600"], "less than one bin"),
        (["--threshold", "nan"], "threshold"),
        (["--seeds", "many"], "invalid int value"),
    ],
)
def test_bad_arguments_one_line_exit_2(ppo, capsys, args, message):
    with pytest.raises(SystemExit) as exit_:
        ppo.main(args)  # refused before anything is compiled
    assert exit_.value.code == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and not captured.out, captured
