"""Tests for ridax.stats and ridax.plots against scipy / brute-force definitions."""

import math
import os
import warnings

import numpy as np
import pytest
import scipy.stats
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from ridax.experiments import stats as S

RNG = np.random.default_rng(12345)


def brute_poi(x, y, lower_is_better):
    """Mean over all pairs of 1[x better than y] + 0.5 * 1[tie]; averaged over columns."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    if x.ndim == 1:
        x, y = x[:, None], y[:, None]
    out = []
    for t in range(x.shape[1]):
        a, b = x[:, t][:, None], y[:, t][None, :]
        better = (a < b) if lower_is_better else (a > b)
        out.append(np.mean(better + 0.5 * (a == b)))
    return float(np.mean(out))


# ----------------------------------------------------------------- mean_ci
def test_mean_ci_matches_scipy_t_interval_1d():
    x = RNG.normal(2.0, 3.0, size=17)
    for conf in (0.5, 0.9, 0.95, 0.99):
        m, lo, hi = S.mean_ci(x, confidence=conf)
        elo, ehi = scipy.stats.t.interval(conf, x.size - 1, loc=x.mean(), scale=scipy.stats.sem(x))
        assert m.shape == () and float(m) == pytest.approx(x.mean())
        assert float(lo) == pytest.approx(elo, rel=1e-12)
        assert float(hi) == pytest.approx(ehi, rel=1e-12)


@pytest.mark.parametrize("axis", [0, 1, -1])
def test_mean_ci_matches_scipy_along_axis(axis):
    x = RNG.poisson(4.0, size=(9, 13)).astype(float)
    m, lo, hi = S.mean_ci(x, axis=axis)
    n = x.shape[axis]
    elo, ehi = scipy.stats.t.interval(0.95, n - 1, loc=x.mean(axis=axis), scale=scipy.stats.sem(x, axis=axis))
    assert m.shape == (x.shape[1 - (axis % 2)],)
    np.testing.assert_allclose(m, x.mean(axis=axis))
    np.testing.assert_allclose(lo, elo, rtol=1e-12)
    np.testing.assert_allclose(hi, ehi, rtol=1e-12)


def test_mean_ci_collapses_without_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for x in ([4.0], [0.1, 0.1, 0.1], np.full((5, 3), 7.0)):
            m, lo, hi = S.mean_ci(x)
            np.testing.assert_array_equal(lo, m)
            np.testing.assert_array_equal(hi, m)
            assert np.all(np.isfinite(m))
        # one collapsed column next to a varying one
        x = np.array([[1.0, 0.0], [1.0, 2.0], [1.0, 4.0]])
        m, lo, hi = S.mean_ci(x)
        assert lo[0] == hi[0] == 1.0
        assert lo[1] < 2.0 < hi[1]
        # single sample along axis 0 of a 2-D array
        m, lo, hi = S.mean_ci(np.array([[1.0, 2.0, 3.0]]))
        np.testing.assert_array_equal(lo, [1.0, 2.0, 3.0])
        np.testing.assert_array_equal(hi, [1.0, 2.0, 3.0])


@pytest.mark.parametrize("conf", [0.0, 1.0, -0.1, 1.5, float("nan")])
def test_mean_ci_bad_confidence(conf):
    with pytest.raises(ValueError, match="confidence"):
        S.mean_ci([1.0, 2.0], confidence=conf)


def test_mean_ci_bad_input():
    with pytest.raises(ValueError, match="empty"):
        S.mean_ci([])
    with pytest.raises(ValueError, match="NaN"):
        S.mean_ci([1.0, float("nan")])
    with pytest.raises(ValueError, match="axis"):
        S.mean_ci(np.ones((3, 2)), axis=2)


@settings(max_examples=60, deadline=None)
@given(
    hnp.arrays(
        np.float64, st.tuples(st.integers(1, 12), st.integers(1, 4)), elements=st.floats(-1e6, 1e6, allow_nan=False)
    ),
    st.floats(0.01, 0.99),
)
def test_mean_ci_property_lo_le_mean_le_hi(x, conf):
    m, lo, hi = S.mean_ci(x, confidence=conf)
    assert np.all(lo <= m) and np.all(m <= hi)
    np.testing.assert_allclose(m, x.mean(axis=0), rtol=1e-9, atol=1e-6)


# ----------------------------------------------------------------- iqm
def test_iqm_hand_computation():
    x = [10, 1, 7, 3, 100, 2, 5, 4]  # sorted: 1 2 3 4 | 5 7 ... -> keep 3 4 5 7
    assert S.iqm(x) == pytest.approx((3 + 4 + 5 + 7) / 4)
    # n = 10: trim int(2.5) = 2 from each end
    y = np.arange(10.0) ** 2
    assert S.iqm(y) == pytest.approx(np.mean(np.sort(y)[2:8]))


def test_iqm_columns_and_pooled():
    x = RNG.normal(size=(20, 3))
    cols = S.iqm(x)
    assert cols.shape == (3,)
    for t in range(3):
        assert cols[t] == pytest.approx(np.mean(np.sort(x[:, t])[5:15]))
    # axis=None is rliable's aggregate_iqm: all runs and tasks pooled
    assert S.iqm(x, axis=None) == pytest.approx(np.mean(np.sort(x.ravel())[15:45]))


def test_iqm_bad_input():
    with pytest.raises(ValueError, match="x"):
        S.iqm([])
    with pytest.raises(ValueError, match="NaN"):
        S.iqm([1.0, np.nan, 2.0])


# ----------------------------------------------------------------- bootstrap
def test_bootstrap_ci_covers_true_mean_and_matches_t():
    x = RNG.normal(3.0, 1.0, size=4000)
    point, lo, hi = S.bootstrap_ci(x, np.mean, reps=2000, seed=7)
    assert point == pytest.approx(x.mean())
    assert lo < 3.0 < hi
    _, tlo, thi = S.mean_ci(x)
    assert lo == pytest.approx(float(tlo), abs=0.01)
    assert hi == pytest.approx(float(thi), abs=0.01)
    assert hi - lo < 0.1


def test_bootstrap_ci_ends_are_the_stated_percentiles_of_the_same_draws():
    """The interval is the 2.5th and 97.5th percentiles of the resampled means (drawn as
    bootstrap_ci draws them), and as wide as the t-interval within 5 %; a 90 % one is narrower."""
    x = RNG.normal(0.0, 1.0, size=400)
    point, lo, hi = S.bootstrap_ci(x, np.mean, reps=4000, seed=11)
    means = x[np.random.default_rng(11).integers(0, x.size, size=(4000, x.size))].mean(axis=1)
    want_lo, want_hi = np.percentile(means, [2.5, 97.5])
    assert lo == pytest.approx(want_lo, rel=1e-12) and hi == pytest.approx(want_hi, rel=1e-12)
    _, tlo, thi = S.mean_ci(x)
    assert hi - lo == pytest.approx(float(thi - tlo), rel=0.05)
    _, lo90, hi90 = S.bootstrap_ci(x, np.mean, reps=4000, confidence=0.9, seed=11)
    assert lo90 == pytest.approx(np.percentile(means, 5.0), rel=1e-12) and hi90 - lo90 < 0.9 * (hi - lo)


def test_bootstrap_ci_deterministic_for_seed():
    x = RNG.poisson(3.0, size=30)
    a = S.bootstrap_ci(x, reps=500, seed=3)
    b = S.bootstrap_ci(x, reps=500, seed=3)
    c = S.bootstrap_ci(x, reps=500, seed=4)
    assert a == b
    assert a[1:] != c[1:]


def test_bootstrap_fast_paths_agree_with_generic():
    x = RNG.normal(size=25)
    x2 = RNG.normal(size=(25, 3))
    # the same index draws are used, so vectorised and per-resample paths agree
    assert np.allclose(
        S.bootstrap_ci(x, np.mean, reps=300, seed=1), S.bootstrap_ci(x, lambda s: np.mean(s), reps=300, seed=1)
    )
    assert np.allclose(
        S.bootstrap_ci(x2, np.mean, reps=300, seed=1), S.bootstrap_ci(x2, lambda s: np.mean(s), reps=300, seed=1)
    )
    assert np.allclose(
        S.bootstrap_ci(x, S.iqm, reps=300, seed=1), S.bootstrap_ci(x, lambda s: S.iqm(s), reps=300, seed=1)
    )


def test_bootstrap_ci_is_stratified_by_task_column():
    # column 0 is all 0, column 1 all 1: stratified resamples keep each column's
    # own runs, so the overall mean is exactly 0.5 every time. Pooled resampling
    # across columns would not.
    x = np.column_stack([np.zeros(10), np.ones(10)])
    point, lo, hi = S.bootstrap_ci(x, np.mean, reps=500, seed=0)
    assert point == lo == hi == 0.5
    # per-column statistics: column 1 is constant, column 0 varies
    y = np.column_stack([RNG.normal(size=10), np.full(10, 5.0)])
    _, lo, hi = S.bootstrap_ci(y, lambda s: s[:, 1].min(), reps=200, seed=0)
    assert lo == hi == 5.0
    # runs within a column are resampled independently per cell (not whole rows):
    # for x[:, 0] = 0..9 and x[:, 1] = 9..0 every row sums to 9, so resampling
    # whole rows would give a zero-width interval for the row-sum mean.
    z = np.column_stack([np.arange(10.0), np.arange(10.0)[::-1]])
    _, lo, hi = S.bootstrap_ci(z, lambda s: s.sum(axis=1).mean(), reps=500, seed=0)
    assert hi - lo > 1.0


def test_bootstrap_ci_percentiles_of_resamples():
    # reps=1: the single resampled statistic is both ends of the interval
    x = np.array([1.0, 2.0, 3.0])
    p, lo, hi = S.bootstrap_ci(x, reps=1, seed=0)
    assert p == 2.0 and lo == hi
    idx = np.random.default_rng(0).integers(0, 3, size=(1, 3))
    assert lo == pytest.approx(x[idx[0]].mean())


def test_bootstrap_ci_bad_input():
    with pytest.raises(ValueError, match="reps"):
        S.bootstrap_ci([1.0, 2.0], reps=0)
    with pytest.raises(ValueError, match="confidence"):
        S.bootstrap_ci([1.0, 2.0], confidence=1.0)
    with pytest.raises(ValueError, match="x"):
        S.bootstrap_ci(np.zeros((0, 3)))
    with pytest.raises(ValueError, match="NaN"):
        S.bootstrap_ci([1.0, np.nan])
    with pytest.raises(ValueError, match="statistic"):
        S.bootstrap_ci(np.ones((4, 2)), S.iqm)  # per-column array, not a scalar


# ----------------------------------------------------------------- probability of improvement
@pytest.mark.parametrize("lower", [True, False])
def test_poi_matches_brute_force_and_scipy(lower):
    x = RNG.poisson(3.0, size=23)  # integer data: many ties
    y = RNG.poisson(4.0, size=31)
    got = S.probability_of_improvement(x, y, lower_is_better=lower)
    assert got == pytest.approx(brute_poi(x, y, lower), abs=1e-12)
    # rliable: U / (n m) with alternative='greater' on the "higher is better" scale
    sx, sy = (-x, -y) if lower else (x, y)
    u = scipy.stats.mannwhitneyu(sx, sy, alternative="greater").statistic
    assert got == pytest.approx(u / (x.size * y.size), abs=1e-12)


def test_poi_2d_averages_columns():
    x = RNG.normal(size=(12, 4))
    y = RNG.normal(0.5, size=(9, 4))
    got = S.probability_of_improvement(x, y, lower_is_better=True)
    assert got == pytest.approx(brute_poi(x, y, True), abs=1e-12)
    per_col = [S.probability_of_improvement(x[:, t], y[:, t]) for t in range(4)]
    assert got == pytest.approx(np.mean(per_col))


def test_poi_known_values():
    assert S.probability_of_improvement([0, 0], [1, 1]) == 1.0  # lower is better
    assert S.probability_of_improvement([0, 0], [1, 1], lower_is_better=False) == 0.0
    assert S.probability_of_improvement([1, 2, 3], [1, 2, 3]) == 0.5
    assert S.probability_of_improvement([1.0], [1.0]) == 0.5


def test_poi_bad_input():
    with pytest.raises(ValueError, match="task columns"):
        S.probability_of_improvement(np.ones((3, 2)), np.ones((3, 3)))
    with pytest.raises(ValueError, match="ndim"):
        S.probability_of_improvement(np.ones(3), np.ones((3, 1)))
    with pytest.raises(ValueError, match="y"):
        S.probability_of_improvement([1.0], [])
    with pytest.raises(ValueError, match="x"):
        S.probability_of_improvement([np.nan], [1.0])


@settings(max_examples=80, deadline=None)
@given(
    hnp.arrays(np.int64, st.integers(1, 15), elements=st.integers(0, 5)),
    hnp.arrays(np.int64, st.integers(1, 15), elements=st.integers(0, 5)),
    st.booleans(),
)
def test_poi_property_complement_and_brute(x, y, lower):
    pxy = S.probability_of_improvement(x, y, lower_is_better=lower)
    pyx = S.probability_of_improvement(y, x, lower_is_better=lower)
    assert pxy + pyx == pytest.approx(1.0, abs=1e-12)
    assert pxy == pytest.approx(brute_poi(x, y, lower), abs=1e-12)
    assert pxy == pytest.approx(S.probability_of_improvement(y, x, lower_is_better=not lower))


def test_poi_ci():
    x = RNG.poisson(2.0, size=40)
    y = RNG.poisson(3.0, size=40)
    p, lo, hi = S.probability_of_improvement_ci(x, y, reps=500, seed=2)
    assert p == S.probability_of_improvement(x, y)
    assert lo < p < hi
    assert (p, lo, hi) == S.probability_of_improvement_ci(x, y, reps=500, seed=2)
    # fully separated samples: every resample gives 1
    assert S.probability_of_improvement_ci([0, 1, 0], [5, 6, 7], reps=50) == (1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="reps"):
        S.probability_of_improvement_ci(x, y, reps=0)


# ----------------------------------------------------------------- tests / effect sizes
def test_mann_whitney_matches_scipy():
    x = RNG.poisson(3.0, size=20)
    y = RNG.poisson(5.0, size=25)
    res = S.mann_whitney(x, y)
    ref = scipy.stats.mannwhitneyu(x, y, alternative="two-sided")
    assert res["U"] == pytest.approx(ref.statistic)
    assert res["p_value"] == pytest.approx(ref.pvalue)
    a, b = x[:, None], y[None, :]
    assert res["rank_biserial"] == pytest.approx(np.mean(a > b) - np.mean(a < b))
    assert res["p_value"] < 0.05  # clearly different Poisson means


def test_mann_whitney_all_ties():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        res = S.mann_whitney([2, 2, 2], [2, 2])
    assert res == {"U": 3.0, "p_value": 1.0, "rank_biserial": 0.0}


def test_welch_matches_scipy_and_effect_sizes():
    x = RNG.normal(1.0, 1.0, size=15)
    y = RNG.normal(0.0, 2.0, size=22)
    res = S.welch_t(x, y)
    ref = scipy.stats.ttest_ind(x, y, equal_var=False)
    assert res["t"] == pytest.approx(ref.statistic)
    assert res["p_value"] == pytest.approx(ref.pvalue)
    sp = math.sqrt(((14 * x.var(ddof=1)) + 21 * y.var(ddof=1)) / 35)
    d = (x.mean() - y.mean()) / sp
    assert res["cohen_d"] == pytest.approx(d)
    assert S.cohen_d(x, y) == pytest.approx(d)
    assert res["hedges_g"] == pytest.approx(d * (1 - 3 / (4 * 37 - 9)), rel=1e-4)
    assert abs(res["hedges_g"]) < abs(res["cohen_d"])
    assert S.hedges_g(x, y) == pytest.approx(res["hedges_g"])
    # welch df (Welch-Satterthwaite)
    vx, vy = x.var(ddof=1) / 15, y.var(ddof=1) / 22
    df = (vx + vy) ** 2 / (vx**2 / 14 + vy**2 / 21)
    assert res["df"] == pytest.approx(df)


def test_welch_constant_samples_no_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        same = S.welch_t([1, 1, 1], [1, 1])
        diff = S.welch_t([1, 1, 1], [2, 2])
    assert same["t"] == 0.0 and same["p_value"] == 1.0 and same["cohen_d"] == 0.0
    assert diff["t"] == -math.inf and diff["p_value"] == 0.0 and diff["cohen_d"] == -math.inf


def test_welch_bad_input():
    with pytest.raises(ValueError, match="x needs at least 2"):
        S.welch_t([1.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="y"):
        S.welch_t([1.0, 2.0], [np.nan, 1.0])
    with pytest.raises(ValueError, match="x"):
        S.welch_t(np.ones((3, 2)), np.ones(3))


# ----------------------------------------------------------------- power
@pytest.mark.parametrize("d, n", [(0.5, 64), (0.8, 26), (0.2, 394), (-0.5, 64)])
def test_seeds_for_power_textbook(d, n):
    assert S.seeds_for_power(d) == n


@pytest.mark.parametrize("d, alpha, power", [(0.5, 0.05, 0.8), (1.3, 0.01, 0.9), (0.05, 0.1, 0.5), (3.0, 0.05, 0.95)])
def test_seeds_for_power_is_minimal(d, alpha, power):
    n = S.seeds_for_power(d, alpha=alpha, power=power)
    assert S.power_two_sample_t(n, d, alpha) >= power
    if n > 2:
        assert S.power_two_sample_t(n - 1, d, alpha) < power


def test_power_matches_noncentral_t_and_alpha_at_zero():
    # under H0 the two-sided t-test rejects with probability alpha exactly
    assert S.power_two_sample_t(10, 0.0, 0.05) == pytest.approx(0.05, abs=1e-10)
    n, d = 20, 0.7
    df, nc = 2 * n - 2, d * math.sqrt(n / 2)
    tc = scipy.stats.t.ppf(0.975, df)
    ref = 1 - scipy.stats.nct.cdf(tc, df, nc) + scipy.stats.nct.cdf(-tc, df, nc)
    assert S.power_two_sample_t(n, d) == pytest.approx(ref)


def test_power_monte_carlo_agrees():
    rng = np.random.default_rng(0)
    n, d, sims = 26, 0.8, 4000
    a = rng.normal(d, 1, size=(sims, n))
    b = rng.normal(0, 1, size=(sims, n))
    p = scipy.stats.ttest_ind(a, b, axis=1).pvalue
    assert np.mean(p < 0.05) == pytest.approx(S.power_two_sample_t(n, d), abs=0.03)


def test_seeds_for_power_edges():
    assert S.seeds_for_power(0.0) == S.SEEDS_UNREACHABLE
    assert S.seeds_for_power(1e-300) == S.SEEDS_UNREACHABLE
    assert S.seeds_for_power(math.inf) == 2
    assert S.seeds_for_power(1e-3) > 10**6
    for kw in ({"alpha": 0.0}, {"alpha": 1.0}, {"power": 0.0}, {"power": 1.0}, {"power": 1.5}, {"alpha": float("nan")}):
        with pytest.raises(ValueError, match=next(iter(kw))):
            S.seeds_for_power(0.5, **kw)
    with pytest.raises(ValueError, match="effect_size"):
        S.seeds_for_power(float("nan"))


# ----------------------------------------------------------------- compare
def test_compare_consistent_with_parts():
    x = RNG.poisson(2.0, size=30)  # "RIDA": fewer collisions
    y = RNG.poisson(4.0, size=35)  # "no-RI"
    r = S.compare(x, y, lower_is_better=True, reps=400, seed=5)
    assert r == S.compare(x, y, lower_is_better=True, reps=400, seed=5)
    assert r["lower_is_better"] is True
    assert r["x"]["n"] == 30 and r["y"]["n"] == 35
    m, lo, hi = S.mean_ci(x)
    assert r["x"]["mean"] == pytest.approx(float(m))
    assert r["x"]["mean_ci"] == pytest.approx((float(lo), float(hi)))
    assert r["x"]["iqm"] == pytest.approx(S.iqm(x))
    for side in ("x", "y"):
        s = r[side]
        assert s["mean_boot_ci"][0] <= s["mean"] <= s["mean_boot_ci"][1]
        assert s["iqm_boot_ci"][0] <= s["iqm"] <= s["iqm_boot_ci"][1]
    poi = r["probability_of_improvement"]
    assert poi["point"] == pytest.approx(S.probability_of_improvement(x, y))
    assert 0.5 < poi["lo"] <= poi["point"] <= poi["hi"]
    md = r["mean_difference"]
    assert md["point"] == pytest.approx(x.mean() - y.mean())
    assert md["lo"] < md["point"] < md["hi"] < 0
    assert r["mann_whitney"] == S.mann_whitney(x, y)
    assert r["welch"] == S.welch_t(x, y)
    assert r["seeds_for_power_80"] == S.seeds_for_power(r["welch"]["cohen_d"])
    # direction flips the probability of improvement only
    r2 = S.compare(x, y, lower_is_better=False, reps=400, seed=5)
    assert r2["probability_of_improvement"]["point"] == pytest.approx(1 - poi["point"])
    assert r2["welch"] == r["welch"]


def test_compare_bad_input():
    with pytest.raises(ValueError, match="x needs at least 2"):
        S.compare([1.0], [1.0, 2.0])
    with pytest.raises(ValueError, match="reps"):
        S.compare([1.0, 2.0], [1.0, 2.0], reps=0)
    with pytest.raises(ValueError, match="y"):
        S.compare([1.0, 2.0], [])


# ----------------------------------------------------------------- learning curves
def test_learning_curve_measures_hand_made():
    c = np.array(
        [
            [1, 0, 0, 0, 2],  # window starts at bin 1 -> step 10
            [0, 0, 0, 1, 1],  # bin 0 -> step 0
            [1, 0, 0, 1, 0],  # never three zeros in a row -> 5 * 10
            [3, 2, 1, 0, 0],  # trailing two zeros are not a full window -> 50
            [1, 1, 0, 0, 0],  # exactly at the end -> bin 2 -> step 20
        ]
    )
    m = S.learning_curve_measures(c)
    np.testing.assert_array_equal(m["steps_to_criterion"], [10, 0, 50, 50, 20])
    np.testing.assert_array_equal(m["total"], [3, 2, 2, 6, 2])
    np.testing.assert_allclose(m["auc"], [np.trapezoid(r) if hasattr(np, "trapezoid") else np.trapz(r) for r in c])
    assert m["total"].dtype == np.int64 and m["steps_to_criterion"].dtype == np.int64
    # window of 1 bin: first zero bin; window of 2
    np.testing.assert_array_equal(
        S.learning_curve_measures(c, window_bins=1)["steps_to_criterion"], [10, 0, 10, 30, 20]
    )
    np.testing.assert_array_equal(
        S.learning_curve_measures(c, window_bins=2)["steps_to_criterion"], [10, 0, 10, 30, 20]
    )
    # window longer than the record: never reached
    np.testing.assert_array_equal(
        S.learning_curve_measures(np.zeros((2, 2)), window_bins=3)["steps_to_criterion"], [20, 20]
    )
    assert S.learning_curve_measures(c, bin_steps=5)["steps_to_criterion"][0] == 5


def test_learning_curve_measures_brute_force_random():
    c = RNG.poisson(0.7, size=(50, 30))
    m = S.learning_curve_measures(c, window_bins=3)
    for s in range(50):
        want = 300
        for b in range(28):
            if np.all(c[s, b : b + 3] == 0):
                want = 10 * b
                break
        assert m["steps_to_criterion"][s] == want
    assert S.learning_curve_measures(c[:, :1])["auc"].tolist() == [0.0] * 50


def test_learning_curve_measures_bad_input():
    with pytest.raises(ValueError, match="counts_per_bin"):
        S.learning_curve_measures(np.array([1, 2, 3]))
    with pytest.raises(ValueError, match="counts_per_bin"):
        S.learning_curve_measures(np.array([[1, -1]]))
    with pytest.raises(ValueError, match="counts_per_bin"):
        S.learning_curve_measures(np.array([[1.0, np.nan]]))
    with pytest.raises(ValueError, match="counts_per_bin"):
        S.learning_curve_measures(np.zeros((0, 4)))
    with pytest.raises(ValueError, match="window_bins"):
        S.learning_curve_measures(np.zeros((2, 4)), window_bins=0)


# ----------------------------------------------------------------- plots
def test_plot_learning_curves_writes_png(tmp_path):
    import matplotlib
    from PIL import Image

    from ridax.views.plots import plot_learning_curves

    backend = matplotlib.get_backend()
    curves = {
        "RIDA": RNG.poisson(1.0, size=(8, 20)),
        "no-RI": RNG.poisson(2.0, size=(8, 20)),
        "single": RNG.poisson(1.0, size=20),
    }
    out = tmp_path / "sub" / "curves.png"
    got = plot_learning_curves(curves, out, title="t", reference={"RIDA": [1.0] * 10, "thesis": [2.0, 1.5, 1.0]})
    assert os.fspath(got) == os.fspath(out)
    assert out.stat().st_size > 0
    with Image.open(out) as im:
        im.verify()
    with Image.open(out) as im:
        assert im.format == "PNG" and im.size[0] > 100 and im.size[1] > 100
    assert sorted(p.name for p in out.parent.iterdir()) == ["curves.png"]  # no temp files left
    assert matplotlib.get_backend() == backend
    # overwriting in place works (os.replace)
    plot_learning_curves({"a": np.ones((3, 4))}, out)
    assert sorted(p.name for p in out.parent.iterdir()) == ["curves.png"]


def test_plot_learning_curves_bad_input(tmp_path):
    from ridax.views.plots import plot_learning_curves

    with pytest.raises(ValueError, match="curves"):
        plot_learning_curves({}, tmp_path / "x.png")
    with pytest.raises(ValueError, match="NaN"):
        plot_learning_curves({"a": np.array([[1.0, np.nan]])}, tmp_path / "x.png")
    assert list(tmp_path.iterdir()) == []


def test_a_ratio_of_means_with_a_zero_denominator_is_infinite_not_huge():
    from ridax.experiments.reports import _ratio_of_means

    assert _ratio_of_means(np.array([[1.0, 0.0], [2.0, 0.0]])) == np.inf
    assert _ratio_of_means(np.zeros((3, 2))) == np.inf
    assert _ratio_of_means(np.array([[1.0, 2.0], [3.0, 2.0]])) == 1.0
    point, lo, hi = S.bootstrap_ci(np.array([[1, 0], [1, 0], [1, 0], [1, 1.0]]), statistic=_ratio_of_means, reps=500)
    assert point == 4.0 and np.isfinite(lo) and hi == np.inf


# --- summaries that never mislead: no zero-width or negative intervals, no means of capped values


def test_mean_summary_of_identical_seeds_has_no_zero_width_interval():
    s = S.mean_summary([3.0] * 8)
    assert s["ci95"] is None and s["all_equal"] and s["n"] == 8
    assert S.format_ci(s["mean"], s["ci95"], 1, n=s["n"]) == "3.0 (all 8 equal)"


def test_mean_summary_of_a_count_never_dips_below_zero():
    s = S.mean_summary([0, 0, 0, 0, 0, 0, 0, 1], lower=0.0)
    assert s["ci95"][0] == 0.0 < s["mean"] < s["ci95"][1] and s["ci_method"] == "bootstrap"
    assert S.mean_summary([0, 0, 0, 0, 0, 0, 0, 1])["ci95"][0] < 0  # the plain t interval would


def test_a_count_interval_is_never_cut_to_a_bound_the_data_did_not_reach():
    """A skewed count whose t interval dips below 0 (mean 10.2 gave "[0.0, 21.1]" when cut)
    gets the bootstrap interval of its mean: inside the data's range, above 0 here."""
    x = np.array([1, 1, 2, 2, 3, 3, 4, 5, 40, 41], float)
    t_lo = S.mean_ci(x)[1]
    assert t_lo < 0  # the t interval reaches below any count
    s = S.mean_summary(x, lower=0.0)
    assert s["ci_method"] == "bootstrap" and x.min() <= s["ci95"][0] < s["mean"] < s["ci95"][1] <= x.max()
    assert s["ci95"] == list(S.bootstrap_ci(x, reps=2000, seed=0)[1:])
    wide = S.mean_summary(x + 100, lower=0.0)  # far from the bound: the t interval, unchanged
    assert wide["ci_method"] == "t" and wide["ci95"] == [float(v) for v in S.mean_ci(x + 100)[1:]]


