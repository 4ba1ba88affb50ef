"""Tests for ridax.compare and `ridax compare`: the numbers are those of ridax.stats / scipy, the
pairwise direction is right, the files are written and readable, and bad input is one line on
stderr, exit status 2 and nothing written."""

from __future__ import annotations

import csv
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import scipy.stats
from PIL import Image

import ridax
from ridax.experiments import compare
from ridax.experiments import stats
from ridax._version import versions
from ridax.cli.app import main
from ridax.experiments.compare import MEASURES, compare_variants, format_table, variants_from_run, variants_from_sweeps
from ridax.io.store import SweepStore

REPS = 200
FILES = {"report.md", "results.csv", "results.json", "learning_curves.png", "score_distributions.png", "intervals.png"}


def synthetic(seed: int = 0) -> dict[str, np.ndarray]:
    """Three variants of collisions per 10-step bin with a known ordering: "fast" learns (its
    rate falls to ~0), "flat" stays at ~1.5 per bin, "mid" at ~0.8; "flat" has fewer seeds."""
    rng = np.random.default_rng(seed)
    return {
        "flat": rng.poisson(1.5, (48, 10)),
        "fast": rng.poisson(np.linspace(1.5, 0.02, 10), (64, 10)),
        "mid": rng.poisson(0.8, (56, 10)),
    }


@pytest.fixture(scope="module")
def data():
    return synthetic()


@pytest.fixture(scope="module")
def report(data):
    return compare_variants(data, reps=REPS, seed=3)


# ---------------------------------------------------------------------------- the numbers
def test_measures_and_summaries_equal_stats_and_scipy(data, report):
    assert list(report["measures"]) == list(MEASURES)
    for key, entry in report["measures"].items():
        assert list(entry["variants"]) == list(data)
        for label, counts in data.items():
            x = stats.learning_curve_measures(counts, 3, bin_steps=10)[key].astype(float)
            s = entry["variants"][label]
            assert s["n"] == counts.shape[0]
            assert s["mean"] == pytest.approx(x.mean(), rel=1e-12)
            lo, hi = scipy.stats.t.interval(0.95, x.size - 1, loc=x.mean(), scale=scipy.stats.sem(x))
            assert s["mean_ci"] == pytest.approx([lo, hi], rel=1e-9)
            assert s["iqm"] == pytest.approx(scipy.stats.trim_mean(x, 0.25), rel=1e-12)
            assert s["median"] == np.median(x) and s["std"] == pytest.approx(np.std(x, ddof=1))
            seeds = s["boot_seeds"]
            assert s["mean_boot_ci"] == list(stats.bootstrap_ci(x, np.mean, REPS, seed=seeds["mean"])[1:])
            assert s["iqm_boot_ci"] == list(stats.bootstrap_ci(x, stats.iqm, REPS, seed=seeds["iqm"])[1:])
            assert s["mean_boot_ci"][0] < s["mean"] < s["mean_boot_ci"][1] or np.ptp(x) == 0


def test_adjusted_p_values_are_benjamini_hochberg_over_the_whole_report(report):
    """One family per test: every measure's every pair, adjusted by scipy's BH."""
    pairs = [pair for entry in report["measures"].values() for pair in entry["vs_baseline"].values()]
    assert len(pairs) == 6
    for test in ("mann_whitney", "welch"):
        raw = np.array([pair[test]["p_value"] for pair in pairs])
        adjusted = np.array([pair[test]["p_adjusted"] for pair in pairs])
        np.testing.assert_allclose(adjusted, scipy.stats.false_discovery_control(raw), rtol=1e-12)
        assert (adjusted >= raw - 1e-15).all()


def test_the_median_interval_is_the_bootstrap_of_the_median(data, report):
    for m, (key, entry) in enumerate(report["measures"].items()):
        for label, s in entry["variants"].items():
            x = stats.learning_curve_measures(data[label], 3)[key].astype(float)
            want = stats.bootstrap_ci(x, np.median, REPS, seed=s["boot_seeds"]["median"])
            assert s["median_boot_ci"] == list(want[1:])


