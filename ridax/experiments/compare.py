"""Compare the learning speed of two or more vehicle variants over many seeds.

    from ridax.experiments.compare import compare_variants, variants_from_run, format_table
    variants = variants_from_run(["task1", "task1-no-ri", "task0"], seeds=1000, steps=100)
    report = compare_variants(variants, out_dir="results/compare")
    print(format_table(report))

A *variant* is a label and its collisions per bin, an int ``[seeds, bins]`` array (a
:class:`ridax.engine.Result`'s ``collisions_per_bin``). Measures, per seed
(:func:`ridax.stats.learning_curve_measures`; lower is better for all three):

* ``total``: collisions over the whole run;
* ``auc``: area under the collisions-per-bin curve (trapezoid rule, one bin per unit);
* ``steps_to_criterion``: steps until the first ``window_bins * bin_steps``-step window
  without a collision (``bins * bin_steps`` when never reached).

Per measure and variant: the mean with its Student-t 95 % CI, percentile-bootstrap 95 % CIs of
the mean and of the interquartile mean (rliable's definitions, :mod:`ridax.stats`). For every
variant against the baseline: :func:`ridax.stats.compare` (probability of improvement with a
bootstrap CI, Mann-Whitney U, Welch's t, Cohen's d / Hedges' g, seeds per group for 80 % power at
the observed effect). The per-bin curves (mean and 95 % t-CI per bin) are reported as well.
"""

from __future__ import annotations

import csv
import io
import json
import math
import zlib
from pathlib import Path

import numpy as np

from ridax import _validate
from ridax.experiments import stats
from ridax._version import versions
from ridax.experiments.stats import format_ci
from ridax.io.files import atomic_write

__all__ = [
    "MEASURES",
    "compare_variants",
    "format_table",
    "write_outputs",
    "write_or_keep",
    "ResultsKept",
    "variants_from_run",
    "variants_from_sweeps",
    "sweeps_bin_steps",
]

#: The learning-speed measures, in report order: key -> short name.
MEASURES = {
    "total": "total collisions",
    "auc": "area under the collision curve",
    "steps_to_criterion": "steps to criterion",
}
#: Bins in the collision-free window of the criterion, unless the run is shorter.
DEFAULT_WINDOW_BINS = 3
FORMAT = "ridax-compare"
VERSION = 1
FILES = ("report.md", "results.csv", "results.json", "learning_curves.png", "score_distributions.png", "intervals.png")

_CSV_FIELDS = [
    "kind",
    "measure",
    "variant",
    "baseline",
    "n",
    "mean",
    "mean_ci_lo",
    "mean_ci_hi",
    "mean_boot_lo",
    "mean_boot_hi",
    "iqm",
    "iqm_boot_lo",
    "iqm_boot_hi",
    "median",
    "median_boot_lo",
    "median_boot_hi",
    "std",
    "mean_difference",
    "mean_difference_lo",
    "mean_difference_hi",
    "probability_of_improvement",
    "poi_lo",
    "poi_hi",
    "mann_whitney_U",
    "mann_whitney_p",
    "mann_whitney_p_bh",
    "rank_biserial",
    "welch_t",
    "welch_df",
    "welch_p",
    "welch_p_bh",
    "cohen_d",
    "hedges_g",
    "seeds_for_power_80",
]


# ---------------------------------------------------------------------------- helpers
def _seed(seed: int, *key) -> int:
    """A deterministic sub-seed for ``key`` (ints and labels), independent of variant order."""
    words = [seed] + [zlib.crc32(k.encode("utf-8")) if isinstance(k, str) else int(k) for k in key]
    return int(np.random.SeedSequence(words).generate_state(1, dtype=np.uint32)[0])


#: The most bootstrap resamples a comparison draws (each is a full resample of every variant's
#: seeds; more only takes longer, and 10**20 would never end).
MAX_REPS = 10**7


def _int(name: str, v, lo: int) -> int:
    return _validate.integer(name, v, lo=lo)