@given(k=st.integers(0, 40), extra=st.integers(0, 40))
def test_proportion_interval_is_inside_0_1_with_width(k, extra):
    n = k + extra
    if n == 0:
        return
    s = S.proportion_summary([True] * k + [False] * extra)
    lo, hi = s["ci95"]
    assert 0.0 <= lo <= s["share"] <= hi <= 1.0 and hi - lo > 0


@given(
    data=st.lists(st.tuples(st.integers(1, 400), st.booleans()), min_size=1, max_size=60),
    thesis=st.integers(1, 400),
)
def test_censored_quantiles_are_observed_values_or_beyond_the_cap(data, thesis):
    values = np.array([v if found else 400 for v, found in data])
    found = np.array([f for _, f in data])
    s = S.censored_summary(values, found, 400, thesis=thesis)
    censored = 1 - found.mean()
    for q, key in ((0.25, "q25"), (0.5, "median"), (0.75, "q75")):
        # a quantile lies beyond the cap exactly when more than 1 - q of the seeds were censored
        assert (s[key] is None) == (int(np.ceil(q * len(values))) > found.sum())
        if s[key] is not None:
            assert s[key] in set(values[found].tolist())
    assert s["observed"]["share"] == pytest.approx(1 - censored)
    assert s["as_good_as_thesis"]["k"] == int((found & (values <= thesis)).sum())
    assert "mean" not in s
    assert S.format_quantiles(s).count(">400") == sum(s[k] is None for k in ("q25", "median", "q75"))