def test_pairs_equal_stats_compare_and_scipy(data, report):
    base = report["settings"]["baseline"]
    assert base == "flat"  # the first variant by default
    for key, entry in report["measures"].items():
        assert set(entry["vs_baseline"]) == {"fast", "mid"}
        y = stats.learning_curve_measures(data[base], 3)[key].astype(float)
        for label, pair in entry["vs_baseline"].items():
            x = stats.learning_curve_measures(data[label], 3)[key].astype(float)
            assert pair["variant"] == label and pair["baseline"] == base
            want = stats.compare(x, y, lower_is_better=True, reps=REPS, seed=pair["seed"])
            for k in ("mean_difference", "probability_of_improvement", "mann_whitney", "welch"):
                got = {name: v for name, v in pair[k].items() if name != "p_adjusted"}
                assert got == pytest.approx(dict(want[k])), (key, label, k)
            assert pair["seeds_for_power_80"] == want["seeds_for_power_80"]
            # and independently of ridax.stats:
            mw = scipy.stats.mannwhitneyu(x, y, alternative="two-sided")
            assert pair["mann_whitney"]["p_value"] == pytest.approx(mw.pvalue, rel=1e-12)
            wt = scipy.stats.ttest_ind(x, y, equal_var=False)
            assert pair["welch"]["t"] == pytest.approx(wt.statistic, rel=1e-12)
            assert pair["welch"]["p_value"] == pytest.approx(wt.pvalue, rel=1e-9)
            # rliable's probability of improvement: P(x < y) + P(x == y) / 2 (lower is better)
            brute = np.mean((x[:, None] < y[None, :]) + 0.5 * (x[:, None] == y[None, :]))
            assert pair["probability_of_improvement"]["point"] == pytest.approx(brute, rel=1e-12)
            pooled = math.sqrt(((x.size - 1) * x.var(ddof=1) + (y.size - 1) * y.var(ddof=1)) / (x.size + y.size - 2))
            assert pair["welch"]["cohen_d"] == pytest.approx((x.mean() - y.mean()) / pooled, rel=1e-9)
            assert pair["seeds_for_power_80"] == stats.seeds_for_power(pair["welch"]["cohen_d"])


def test_direction_fewer_collisions_is_improvement(data, report):
    for key in MEASURES:  # "fast" collides less and reaches the criterion sooner than "flat"
        p = report["measures"][key]["vs_baseline"]["fast"]
        assert p["probability_of_improvement"]["point"] > 0.5 and p["probability_of_improvement"]["lo"] > 0.5
        assert p["mean_difference"]["point"] < 0 and p["mean_difference"]["hi"] < 0
        assert p["welch"]["cohen_d"] < 0 and p["welch"]["t"] < 0 and p["mann_whitney"]["rank_biserial"] < 0
        assert p["welch"]["p_value"] < 1e-3 and p["mann_whitney"]["p_value"] < 1e-3
    # the other way round: with "fast" as the baseline, "flat" is worse
    flipped = compare_variants(data, reps=50, baseline="fast")
    for key in MEASURES:
        p = flipped["measures"][key]["vs_baseline"]["flat"]
        assert p["probability_of_improvement"]["point"] < 0.5 and p["welch"]["cohen_d"] > 0
        assert p["mean_difference"]["point"] > 0 and p["baseline"] == "fast"
    assert set(flipped["measures"]["total"]["vs_baseline"]) == {"flat", "mid"}
    # the curves: per-bin means with t-intervals
    curve = report["variants"]["fast"]["curve"]
    m, lo, hi = stats.mean_ci(data["fast"].astype(float), axis=0)
    assert curve["mean"] == pytest.approx(m) and curve["lo"] == pytest.approx(lo) and curve["hi"] == pytest.approx(hi)
    assert report["variants"]["fast"]["reached_criterion"] > report["variants"]["flat"]["reached_criterion"]


