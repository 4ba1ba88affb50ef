"""Statistics for comparing learning speed of vehicle variants over many seeds.

Typical use: per-seed collision counts of two variants (e.g. "RIDA" vs
"no-RI"), where *lower is better*::

    from ridax import stats
    res = stats.compare(collisions_rida, collisions_nori, lower_is_better=True)

All functions are pure: NumPy arrays in, floats / NumPy arrays / plain dicts
out. Every random quantity is drawn from ``np.random.default_rng(seed)`` with
an explicit integer ``seed``, so results are reproducible.

Several definitions follow *rliable* (Agarwal et al., "Deep Reinforcement
Learning at the Edge of the Statistical Precipice", NeurIPS 2021;
https://github.com/google-research/rliable):

* interquartile mean -- ``rliable/metrics.py::aggregate_iqm``
  (``scipy.stats.trim_mean(scores, 0.25)``);
* probability of improvement -- ``rliable/metrics.py::probability_of_improvement``
  (Mann-Whitney U / (n*m) per task, averaged over tasks);
* stratified percentile bootstrap -- ``rliable/library.py::StratifiedBootstrap``,
  ``StratifiedIndependentBootstrap`` and ``get_interval_estimates``
  (resample runs with replacement independently within each task column).

They are reimplemented here in NumPy (rliable itself depends on ``arch``).

Shapes: ``[runs]`` is one measure over seeds; ``[runs, tasks]`` is rliable's
score matrix (one column per task / environment / measure).
"""

from __future__ import annotations

import math
import numbers
import sys
import warnings
from typing import Callable

import numpy as np
import scipy.stats

__all__ = [
    "ALTERNATIVES",
    "SEEDS_UNREACHABLE",
    "adjust_p",
    "mean_ci",
    "mean_summary",
    "format_ci",
    "proportion_summary",
    "censored_summary",
    "format_quantiles",
    "iqm",
    "bootstrap_ci",
    "probability_of_improvement",
    "probability_of_improvement_ci",
    "mann_whitney",
    "welch_t",
    "cohen_d",
    "hedges_g",
    "power_two_sample_t",
    "seeds_for_power",
    "compare",
    "learning_curve_measures",
]

#: Returned by :func:`seeds_for_power` when no finite number of seeds reaches the
#: requested power: the effect size is 0 (or so small that the count would not
#: fit in 63 bits). It is ``sys.maxsize`` so that a check like
#: ``n_seeds >= seeds_for_power(d)`` correctly reads "not enough".
SEEDS_UNREACHABLE: int = sys.maxsize

# Upper bound on elements materialised at once by the vectorised bootstrap.
_CHUNK_ELEMENTS = 1 << 22


# --------------------------------------------------------------------------
# validation helpers
# --------------------------------------------------------------------------
def _as_array(name: str, x, ndims: tuple[int, ...] = (1, 2)) -> np.ndarray:
    """Float64 array from ``x``; ValueError naming ``name`` if unusable."""
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a numeric array: {exc}") from None
    if arr.ndim not in ndims:
        want = " or ".join(f"{d}-D" for d in ndims)
        raise ValueError(f"{name} must be {want}, got shape {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"{name} must not be empty, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} contains NaN or inf")
    return arr


def _check_confidence(confidence) -> float:
    try:
        c = float(confidence)
    except (TypeError, ValueError):
        raise ValueError(f"confidence must be a number in (0, 1), got {confidence!r}") from None
    if not 0.0 < c < 1.0:  # also rejects NaN
        raise ValueError(f"confidence must be in (0, 1), got {confidence!r}")
    return c


def _check_reps(reps) -> int:
    if isinstance(reps, bool) or not isinstance(reps, numbers.Integral) or reps < 1:
        raise ValueError(f"reps must be an integer >= 1, got {reps!r}")
    return int(reps)


def _check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    return int(seed)


def _check_pair(x, y) -> tuple[np.ndarray, np.ndarray]:
    """Validate two [runs] or [runs, tasks] arrays with matching task columns."""
    x = _as_array("x", x)
    y = _as_array("y", y)
    if x.ndim != y.ndim:
        raise ValueError(f"x and y must have the same ndim, got x {x.shape} and y {y.shape}")
    if x.ndim == 2 and x.shape[1] != y.shape[1]:
        raise ValueError(f"x and y must have the same number of task columns, got x {x.shape} and y {y.shape}")
    return x, y


def _child_seeds(seed: int, k: int) -> list[int]:
    """``k`` independent integer seeds derived deterministically from ``seed``."""
    state = np.random.SeedSequence(seed).generate_state(k, dtype=np.uint32)
    return [int(s) for s in state]