# ----------------------------------------------------------------- against scipy, on fixed data
FIXED_X = np.array([3.1, 0.4, 2.2, 5.9, 1.7, 0.9, 4.4, 2.8, 0.2, 3.6])
FIXED_Y = np.array([1.2, 0.1, 0.8, 2.5, 0.3, 1.9, 0.7, 1.1, 0.6, 2.2, 0.9, 0.4])


@pytest.mark.parametrize("alternative", ["two-sided", "less", "greater"])
def test_one_and_two_sided_tests_are_scipys(alternative):
    mw = S.mann_whitney(FIXED_X, FIXED_Y, alternative=alternative)
    assert mw["p_value"] == scipy.stats.mannwhitneyu(FIXED_X, FIXED_Y, alternative=alternative).pvalue
    welch = S.welch_t(FIXED_X, FIXED_Y, alternative=alternative)
    want = scipy.stats.ttest_ind(FIXED_X, FIXED_Y, equal_var=False, alternative=alternative).pvalue
    assert welch["p_value"] == pytest.approx(want, rel=1e-12)


def test_one_sided_p_values_point_the_stated_way():
    greater = S.welch_t(FIXED_X, FIXED_Y, alternative="greater")["p_value"]
    less = S.welch_t(FIXED_X, FIXED_Y, alternative="less")["p_value"]
    two = S.welch_t(FIXED_X, FIXED_Y)["p_value"]
    assert greater < 0.05 < less and greater == pytest.approx(two / 2) and greater + less == pytest.approx(1.0)
    assert S.welch_t([1.0, 1.0], [0.0, 0.0], alternative="less")["p_value"] == 1.0
    assert S.welch_t([1.0, 1.0], [0.0, 0.0], alternative="greater")["p_value"] == 0.0
    with pytest.raises(ValueError, match="alternative: 'bigger'"):
        S.mann_whitney(FIXED_X, FIXED_Y, alternative="bigger")


