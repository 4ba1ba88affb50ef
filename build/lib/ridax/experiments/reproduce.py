"""Chapter 7 reproduced: every thesis number and claim, measured over many seeds, in one report.

    measures, results = ridax.reproduce.evaluate(seeds=64)
    ridax.reproduce.objective(measures)      # how far the readings sit from the thesis
    ridax.reproduce.write_report("report", seeds=64)   # what `ridax reproduce` writes

The thesis ran one trial of each task. Here each of its numbers gets the distribution over seeds
(median and quartiles, and the mean where no value is capped; capped leg lengths as censored),
the share of seeds whose single trial was at least as good as the thesis's, and each
qualitative claim (an ordering, a falling curve, learning against a frozen DA) a significance
test. :func:`objective` scores a set of readings against all of them at once
(README, "Readings"), and :func:`sensitivity` measures every claim under each alternative reading.
"""

from __future__ import annotations

import dataclasses
import json
import math
import warnings
from pathlib import Path

import numpy as np
import scipy.stats

from ridax.runner import engine
from ridax.experiments import reports
from ridax.experiments import stats
from ridax.experiments import tasks
from ridax.experiments.readings import READINGS, Readings, conventions_facing_free

#: Significance level of every claim's test.
ALPHA = 0.05
TASK3_STEPS = 100
#: Fig. 7-12's "approached zero": the light RI jogs in under this share of its engagements.
JOG_NEAR_ZERO = 0.1


def vehicles(readings: Readings) -> dict:
    """{key: (config, steps, record)}: every vehicle of chapter 7 under ``readings``."""
    legs = len(tasks.TABLE_7_1_STARTS) * int(readings.leg_cap)
    r = readings
    return {
        "task0": (tasks.task0(readings=r), 100, "full"),
        "task1": (tasks.task1(readings=r), 100, "full"),
        "task1-no-ri": (tasks.task1(ri=False, readings=r), 100, "full"),
        "task2": (tasks.task2(readings=r), legs, "full"),
        "task2-no-ri": (tasks.task2(ri=False, readings=r), legs, "bins"),
        "task2-frozen": (tasks.task2(learner=tasks.frozen(tasks.task2(readings=r).learner), readings=r), legs, "full"),
        "task3": (tasks.task3(readings=r), TASK3_STEPS, "bins"),
        "task3-no-ri": (tasks.task3(ri=False, readings=r), TASK3_STEPS, "bins"),
        "task3-frozen": (_frozen_after_pretraining(tasks.task3(readings=r)), TASK3_STEPS, "bins"),
        "task4-training": (tasks.task4_training(readings=r), tasks.TASK4_TRAINING_STEPS, "bins"),
        "task4": (tasks.task4(readings=r), tasks.TASK4_PERFORMANCE_STEPS, "bins"),
        "task4-untaught": (tasks.task4(taught=False, readings=r), tasks.TASK4_PERFORMANCE_STEPS, "bins"),
    }


#: The tasks a task's vehicles are trained on first (task 3's DA pretrains on task 2, 7.6.2; task
#: 4's instructor is trained on task 2, or task 1 under teacher=task1): their readings change it too.
TRAINED_ON = {"task3": ("task2",), "task4": ("task1", "task2")}


def _frozen_after_pretraining(config):
    """``config`` whose DA learns in its pretraining phases and is frozen (``tasks.frozen``) in its own."""
    return config.replace(learner=tasks.frozen(config.learner))


def tasks_of(key: str) -> tuple[str, ...]:
    """The tasks whose readings a vehicle ``key`` of :func:`vehicles` depends on: its own and
    those it is trained on (:data:`TRAINED_ON`)."""
    task = key.split("-")[0]
    return (task, *TRAINED_ON.get(task, ()))


def affected(name: str) -> tuple[str, ...]:
    """Which vehicles a reading changes (a reading's sensitivity reruns only these)."""
    wanted = set(READINGS[name].tasks)
    return tuple(key for key in vehicles(Readings()) if wanted & set(tasks_of(key)))


def run_vehicles(seeds, readings: Readings, keys=None, progress=None) -> dict:
    """{key: Result} of the vehicles ``keys`` (default all) over ``seeds``."""
    seeds = engine.seeds_array(seeds)
    out = {}
    for key, (config, steps, record) in vehicles(readings).items():
        if keys is not None and key not in keys:
            continue
        if progress is not None:
            progress(f"{key}: {len(seeds)} seeds x {steps} steps")
        out[key] = engine.run(config, seeds=seeds, steps=steps, record=record)
    return out


