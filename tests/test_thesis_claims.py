"""The thesis's qualitative claims for tasks 0 and 1 (7.3.3, 7.4.3), at 256 seeds x 100 steps.

Each claim is a one-sided significance test over seeds; the thesis ran one trial each.
"""

import numpy as np
import pytest
from scipy import stats

import ridax
from ridax import tasks
from ridax.readings import Readings

SEEDS, STEPS, ALPHA = 256, 100, 0.01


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


def test_reflexes_alone_collide_less_than_the_da_alone_only_under_some_heading_conventions(collisions):
    """7.3.3 / 7.4.3: RI-only 37 collisions against DA-only 64. Under the default convention
    (SE-ccw) the RI-only vehicle's start (2, 2, 0) faces a wall sooner and it collides about 31
    times, level with the DA alone (about 33): the ordering is not reproduced there (README,
    "Task 1"). Under S-ccw, the previous default, it holds (22 against 34)."""
    less = lambda a, b: stats.ttest_ind(a, b, equal_var=False, alternative="less").pvalue  # noqa: E731
    assert less(totals(collisions, "RI-only"), totals(collisions, "DA-only")) > 0.05
    south = Readings(headings="S-ccw")
    ri, da = (
        np.asarray(ridax.run(config, seeds=SEEDS, steps=STEPS).total_collisions).astype(float)
        for config in (tasks.task0(readings=south), tasks.task1(ri=False, readings=south))
    )
    assert less(ri, da) < ALPHA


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