def test_benjamini_hochberg_is_scipys_and_skips_untested_claims():
    p = np.array([0.01, 0.04, 0.03, 0.20, 0.005, np.nan, 0.5])
    got = S.adjust_p(p)
    tested = ~np.isnan(p)
    np.testing.assert_allclose(got[tested], scipy.stats.false_discovery_control(p[tested]), rtol=1e-12)
    assert np.isnan(got[5]) and (got[tested] >= p[tested]).all()
    np.testing.assert_allclose(S.adjust_p(p, "by")[tested], scipy.stats.false_discovery_control(p[tested], method="by"))
    by_hand = np.minimum.accumulate((np.sort(p[tested]) * 6 / np.arange(1, 7))[::-1])[::-1]
    np.testing.assert_allclose(np.sort(got[tested]), by_hand)
    with pytest.raises(ValueError, match="p_values"):
        S.adjust_p([0.5, 1.5])
    with pytest.raises(ValueError, match="method"):
        S.adjust_p([0.5], "holm")


@pytest.mark.parametrize("statistic", [np.mean, np.median, S.iqm])
def test_bca_is_scipys_bootstrap(statistic):
    point, lo, hi = S.bootstrap_ci(FIXED_X, statistic, reps=3000, seed=5, method="BCa")
    fn = (lambda s, axis=-1: S.iqm(s, axis=axis)) if statistic is S.iqm else statistic
    want = scipy.stats.bootstrap(
        (FIXED_X,), fn, n_resamples=3000, method="BCa", vectorized=True, rng=np.random.default_rng(5)
    ).confidence_interval
    assert (lo, hi) == (want.low, want.high) and point == float(statistic(FIXED_X))
    _, plo, phi = S.bootstrap_ci(FIXED_X, statistic, reps=3000, seed=5)
    assert (lo, hi) != (plo, phi)  # a different interval from the percentile one
    with pytest.raises(ValueError, match="method: 'bca'"):
        S.bootstrap_ci(FIXED_X, method="bca")