def test_deterministic_and_independent_of_order(data, report):
    again = compare_variants(data, reps=REPS, seed=3)
    assert again == report
    reordered = compare_variants({k: data[k] for k in ("flat", "mid", "fast")}, reps=REPS, seed=3)
    assert list(reordered["variants"]) == ["flat", "mid", "fast"]
    assert reordered["measures"] == report["measures"]  # sub-seeds follow the labels, not the order
    other = compare_variants(data, reps=REPS, seed=4)
    assert (
        other["measures"]["total"]["variants"]["fast"]["mean_boot_ci"]
        != report["measures"]["total"]["variants"]["fast"]["mean_boot_ci"]
    )


def test_report_is_json_able(report):
    assert json.loads(json.dumps(report, allow_nan=False)) == report


def test_degenerate_samples(tmp_path):
    """Identical constant variants: no effect, no finite seed count; two different constants:
    infinite effect size, written to results.json as null (strict JSON)."""
    zeros, ones = np.zeros((8, 5), int), np.ones((8, 5), int)
    same = compare_variants({"a": zeros, "b": zeros.copy()}, reps=20)
    pair = same["measures"]["total"]["vs_baseline"]["b"]
    assert pair["seeds_for_power_80"] is None and pair["welch"]["p_value"] == 1.0
    assert pair["probability_of_improvement"]["point"] == 0.5
    diff = compare_variants({"a": zeros, "b": ones}, out_dir=tmp_path, reps=20)
    d = diff["measures"]["total"]["vs_baseline"]["b"]["welch"]["cohen_d"]
    assert d == math.inf
    text = (tmp_path / "results.json").read_text()
    loaded = json.loads(text, parse_constant=lambda c: pytest.fail(f"non-strict JSON constant {c}"))
    assert loaded["measures"]["total"]["vs_baseline"]["b"]["welch"]["cohen_d"] is None
    assert "inf" in format_table(diff)


@pytest.mark.parametrize(
    "variants, kw, match",
    [
        ({"a": np.zeros((4, 3), int)}, {}, "at least two"),
        ({}, {}, "at least two"),
        ({"a": np.zeros((4, 3), int), "b": np.zeros((4, 4), int)}, {}, "same number of steps"),
        ({"a": np.zeros((1, 3), int), "b": np.zeros((4, 3), int)}, {}, "at least 2 seeds"),
        ({"a": np.zeros((4, 3), int), "b": -np.ones((4, 3), int)}, {}, "non-negative"),
        ({"a": np.zeros((4, 3), int), "b": np.full((4, 3), 0.5)}, {}, "whole numbers"),
        ({"a": np.zeros(4, int), "b": np.zeros(4, int)}, {}, "shape"),
        ({"a": np.zeros((4, 3), int), "b": np.zeros((4, 3), int)}, {"baseline": "c"}, "baseline"),
        ({"a": np.zeros((4, 3), int), "b": np.zeros((4, 3), int)}, {"reps": 0}, "reps"),
        ({"a": np.zeros((4, 3), int), "b": np.zeros((4, 3), int)}, {"window_bins": 0}, "window_bins"),
    ],
)
def test_bad_input_raises_and_writes_nothing(tmp_path, variants, kw, match):
    out = tmp_path / "out"
    with pytest.raises(ValueError, match=match):
        compare_variants(variants, out_dir=out, **kw)
    assert not out.exists()


