"""Choose the walker's open readings (Tables 5-1 to 5-5) by coordinate descent, on calibration seeds.

    python scripts/choose_walker_readings.py --seeds-per-driver 4 --first-seed 5000

The objective (``ridax.experiments.walker.objective``): the mean, over strategies 1-5 and
the three metrics (whisker contacts, collisions, time), of |log((1 + ridax's mean) / (1 + the
thesis's mean))| (strategy 1's whisker contacts, which the thesis does not give, sit out), plus
the share of the thesis's ordering claims (``experiment.ordering``, 5.3.5-5.3.6) that fail on
the means. It is minimised by coordinate descent from the previous defaults: each reading in
turn takes the choice that scores best with the others held, until a whole pass changes nothing
(or ``--passes`` run out). The readings and their choices are :data:`CHOICES`; the long sustain
is held at the text's "about 1.5 seconds" (5.3.4).

The seeds (5000 on) are disjoint from those the README and ``ridax reproduce`` report (0 on);
the previous defaults and the chosen set are scored again on a check block (6000 on). Each
strategy's trials are run once per (seeds, the readings they depend on): a sustain changes only
the strategies it times (the short one: 2 and 4), so the others are reused. Writes every
evaluation (its readings, objective, terms, table of per-strategy means and seconds), the chosen
set, the previous defaults' score, the runners-up and the check block's scores to
scripts/results/choose_walker_readings.json.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from ridax.experiments import reproduce
from ridax.experiments import walker as experiment
from ridax.worlds.walker.course import Course
from ridax.worlds.walker.env import WalkerEnv
from ridax.worlds.walker.reflexes import Readings
from ridax.runner.walker_trial import TrialSpec

#: Each reading's choices, in the order the descent visits them. ``short``: strategies 2 and 4's
#: sustain (s), "< 1 sec" (5.3.4); ``whisker_reach``: metres the whisker tips stand beyond the
#: body's sides (None: the MJCF's 3 mm); ``feet_collide``: the feet collide and count;
#: ``driver_during_override``: what a driver does while an RI holds control; ``erratic``: where
#: the drivers' lapses act; ``start_back``: metres the start stands back from the first pylons.
CHOICES = {
    "short": (0.15, 0.3, 0.5),
    "whisker_reach": (None, 0.02),
    "feet_collide": (False, True),
    "driver_during_override": ("steer", "hold", "release"),
    "erratic": ("driver", "vehicle"),
    "start_back": (0.0, 0.1),
}
#: The long sustain, held: "the sustain time was increased to about 1.5 seconds" (5.3.4).
LONG = 1.5
#: The defaults before this descent (``ridax walker trial``'s), its start.
PREVIOUS = {
    "short": 0.5,
    "whisker_reach": None,
    "feet_collide": False,
    "driver_during_override": "steer",
    "erratic": "driver",
    "start_back": 0.0,
}
STRATEGIES = (1, 2, 3, 4, 5)
#: The sustain each strategy runs under (None: strategy 1 has no whiskers' RI).
SUSTAIN_OF = {1: None, 2: "short", 3: "long", 4: "short", 5: "long"}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds-per-driver", type=int, default=4, help="seeds per driver (default 4: 16 walkers)")
    parser.add_argument("--first-seed", type=int, default=5000)
    parser.add_argument("--check-first-seed", type=int, default=6000, help="a second calibration block")
    parser.add_argument("--max-time", type=float, default=90.0, help="seconds a trial may last (the thesis's 90)")
    parser.add_argument("--passes", type=int, default=2)
    parser.add_argument(
        "--only",
        default=None,
        metavar="NAMES",
        help=f"descend over these readings only (comma-separated; of {', '.join(CHOICES)})",
    )
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "choose_walker_readings.json"))
    args = parser.parse_args(argv)
    names = list(CHOICES) if args.only is None else [n.strip() for n in args.only.split(",") if n.strip()]
    for name in names:
        if name not in CHOICES:
            parser.error(f"--only: {name!r}; expected some of {', '.join(CHOICES)}")
    n = args.seeds_per_driver
    if n < 1 or args.passes < 0:
        parser.error("--seeds-per-driver must be positive and --passes non-negative")
    if abs(args.check_first_seed - args.first_seed) < 4 * n:
        parser.error(f"--check-first-seed: {args.check_first_seed}; its block overlaps the calibration seeds")
    compiles = _compile_counter()
    started = time.perf_counter()
    run = _cached_runner(args.seeds_per_driver, args.max_time)

    def evaluate(first_seed: int, readings: dict, label: str) -> tuple[dict, dict]:
        begun, before = time.perf_counter(), dict(compiles)
        results, new = run(first_seed, readings)
        row = _row(readings, results)
        row["walkers_run"] = new
        row["programs_compiled"] = compiles["programs"] - before["programs"]
        row["compile_seconds"] = round(compiles["seconds"] - before["seconds"], 1)
        row["seconds"] = round(time.perf_counter() - begun, 1)
        print(
            f"{label} {_changed(readings)}: objective {row['objective']:.3f} "
            f"(distance {row['terms']['distance']:.3f}, claims failing {row['terms']['claims']:.3f}; "
            f"{new} walkers run, {row['programs_compiled']} programs compiled ({row['compile_seconds']:.0f} s), "
            f"{row['seconds']:.0f} s; "
            f"{time.perf_counter() - started:.0f} s in all)",
            flush=True,
        )
        return row, results

    previous = dict(PREVIOUS)
    measured, _ = evaluate(args.first_seed, previous, "previous defaults")
    previous_row = measured
    current, evaluations = dict(previous), [measured]
    for sweep in range(args.passes):
        changed = False
        for name in names:
            best = (measured["objective"], current[name], measured)
            for choice in CHOICES[name]:
                if choice == current[name]:
                    continue
                candidate = {**current, name: choice}
                scored, _ = evaluate(args.first_seed, candidate, f"pass {sweep + 1} {name}={choice}")
                evaluations.append(scored)
                if scored["objective"] < best[0] - 1e-9:
                    best = (scored["objective"], choice, scored)
            if best[1] != current[name]:
                current = {**current, name: best[1]}
                measured = best[2]
                changed = True
                print(f"  -> {name}={best[1]} (objective {measured['objective']:.3f})", flush=True)
        if not changed:
            break
    # the objective's noise: the previous defaults and the chosen set on a disjoint block
    check = {}
    for label, readings in (("previous", previous), ("chosen", current)):
        check[label], _ = evaluate(args.check_first_seed, readings, f"check on seeds {args.check_first_seed}.. {label}")
    ranked = sorted(
        {json.dumps(e["readings"], sort_keys=True): e for e in evaluations}.values(), key=lambda e: e["objective"]
    )
    out = {
        "seeds": [args.first_seed, args.first_seed + 4 * n - 1],
        "seeds_per_driver": n,
        "walkers_per_strategy": 4 * n,
        "max_time_s": args.max_time,
        "passes": args.passes,
        "descended_over": names,
        "objective": "mean over strategies 1-5 and metrics (sensor_contacts, collisions, time_s; strategy 1's "
        "sensor_contacts sits out, the thesis gives none) of |log((1 + ridax mean) / (1 + thesis mean))| + the share "
        "of the thesis's ordering claims (experiment.ordering) failing on the means",
        "choices": {k: list(v) for k, v in CHOICES.items()},
        "long_sustain_s": LONG,
        "previous": previous,
        "previous_objective": previous_row["objective"],
        "previous_terms": previous_row["terms"],
        "chosen": current,
        "chosen_changed": _changed(current),
        "chosen_objective": measured["objective"],
        "chosen_terms": measured["terms"],
        "chosen_table": measured["table"],
        "check_seeds": [args.check_first_seed, args.check_first_seed + 4 * n - 1],
        "check_objective": {k: v["objective"] for k, v in check.items()},
        "check": check,
        "runners_up": ranked[:6],
        "evaluations": evaluations,
        "programs_compiled": compiles["programs"],
        "compile_seconds": round(compiles["seconds"], 1),
        "compile_cache_hits": compiles["cache_hits"],
        "seconds": round(time.perf_counter() - started, 1),
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(reproduce._json(out), indent=2) + "\n")
    print(f"chosen: {_changed(current)} objective {measured['objective']:.3f}; wrote {args.out}")
    return 0


def _cached_runner(seeds_per_driver: int, max_time: float):
    """``run(first_seed, readings) -> (results, walkers run)``: :func:`experiment.run_trials` over
    the 5 strategies x 4 drivers x ``seeds_per_driver``, each strategy's trials run once per
    (first seed, the readings they depend on: all but the sustains they do not use) and the
    strategies' results stacked in order. Every seed's results are independent of its batch
    (``engine.jit``), so a strategy run alone gives what it gives beside the others."""
    cache, envs = {}, {}

    def signature(first_seed, readings, s):
        own = {k: v for k, v in readings.items() if k != "short"}
        sustain = {None: None, "short": readings["short"], "long": LONG}[SUSTAIN_OF[s]]
        return (first_seed, s, sustain, tuple(sorted(own.items(), key=lambda kv: kv[0])))

    def run(first_seed: int, readings: dict) -> tuple[dict, int]:
        missing = [s for s in STRATEGIES if signature(first_seed, readings, s) not in cache]
        if missing:
            scene = (readings["whisker_reach"], readings["feet_collide"], readings["start_back"])
            if scene not in envs:
                envs[scene] = WalkerEnv(
                    course=Course(start_back=readings["start_back"]),
                    whisker_reach=readings["whisker_reach"],
                    feet_collide=readings["feet_collide"],
                )
            spec = TrialSpec(
                max_time=max_time,
                driver_during_override=readings["driver_during_override"],
                erratic=readings["erratic"],
            )
            results = experiment.run_trials(
                strategies=missing,
                drivers=4,
                seeds=seeds_per_driver,
                spec=spec,
                env=envs[scene],
                first_seed=first_seed,
                progress=False,
                keep_paths=False,
                readings=Readings(short=readings["short"], long=LONG),
            )
            for i, s in enumerate(missing):
                cache[signature(first_seed, readings, s)] = _one(results, i)
        parts = [cache[signature(first_seed, readings, s)] for s in STRATEGIES]
        return _stack(parts), len(missing) * 4 * seeds_per_driver

    return run


def _one(results: dict, i: int) -> dict:
    """Strategy ``i``'s slice of :func:`experiment.run_trials`'s results (a leading axis of 1)."""
    out = dict(results)
    for k in experiment._FIELDS + ("strategies", "sustain_s"):
        out[k] = np.asarray(results[k])[i : i + 1]
    return out


def _stack(parts: list[dict]) -> dict:
    out = dict(parts[0])
    for k in experiment._FIELDS + ("strategies", "sustain_s"):
        out[k] = np.concatenate([p[k] for p in parts])
    return out


def _row(readings: dict, results: dict) -> dict:
    claims = experiment.ordering(results)
    table = {}
    for i, s in enumerate(results["strategies"].tolist()):
        table[str(s)] = {m: round(float(np.mean(results[m][i], dtype=np.float64)), 3) for m in experiment.METRICS}
        table[str(s)]["finished"] = round(float(results["finished"][i].mean()), 3)
        table[str(s)]["fell"] = round(float(results["fell"][i].mean()), 3)
    return {
        "readings": dict(readings),
        "objective": experiment.objective(results, claims),
        "terms": experiment.objective_terms(results, claims),
        "claims_holding": sum(c["holds"] for c in claims),
        "claims": len(claims),
        "failing": [c["claim"] for c in claims if not c["holds"]],
        "table": table,
    }


def _changed(readings: dict) -> dict:
    return {k: v for k, v in readings.items() if PREVIOUS[k] != v}


def _compile_counter() -> dict:
    """{"programs": XLA compiles of 1 s or more (the trials'), "seconds": their total, "cache_hits":
    programs the persistent compilation cache gave instead}, counted as they happen."""
    import jax

    counts = {"programs": 0, "seconds": 0.0, "cache_hits": 0}
    hit = [False]

    def on_event(event, **kwargs):
        if event == "/jax/compilation_cache/cache_hits":
            hit[0] = True

    def on_duration(event, duration, **kwargs):
        if event != "/jax/core/compile/backend_compile_duration":
            return
        if hit[0]:
            counts["cache_hits"] += 1
        elif duration >= 1.0:
            counts["programs"] += 1
            counts["seconds"] += duration
        hit[0] = False

    jax.monitoring.register_event_listener(on_event)
    jax.monitoring.register_event_duration_secs_listener(on_duration)
    return counts


if __name__ == "__main__":
    sys.exit(main())