def test_score_distribution_is_the_share_above_each_threshold_with_a_band(tmp_path):
    from PIL import Image

    from ridax.views import plots

    x = np.array([0, 1, 1, 2, 5, 9], float)
    taus = np.array([-1, 0, 1, 4.5, 9])
    curve, lo, hi = plots.score_distribution(x, taus, reps=500, seed=3)
    np.testing.assert_allclose(curve, [1, 5 / 6, 3 / 6, 2 / 6, 0])
    assert (lo <= curve).all() and (curve <= hi).all() and hi[2] - lo[2] > 0.2
    idx = np.random.default_rng(3).integers(0, 6, size=(500, 6))
    want = np.percentile((x[idx][:, :, None] > taus).mean(1), [2.5, 97.5], axis=0)
    np.testing.assert_allclose([lo, hi], want)
    out = plots.plot_score_distributions({"a": x, "b": x + 3}, tmp_path / "sd.png", reps=50)
    with Image.open(out) as im:
        assert im.format == "PNG" and im.size[0] > 300
    with pytest.raises(ValueError, match="values"):
        plots.score_distribution([np.nan], taus)


# --- the mutants that survived scripts/mutation.py on stats.py, each pinned by its exact behaviour ---


def test_format_ci_writes_two_decimals_by_default_for_python_and_numpy_floats():
    assert S.format_ci(1.23456, [1.0, 2.5]) == "1.23 [1.00, 2.50]"
    assert S.format_ci(np.float32(0.5), (np.float64(0.25), 1)) == "0.50 [0.25, 1.00]"
    assert S.format_ci(math.inf, [0.0, math.nan], digits=1) == "inf [0.0, nan]"