# ---------------------------------------------------------------------------- the files
def test_files_written_and_readable(tmp_path, data):
    out = tmp_path / "deep" / "out"
    report = compare_variants(data, out_dir=out, reps=REPS, seed=3)
    assert {p.name for p in out.iterdir()} == FILES  # no temp files left behind

    written = json.loads((out / "results.json").read_text())
    assert written.pop("versions") == versions()  # the file records which ridax and jax wrote it
    assert written == report

    rows = list(csv.DictReader((out / "results.csv").open()))
    variant_rows = [r for r in rows if r["kind"] == "variant"]
    pair_rows = [r for r in rows if r["kind"] == "pair"]
    assert len(variant_rows) == len(MEASURES) * len(data) and len(pair_rows) == len(MEASURES) * (len(data) - 1)
    for r in variant_rows:
        s = report["measures"][r["measure"]]["variants"][r["variant"]]
        assert float(r["mean"]) == s["mean"] and float(r["iqm_boot_hi"]) == s["iqm_boot_ci"][1]
        assert int(r["n"]) == s["n"]
    for r in pair_rows:
        p = report["measures"][r["measure"]]["vs_baseline"][r["variant"]]
        assert r["baseline"] == "flat"
        assert float(r["probability_of_improvement"]) == p["probability_of_improvement"]["point"]
        assert float(r["welch_p"]) == p["welch"]["p_value"] and float(r["cohen_d"]) == p["welch"]["cohen_d"]
        assert int(r["seeds_for_power_80"]) == p["seeds_for_power_80"]

    with Image.open(out / "learning_curves.png") as im:
        im.verify()
    with Image.open(out / "learning_curves.png") as im:
        assert im.format == "PNG" and im.size[0] > 200 and im.size[1] > 100

    md = (out / "report.md").read_text()
    assert "![learning curves](learning_curves.png)" in md
    for label in data:
        assert f"| {label} |" in md
    for name in MEASURES.values():
        assert f"## {name}" in md
    p = report["measures"]["total"]["vs_baseline"]["fast"]["probability_of_improvement"]
    assert f"{p['point']:.3f} [{p['lo']:.3f}, {p['hi']:.3f}]" in md

    table = format_table(report)
    for label in data:
        assert label in table
    assert f"{report['measures']['auc']['variants']['mid']['mean']:.2f}" in table


# ---------------------------------------------------------------------------- sources of variants
@pytest.fixture(scope="module")
def two_tasks():
    return variants_from_run(["task0", "task1"], seeds=16, steps=30)


def test_variants_from_run(two_tasks):
    assert list(two_tasks) == ["task0", "task1"]
    for name, counts in two_tasks.items():
        assert counts.shape == (16, 3)
        direct = ridax.run(ridax.tasks.get(name), 16, 30, record="bins").collisions_per_bin
        assert np.array_equal(counts, np.asarray(direct))
    assert not np.array_equal(two_tasks["task0"], two_tasks["task1"])
    report = compare_variants(two_tasks, reps=20)
    assert report["measures"]["total"]["variants"]["task1"]["n"] == 16


@pytest.mark.parametrize(
    "names, seeds, match",
    [
        (["task1", "nope"], 4, "unknown task 'nope'"),
        (["task1"], 4, "at least two"),
        (["task1", "task1"], 4, "once"),
        (["task0", "task1"], 1, "at least 2 seeds"),
    ],
)
def test_variants_from_run_rejects(names, seeds, match):
    with pytest.raises(ValueError, match=match):
        variants_from_run(names, seeds, 20)


@pytest.fixture(scope="module")
def sweeps(tmp_path_factory):
    """Real sweeps (ridax.sweep): task0 x collision.sustain in {1, 2}, 16 seeds in chunks of 6
    (the last one padded), 30 steps; and a one-point sweep."""
    from ridax.experiments.sweep import sweep

    root = tmp_path_factory.mktemp("sweeps")
    sweep(
        "task0", seeds=16, steps=30, grid={"collision.sustain": [1, 2]}, out=root / "two", chunk_seeds=6, progress=False
    )
    sweep(
        "task0", seeds=16, steps=30, grid={"collision.sustain": [2]}, out=root / "one", chunk_seeds=16, progress=False
    )
    return root


def test_variants_from_sweeps(sweeps, two_tasks):
    v = variants_from_sweeps([sweeps / "two"])
    assert list(v) == ["task0[collision.sustain=1]", "task0[collision.sustain=2]"]
    # sustain 1 is task0's default: the same counts as running it directly, seed for seed
    assert np.array_equal(v["task0[collision.sustain=1]"], two_tasks["task0"])
    assert not np.array_equal(v["task0[collision.sustain=2]"], two_tasks["task0"])
    with pytest.raises(ValueError, match="appears twice"):
        variants_from_sweeps([sweeps / "two", sweeps / "one"])  # sustain=2 is in both
    report = compare_variants(v, reps=20)
    assert report["settings"]["baseline"] == "task0[collision.sustain=1]"