def _check_variants(variants) -> dict[str, np.ndarray]:
    if not isinstance(variants, dict):
        raise ValueError(f"variants: expected a dict of label -> [seeds, bins] array, got {type(variants).__name__}")
    if len(variants) < 2:
        raise ValueError(
            f"variants: need at least two variants to compare, got {len(variants)}"
            + (f" ({', '.join(map(str, variants))})" if variants else "")
        )
    out, bins = {}, None
    for label, arr in variants.items():
        if not isinstance(label, str) or not label:
            raise ValueError(f"variants: labels must be non-empty strings, got {label!r}")
        try:
            a = np.asarray(arr)
        except (TypeError, ValueError) as e:
            raise ValueError(f"variant {label!r}: not an array: {e}") from None
        if a.ndim != 2 or a.shape[1] < 1:
            raise ValueError(f"variant {label!r}: expected collisions per bin [seeds, bins], got shape {a.shape}")
        if a.shape[0] < 2:
            raise ValueError(f"variant {label!r}: needs at least 2 seeds, got {a.shape[0]}")
        if (
            not (np.issubdtype(a.dtype, np.integer) or np.issubdtype(a.dtype, np.floating))
            or not np.all(np.isfinite(a))
            or np.any(a < 0)
            or np.any(a != np.round(a))
        ):
            raise ValueError(f"variant {label!r}: collisions per bin must be non-negative whole numbers")
        if bins is not None and a.shape[1] != bins:
            first = next(iter(out))
            raise ValueError(
                f"variant {label!r} has {a.shape[1]} bins but {first!r} has {bins}; "
                "variants must cover the same number of steps"
            )
        bins = a.shape[1]
        out[label] = a.astype(np.int64)
    return out