def test_censored_summary_refuses_values_and_observed_of_different_shapes():
    with pytest.raises(ValueError, match="same non-empty shape"):
        S.censored_summary([1.0, 2.0, 3.0], [True, False], cap=400)
    with pytest.raises(ValueError, match="same non-empty shape"):
        S.censored_summary([], [], cap=400)


def test_mean_ci_refuses_an_axis_one_past_the_last():
    x = np.ones((4, 3))
    with pytest.raises(ValueError, match="axis 2 is out of range"):
        S.mean_ci(x, axis=2)
    with pytest.raises(ValueError, match="axis -3 is out of range"):
        S.mean_ci(x, axis=-3)
    assert np.shape(S.mean_ci(x, axis=-2)[0]) == (3,)


def test_the_bootstraps_default_to_2000_resamples_as_documented(monkeypatch):
    drawn = []
    interval = S._percentile_interval
    monkeypatch.setattr(
        S, "_percentile_interval", lambda samples, c: drawn.append(len(samples)) or interval(samples, c)
    )
    x, y = RNG.normal(size=30), RNG.normal(size=20)
    assert S.bootstrap_ci(x) == S.bootstrap_ci(x, reps=2000)
    S.probability_of_improvement_ci(x, y)
    assert drawn == [2000, 2000, 2000]