def test_variants_from_sweeps_rejects_missing_foreign_incomplete_corrupt(sweeps, tmp_path):
    with pytest.raises(ValueError, match="holds no sweep"):
        variants_from_sweeps([tmp_path / "missing"])
    SweepStore.create_or_open(tmp_path / "foreign", {"task": "task0"}, 1, {})
    with pytest.raises(ValueError, match="not a ridax.sweep"):
        variants_from_sweeps([tmp_path / "foreign"])
    shutil.copytree(sweeps / "two", tmp_path / "half")
    (tmp_path / "half" / "chunks" / "chunk_00001.npz").unlink()
    with pytest.raises(ValueError, match="incomplete"):
        variants_from_sweeps([tmp_path / "half"])
    shutil.copytree(sweeps / "two", tmp_path / "bad")
    chunk = tmp_path / "bad" / "chunks" / "chunk_00002.npz"
    chunk.write_bytes(chunk.read_bytes()[:-40])
    with pytest.raises(ValueError, match="corrupt"):
        variants_from_sweeps([tmp_path / "bad"])


# ---------------------------------------------------------------------------- the command line
def test_cli_tasks_success(tmp_path, capsys, two_tasks):
    out = tmp_path / "cmp"
    rc = main(["compare", "task0", "task1", "--seeds", "16", "--steps", "30", "--reps", "50", "--out", str(out)])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    assert {p.name for p in out.iterdir()} == FILES
    report = json.loads((out / "results.json").read_text())
    assert report.pop("versions") == versions()
    assert report["settings"]["baseline"] == "task0" and report["settings"]["reps"] == 50
    expected = compare_variants(two_tasks, reps=50)  # the same seeds, so the same runs
    assert report == json.loads(json.dumps(expected), parse_constant=lambda c: None)
    assert "total collisions" in captured.out and "task1" in captured.out and "P(better than task0)" in captured.out


def test_cli_sweeps_success(tmp_path, capsys, sweeps):
    out = tmp_path / "cmp"
    rc = main(
        [
            "compare",
            "--sweeps",
            str(sweeps / "two"),
            "--reps",
            "30",
            "--baseline",
            "task0[collision.sustain=2]",
            "--out",
            str(out),
        ]
    )
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    assert {p.name for p in out.iterdir()} == FILES
    report = json.loads((out / "results.json").read_text())
    assert report["settings"]["baseline"] == "task0[collision.sustain=2]" and report["settings"]["steps"] == 30
    assert list(report["measures"]["auc"]["vs_baseline"]) == ["task0[collision.sustain=1]"]
    assert "task0[collision.sustain=1]" in (out / "report.md").read_text()
    assert "task0[collision.sustain=1]" in captured.out


def _tampered_sweep(root, tmp_path):
    shutil.copytree(root / "two", tmp_path / "tampered")
    m = tmp_path / "tampered" / "manifest.json"
    m.write_text(m.read_text().replace('"task0"', '"task1"'))  # checksum mismatch
    return ["--sweeps", str(tmp_path / "tampered")]


@pytest.mark.parametrize(
    "args, match",
    [
        (lambda s, t: ["nope", "task1", "--seeds", "4"], "unknown task"),
        (lambda s, t: ["task1", "--seeds", "4"], "at least two"),
        (lambda s, t: ["task1", "task1", "--seeds", "4"], "once"),
        (lambda s, t: ["task0", "task1", "--seeds", "1"], "--seeds"),
        (lambda s, t: ["task0", "task1", "--seeds", "4", "--baseline", "task9"], "--baseline"),
        (lambda s, t: ["task0", "task1", "--seeds", "4", "--reps", "0"], "--reps"),
        (lambda s, t: [], "two or more"),
        (lambda s, t: ["task0", "--sweeps", str(s / "two")], "not both"),
        (lambda s, t: ["--sweeps", str(t / "missing")], "holds no sweep"),
        (_tampered_sweep, "corrupted"),
        (lambda s, t: ["--sweeps", str(s / "one")], "at least two"),
        (lambda s, t: ["--sweeps", str(s / "two"), "--baseline", "task0"], "baseline"),
    ],
)
def test_cli_errors(tmp_path, capsys, sweeps, args, match):
    out = tmp_path / "out"
    argv = ["compare", *args(sweeps, tmp_path), "--out", str(out)]
    sweeps_before = sorted(p.relative_to(sweeps) for p in sweeps.rglob("*"))
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    rc = main(argv)
    captured = capsys.readouterr()
    assert rc == 2
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ridax: error:") and match in lines[0], captured.err
    assert not out.exists()
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before
    assert sorted(p.relative_to(sweeps) for p in sweeps.rglob("*")) == sweeps_before