def _jsonable(obj):
    """Tuples to lists, NumPy scalars to Python numbers, recursively."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj)
    return obj


def _strict(obj):
    """``obj`` with non-finite floats as None (strict JSON)."""
    if isinstance(obj, dict):
        return {k: _strict(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_strict(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def _summary(a: np.ndarray, reps: int, seed: int, label: str, m: int) -> dict:
    s_mean, s_iqm = _seed(seed, 0, m, label, "mean"), _seed(seed, 0, m, label, "iqm")
    s_median = _seed(seed, 0, m, label, "median")
    mean, lo, hi = stats.mean_ci(a)
    _, blo, bhi = stats.bootstrap_ci(a, np.mean, reps=reps, seed=s_mean)
    q, qlo, qhi = stats.bootstrap_ci(a, stats.iqm, reps=reps, seed=s_iqm)
    _, mlo, mhi = stats.bootstrap_ci(a, np.median, reps=reps, seed=s_median)
    return {
        "n": int(a.size),
        "mean": float(mean),
        "mean_ci": [float(lo), float(hi)],
        "mean_boot_ci": [blo, bhi],
        "iqm": q,
        "iqm_boot_ci": [qlo, qhi],
        "median": float(np.median(a)),
        "median_boot_ci": [mlo, mhi],
        "std": float(np.std(a, ddof=1)),
        "boot_seeds": {"mean": s_mean, "iqm": s_iqm, "median": s_median},
    }


# ---------------------------------------------------------------------------- the comparison
def compare_variants(
    variants: dict,
    out_dir=None,
    bin_steps: int = 10,
    window_bins: int | None = None,
    reps: int = 1000,
    seed: int = 0,
    baseline: str | None = None,
    nonfinite: dict | None = None,
    invalid: dict | None = None,
) -> dict:
    """Compare the learning speed of two or more variants.

    Args:
      variants: label -> collisions per bin, ``[seeds, bins]`` non-negative whole numbers; at
        least two variants, each with at least 2 seeds, all with the same number of bins.
      out_dir: if given, a directory (created) for ``report.md``, ``results.csv``,
        ``results.json``, ``learning_curves.png``, ``score_distributions.png`` and ``intervals.png``
        (:data:`FILES`); each is written atomically, and only after
        every number has been computed.
      bin_steps: steps per bin; window_bins: bins in the collision-free criterion window (default
        3, or the whole run when it is shorter; a window longer than the run is refused).
      reps: bootstrap resamples for every bootstrap interval.
      seed: integer seed; every bootstrap's seed derives from it, the measure and the labels.
      baseline: the label every other variant is compared with (default: the first).
      nonfinite: label -> seeds already left out because their DA went non-finite (recorded
        in the report and the table); default the ``nonfinite`` attribute of :class:`Variants`.
      invalid: label -> seeds left out because an action outside the world's range reached
        their actuators (``Result.invalid_action_at``); default the ``invalid`` attribute.

    Returns:
      a JSON-able dict (95 % intervals throughout, lower is better for every measure)::

        {"format": "ridax-compare", "version": 1,
         "settings": {"bin_steps", "window_bins", "criterion_steps", "reps", "seed",
                      "baseline", "confidence", "lower_is_better"},
         "variants": {label: {"seeds", "bins", "curve": {"mean", "lo", "hi"}  # per bin
                              "reached_criterion"}},               # fraction of seeds
         "measures": {measure: {"name", "description",
                                "variants": {label: {"n", "mean", "mean_ci", "mean_boot_ci",
                                                     "iqm", "iqm_boot_ci", "median", "std",
                                                     "boot_seeds": {"mean", "iqm"}}},
                                "vs_baseline": {label: {"variant", "baseline", "seed",
                                                        **stats.compare(variant, baseline)
                                                        without its "x" and "y"}}}}}

      ``vs_baseline[label]`` is ``stats.compare(x=label's values, y=baseline's values,
      lower_is_better=True, reps=reps, seed=seed)`` with that entry's ``seed``: the mean
      difference is label minus baseline, the probability of improvement is P(label better
      than baseline), Cohen's d is positive when label collides more; ``seeds_for_power_80``
      is None where no number of seeds suffices (observed effect 0). Floats may be inf
      (e.g. Cohen's d of two different constant samples); ``results.json`` writes them as null.
    """
    nonfinite = dict(nonfinite if nonfinite is not None else getattr(variants, "nonfinite", {}))
    invalid = dict(invalid if invalid is not None else getattr(variants, "invalid", {}))
    data = _check_variants(variants)
    bin_steps = _int("bin_steps", bin_steps, 1)
    window_bins = None if window_bins is None else _int("window_bins", window_bins, 1)
    reps = _validate.integer("reps", reps, lo=1, hi=MAX_REPS)
    seed = _int("seed", seed, 0)
    labels = list(data)
    if baseline is None:
        baseline = labels[0]
    if baseline not in data:
        raise ValueError(f"baseline: {baseline!r} is not one of the variants ({', '.join(labels)})")
    bins = next(iter(data.values())).shape[1]
    if window_bins is None:
        window_bins = min(DEFAULT_WINDOW_BINS, bins)
    if window_bins > bins:
        raise ValueError(
            f"window_bins: {window_bins} bins ({window_bins * bin_steps} steps) is longer than the run's {bins} bins; "
            "the criterion could never be reached"
        )

    measures = {label: stats.learning_curve_measures(a, window_bins, bin_steps=bin_steps) for label, a in data.items()}
    report = {
        "format": FORMAT,
        "version": VERSION,
        "settings": {
            "bin_steps": bin_steps,
            "window_bins": window_bins,
            "criterion_steps": window_bins * bin_steps,
            "bins": bins,
            "steps": bins * bin_steps,
            "reps": reps,
            "seed": seed,
            "baseline": baseline,
            "confidence": 0.95,
            "lower_is_better": True,
        },
        "variants": {},
        "measures": {},
    }
    for label, a in data.items():
        mean, lo, hi = stats.mean_ci(a.astype(np.float64), axis=0)
        report["variants"][label] = {
            "seeds": int(a.shape[0]),
            "bins": int(a.shape[1]),
            "curve": {"mean": mean.tolist(), "lo": lo.tolist(), "hi": hi.tolist()},
            "reached_criterion": float(np.mean(measures[label]["steps_to_criterion"] < bins * bin_steps)),
            "nonfinite_seeds": int(nonfinite.get(label, 0)),
            "invalid_action_seeds": int(invalid.get(label, 0)),
        }
    descriptions = {
        "total": "collisions over the whole run",
        "auc": "area under the collisions-per-bin curve (trapezoid rule, one unit per bin)",
        "steps_to_criterion": f"steps until the first {window_bins * bin_steps}-step window without a "
        f"collision ({bins * bin_steps} if never reached)",
    }
    for m, key in enumerate(MEASURES):
        entry = {"name": MEASURES[key], "description": descriptions[key], "variants": {}, "vs_baseline": {}}
        for label in labels:
            entry["variants"][label] = _summary(measures[label][key].astype(np.float64), reps, seed, label, m)
        y = measures[baseline][key].astype(np.float64)
        for label in labels:
            if label == baseline:
                continue
            s = _seed(seed, 1, m, label, baseline)
            res = stats.compare(measures[label][key].astype(np.float64), y, lower_is_better=True, reps=reps, seed=s)
            res = {k: v for k, v in res.items() if k not in ("x", "y")}
            if res["seeds_for_power_80"] == stats.SEEDS_UNREACHABLE:
                res["seeds_for_power_80"] = None
            entry["vs_baseline"][label] = {"variant": label, "baseline": baseline, "seed": s, **res}
        report["measures"][key] = entry
    _adjust(report)
    report = _jsonable(report)

    if out_dir is not None:
        write_or_keep(report, data, out_dir)
    return report


def _adjust(report: dict) -> None:
    """Benjamini-Hochberg adjusted p-values beside the raw ones (``p_adjusted``): the
    Mann-Whitney tests of every measure and pair form one family, the Welch tests another."""
    pairs = [pair for entry in report["measures"].values() for pair in entry["vs_baseline"].values()]
    for test in ("mann_whitney", "welch"):
        adjusted = stats.adjust_p([pair[test]["p_value"] for pair in pairs]) if pairs else []
        for pair, p in zip(pairs, adjusted):
            pair[test]["p_adjusted"] = float(p)


class ResultsKept(OSError):
    """Writing a comparison's outputs failed after every number was computed. The report is
    not lost: it is ``.report``, and its JSON was saved to ``.kept`` (a file in the system's
    temporary folder), which the message names."""

    def __init__(self, error: OSError, out_dir, report: dict, kept: Path | None):
        reason = error.strerror or str(error)
        where = f" ({error.filename})" if error.filename else f" ({out_dir})"
        saved = f"; the computed results are kept in {kept}" if kept else "; the results could not be kept either"
        super().__init__(error.errno, f"writing {out_dir} failed: {reason}{where}{saved}")
        self.report, self.kept = report, kept


def write_or_keep(report: dict, variants: dict, out_dir) -> list[Path]:
    """:func:`write_outputs`; where the disk refuses (full, removed, read-only), the computed
    report's JSON goes to a fresh temporary file instead and :class:`ResultsKept` is raised."""
    try:
        return write_outputs(report, variants, out_dir)
    except OSError as error:
        import tempfile

        try:
            fd, name = tempfile.mkstemp(prefix="ridax-compare-", suffix=".json")
            with open(fd, "w", encoding="utf-8") as f:
                f.write(json.dumps(_strict(report), indent=2, allow_nan=False) + "\n")
            kept = Path(name)
        except OSError:
            kept = None
        raise ResultsKept(error, out_dir, report, kept) from error


# ---------------------------------------------------------------------------- output
def _f(x, digits: int = 2) -> str:
    if x is None:
        return "-"
    if isinstance(x, float) and not math.isfinite(x):
        return str(x)
    return f"{x:.{digits}f}"


def _p(p) -> str:
    if p is None or (isinstance(p, float) and not math.isfinite(p)):
        return "-"
    return f"{p:.2g}" if p >= 1e-4 else f"{p:.1e}"


def _ci(point, ci, digits: int = 2) -> str:
    return format_ci(point, ci, digits)


def _seeds(n) -> str:
    return "never" if n is None else str(n)


def _rows(report: dict, key: str, full: bool = True) -> tuple[list[str], list[list[str]]]:
    """Header and rows of one measure's table; ``full=False`` drops the wider columns."""
    entry, base = report["measures"][key], report["settings"]["baseline"]
    head = [
        "variant",
        "n",
        "mean [t 95% CI]",
        "mean [boot CI]",
        "IQM [boot CI]",
        "median",
        f"P(better than {base}) [CI]",
        "mean - base [boot CI]",
        "MW p",
        "MW p (BH)",
        "Welch p",
        "Welch p (BH)",
        "Cohen d",
        "seeds@80%",
    ]
    rows = []
    for label, s in entry["variants"].items():
        row = [
            label,
            str(s["n"]),
            _ci(s["mean"], s["mean_ci"]),
            f"[{_f(s['mean_boot_ci'][0])}, {_f(s['mean_boot_ci'][1])}]",
            _ci(s["iqm"], s["iqm_boot_ci"]),
            _f(s["median"], 1),
        ]
        pair = entry["vs_baseline"].get(label)
        if pair is None:
            row += ["(baseline)", "", "", "", "", "", "", ""]
        else:
            poi, md = pair["probability_of_improvement"], pair["mean_difference"]
            row += [
                _ci(poi["point"], (poi["lo"], poi["hi"]), 3),
                _ci(md["point"], (md["lo"], md["hi"])),
                _p(pair["mann_whitney"]["p_value"]),
                _p(pair["mann_whitney"]["p_adjusted"]),
                _p(pair["welch"]["p_value"]),
                _p(pair["welch"]["p_adjusted"]),
                _f(pair["welch"]["cohen_d"]),
                _seeds(pair["seeds_for_power_80"]),
            ]
        rows.append(row)
    if not full:
        keep = [0, 1, 2, 4, 6, 8, 9, 10, 11, 12, 13]
        head, rows = [head[i] for i in keep], [[r[i] for i in keep] for r in rows]
    return head, rows


def format_table(report: dict) -> str:
    """The report as plain-text tables, one per measure, for the terminal."""
    st = report["settings"]
    lines = [
        f"compare: {len(report['variants'])} variants, {st['steps']} steps ({st['bins']} bins of "
        f"{st['bin_steps']}), baseline {st['baseline']!r}, {st['reps']} bootstrap resamples; "
        "lower is better; 95% CIs"
    ]
    for key, entry in report["measures"].items():
        head, rows = _rows(report, key, full=False)
        widths = [max(len(r[i]) for r in [head] + rows) for i in range(len(head))]
        lines += ["", f"{entry['name']}: {entry['description']}"]
        for r in [head] + rows:
            lines.append("  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip())
    reached = ", ".join(f"{k} {v['reached_criterion']:.0%}" for k, v in report["variants"].items())
    lines += ["", f"seeds reaching the criterion ({st['criterion_steps']} steps without a collision): {reached}"]
    dropped = {k: v.get("nonfinite_seeds", 0) for k, v in report["variants"].items()}
    if any(dropped.values()):
        lines.append(
            "left out, their DA went non-finite (NaN or inf): "
            + ", ".join(f"{k} {n} seeds" for k, n in dropped.items())
        )
    dropped = {k: v.get("invalid_action_seeds", 0) for k, v in report["variants"].items()}
    if any(dropped.values()):
        lines.append(
            "left out, an action outside the world's range stopped the vehicle: "
            + ", ".join(f"{k} {n} seeds" for k, n in dropped.items())
        )
    return "\n".join(lines)


def _markdown(report: dict, figure: str) -> str:
    st = report["settings"]
    out = [
        "# ridax compare",
        "",
        f"{len(report['variants'])} variants, {st['steps']} steps in {st['bins']} bins of {st['bin_steps']} steps. "
        f"Baseline: `{st['baseline']}`. Lower is better for every measure. Intervals are 95 %: the "
        "Student-t interval of the mean, and percentile-bootstrap intervals "
        f"({st['reps']} resamples, seed {st['seed']}) of the mean, of the interquartile mean (IQM) and of "
        "the probability of improvement (rliable's definitions). *P(better)* is the probability that a "
        "seed of the variant has a lower value than a seed of the baseline (ties count one half); "
        "*MW p*: two-sided Mann-Whitney U test; *Welch p*: Welch's t-test; *(BH)*: Benjamini-Hochberg "
        "adjusted over every measure and pair of the report (one family per test), to compare with a false "
        "discovery rate; *Cohen d* is positive when "
        "the variant's mean is higher; *seeds@80%*: seeds per group a two-sided t-test at alpha 0.05 "
        "needs to detect the observed effect with 80 % power.",
        "",
        "| variant | seeds | reached criterion |",
        "|---|---|---|",
    ]
    for label, v in report["variants"].items():
        out.append(f"| {label} | {v['seeds']} | {v['reached_criterion']:.1%} |")
    out += [
        "",
        f"![learning curves]({figure})",
        "",
        "Score distributions (the share of seeds whose total collisions exceed each count, with 95 % "
        "bootstrap bands) and interval estimates (mean, median and IQM of each measure, 95 % bootstrap):",
        "",
        "![score distributions](score_distributions.png)",
        "",
        "![interval estimates](intervals.png)",
        "",
    ]
    for key, entry in report["measures"].items():
        head, rows = _rows(report, key)
        out += [
            f"## {entry['name']}",
            "",
            entry["description"] + ".",
            "",
            "| " + " | ".join(head) + " |",
            "|" + "---|" * len(head),
        ]
        out += ["| " + " | ".join(c.replace("|", "\\|") for c in r) + " |" for r in rows]
        out.append("")
    return "\n".join(out)


def _csv(report: dict) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=_CSV_FIELDS, lineterminator="\n")
    w.writeheader()
    base = report["settings"]["baseline"]
    for key, entry in report["measures"].items():
        for label, s in entry["variants"].items():
            w.writerow(
                {
                    "kind": "variant",
                    "measure": key,
                    "variant": label,
                    "n": s["n"],
                    "mean": s["mean"],
                    "mean_ci_lo": s["mean_ci"][0],
                    "mean_ci_hi": s["mean_ci"][1],
                    "mean_boot_lo": s["mean_boot_ci"][0],
                    "mean_boot_hi": s["mean_boot_ci"][1],
                    "iqm": s["iqm"],
                    "iqm_boot_lo": s["iqm_boot_ci"][0],
                    "iqm_boot_hi": s["iqm_boot_ci"][1],
                    "median": s["median"],
                    "median_boot_lo": s["median_boot_ci"][0],
                    "median_boot_hi": s["median_boot_ci"][1],
                    "std": s["std"],
                }
            )
        for label, p in entry["vs_baseline"].items():
            md, poi, mw, we = p["mean_difference"], p["probability_of_improvement"], p["mann_whitney"], p["welch"]
            w.writerow(
                {
                    "kind": "pair",
                    "measure": key,
                    "variant": label,
                    "baseline": base,
                    "mean_difference": md["point"],
                    "mean_difference_lo": md["lo"],
                    "mean_difference_hi": md["hi"],
                    "probability_of_improvement": poi["point"],
                    "poi_lo": poi["lo"],
                    "poi_hi": poi["hi"],
                    "mann_whitney_U": mw["U"],
                    "mann_whitney_p": mw["p_value"],
                    "mann_whitney_p_bh": mw["p_adjusted"],
                    "rank_biserial": mw["rank_biserial"],
                    "welch_t": we["t"],
                    "welch_df": we["df"],
                    "welch_p": we["p_value"],
                    "welch_p_bh": we["p_adjusted"],
                    "cohen_d": we["cohen_d"],
                    "hedges_g": we["hedges_g"],
                    "seeds_for_power_80": "" if p["seeds_for_power_80"] is None else p["seeds_for_power_80"],
                }
            )
    return buf.getvalue()


def write_outputs(report: dict, variants: dict, out_dir) -> list[Path]:
    """Write ``report.md``, ``results.csv``, ``results.json`` and ``learning_curves.png`` to
    ``out_dir`` (created): every text is rendered before the first write, and the files are
    staged and moved in together, so a failure leaves ``out_dir`` as it was."""
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ValueError(f"out_dir: {out} exists and is not a directory")
    texts = {
        "report.md": _markdown(report, "learning_curves.png"),
        "results.csv": _csv(report),
        "results.json": json.dumps(_strict({**report, "versions": versions()}), indent=2, allow_nan=False) + "\n",
    }
    st = report["settings"]
    from ridax.io.files import staged_directory
    from ridax.views.plots import plot_intervals, plot_learning_curves, plot_score_distributions

    with staged_directory(out) as stage:  # all the files appear together, or none does
        plot_learning_curves(
            {k: np.asarray(v) for k, v in variants.items()},
            stage / "learning_curves.png",
            ylabel=f"collisions per {st['bin_steps']} steps",
            bin_steps=st["bin_steps"],
            title=f"collisions per {st['bin_steps']} steps, mean and 95% CI",
        )
        plot_score_distributions(
            {k: np.asarray(v).sum(axis=1) for k, v in variants.items()},
            stage / "score_distributions.png",
            xlabel=f"total collisions in {st['steps']} steps",
            reps=st["reps"],
            seed=st["seed"],
        )
        plot_intervals(report, stage / "intervals.png")
        for name in ("results.csv", "results.json", "report.md"):
            atomic_write(stage / name, lambda f, t=texts[name]: f.write(t.encode("utf-8")))
    return [out / name for name in FILES]


# ---------------------------------------------------------------------------- sources of variants
class Variants(dict):
    """label -> collisions per bin ``[seeds, bins]`` of the seeds whose DA stayed finite, with
    ``nonfinite``: label -> the seeds left out (their DA went NaN or inf and the vehicle stopped),
    and ``invalid``: label -> those left out because an action out of the world's range stopped it."""

    def __init__(self):
        super().__init__()
        self.nonfinite: dict[str, int] = {}
        self.invalid: dict[str, int] = {}

    def add(self, label: str, counts: np.ndarray, finite: np.ndarray, valid: np.ndarray | None = None) -> None:
        finite = np.asarray(finite, bool)
        valid = np.ones_like(finite) if valid is None else np.asarray(valid, bool)
        self[label] = counts[finite & valid]
        self.nonfinite[label] = int((~finite).sum())
        self.invalid[label] = int((finite & ~valid).sum())


def variants_from_run(
    names: list[str], seeds, steps: int, progress: bool = False, readings=None, learner: str | None = None
) -> dict[str, np.ndarray]:
    """Run each named task (:data:`ridax.tasks.REGISTRY`) over ``seeds`` for ``steps`` steps
    (``record="bins"``) and return label (the task name) -> collisions per bin ``[S, B]``.

    Every name is checked before anything runs: unknown or repeated names, fewer than two
    names, fewer than 2 seeds, or tasks with different ``bin_steps`` raise ValueError.
    ``progress``: a progress bar per task on stderr (``ridax.run(..., progress=True)``);
    ``readings``: the :class:`ridax.readings.Readings` every task is built with; ``learner``: a
    name in :data:`ridax.learners.LEARNERS` to replace each learning DA with (default DAs kept).
    """
    from ridax.runner import engine
    from ridax.experiments import tasks

    names = list(names)
    if len(names) < 2:
        raise ValueError(f"tasks: need at least two variants to compare, got {len(names)}")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ValueError(f"tasks: each task may be named once, repeated: {', '.join(dup)}")
    configs = {name: tasks.with_learner(tasks.task(name).config(readings=readings), learner) for name in names}
    seed_array = engine.seeds_array(seeds)
    if seed_array.size < 2:
        raise ValueError(f"seeds: need at least 2 seeds to compare, got {seed_array.size}")
    steps = _int("steps", steps, 1)
    widths = {c.bin_steps for c in configs.values()}
    if len(widths) > 1:
        raise ValueError(f"tasks: variants bin collisions differently (bin_steps {sorted(widths)})")
    out = Variants()
    for name, config in configs.items():
        result = engine.run(config, seed_array, steps, record="bins", progress=progress)
        out.add(
            name, np.asarray(result.collisions_per_bin), np.asarray(result.finite), np.asarray(result.valid_actions)
        )
    return out


def _format_value(v) -> str:
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, tuple)):
        return "(" + ",".join(_format_value(x) for x in v) + ")"
    return str(v)