def test_bca_resamples_a_two_point_sample():
    """Two distinct values are enough spread to resample: the interval spans them."""
    point, lo, hi = S.bootstrap_ci(np.array([1.0, 3.0]), method="BCa")
    assert point == 2.0 and lo < point < hi


def test_every_resample_can_draw_the_first_seed():
    """A lone outlier at index 0 must reach the bootstrap draws of every resampling loop."""
    x, y = np.array([100.0, 0, 0, 0, 0]), np.zeros(5)
    out = S.compare(x, y, reps=500)
    assert out["mean_difference"]["hi"] > 0  # resamples that hold x[0]
    out = S.compare(y, x, reps=500)
    assert out["mean_difference"]["lo"] < 0
    # y[0] is the only y that a constant x of 5 beats lower: P(x better) = 4/5, and resamples vary
    _, lo, hi = S.probability_of_improvement_ci(np.full(5, 5.0), np.array([0.0, 10, 10, 10, 10]), reps=500)
    assert lo <= 0.6 and hi == 1.0  # excluding y[0], every resample would give 1


def test_adjust_p_takes_the_bounds_zero_and_one():
    np.testing.assert_allclose(S.adjust_p([0.0, 1.0, 0.5]), scipy.stats.false_discovery_control([0.0, 1.0, 0.5]))
    with pytest.raises(ValueError, match=r"in \[0, 1\]"):
        S.adjust_p([-1e-12, 0.5])