def test_cli_out_is_a_file(tmp_path, capsys):
    out = tmp_path / "file"
    out.write_text("keep")
    assert main(["compare", "task0", "task1", "--seeds", "4", "--out", str(out)]) == 2
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert out.read_text() == "keep"


def test_a_failed_write_never_discards_the_computed_comparison(tmp_path, monkeypatch, capsys):
    """The disk fills after the numbers are computed: the table was already printed, the error
    is one line naming where the results were kept, and that file holds the whole report."""
    import errno

    from ridax.experiments import compare as compare_lib

    def full_disk(path, write):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(compare_lib, "atomic_write", full_disk)
    monkeypatch.setattr("ridax.views.plots.atomic_write", full_disk, raising=False)
    out = tmp_path / "cmp"
    argv = ["compare", "task0", "task1", "--seeds", "4", "--steps", "20", "--reps", "20", "--no-progress"]
    rc = main([*argv, "--out", str(out)])
    captured = capsys.readouterr()
    assert rc == 2
    assert "steps_to_criterion" in captured.out or "total" in captured.out  # the table came first
    (line,) = captured.err.strip().splitlines()
    assert "No space left on device" in line and "kept in " in line
    kept = Path(line.split("kept in ")[1].strip())
    report = json.loads(kept.read_text())
    assert set(report["variants"]) == {"task0", "task1"} and "total" in report["measures"]
    kept.unlink()
    assert not out.exists() or not any(out.iterdir())  # nothing half-written
    # and in Python the exception carries the report itself
    variants = synthetic()
    with pytest.raises(compare_lib.ResultsKept) as info:
        compare_variants(variants, out_dir=tmp_path / "py", reps=20)
    assert info.value.report["measures"] and info.value.kept.exists()
    info.value.kept.unlink()


def test_a_window_longer_than_the_run_is_refused_and_the_default_fits_a_short_run():
    counts = {"a": np.zeros((4, 2), int), "b": np.ones((4, 2), int)}
    with pytest.raises(ValueError, match=r"window_bins: 5 bins \(50 steps\) is longer than the run's 2 bins"):
        compare.compare_variants(counts, window_bins=5, reps=20)
    report = compare.compare_variants(counts, reps=20)
    assert report["settings"]["window_bins"] == 2 and report["variants"]["a"]["reached_criterion"] == 1.0


def test_sweeps_of_other_lengths_are_refused_and_faulted_sweeps_are_their_own_variants(tmp_path):
    import ridax
    from ridax.runner import faults

    short = ridax.sweep("task1", seeds=4, steps=20, out=tmp_path / "short", progress=False)
    longer = ridax.sweep("task1", seeds=4, steps=30, out=tmp_path / "long", progress=False)
    faulted_config = ridax.tasks.task1().replace(faults=(faults.parse_fault("remove:collision@10"),))
    ridax.sweep(faulted_config, seeds=4, steps=20, out=tmp_path / "faulted", progress=False)
    with pytest.raises(ValueError, match=r"sweeps: they ran different lengths \(.*short 20 steps, .*long 30 steps\)"):
        compare.variants_from_sweeps([short.directory, longer.directory])
    variants = compare.variants_from_sweeps([short.directory, tmp_path / "faulted"])
    assert list(variants)[1].endswith("+remove-collision@10")
    with pytest.raises(ValueError, match="appears twice .*compare sweeps that differ"):
        compare.variants_from_sweeps([short.directory, short.directory])