def _percentile_interval(samples: np.ndarray, confidence: float) -> tuple[float, float]:
    alpha = 1.0 - confidence
    # +-inf samples (an unbounded statistic, e.g. a ratio over a zero mean) stand in as the
    # largest floats, so that interpolating between two of them does not give inf - inf = nan
    big = np.finfo(np.float64).max
    samples = np.clip(np.asarray(samples, np.float64), -big, big)
    lo, hi = np.percentile(samples, [100.0 * alpha / 2.0, 100.0 * (1.0 - alpha / 2.0)])
    unbounded = lambda v: float(np.copysign(np.inf, v)) if abs(v) >= big / 2 else float(v)  # noqa: E731
    return unbounded(lo), unbounded(hi)


# --------------------------------------------------------------------------
# point estimates and intervals
# --------------------------------------------------------------------------
def mean_summary(x, lower: float | None = None) -> dict:
    """{"mean", "ci95", "n"}: the mean over seeds of 1-D ``x`` with its Student-t 95 %
    interval (:func:`mean_ci`), as JSON-able numbers. ``lower``: the measure's least possible
    value (0 for counts, rates and times). Where the t interval reaches below it (skewed counts
    at small n), ``ci95`` is the percentile bootstrap interval of the mean instead (2000
    resamples, seed 0), which lies within the data's range, and ``ci_method`` says
    "bootstrap" ("t" otherwise): an interval is never cut to a bound the data did not reach.
    Where every seed gave the same value the interval would have zero width: ``ci95`` is then
    None and ``all_equal`` True, and :func:`format_ci` writes "x (all n equal)"."""
    arr = _as_array("x", x, (1,))
    mean, lo, hi = mean_ci(arr)
    out = {"mean": float(mean), "ci95": [float(lo), float(hi)], "n": int(arr.size), "ci_method": "t"}
    if arr.size and np.ptp(arr) == 0:
        out.update(ci95=None, all_equal=True)
    elif lower is not None and lo < lower:
        _, b_lo, b_hi = bootstrap_ci(arr, reps=2000, seed=0)
        out.update(ci95=[float(b_lo), float(b_hi)], ci_method="bootstrap")
    return out


def format_ci(point, ci, digits: int = 2, width: int = 0, n: int | None = None) -> str:
    """``point [lo, hi]`` with ``digits`` decimals, each number right-aligned to ``width``;
    "-" for a missing number, "inf"/"nan" as such; ``ci=None`` (every seed the same,
    :func:`mean_summary`): ``point (all n equal)``. The one formatter of every table."""

    def checked(x, name):
        if x is not None and (isinstance(x, (str, bytes)) or np.ndim(x) != 0 or np.asarray(x).dtype.kind not in "iuf"):
            raise TypeError(f"format_ci: {name} must be a number or None, got {type(x).__name__} {x!r}")
        return x

    point = checked(point, "point")
    if ci is not None:
        if isinstance(ci, (str, bytes)) or not hasattr(ci, "__len__") or len(ci) != 2:
            raise TypeError(f"format_ci: ci must be a (lo, hi) pair or None, got {ci!r}")
        ci = (checked(ci[0], "ci[0]"), checked(ci[1], "ci[1]"))

    def number(x, w=width):
        if x is None:
            return "-".rjust(w)
        if isinstance(x, float) and not math.isfinite(x):
            return str(x).rjust(w)
        return f"{x:{w}.{digits}f}"

    if ci is None and point is not None:
        return f"{number(point)} {'(all ' + str(n) + ' equal)' if n else '(all equal)'}"
    return f"{number(point)} [{number(ci[0])}, {number(ci[1])}]"


def proportion_summary(successes, confidence: float = 0.95) -> dict:
    """{"share", "ci95", "n", "k"}: the share of True in 1-D bool ``successes`` with its Wilson
    score interval (never zero-width, never outside [0, 1], even at 0 or n of n)."""
    given = np.asarray(successes) if successes is not None else np.asarray([None])
    if given.dtype.kind not in "biuf" or (given.dtype.kind != "b" and not np.isin(given, (0, 1)).all()):
        shown = given.dtype if given.dtype.kind not in "iuf" else "values other than 0 and 1"
        raise ValueError(f"successes must be bools (or 0/1), got {shown}")  # NaN would count as a success
    arr = given.astype(bool).reshape(-1)
    if arr.size == 0:
        raise ValueError("successes must not be empty")
    k, n = int(arr.sum()), int(arr.size)
    ci = scipy.stats.binomtest(k, n).proportion_ci(_check_confidence(confidence), method="wilson")
    return {"share": k / n, "ci95": [float(ci.low), float(ci.high)], "n": n, "k": k}


