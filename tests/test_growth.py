"""The hierarchy grows without change (1.7, 8.2): a new RI of a new rank joins a trained vehicle
through the public interfaces alone, and adds the behaviour it stands for."""

from __future__ import annotations

import numpy as np
from scipy.stats import mannwhitneyu, wilcoxon

import ridax
from ridax.experiments import tasks
from ridax.worlds.grid.reflexes import LightAvoidingReflex

SEEDS, TRAIN, STEPS = 96, 200, 100


def _light_exposure(config, poses):
    """float [S]: the light the ring sensed, summed over the run, per seed (poses [S, T + 1, 3])."""
    table = config.world._host_tables["light_intensity"].sum(-1)
    rows, cols, headings = (np.asarray(poses[:, 1:, k], np.int64) for k in range(3))
    return table[rows, cols, headings].sum(-1)


def test_a_light_avoiding_ri_added_to_a_trained_task1_vehicle_keeps_it_away_from_the_light():
    """Task 1's trained vehicle with a light-avoiding RI added at a free rank under its collision
    RI (rank 2; the safety reflex keeps the last word), by ``config.replace`` only: it senses less
    light than without it, seed for seed. Its collisions rise (the jogs meet walls that the
    collision RI then catches: 6.8 -> 12.5 per 100 steps at 96 seeds) but stay below the
    reflex-only vehicle's (22.4), so the DA's learned avoidance still works under the new RI."""
    config = tasks.task1()
    trained = ridax.run(config, seeds=SEEDS, steps=TRAIN, record="bins").final.learner
    assert [r.rank for r in config.reflexes] == [2]
    grown = config.replace(reflexes=config.reflexes + (LightAvoidingReflex(rank=1),))
    assert grown.components == ("DA", "light-avoid", "collision")
    before = ridax.run(config, seeds=SEEDS, steps=STEPS, learner=trained)
    after = ridax.run(grown, seeds=SEEDS, steps=STEPS, learner=trained)
    light_before, light_after = _light_exposure(config, before.poses), _light_exposure(grown, after.poses)
    assert light_after.mean() < 0.8 * light_before.mean()
    assert wilcoxon(light_after, light_before, alternative="less").pvalue < 1e-3
    # the new RI takes control where it should, and the DA's learned avoidance keeps collisions low
    assert (np.asarray(after.overrides_per_bin)[..., 1].sum(-1) > 0).mean() > 0.5
    reflex_only = ridax.run(tasks.task0(), seeds=SEEDS, steps=STEPS, record="bins").total_collisions
    assert mannwhitneyu(after.total_collisions, reflex_only, alternative="less").pvalue < 1e-3