def sweeps_bin_steps(dirs) -> int:
    """Steps per bin of the sweeps in ``dirs``: the manifest config's ``bin_steps`` (10, the
    engine's default, where absent); ValueError if the sweeps disagree."""
    from ridax.io.store import SweepStore

    if isinstance(dirs, (str, Path)):
        dirs = [dirs]
    found = set()
    for d in dirs:
        v = SweepStore.open(d).config.get("bin_steps", 10)
        found.add(_int(f"sweep {d}: bin_steps", v, 1))
    if len(found) != 1:
        raise ValueError(f"sweeps: the sweeps bin collisions differently (bin_steps {sorted(found)})")
    return found.pop()


def variants_from_sweeps(dirs) -> dict[str, np.ndarray]:
    """Read :func:`ridax.sweep.sweep` directories into variants, one per grid point.

    Uses :func:`ridax.sweep.open_sweep` and its ``load(["collisions_per_bin"])``, which
    verifies every chunk and places each chunk's block (its ``points`` x ``seeds``) into the
    ``[G, S, B]`` array, grid axis first. Grid point ``g`` (``result.points[g]``, the cartesian
    product of the manifest's ``grid``) becomes the variant ``task[name=value,...]``, just
    ``task`` for a sweep without a grid. Missing, incomplete, corrupted or foreign directories
    and repeated labels raise ValueError (:class:`ridax.store.StoreError` is one).
    """
    from ridax.experiments.sweep import open_sweep

    if isinstance(dirs, (str, Path)):
        dirs = [dirs]
    out = Variants()
    results = [(d, open_sweep(d)) for d in dirs]
    lengths = {d: r.steps for d, r in results}
    if len(set(lengths.values())) > 1:
        raise ValueError(
            "sweeps: they ran different lengths ("
            + ", ".join(f"{d} {n} steps" for d, n in lengths.items())
            + "); compare sweeps of one --steps, so that their bins line up"
        )
    for d, result in results:
        counts = result.load(["collisions_per_bin"])["collisions_per_bin"]
        finite, valid = (
            result.load([field])[field] < 0 if field in result.fields else np.ones(counts.shape[:2], bool)
            for field in ("nonfinite_at", "invalid_action_at")
        )
        if counts.ndim != 3 or counts.shape[0] != len(result.points):
            raise ValueError(
                f"sweep {d}: collisions_per_bin has shape {counts.shape}, expected "
                f"[{len(result.points)} grid points, seeds, bins]"
            )
        task = result.task
        if not task:
            vehicle = result.record.get("vehicle")
            task = vehicle.get("name") if isinstance(vehicle, dict) else None
            task = task or Path(d).name
        vehicle = result.record.get("vehicle")
        faults = vehicle.get("faults") if isinstance(vehicle, dict) else None
        if faults:  # a faulted vehicle is its own variant: its label says which faults, from which step
            task += "+" + "+".join(f"{f.get('name')}@{f.get('at')}" for f in faults if isinstance(f, dict))
        for g, point in enumerate(result.points):
            label = (
                task if not point else task + "[" + ",".join(f"{k}={_format_value(v)}" for k, v in point.items()) + "]"
            )
            if label in out:
                raise ValueError(
                    f"sweep {d}: variant {label!r} appears twice (the same task, faults and grid point in an earlier "
                    "sweep); compare sweeps that differ in their vehicle or grid"
                )
            out.add(label, np.asarray(counts[g], dtype=np.int64), finite[g], valid[g])
    return out
