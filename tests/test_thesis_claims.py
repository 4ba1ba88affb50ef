"""The thesis's qualitative claims for tasks 0 and 1 (7.3.3, 7.4.3), at 1024 seeds x 100 steps.

Each claim is a one-sided significance test over seeds; the thesis ran one trial each.
"""

import numpy as np
import pytest
from scipy import stats

import ridax
from ridax.experiments import tasks

SEEDS, STEPS, ALPHA = 1024, 100, 0.01


@pytest.fixture(scope="module")
def collisions():
    """bool [SEEDS, STEPS] per vehicle."""
    vehicles = {"RIDA": tasks.task1(), "RI-only": tasks.task0(), "DA-only": tasks.task1(ri=False)}
    return {
        name: np.asarray(ridax.run(config, seeds=SEEDS, steps=STEPS).collisions) for name, config in vehicles.items()
    }


def totals(collisions, name):
    return collisions[name].sum(1).astype(float)


def test_rida_collides_less_than_the_reflexes_alone(collisions):
    result = stats.ttest_ind(
        totals(collisions, "RIDA"), totals(collisions, "RI-only"), equal_var=False, alternative="less"
    )
    assert result.pvalue < ALPHA


def test_reflexes_alone_collide_less_than_the_da_alone(collisions):
    """7.3.3 / 7.4.3: RI-only 37 collisions against DA-only 64. Here the gap is small (31, the
    same for every seed under the default SE-ccw, against about 35), so it needs 1024 seeds."""
    result = stats.ttest_ind(
        totals(collisions, "RI-only"), totals(collisions, "DA-only"), equal_var=False, alternative="less"
    )
    assert result.pvalue < ALPHA


def test_rida_collides_less_in_its_last_third_than_in_its_first(collisions):
    third = STEPS // 3
    first, last = collisions["RIDA"][:, :third].sum(1), collisions["RIDA"][:, -third:].sum(1)
    assert stats.wilcoxon(last, first, alternative="less").pvalue < ALPHA


def test_reflexes_alone_do_not_improve_over_time(collisions):
    """Fig. 7-6: task 0's collision rate shows no downward trend (nothing learns)."""
    third = STEPS // 3
    first, last = collisions["RI-only"][:, :third].sum(1), collisions["RI-only"][:, -third:].sum(1)
    assert stats.wilcoxon(last, first, alternative="less").pvalue > ALPHA


def test_the_da_alone_keeps_colliding_to_the_end_more_often_than_rida(collisions):
    """7.4.3: the DA-only vehicle 'continued to collide until virtually the end of the trial'.

    Counted as vehicles colliding in at least half of their last 10 steps.
    """
    late = {name: collisions[name][:, -10:].sum(1) >= 5 for name in ("RIDA", "DA-only")}
    table = [[late["DA-only"].sum(), SEEDS - late["DA-only"].sum()], [late["RIDA"].sum(), SEEDS - late["RIDA"].sum()]]
    assert stats.fisher_exact(table, alternative="greater").pvalue < ALPHA