def test_welch_t_with_one_constant_sample_is_scipys():
    x, y = np.full(6, 2.0), np.array([1.0, 2.5, 3.0, 4.0, 2.0, 3.5])
    want = scipy.stats.ttest_ind(x, y, equal_var=False)
    got = S.welch_t(x, y)
    assert got["t"] == pytest.approx(want.statistic) and got["p_value"] == pytest.approx(want.pvalue)
    assert got["df"] == pytest.approx(y.size - 1)  # Welch-Satterthwaite: all the variance is y's


@pytest.mark.parametrize("shift", [1.0, 0.5, -1.0])
def test_welch_t_of_two_constant_samples_by_their_difference(shift):
    x, y = np.full(4, 2.0 + shift), np.full(3, 2.0)
    two = S.welch_t(x, y)
    assert two == {
        "t": math.copysign(math.inf, shift),
        "df": 5.0,
        "p_value": 0.0,
        **{k: two[k] for k in two if k in ("cohen_d", "hedges_g")},
    }
    assert S.welch_t(x, y, alternative="greater")["p_value"] == (0.0 if shift > 0 else 1.0)
    assert S.welch_t(x, y, alternative="less")["p_value"] == (0.0 if shift < 0 else 1.0)
    same = S.welch_t(y, np.full(5, 2.0))
    assert same["t"] == 0.0 and same["p_value"] == 1.0 and same["df"] == 6.0


def test_seeds_for_power_is_unreachable_once_the_count_passes_2_to_the_62():
    z = scipy.stats.norm.ppf(0.975) + scipy.stats.norm.ppf(0.8)
    d = z / math.sqrt(2.0**62.5 / 2.0)  # the normal approximation gives 2**62.5 seeds
    assert S.seeds_for_power(d) == S.SEEDS_UNREACHABLE
    assert S.seeds_for_power(0.5) == 64  # a count well inside the guard is searched for


@pytest.mark.parametrize("d", [8.0, 10.0, 30.0])
def test_seeds_for_power_never_goes_below_two(d):
    assert S.seeds_for_power(d) == 2 and S.power_two_sample_t(2, d) >= 0.8


def test_compare_reports_the_sample_std_and_seeds_each_bootstrap_apart():
    x, y = RNG.normal(size=12), RNG.normal(1.0, size=9)
    out = S.compare(x, y, reps=300, seed=7)
    assert out["x"]["std"] == pytest.approx(np.std(x, ddof=1)) and out["y"]["std"] == pytest.approx(np.std(y, ddof=1))
    s = S._child_seeds(7, 6)
    assert out["x"]["mean_boot_ci"] == S.bootstrap_ci(x, np.mean, reps=300, seed=s[0])[1:]
    assert (out["y"]["iqm"], *out["y"]["iqm_boot_ci"]) == S.bootstrap_ci(y, S.iqm, reps=300, seed=s[3])


def test_the_bootstraps_chunking_changes_no_draw(monkeypatch):
    """Equivalent mutants: the chunk size (``_CHUNK_ELEMENTS``) bounds memory only."""
    x = RNG.normal(size=(40, 3))
    want = S.bootstrap_ci(x, reps=500)
    monkeypatch.setattr(S, "_CHUNK_ELEMENTS", 7)
    assert S.bootstrap_ci(x, reps=500) == want
    monkeypatch.setattr(S, "_CHUNK_ELEMENTS", 2 << 22)
    assert S.bootstrap_ci(x, reps=500) == want