def censored_summary(values, observed, cap: float, thesis: float | None = None) -> dict:
    """Quantiles of a measure capped at ``cap`` (steps to find the light, where a leg that
    did not find it stopped at the cap): never a mean, since the capped values are only lower
    bounds.

    values: [n] the measure; observed: bool [n], the event happened (False: censored at
    ``cap``). Returns {"n", "observed": :func:`proportion_summary`, "median", "q25", "q75"}, a
    quantile being None where more than that share of seeds were censored (it lies beyond the
    cap; tables write ">cap"), and with ``thesis`` (a single trial's value) "as_good_as_thesis":
    the share of seeds whose event happened within ``thesis``, i.e. how likely one trial as good
    as the thesis's is.
    """
    values = np.asarray(values, np.float64).reshape(-1)
    observed = np.asarray(observed, bool).reshape(-1)
    if values.shape != observed.shape or values.size == 0:
        raise ValueError(f"values {values.shape} and observed {observed.shape}: expected the same non-empty shape")
    ranked = np.sort(np.where(observed, values, np.inf))

    def quantile(q):
        # the lower empirical quantile (an observed value, no interpolation into the censored)
        v = ranked[max(int(math.ceil(q * ranked.size)) - 1, 0)]
        return float(v) if np.isfinite(v) else None

    out = {
        "n": int(values.size),
        "cap": float(cap),
        "observed": proportion_summary(observed),
        "median": quantile(0.5),
        "q25": quantile(0.25),
        "q75": quantile(0.75),
    }
    if thesis is not None:
        out["thesis"] = float(thesis)
        out["as_good_as_thesis"] = proportion_summary(observed & (values <= thesis))
    return out


def format_quantiles(summary: dict, digits: int = 0) -> str:
    """``median [q25, q75]`` of :func:`censored_summary`, ">cap" for a quantile beyond the cap."""

    def number(x):
        return f">{summary['cap']:.{digits}f}" if x is None else f"{x:.{digits}f}"

    return f"{number(summary['median'])} [{number(summary['q25'])}, {number(summary['q75'])}]"


