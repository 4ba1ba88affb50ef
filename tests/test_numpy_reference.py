"""The NumPy loop of benchmarks/numpy_vehicle.py is the engine's vehicle, seed for seed.

It re-does the counter hash in NumPy and all arithmetic in float32, so a seed's trajectory
can leave the engine's only where the last bit of a dot product or tanh (XLA's and NumPy's
differ) flips a near-tie in the DA's argmax. That did not happen for any seed of these runs;
over longer runs it does for a few per cent of the seeds after ~150 steps, as the weights'
rounding differences grow, which is why the horizon here is short.
"""

import importlib.util
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

import ridax
from ridax.runner import rng

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "numpy_vehicle.py"
_spec = importlib.util.spec_from_file_location("numpy_vehicle", _PATH)
numpy_vehicle = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(numpy_vehicle)

SEEDS, STEPS = 64, 60
#: Seeds allowed to leave the engine's trajectory through a float-rounding argmax flip.
MAX_DIVERGED = 1


def test_the_hash_matches_ridax_rng_bit_for_bit():
    seeds = np.array([0, 1, 7, 12345, 2**32 - 1], np.uint32)
    for step, stream, size in [(0, rng.STREAM_INIT, 421), (1, rng.STREAM_LEARNER, 25), (999, rng.STREAM_REFLEX + 2, 1)]:
        ours = numpy_vehicle.uniform(seeds, step, stream, size)
        theirs = np.stack(
            [np.asarray(rng.uniform("hash", jnp.uint32(s), jnp.int32(step), stream, (size,))) for s in seeds]
        )
        np.testing.assert_array_equal(ours.view(np.uint32), theirs.view(np.uint32))


@pytest.mark.parametrize(
    "config",
    [ridax.tasks.task1(), ridax.tasks.task1(ri=False), ridax.tasks.task1(sustain=3)],
    ids=["task1", "task1-no-ri", "task1-sustain3"],
)
def test_collision_counts_agree_with_the_engine(config):
    engine = ridax.run(config, seeds=SEEDS, steps=STEPS)
    reference = numpy_vehicle.run_numpy(config, np.arange(SEEDS), STEPS)
    engine_counts = np.asarray(engine.collisions_per_bin)
    diverged = ~np.all(engine_counts == reference["collisions_per_bin"], axis=1)
    print(f"{config.name}: {int(diverged.sum())} of {SEEDS} seeds diverged")
    assert diverged.sum() <= MAX_DIVERGED
    agree = ~diverged
    np.testing.assert_array_equal(np.asarray(engine.collisions)[agree], reference["collisions"][agree])
    np.testing.assert_array_equal(np.asarray(engine.winner)[agree], reference["winner"][agree])
    final_pose = np.stack([reference["final"][k] for k in ("row", "col", "heading")], 1)
    np.testing.assert_array_equal(np.asarray(engine.poses)[agree, -1], final_pose[agree])