def _thirds(collisions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Collisions in the first and last third of each seed's run, per 100 steps."""
    steps = collisions.shape[1]
    third = max(steps // 3, 1)
    scale = 100.0 / third
    return collisions[:, :third].sum(1) * scale, collisions[:, steps - third :].sum(1) * scale


def _fell(first: np.ndarray, last: np.ndarray) -> dict:
    """A paired one-sided test that ``last`` is below ``first`` (Wilcoxon signed rank)."""
    diff = np.asarray(first, float) - np.asarray(last, float)
    if not np.any(diff != 0):
        return {"p_value": 1.0, "first_mean": float(np.mean(first)), "last_mean": float(np.mean(last))}
    p = scipy.stats.wilcoxon(diff, alternative="greater", zero_method="wilcox").pvalue
    return {"p_value": float(p), "first_mean": float(np.mean(first)), "last_mean": float(np.mean(last))}


def _better(x: np.ndarray, y: np.ndarray) -> dict:
    """x lower than y in the mean (one-sided Welch t, ``p_value``), with the rank view beside it:
    the probability that a single seed of x beats one of y [95 % CI] and its Mann-Whitney p."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if np.ptp(np.concatenate([x, y])) == 0:
        p, p_rank = 1.0, 1.0
    else:
        with warnings.catch_warnings():  # near-constant samples: scipy warns, the p-value stands
            warnings.simplefilter("ignore", RuntimeWarning)
            p = scipy.stats.ttest_ind(x, y, equal_var=False, alternative="less").pvalue
        p_rank = scipy.stats.mannwhitneyu(x, y, alternative="less").pvalue
    poi = stats.probability_of_improvement_ci(x, y, lower_is_better=True, reps=500, seed=0)
    return {
        "p_value": float(p) if np.isfinite(p) else 1.0,
        "mean_x": float(x.mean()),
        "mean_y": float(y.mean()),
        "mann_whitney_p": float(p_rank),
        "probability_of_improvement": [float(v) for v in poi],
    }


def _distance(value: float, thesis: float) -> float:
    return abs(math.log((1.0 + value) / (1.0 + thesis)))


def _number(name, values, thesis, lower_is_better=True, observed=None, cap=None) -> dict:
    """A thesis number beside the seeds' distribution: median [quartiles], the mean [95 % CI]
    (None for capped, censored values: never averaged), the share of seeds whose single trial
    was at least as good (95 % CI), and the distances the objective uses."""
    values = np.asarray(values, float)
    mean = None
    if observed is not None:
        summary = stats.censored_summary(values, observed, cap, thesis=thesis)
        median = summary["median"] if summary["median"] is not None else float(cap)
        good = summary["as_good_as_thesis"]
        text = stats.format_quantiles(summary)
    else:
        q25, median, q75 = (float(v) for v in np.percentile(values, [25, 50, 75]))
        mean = reports._stat(values)
        summary = {"n": int(values.size), "median": median, "q25": q25, "q75": q75, "mean": mean}
        good = stats.proportion_summary(values <= thesis if lower_is_better else values >= thesis)
        text = f"{median:.1f} [{q25:.1f}, {q75:.1f}]"
    return {
        "name": name,
        "thesis": thesis,
        "median": float(median),
        "mean": None if mean is None else mean["mean"],
        "text": text,
        "mean_text": "-" if mean is None else reports._fmt(mean, width=0),
        "summary": summary,
        "as_good_as_thesis": good,
        "distance": _distance(median, thesis),
        "mean_distance": None if mean is None else _distance(mean["mean"], thesis),
    }


def measures(results: dict, readings: Readings) -> dict:
    """Every thesis number (``numbers``) and qualitative claim (``claims``) from ``results``
    (:func:`run_vehicles`), over the seeds whose DAs stayed finite in every vehicle."""
    keep = np.logical_and.reduce([np.asarray(r.healthy) for r in results.values()])
    res = {k: _take(r, keep) for k, r in results.items()}
    numbers, claims = [], []

    hits = {k: np.asarray(res[k].collisions).astype(float) for k in ("task0", "task1", "task1-no-ri")}
    totals = {k: h.sum(1) for k, h in hits.items()}
    numbers.append(_number("task 0: RI-only collisions in 100 steps (7.3.3)", totals["task0"], 37))
    numbers.append(_number("task 1: RIDA collisions in 100 steps (7.4.3)", totals["task1"], 11))
    first, last = _thirds(hits["task1"])
    numbers.append(_number("task 1: RIDA collisions in the last third, per 100 steps", last, 0))
    numbers.append(_number("task 1: DA-only collisions in 100 steps (7.4.3)", totals["task1-no-ri"], 64))
    order = {
        "RIDA < RI-only": _better(totals["task1"], totals["task0"]),
        "RI-only < DA-only": _better(totals["task0"], totals["task1-no-ri"]),
    }
    claims.append(
        _claim("task 1: RIDA < RI-only < DA-only (7.4.3)", all(o["p_value"] < ALPHA for o in order.values()), order)
    )
    fell = _fell(first, last)
    claims.append(
        _claim("task 1: RIDA's collisions fall over the trial (figs. 7-9, 7-10)", fell["p_value"] < ALPHA, fell)
    )
    ri_first, ri_last = _thirds(hits["task0"])
    flat = _fell(ri_first, ri_last)
    claims.append(_claim("task 0: the RI alone shows no downward trend (fig. 7-6)", flat["p_value"] >= ALPHA, flat))
    da_first, da_last = _thirds(hits["task1-no-ri"])
    to_end = _better(last, da_last)
    claims.append(
        _claim("task 1: the DA alone collides to the end, RIDA less (7.4.3)", to_end["p_value"] < ALPHA, to_end)
    )

    cap = int(readings.leg_cap)
    faster, safer = [], []
    for leg, start in enumerate(tasks.TABLE_7_1_STARTS):
        per_vehicle = {}
        for key, label in (("task2", "RIDA"), ("task2-no-ri", "no-RI")):
            taken = np.asarray(res[key].steps_to_light)[:, leg]
            found = np.asarray(res[key].light_found)[:, leg]
            hits_leg = np.asarray(res[key].leg_collisions)[:, leg]
            per_vehicle[label] = (taken, hits_leg / np.maximum(taken, 1))
            numbers.append(
                _number(
                    f"Table 7-1 leg {leg + 1} {start}: {label} steps to the light",
                    taken,
                    tasks.TABLE_7_1[label]["steps"][leg],
                    observed=found,
                    cap=cap,
                )
            )
        faster.append(_better(per_vehicle["RIDA"][0], per_vehicle["no-RI"][0]))
        safer.append(_better(per_vehicle["RIDA"][1], per_vehicle["no-RI"][1]))
    n_faster = sum(f["probability_of_improvement"][0] > 0.5 for f in faster)
    claims.append(
        _claim(
            "Table 7-1: RIDA finds the light sooner in at least 4 of 5 legs (7.5.3)", n_faster >= 4, {"legs": faster}
        )
    )
    claims.append(
        _claim(
            "Table 7-1: RIDA's collision rate is lower in all five legs (7.5.3)",
            all(s["p_value"] < ALPHA for s in safer),
            {"legs": safer},
        )
    )
    engagements, jogs = reports.light_ri_legs(res["task2"])
    jogged = fig_7_12(
        reports.jog_shares(res["task2"]), reports.jog_shares(res["task2-frozen"]), (engagements - jogs)[:, -1].mean()
    )
    claims.append(
        _claim(
            f"fig. 7-12: the light RI's jogs approach zero as the DA learns (its share of the RI's engagements in "
            f"the last leg below a frozen DA's and below {JOG_NEAR_ZERO:g}) while positive reinforcement goes on",
            jogged.pop("holds"),
            {"jog_share": jogged},
        )
    )

    pos3 = {k: np.asarray(res[k].positive_per_bin).sum(1) * 10.0 / TASK3_STEPS for k in ("task3", "task3-no-ri")}
    both = np.stack([pos3["task3"], pos3["task3-no-ri"]], 1)
    ratio = stats.bootstrap_ci(both, statistic=reports._ratio_of_means, reps=1000, seed=0)
    ratio = [float(v) for v in ratio]
    ratio_distance = abs(math.log(max(ratio[0], 1e-3) / 2.0)) if math.isfinite(ratio[0]) else 10.0
    numbers.append(
        {
            "name": "task 3: RIDA / simple reinforcement, positive-reinforcement rate (7.6.3)",
            "thesis": 2.0,
            "median": ratio[0],
            "mean": ratio[0],
            "text": stats.format_ci(ratio[0], ratio[1:], 2),
            "mean_text": "(a ratio of means)",
            "summary": {"ratio_of_means": ratio},
            "as_good_as_thesis": None,
            "distance": ratio_distance,
            "mean_distance": ratio_distance,
        }
    )
    claims.append(
        _claim("task 3: RIDA earns positive reinforcement more often (7.6.3)", ratio[1] > 1.0, {"ratio": ratio})
    )
    jogs3 = np.asarray(res["task3"].overrides_per_bin)[:, :, 1].astype(float)
    third3 = max(jogs3.shape[1] // 3, 1)
    dwindles = _fell(jogs3[:, :third3].mean(1), jogs3[:, -third3:].mean(1))
    frozen3 = np.asarray(res["task3-frozen"].overrides_per_bin)[:, :, 1].astype(float)
    learned = _fell(frozen3[:, -third3:].mean(1), jogs3[:, -third3:].mean(1))  # same seeds: paired
    learned["test"] = "last third, learning vs frozen DA"
    claims.append(
        _claim(
            "fig. 7-14: the light-avoiding RI's activations dwindle as the DA learns (fewer in the last third "
            "than in the first, and than a frozen DA's on the same seeds)",
            dwindles["p_value"] < ALPHA and learned["p_value"] < ALPHA,
            {"dwindle": dwindles, "below_frozen": learned},
        )
    )

    training = res["task4-training"]
    caught = np.asarray(training.overrides_per_bin)[:, :, 2].sum(1)
    numbers.append(_number("task 4: instructor failures caught by the collision RI (7.7.3)", caught, 1))
    performance = np.asarray(res["task4"].total_collisions).astype(float)
    untaught = np.asarray(res["task4-untaught"].total_collisions).astype(float)
    numbers.append(_number("task 4: performance-phase collisions, no RI (7.7.3, fig. 7-17)", performance, 1))
    numbers[-1]["summary"]["performance"] = reports.trapped_summary(performance)
    taught = _better(performance, untaught)
    claims.append(
        _claim("task 4: the taught perceptron collides less than an untaught one", taught["p_value"] < ALPHA, taught)
    )
    per_bin = np.asarray(training.collisions_per_bin).astype(float)
    early, late = per_bin[:, :12].sum(1) / 12, per_bin[:, 12:].sum(1) / max(per_bin.shape[1] - 12, 1)
    later = _fell(early, late)
    claims.append(_claim("fig. 7-16: the perceptron collides less after step ~120", later["p_value"] < ALPHA, later))
    _adjust(claims)
    return {
        "seeds": int(keep.sum()),
        "nonfinite_seeds": int((~keep).sum()),
        "readings": dataclasses.asdict(readings),
        "numbers": numbers,
        "claims": claims,
        "objective": objective({"numbers": numbers, "claims": claims}),
        "objective_terms": objective_terms({"numbers": numbers, "claims": claims}),
    }


def fig_7_12(learning: np.ndarray, frozen: np.ndarray, positive_last_leg: float) -> dict:
    """Fig. 7-12's claim from the jog shares [S, legs] (``reports.jog_shares``) of a learning DA
    and of the same vehicle with a frozen DA (``tasks.frozen``) on the same seeds: it holds when,
    in the last leg, the learning DA's share is below the frozen DA's (one-sided Mann-Whitney)
    and below :data:`JOG_NEAR_ZERO` (one-sided t), while positive reinforcement goes on. A
    frozen DA set against itself cannot pass."""
    per_leg = []
    for leg in range(learning.shape[1]):
        a, b = learning[:, leg], frozen[:, leg]
        a, b = a[np.isfinite(a)], b[np.isfinite(b)]
        p = 1.0
        if a.size and b.size and np.ptp(np.concatenate([a, b])) > 0:
            p = float(scipy.stats.mannwhitneyu(a, b, alternative="less").pvalue)
        per_leg.append(
            {
                "leg": leg + 1,
                "share": float(a.mean()) if a.size else None,
                "frozen_share": float(b.mean()) if b.size else None,
                "seeds": int(a.size),
                "frozen_seeds": int(b.size),
                "p_below_frozen": p,
            }
        )
    last = learning[:, -1][np.isfinite(learning[:, -1])]
    if last.size > 1 and np.ptp(last) > 0:
        p_zero = float(scipy.stats.ttest_1samp(last, JOG_NEAR_ZERO, alternative="less").pvalue)
    else:
        p_zero = 0.0 if last.size and last.mean() < JOG_NEAR_ZERO else 1.0
    below_frozen = {"test": "Mann-Whitney, last leg", "p_value": per_leg[-1]["p_below_frozen"]}
    near_zero = {"test": f"one-sided t against {JOG_NEAR_ZERO:g}, last leg", "p_value": p_zero}
    return {
        "per_leg": per_leg,
        "below_frozen": below_frozen,
        "near_zero": near_zero,
        "near_zero_share": JOG_NEAR_ZERO,
        "positive_last_leg": float(positive_last_leg),
        "holds": bool(below_frozen["p_value"] < ALPHA and p_zero < ALPHA and positive_last_leg > 0),
    }


def _claim(name: str, holds: bool, detail: dict) -> dict:
    return {"name": name, "holds": bool(holds), "detail": detail}


def claim_tests(claims: list[dict]) -> list[dict]:
    """Every test the claims rest on: each dict holding a ``p_value`` in the claims' details, in order."""
    tests = []

    def walk(node):
        if isinstance(node, dict):
            if "p_value" in node:
                tests.append(node)
            for value in node.values():
                walk(value)
        elif isinstance(node, list):
            for value in node:
                walk(value)

    walk([claim["detail"] for claim in claims])
    return tests


def _adjust(claims: list[dict]) -> None:
    """Write ``p_adjusted`` beside every ``p_value`` the claims rest on: Benjamini-Hochberg over
    all of them together, one family (each claim still holds or not by its raw p at ALPHA)."""
    tests = claim_tests(claims)
    if tests:
        for test, adjusted in zip(tests, stats.adjust_p([t["p_value"] for t in tests], method="bh")):
            test["p_adjusted"] = float(adjusted)


def _take(result, keep):
    import jax

    return jax.tree.map(lambda a: np.asarray(a)[keep], result)


def objective_terms(measured: dict) -> dict:
    """The objective's four terms (:func:`objective`), each a mean:

    - ``median``: over the thesis's numbers, |log((1 + ridax median) / (1 + thesis))| (a
      censored median counts as the cap; the task-3 ratio as |log(ratio / 2)|);
    - ``mean``: the same of the mean, over the numbers that have one (not the capped legs, which
      are never averaged; the task-3 ratio is a ratio of means): it sees what a median hides,
      e.g. a share of trapped seeds far from the rest;
    - ``implausible``: over the numbers with a share of seeds at least as good as the thesis's
      one trial, 1 - that share (how unlikely the thesis's trial would be here);
    - ``claims``: the share of qualitative claims that fail.
    """
    numbers = measured["numbers"]
    means = [n["mean_distance"] for n in numbers if n.get("mean_distance") is not None]
    shares = [n["as_good_as_thesis"]["share"] for n in numbers if n.get("as_good_as_thesis")]
    return {
        "median": float(np.mean([n["distance"] for n in numbers])),
        "mean": float(np.mean(means)) if means else 0.0,
        "implausible": float(np.mean([1.0 - s for s in shares])) if shares else 0.0,
        "claims": float(np.mean([not c["holds"] for c in measured["claims"]])),
    }


def objective(measured: dict) -> float:
    """How far a set of readings sits from the thesis, lower better: the sum of
    :func:`objective_terms` (the medians' and the means' log distances from the thesis's
    numbers, how implausible its single trials are here, the share of claims failing)."""
    return float(sum(objective_terms(measured).values()))


def evaluate(seeds=64, readings: Readings | None = None, progress=None):
    """(measures, results) of every chapter-7 vehicle over ``seeds`` under ``readings``."""
    readings = readings or Readings()
    results = run_vehicles(seeds, readings, progress=progress)
    return measures(results, readings), results


def alternatives() -> list[tuple[str, str]]:
    """Every (reading, choice) other than the default worth measuring: for the heading
    convention, only those that face every thesis start toward a free cell."""
    from ridax.worlds.grid import arena as arena_lib

    poses = tasks.TABLE_7_1_STARTS + (tasks.THESIS_START,)
    out = []
    for name, reading in READINGS.items():
        choices = conventions_facing_free(arena_lib.thesis(), poses) if name == "headings" else reading.choices
        out += [(name, c) for c in choices if c != getattr(Readings(), name)]
    return out


def sensitivity(seeds, base: Readings, base_results: dict, progress=None) -> list[dict]:
    """Every claim and number under each alternative reading, one at a time from ``base``;
    only the vehicles a reading changes are rerun."""
    rows = []
    for name, choice in alternatives():
        readings = base.replace(**{name: choice})
        if progress is not None:
            progress(f"sensitivity: {name}={choice}")
        rerun = run_vehicles(seeds, readings, keys=affected(name))
        measured = measures({**base_results, **rerun}, readings)
        rows.append({"reading": name, "choice": choice, **measured})
    return rows


def _json(obj):
    """``obj`` as strict JSON values: NumPy scalars to Python numbers, non-finite floats to None."""
    from ridax.experiments.compare import _jsonable, _strict

    return _strict(_jsonable(obj))


def report_json(measured: dict, rows: list[dict], walker: dict | None = None) -> str:
    from ridax._version import versions

    data = {"versions": versions(), "measures": measured, "sensitivity": rows, "walker": walker}
    return json.dumps(_json(data), indent=2, allow_nan=False)


def walker_markdown(walker: dict) -> str:
    """Tables 5-1 to 5-5 as markdown: each strategy's means [95 % CI] beside the thesis's mean
    over its four drivers, and the thesis's ordering claims with their paired tests."""
    rows = walker["rows"]
    n = next(iter(rows.values()))["n"]
    lines = [
        "",
        "## Tables 5-1 to 5-5: the walker",
        "",
        f"Each strategy over {n} walkers (4 simulated drivers x {n // 4} seeds, 90 s), mean [95 % CI] / the "
        "thesis's mean over its 4 drivers.",
        "",
        "| strategy | whisker touches | collisions | time (s) | finished |",
        "|---|---|---|---|---|",
    ]
    for s, row in rows.items():
        cells = []
        for m in ("sensor_contacts", "collisions", "time_s"):
            thesis = row[m]["thesis_mean"]
            ours = stats.format_ci(row[m]["mean"], row[m]["ci95"], 1, n=row[m].get("n"))
            cells.append(f"{ours} / {'n/a' if thesis is None else f'{thesis:.1f}'}")
        lines.append(f"| {s} {row['name']} | " + " | ".join(cells) + f" | {row['finished']:.0%} |")
    lines += ["", "| the thesis's ordering (5.3.5, 5.3.6) | holds here (means) | paired Wilcoxon p |", "|---|---|---|"]
    for c in walker["claims"]:
        means = f"{c['means'][0]:.1f} vs {c['means'][1]:.1f}"
        lines.append(f"| {c['claim']} | {'yes' if c['holds'] else '**no**'} ({means}) | {c['p']:.3g} |")
    return "\n".join(lines) + "\n"


def walker_tables(seeds_per_driver: int = 1, progress=None) -> dict:
    """Tables 5-1 to 5-5 (the walker, 5.3): every whisker strategy with the 4 simulated drivers
    x ``seeds_per_driver`` seeds, 90 s trials: {"rows": experiment.table, "claims": ordering}."""
    from ridax.experiments import walker as experiment

    if progress is not None:
        progress(f"walker: 5 strategies x 4 drivers x {seeds_per_driver} seeds, 90 s trials")
    results = experiment.run_trials(drivers=4, seeds=seeds_per_driver, progress=False, keep_paths=False)
    return {"rows": experiment.table(results), "claims": experiment.ordering(results)}


def write_report(
    out,
    seeds=64,
    readings: Readings | None = None,
    progress=None,
    with_sensitivity: bool = True,
    walker_seeds: int = 1,
):
    """Run everything and write ``out/report.md``, ``out/report.json`` and the figures' PNGs
    (staged, so a failure leaves ``out`` as it was). ``walker_seeds``: seeds per driver of the
    walker's Tables 5-1 to 5-5 (0: leave the walker out). Returns (measures, sensitivity rows)."""
    from ridax.io import files as _io

    readings = readings or Readings()
    measured, results = evaluate(seeds, readings, progress)
    rows = sensitivity(seeds, readings, results, progress) if with_sensitivity else []
    walker = walker_tables(walker_seeds, progress) if walker_seeds else None
    with _io.staged_directory(Path(out)) as stage:
        pictures = _figures(stage, results, readings)
        markdown = _markdown(measured, rows, pictures, seeds) + (walker_markdown(walker) if walker else "")
        _io.atomic_write(stage / "report.md", lambda f: f.write(markdown.encode()))
        _io.atomic_write(stage / "report.json", lambda f: f.write(report_json(measured, rows, walker).encode()))
    return measured, rows


FIGURES = ("fig_7_5.png", "fig_7_6.png", "fig_7_8.png", "fig_7_9.png", "fig_7_10.png")
FIGURES += ("fig_7_12.png", "fig_7_14.png", "fig_7_16.png", "fig_7_17.png")


def _figures(stage: Path, results: dict, readings: Readings) -> dict:
    """The chapter's figures as PNGs in ``stage``: {file: caption}."""
    from ridax.views import playback
    from ridax.views.plots import plot_learning_curves
    from ridax.worlds.grid import arena as arena_lib

    arena = arena_lib.thesis()
    n = len(np.asarray(results["task0"].seeds))

    def path_image(key):
        r = results[key]
        poses = np.asarray(r.poses)[0].astype(np.int64)
        return playback.render_path(
            arena.walls, poses[:, 0], poses[:, 1], poses[:, 2], np.asarray(r.collisions)[0], arena.light
        )

    captions = {}
    path_image("task0").save(stage / "fig_7_5.png")
    captions["fig_7_5.png"] = (
        "fig. 7-5: the RI-only vehicle's path, seed 0; dots are collisions (thesis: at the corners)"
    )
    plot_learning_curves(
        {"RI-only": np.asarray(results["task0"].collisions_per_bin)},
        stage / "fig_7_6.png",
        title=f"task 0: collisions per 10 steps, {n} seeds (fig. 7-6)",
    )
    captions["fig_7_6.png"] = "fig. 7-6: the RI-only vehicle's collisions per 10 steps (thesis: no downward trend)"
    playback.side_by_side([path_image("task1"), path_image("task1-no-ri")], ["RIDA, seed 0", "DA-only, seed 0"]).save(
        stage / "fig_7_8.png"
    )
    captions["fig_7_8.png"] = "fig. 7-8: RIDA and the DA alone, seed 0"
    plot_learning_curves(
        {"RIDA": np.asarray(results["task1"].collisions_per_bin)},
        stage / "fig_7_9.png",
        title=f"task 1, RIDA: collisions per 10 steps, {n} seeds (fig. 7-9)",
    )
    captions["fig_7_9.png"] = "fig. 7-9: RIDA's collisions per 10 steps (thesis: none in the last third)"
    plot_learning_curves(
        {
            "DA-only": np.asarray(results["task1-no-ri"].collisions_per_bin),
            "RIDA": np.asarray(results["task1"].collisions_per_bin),
        },
        stage / "fig_7_10.png",
        title=f"task 1: the DA alone against RIDA, {n} seeds (fig. 7-10)",
    )
    captions["fig_7_10.png"] = "fig. 7-10: the DA alone collides to the end"
    light = {
        "task2": {"RIDA": results["task2"], "no-RI": results["task2-no-ri"]},
        "task3": {"RIDA": results["task3"], "no-RI": results["task3-no-ri"]},
        "task4": {
            "training": results["task4-training"],
            "performance": results["task4"],
            "untaught": results["task4-untaught"],
        },
    }
    for task, group in light.items():
        for name, (curves, ylabel, title) in reports.figures(task, group).items():
            plot_learning_curves(curves, stage / name, ylabel=ylabel, title=f"{title}, {n} seeds")
            captions[name] = title
    return captions


def _markdown(measured: dict, rows: list[dict], pictures: dict, seeds) -> str:
    n_seeds = len(engine.seeds_array(seeds))
    changed = Readings(**measured["readings"]).changed()
    lines = [
        "# Chapter 7 reproduced",
        "",
        f"{measured['seeds']} seeds (of {n_seeds}; {measured['nonfinite_seeds']} left out whose DA went non-finite), "
        f"readings: {'the defaults' if not changed else ', '.join(f'{k}={v}' for k, v in changed.items())}. "
        "The thesis ran one trial of each task; each of its numbers is set beside the distribution over seeds: "
        "the median [quartiles] (a leg capped before it found the light counts as censored, `>cap`), and the share "
        "of seeds whose one trial was at least as good as the thesis's [95 % CI].",
        "",
        f"Objective (README, Readings; lower is closer to the thesis): **{measured['objective']:.3f}**",
        "",
        "## The thesis's numbers",
        "",
        "| measure | thesis | ridax median [quartiles] | mean [95 % CI] | seeds at least as good |",
        "|---|---|---|---|---|",
    ]
    for num in measured["numbers"]:
        good = num["as_good_as_thesis"]
        share = "-" if good is None else f"{good['share']:.0%} [{good['ci95'][0]:.0%}, {good['ci95'][1]:.0%}]"
        lines.append(f"| {num['name']} | {num['thesis']:g} | {num['text']} | {num.get('mean_text', '-')} | {share} |")
    lines += ["", "A capped leg is never averaged (mean `-`)."]
    task4 = next((n["summary"]["performance"] for n in measured["numbers"] if "performance" in n["summary"]), None)
    if task4 is not None:
        lines += [
            "",
            "Task 4's performance phase (7.7.3: \"Only one collision occurred in this particular trial--when the "
            f'vehicle was released"): {reports.format_trapped(task4)}; a seed is trapped at '
            f">= {task4['trapped_at']} collisions in the {tasks.TASK4_PERFORMANCE_STEPS} steps.",
        ]
    terms = measured.get("objective_terms")
    if terms:
        lines += [
            "",
            "The objective's terms: "
            + ", ".join(f"{k} {v:.3f}" for k, v in terms.items())
            + " (medians' and means' log distances, 1 - the share as good as the thesis, claims failing).",
        ]
    lines += ["", "## The thesis's claims", "", "| claim | holds here | test |", "|---|---|---|"]
    for claim in measured["claims"]:
        lines.append(f"| {claim['name']} | {'yes' if claim['holds'] else '**no**'} | {_test_text(claim['detail'])} |")
    lines += [
        "",
        "Each claim holds or not by its raw p at 0.05; BH: the Benjamini-Hochberg adjusted p, over every test "
        "the claims rest on as one family.",
        "",
        "## Figures",
        "",
    ]
    for name, caption in pictures.items():
        lines += [f"![{caption}]({name})", "", f"*{caption}*", ""]
    if rows:
        lines += [
            "## Sensitivity: every claim under each alternative reading",
            "",
            "One reading changed at a time from the defaults; only the vehicles it changes are rerun. "
            "Claims that hold are marked y, those that fail n, in the order of the claims table.",
            "",
            "| reading | objective | claims | "
            + " | ".join(f"{i + 1}" for i in range(len(measured["numbers"])))
            + " |",
            "|---|---|---|" + "---|" * len(measured["numbers"]),
            f"| (defaults) | {measured['objective']:.3f} | {_claim_marks(measured)} | "
            + " | ".join(f"{n['median']:.3g}" for n in measured["numbers"])
            + " |",
        ]
        for row in sorted(rows, key=lambda r: r["objective"]):
            lines.append(
                f"| {row['reading']}={row['choice']} | {row['objective']:.3f} | {_claim_marks(row)} | "
                + " | ".join(f"{n['median']:.3g}" for n in row["numbers"])
                + " |"
            )
        lines += ["", "Numbered columns: the medians of the numbers table, in its order.", ""]
    return "\n".join(lines) + "\n"


def _claim_marks(measured: dict) -> str:
    return "".join("y" if c["holds"] else "n" for c in measured["claims"])


def _bh(detail: dict) -> str:
    return f" (BH {detail['p_adjusted']:.3g})" if "p_adjusted" in detail else ""


def _test_text(detail: dict) -> str:
    if "per_leg" in detail:
        legs = detail["per_leg"]

        def shares(key):
            return " ".join("-" if leg[key] is None else f"{leg[key]:.2f}" for leg in legs)

        return (
            f"jog share per leg {shares('share')} (frozen DA {shares('frozen_share')}); last leg below the frozen "
            f"DA's: Mann-Whitney p = {detail['below_frozen']['p_value']:.3g}{_bh(detail['below_frozen'])}; below "
            f"{detail['near_zero_share']:g}: t p = {detail['near_zero']['p_value']:.3g}{_bh(detail['near_zero'])}; "
            f"positive reinforcement in the last leg {detail['positive_last_leg']:.2f} per seed"
        )
    if "legs" in detail:
        return "per leg P(RIDA better): " + ", ".join(
            f"{d['probability_of_improvement'][0]:.2f}" for d in detail["legs"]
        )
    if "ratio" in detail:
        r = detail["ratio"]
        return f"ratio {r[0]:.2f} [{r[1]:.2f}, {r[2]:.2f}]"
    if "first_mean" in detail:
        return (
            f"first {detail['first_mean']:.2f} -> last {detail['last_mean']:.2f}, Wilcoxon p = {detail['p_value']:.3g}"
            f"{_bh(detail)}"
        )
    if "probability_of_improvement" in detail:
        poi = detail["probability_of_improvement"]
        return (
            f"means {detail['mean_x']:.2f} < {detail['mean_y']:.2f}, Welch p = {detail['p_value']:.3g}{_bh(detail)}; "
            f"P(a seed better) {poi[0]:.2f} [{poi[1]:.2f}, {poi[2]:.2f}]"
        )
    return "; ".join(f"{k}: {_test_text(v)}" for k, v in detail.items() if isinstance(v, dict))