def mean_ci(x, confidence: float = 0.95, axis: int | None = 0):
    """Mean and Student-t confidence interval of the mean along ``axis``.

    Args:
      x: array, e.g. ``[seeds]`` or ``[seeds, bins]``; finite, non-empty.
      confidence: coverage in (0, 1).
      axis: axis holding the samples (``None``: all elements).

    Returns:
      ``(mean, lo, hi)``, NumPy arrays of ``x``'s shape without ``axis``
      (0-d for 1-D input). ``lo, hi = mean -/+ t_{(1+c)/2, n-1} * s / sqrt(n)``
      with ``s`` the sample std (ddof=1), i.e. ``scipy.stats.t.interval``.
      With one sample, or where all samples are equal, ``lo == hi == mean``.
    """
    c = _check_confidence(confidence)
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"x must be a numeric array: {exc}") from None
    if arr.size == 0:
        raise ValueError(f"x must not be empty, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("x contains NaN or inf")
    if axis is None:
        arr, axis = arr.reshape(-1), 0
    if arr.ndim == 0:
        raise ValueError("x must have at least one dimension")
    if not -arr.ndim <= axis < arr.ndim:
        raise ValueError(f"axis {axis} is out of range for x of shape {arr.shape}")
    arr = np.moveaxis(arr, axis, 0)
    n = arr.shape[0]
    mean = np.mean(arr, axis=0)
    if n < 2:
        return np.asarray(mean), np.asarray(mean).copy(), np.asarray(mean).copy()
    sem = np.std(arr, axis=0, ddof=1) / math.sqrt(n)
    sem = np.where(np.ptp(arr, axis=0) == 0, 0.0, sem)  # exact collapse
    half = scipy.stats.t.ppf(0.5 + c / 2.0, n - 1) * sem
    return np.asarray(mean), np.asarray(mean - half), np.asarray(mean + half)


def iqm(x, axis: int | None = 0):
    """Interquartile mean: the 25% trimmed mean (``scipy.stats.trim_mean``).

    rliable's ``aggregate_iqm`` uses ``axis=None`` (all runs and tasks pooled);
    the default here, ``axis=0``, gives one IQM per task column.

    Args:
      x: ``[runs]`` or ``[runs, tasks]`` (any ndim with ``axis=None``).
      axis: axis over which to trim, or ``None`` to pool all elements.

    Returns:
      float for 1-D input or ``axis=None``, else a ``[tasks]`` array.
    """
    arr = _as_array("x", x, ndims=tuple(range(1, 33)) if axis is None else (1, 2))
    if axis is not None and not -arr.ndim <= axis < arr.ndim:
        raise ValueError(f"axis {axis} is out of range for x of shape {arr.shape}")
    out = scipy.stats.trim_mean(arr, proportiontocut=0.25, axis=axis)
    return float(out) if np.ndim(out) == 0 else np.asarray(out)


def _resample(x: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """Gather ``x`` ([runs] or [runs, tasks]) with run indices ``idx`` ([..., runs(, tasks)])."""
    if x.ndim == 1:
        return x[idx]
    return x[idx, np.arange(x.shape[1])]


def _bootstrap_stats(x: np.ndarray, statistic: Callable, reps: int, rng) -> np.ndarray:
    """``reps`` values of ``statistic`` on stratified resamples of ``x``."""
    runs = x.shape[0]
    chunk = max(1, min(reps, _CHUNK_ELEMENTS // max(1, x.size)))
    out = np.empty(reps, dtype=np.float64)
    fast_mean = statistic is np.mean
    fast_iqm = statistic is iqm and x.ndim == 1
    done = 0
    while done < reps:
        k = min(chunk, reps - done)
        idx = rng.integers(0, runs, size=(k, *x.shape))  # stratified: per cell
        samples = _resample(x, idx)  # [k, runs(, tasks)]
        if fast_mean:
            out[done : done + k] = samples.reshape(k, -1).mean(axis=1)
        elif fast_iqm:
            out[done : done + k] = scipy.stats.trim_mean(samples, 0.25, axis=1)
        else:
            for i in range(k):
                out[done + i] = float(statistic(samples[i]))
        done += k
    return out


def bootstrap_ci(
    x,
    statistic: Callable[[np.ndarray], float] = np.mean,
    reps: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
    method: str = "percentile",
) -> tuple[float, float, float]:
    """Bootstrap confidence interval of ``statistic(x)``: percentile (the default) or BCa.

    ``method="BCa"`` (bias-corrected and accelerated; better coverage at small n) is
    ``scipy.stats.bootstrap``'s, for 1-D ``x``, with ``statistic`` applied along the last axis
    of its resamples (``np.mean``, ``np.median``, :func:`iqm` and any vectorised statistic).

    For 2-D ``x`` the bootstrap is *stratified* as in rliable's
    ``StratifiedBootstrap`` (``task_bootstrap=False``): every cell ``[r, t]`` of
    a resample is drawn with replacement from column ``t``, so each task keeps
    its own runs. The interval is the ``(1 -/+ confidence)/2`` percentiles of the
    ``reps`` bootstrap values (rliable's default ``method='percentile'``).

    Args:
      x: ``[runs]`` or ``[runs, tasks]``.
      statistic: maps an array shaped like ``x`` to a scalar (for 2-D ``x``
        an aggregate such as ``np.mean`` or ``lambda s: iqm(s, axis=None)``,
        rliable's IQM over all runs and tasks). ``np.mean`` (and ``iqm`` on
        1-D ``x``) are vectorised; other statistics are called once per resample.
      reps: number of bootstrap resamples (>= 1).
      confidence: coverage in (0, 1).
      seed: integer seed for ``np.random.default_rng``.

    Returns:
      ``(point, lo, hi)`` floats; ``point = statistic(x)``.
    """
    if method not in ("percentile", "BCa"):
        raise ValueError(f"method: {method!r}; expected 'percentile' or 'BCa'")
    x = _as_array("x", x)
    reps = _check_reps(reps)
    c = _check_confidence(confidence)
    if method == "BCa":
        return _bca(x, statistic, reps, c, _check_seed(seed))
    seed = _check_seed(seed)
    if not callable(statistic):
        raise ValueError(f"statistic must be callable, got {statistic!r}")
    point = statistic(x)
    if np.ndim(point) != 0:
        raise ValueError(
            f"statistic must return a scalar, got shape {np.shape(point)} "
            "(for [runs, tasks] input pass e.g. lambda s: iqm(s, axis=None))"
        )
    point = float(point)
    boot = _bootstrap_stats(x, statistic, reps, np.random.default_rng(seed))
    lo, hi = _percentile_interval(boot, c)
    return point, lo, hi


def _bca(x: np.ndarray, statistic: Callable, reps: int, confidence: float, seed: int) -> tuple[float, float, float]:
    if x.ndim != 1:
        raise ValueError(f"x: method='BCa' takes 1-D x, got shape {x.shape}")
    if x.size < 2 or np.ptp(x) == 0:
        point = float(statistic(x))
        return point, point, point  # no spread to resample
    fn = (lambda s, axis=-1: iqm(s, axis=axis)) if statistic is iqm else statistic
    res = scipy.stats.bootstrap(
        (x,),
        fn,
        n_resamples=reps,
        confidence_level=confidence,
        method="BCa",
        vectorized=statistic in (np.mean, np.median, iqm),
        rng=np.random.default_rng(seed),
    )
    return float(statistic(x)), float(res.confidence_interval.low), float(res.confidence_interval.high)


# --------------------------------------------------------------------------
# probability of improvement
# --------------------------------------------------------------------------
def _u_fraction(a: np.ndarray, b: np.ndarray) -> float:
    """#(a_i > b_j) + 0.5 #(a_i == b_j), divided by len(a) * len(b). O((n+m) log)."""
    bs = np.sort(b)
    ua, ca = np.unique(a, return_counts=True)  # few distinct values for counts
    less = np.searchsorted(bs, ua, side="left")  # #(b_j < a_i)
    less_eq = np.searchsorted(bs, ua, side="right")  # #(b_j <= a_i)
    wins = np.dot(ca, less).astype(np.float64)
    ties = np.dot(ca, less_eq - less).astype(np.float64)
    return float((wins + 0.5 * ties) / (a.size * b.size))


def _poi(x: np.ndarray, y: np.ndarray, lower_is_better: bool) -> float:
    if lower_is_better:
        x, y = -x, -y
    if x.ndim == 1:
        return _u_fraction(x, y)
    return float(np.mean([_u_fraction(x[:, t], y[:, t]) for t in range(x.shape[1])]))


def probability_of_improvement(x, y, lower_is_better: bool = True) -> float:
    """P(X is better than Y), ties counted one half.

    rliable's ``probability_of_improvement``: per task, the Mann-Whitney U
    statistic of X over Y divided by ``n * m``, i.e. the fraction of the
    ``n * m`` (x_i, y_j) pairs in which x_i is better, plus half the ties;
    averaged over task columns. "Better" is smaller when ``lower_is_better``.

    Args:
      x: ``[n]`` or ``[n, tasks]`` scores of X.
      y: ``[m]`` or ``[m, tasks]`` scores of Y (same task columns as ``x``).

    Returns:
      float in [0, 1]; ``poi(x, y) + poi(y, x) == 1``.
    """
    x, y = _check_pair(x, y)
    return _poi(x, y, bool(lower_is_better))


def probability_of_improvement_ci(
    x,
    y,
    lower_is_better: bool = True,
    reps: int = 2000,
    confidence: float = 0.95,
    seed: int = 0,
) -> tuple[float, float, float]:
    """Probability of improvement with a percentile bootstrap interval.

    ``x`` and ``y`` are resampled independently, each stratified by task column,
    as rliable's ``StratifiedIndependentBootstrap``.

    Returns:
      ``(point, lo, hi)`` floats.
    """
    x, y = _check_pair(x, y)
    reps = _check_reps(reps)
    c = _check_confidence(confidence)
    seed = _check_seed(seed)
    lib = bool(lower_is_better)
    rng = np.random.default_rng(seed)
    boot = np.empty(reps, dtype=np.float64)
    for i in range(reps):
        xs = _resample(x, rng.integers(0, x.shape[0], size=x.shape))
        ys = _resample(y, rng.integers(0, y.shape[0], size=y.shape))
        boot[i] = _poi(xs, ys, lib)
    lo, hi = _percentile_interval(boot, c)
    return _poi(x, y, lib), lo, hi


# --------------------------------------------------------------------------
# hypothesis tests and effect sizes (1-D samples)
# --------------------------------------------------------------------------
def mann_whitney(x, y, alternative: str = "two-sided") -> dict:
    """Mann-Whitney U test (``scipy.stats.mannwhitneyu``).

    Args:
      x: ``[n]``; y: ``[m]``.
      alternative: ``"two-sided"``, ``"less"`` (x tends to be smaller than y) or ``"greater"``.

    Returns:
      dict with ``U`` (scipy's U1: #(x > y) + 0.5 #ties), ``p_value``
      (for ``alternative``) and ``rank_biserial = 2 U / (n m) - 1`` in [-1, 1]
      (positive when x tends to be *larger* than y, whatever is better).
    """
    alternative = _check_alternative(alternative)
    x = _as_array("x", x, ndims=(1,))
    y = _as_array("y", y, ndims=(1,))
    if np.ptp(np.concatenate([x, y])) == 0:  # all tied: scipy's asymptotic p divides by 0
        u, p = 0.5 * x.size * y.size, 1.0
    else:
        res = scipy.stats.mannwhitneyu(x, y, alternative=alternative)
        u, p = float(res.statistic), float(res.pvalue)
    return {"U": u, "p_value": p, "rank_biserial": 2.0 * u / (x.size * y.size) - 1.0}


ALTERNATIVES = ("two-sided", "less", "greater")


def _check_alternative(alternative) -> str:
    if alternative not in ALTERNATIVES:
        raise ValueError(f"alternative: {alternative!r}; expected one of {', '.join(ALTERNATIVES)}")
    return alternative


def adjust_p(p_values, method: str = "bh") -> np.ndarray:
    """Benjamini-Hochberg (``"bh"``) or Benjamini-Yekutieli (``"by"``) adjusted p-values
    (``scipy.stats.false_discovery_control``) of ``p_values`` [k], in their order: reject where
    the adjusted p is below the false discovery rate wanted. NaN entries (no test) stay NaN
    and are not counted among the k tests."""
    if method not in ("bh", "by"):
        raise ValueError(f"method: {method!r}; expected 'bh' or 'by'")
    if p_values is None:
        raise ValueError("p_values must be a 1-D array of p-values, got None")
    try:
        p = np.asarray(p_values, np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"p_values must be a numeric array: {exc}") from None
    if p.ndim != 1:
        raise ValueError(f"p_values must be 1-D (one p per test), got shape {p.shape}")
    out = np.full(p.shape, np.nan)
    tested = ~np.isnan(p)
    if np.any((p[tested] < 0) | (p[tested] > 1)):
        raise ValueError("p_values: each must be in [0, 1] (or NaN for no test)")
    if tested.any():
        out[tested] = scipy.stats.false_discovery_control(p[tested], method=method)
    return out


def _pooled_sd(x: np.ndarray, y: np.ndarray) -> float:
    n, m = x.size, y.size
    ssx = float(np.sum((x - x.mean()) ** 2)) if np.ptp(x) else 0.0
    ssy = float(np.sum((y - y.mean()) ** 2)) if np.ptp(y) else 0.0
    return math.sqrt((ssx + ssy) / (n + m - 2))


def _check_two_runs(x: np.ndarray, y: np.ndarray) -> None:
    for name, a in (("x", x), ("y", y)):
        if a.size < 2:
            raise ValueError(f"{name} needs at least 2 runs, got {a.size}")


def cohen_d(x, y) -> float:
    """Cohen's d: ``(mean(x) - mean(y)) / s_pooled`` (pooled sd, ddof=1).

    ``x``: ``[n]``, ``y``: ``[m]``, n, m >= 2. With zero pooled sd: 0 for equal
    means, else +-inf.
    """
    x = _as_array("x", x, ndims=(1,))
    y = _as_array("y", y, ndims=(1,))
    _check_two_runs(x, y)
    return _cohen_d(x, y)


def _cohen_d(x: np.ndarray, y: np.ndarray) -> float:
    diff = float(x.mean() - y.mean())
    sd = _pooled_sd(x, y)
    if sd == 0.0:
        return 0.0 if diff == 0.0 else math.copysign(math.inf, diff)
    return diff / sd


def _hedges_j(df: int) -> float:
    """Exact small-sample bias correction J(df) = G(df/2) / (sqrt(df/2) G((df-1)/2))."""
    return math.exp(math.lgamma(df / 2.0) - math.lgamma((df - 1) / 2.0)) / math.sqrt(df / 2.0)


def hedges_g(x, y) -> float:
    """Hedges' g: Cohen's d times the exact bias correction J(n + m - 2)
    (Hedges 1981; ~ ``1 - 3 / (4 (n + m) - 9)``)."""
    x = _as_array("x", x, ndims=(1,))
    y = _as_array("y", y, ndims=(1,))
    _check_two_runs(x, y)
    return _cohen_d(x, y) * _hedges_j(x.size + y.size - 2)


def welch_t(x, y, alternative: str = "two-sided") -> dict:
    """Welch's unequal-variance t-test (``scipy.stats.ttest_ind(equal_var=False)``).

    Args:
      x: ``[n]``; y: ``[m]``; n, m >= 2.
      alternative: ``"two-sided"``, ``"less"`` (mean(x) < mean(y)) or ``"greater"``.

    Returns:
      dict with ``t``, ``df`` (Welch-Satterthwaite), ``p_value`` (for ``alternative``),
      ``cohen_d`` and ``hedges_g`` (positive when mean(x) > mean(y)). If both
      samples are constant: ``t = 0, p = 1`` for equal means, else
      ``t = +-inf`` and ``p`` 0 or 1 by the direction.
    """
    alternative = _check_alternative(alternative)
    x = _as_array("x", x, ndims=(1,))
    y = _as_array("y", y, ndims=(1,))
    _check_two_runs(x, y)
    d = _cohen_d(x, y)
    g = d * _hedges_j(x.size + y.size - 2)
    if np.ptp(x) == 0 and np.ptp(y) == 0:
        diff = float(x[0] - y[0])
        t = 0.0 if diff == 0 else math.copysign(math.inf, diff)
        supported = {"two-sided": diff != 0, "less": diff < 0, "greater": diff > 0}[alternative]
        return {
            "t": t,
            "df": float(x.size + y.size - 2),
            "p_value": 0.0 if supported else 1.0,
            "cohen_d": d,
            "hedges_g": g,
        }
    with warnings.catch_warnings():
        # near-constant samples trigger scipy's "catastrophic cancellation" note
        warnings.simplefilter("ignore", RuntimeWarning)
        res = scipy.stats.ttest_ind(x, y, equal_var=False, alternative=alternative)
    df = float(getattr(res, "df", np.nan))
    return {"t": float(res.statistic), "df": df, "p_value": float(res.pvalue), "cohen_d": d, "hedges_g": g}


# --------------------------------------------------------------------------
# power analysis
# --------------------------------------------------------------------------
def _check_alpha_power(alpha, power) -> tuple[float, float]:
    for name, v in (("alpha", alpha), ("power", power)):
        try:
            fv = float(v)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a number in (0, 1), got {v!r}") from None
        if not 0.0 < fv < 1.0:
            raise ValueError(f"{name} must be in (0, 1), got {v!r}")
    return float(alpha), float(power)


def power_two_sample_t(n: int, effect_size: float, alpha: float = 0.05) -> float:
    """Power of a two-sided two-sample (pooled) t-test with ``n`` per group.

    Under the alternative, T ~ noncentral t(df = 2n - 2, nc = d sqrt(n / 2));
    power = P(T > t_crit) + P(T < -t_crit), t_crit = t_{1 - alpha/2, df}.
    """
    alpha, _ = _check_alpha_power(alpha, 0.5)
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 2:
        raise ValueError(f"n must be an integer >= 2, got {n!r}")
    d = float(effect_size)
    if math.isnan(d):
        raise ValueError("effect_size is NaN")
    if math.isinf(d):
        return 1.0
    df = 2.0 * n - 2.0
    nc = abs(d) * math.sqrt(n / 2.0)
    tc = scipy.stats.t.ppf(1.0 - alpha / 2.0, df)
    return float(scipy.stats.nct.sf(tc, df, nc) + scipy.stats.nct.cdf(-tc, df, nc))


def seeds_for_power(effect_size: float, alpha: float = 0.05, power: float = 0.8) -> int:
    """Seeds per group for a two-sided two-sample t-test to reach ``power``.

    Smallest ``n >= 2`` with :func:`power_two_sample_t` ``(n, d, alpha) >= power``,
    solved exactly with the noncentral t (``scipy.stats.nct``), e.g. 64 for
    d = 0.5 and 26 for d = 0.8 at alpha = 0.05, power = 0.8 (Cohen 1988).

    Args:
      effect_size: standardized effect (Cohen's d); its sign is ignored.
      alpha: two-sided significance level in (0, 1).
      power: target power in (0, 1).

    Returns:
      int; :data:`SEEDS_UNREACHABLE` (``sys.maxsize``) if ``effect_size`` is 0
      or too small for the count to fit in 63 bits; 2 if it is infinite.

    Raises:
      ValueError: alpha or power outside (0, 1), or NaN / non-numeric effect.
    """
    alpha, power = _check_alpha_power(alpha, power)
    try:
        d = abs(float(effect_size))
    except (TypeError, ValueError):
        raise ValueError(f"effect_size must be a number, got {effect_size!r}") from None
    if math.isnan(d):
        raise ValueError("effect_size is NaN")
    if math.isinf(d):
        return 2
    if d == 0.0:
        return SEEDS_UNREACHABLE
    z = scipy.stats.norm.ppf(1.0 - alpha / 2.0) + scipy.stats.norm.ppf(power)
    with np.errstate(over="ignore"):
        approx = 2.0 * (max(z, 0.0) / d) ** 2  # normal approximation (a lower bound)
    if not math.isfinite(approx) or approx > 2.0**62:
        return SEEDS_UNREACHABLE

    def ok(n: int) -> bool:
        return power_two_sample_t(n, d, alpha) >= power

    lo = max(2, int(approx))  # the t-test needs at least the normal-theory n
    if ok(lo):
        # walk down in case the approximation overshoots (it should not)
        while lo > 2 and ok(lo - 1):
            lo -= 1
        return lo
    hi = lo + 1
    while not ok(hi):  # exponential search, then bisection on (lo, hi]
        lo, hi = hi, 2 * hi
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if ok(mid):
            hi = mid
        else:
            lo = mid
    return hi


# --------------------------------------------------------------------------
# one-call comparison
# --------------------------------------------------------------------------
def _summary(a: np.ndarray, reps: int, seeds: list[int]) -> dict:
    m, lo, hi = mean_ci(a)
    _, blo, bhi = bootstrap_ci(a, np.mean, reps=reps, seed=seeds[0])
    q, qlo, qhi = bootstrap_ci(a, iqm, reps=reps, seed=seeds[1])
    return {
        "n": int(a.size),
        "mean": float(m),
        "mean_ci": (float(lo), float(hi)),
        "mean_boot_ci": (blo, bhi),
        "iqm": q,
        "iqm_boot_ci": (qlo, qhi),
        "median": float(np.median(a)),
        "std": float(np.std(a, ddof=1)) if a.size > 1 else 0.0,
    }


def compare(x, y, lower_is_better: bool = True, reps: int = 2000, seed: int = 0) -> dict:
    """Compare two samples of one measure (e.g. collisions per run of two variants).

    Args:
      x: ``[n]`` per-seed values of variant X; y: ``[m]`` of variant Y; n, m >= 2.
      lower_is_better: direction of "better" (True for collisions).
      reps: bootstrap resamples for every bootstrap interval.
      seed: integer seed; sub-seeds for each bootstrap derive from it.

    Returns:
      dict (95% intervals throughout)::

        {"lower_is_better": bool,
         "x", "y": {"n", "mean", "mean_ci": (lo, hi) [t],
                    "mean_boot_ci": (lo, hi), "iqm", "iqm_boot_ci": (lo, hi),
                    "median", "std"},
         "mean_difference": {"point", "lo", "hi"}  # mean(x) - mean(y), bootstrap
         "probability_of_improvement": {"point", "lo", "hi"}  # P(X better than Y)
         "mann_whitney": {"U", "p_value", "rank_biserial"},
         "welch": {"t", "df", "p_value", "cohen_d", "hedges_g"},
         "seeds_for_power_80": int}  # per group, at the observed |Cohen's d|;
                                     # SEEDS_UNREACHABLE if d == 0
    """
    x = _as_array("x", x, ndims=(1,))
    y = _as_array("y", y, ndims=(1,))
    _check_two_runs(x, y)
    reps = _check_reps(reps)
    seed = _check_seed(seed)
    s = _child_seeds(seed, 6)
    welch = welch_t(x, y)

    rng = np.random.default_rng(s[4])
    diffs = np.empty(reps)
    for i in range(reps):
        diffs[i] = x[rng.integers(0, x.size, x.size)].mean() - y[rng.integers(0, y.size, y.size)].mean()
    dlo, dhi = _percentile_interval(diffs, 0.95)
    p, plo, phi = probability_of_improvement_ci(x, y, lower_is_better, reps=reps, seed=s[5])
    return {
        "lower_is_better": bool(lower_is_better),
        "x": _summary(x, reps, s[0:2]),
        "y": _summary(y, reps, s[2:4]),
        "mean_difference": {"point": float(x.mean() - y.mean()), "lo": dlo, "hi": dhi},
        "probability_of_improvement": {"point": p, "lo": plo, "hi": phi},
        "mann_whitney": mann_whitney(x, y),
        "welch": welch,
        "seeds_for_power_80": seeds_for_power(welch["cohen_d"], alpha=0.05, power=0.8),
    }


# --------------------------------------------------------------------------
# learning-curve summaries
# --------------------------------------------------------------------------
def learning_curve_measures(counts_per_bin, window_bins: int = 3, *, bin_steps: int = 10) -> dict:
    """Per-seed learning-speed measures from binned collision counts.

    Args:
      counts_per_bin: ``[seeds, bins]`` non-negative collision counts, bin ``b``
        covering steps ``[b * bin_steps, (b + 1) * bin_steps)``.
      window_bins: length (in bins) of the collision-free criterion window.
      bin_steps: steps per bin (10 in the thesis setup).

    Returns:
      dict of ``[seeds]`` arrays:
        ``total`` (int64): sum over bins;
        ``auc`` (float64): trapezoid area under the per-bin curve, unit x-spacing
        (one bin), so a single bin gives 0;
        ``steps_to_criterion`` (int64): ``b * bin_steps`` for the first bin ``b``
        with ``counts[b : b + window_bins]`` all zero (window entirely inside the
        record), else ``bins * bin_steps`` (never reached).
    """
    c = _as_array("counts_per_bin", counts_per_bin, ndims=(2,))
    if np.any(c < 0):
        raise ValueError("counts_per_bin must be non-negative")
    if np.any(c != np.round(c)):
        raise ValueError("counts_per_bin must hold whole numbers")
    for name, v in (("window_bins", window_bins), ("bin_steps", bin_steps)):
        if isinstance(v, bool) or not isinstance(v, numbers.Integral) or v < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {v!r}")
    seeds, bins = c.shape
    total = c.sum(axis=1).astype(np.int64)
    auc = c.sum(axis=1) - 0.5 * (c[:, 0] + c[:, -1]) if bins > 1 else np.zeros(seeds)

    w = int(window_bins)
    steps = np.full(seeds, bins * int(bin_steps), dtype=np.int64)
    if w <= bins:
        zeros = np.concatenate([np.zeros((seeds, 1), np.int64), np.cumsum(c == 0, axis=1, dtype=np.int64)], axis=1)
        full = (zeros[:, w:] - zeros[:, :-w]) == w  # [seeds, bins - w + 1]
        hit = full.any(axis=1)
        steps[hit] = np.argmax(full[hit], axis=1) * int(bin_steps)
    return {"total": total, "auc": np.asarray(auc, dtype=np.float64), "steps_to_criterion": steps}
