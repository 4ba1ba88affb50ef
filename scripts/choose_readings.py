"""Choose the readings' defaults on every chapter-7 task at once, on calibration seeds.

    python scripts/choose_readings.py --seeds 128 --first-seed 10000

The objective (``ridax.reproduce.objective``: the mean log distances of ridax's medians and means
from the thesis's numbers, how implausible the thesis's single trials are among ridax's seeds,
and the share of its qualitative claims that fail) is minimised by coordinate descent: each
reading in turn takes the choice that scores best with the others held, until a whole pass
changes nothing. Readings the text decides are held at the text's choice, and choices the text
rules out are never taken. The seeds (10000 on) are disjoint from those the README and ``ridax
reproduce`` report (0 on); the start, the chosen set and the previous defaults are scored again
on a check block (20000 on). Writes every evaluation, the chosen set and the runners-up to
scripts/results/choose_readings.json. At 128 seeds it takes about an hour on a 2-core machine.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from ridax.experiments import reproduce
from ridax.experiments.readings import READINGS, Readings

#: Readings the thesis's main text decides, held at its choice: 7.7.1 "the DA created in Test 2
#: Trial 1" (teacher); 7.5.2 "if the DA persists in attempting to move away from the light it can
#: since the RI only jogs the vehicle controls" (jog: nudge, which lets the DA's own move stand);
#: 7.6.2 "to punish a DA which attempts to move towards it of its own accord. Positive
#: reinforcement is employed if the vehicle moves away from detected light on its own" (reinforce:
#: the DA's own move, not the light's change whoever moved).
#: 7.7.2: the instructor "received sensory input from all the sonar sensors", "Whiskers and sonar
#: were the only sensors employed in the test" (teacher_light: its light inputs get no signal).
TEXT_DECIDES = {"teacher": "task2", "jog": "nudge", "reinforce": "own-move", "teacher_light": "zeros"}
#: Choices the text rules out, never taken. 7.7.3: in the performance phase the perceptron, which
#: no longer learns, "quickly discovered a collision-free path and repeated it"; "only one collision
#: occurred ... when the vehicle was released". Under stay (and turn, for a forward move) a blocked
#: move leaves the pose, so the inputs and the deterministic apprentice's move, as they were: it
#: collides on every remaining step. Only the deflect choices move every blocked apprentice on.
RULED_OUT = {"blocked_da_move": ("stay", "turn", "turn-in-performance")}
#: The defaults before this descent (README, "Readings"), scored beside it on both blocks.
PREVIOUS = {
    "headings": "S-ccw",
    "blocked_da_move": "stay",
    "teacher_light": "ring",
    "task4_start": "task1",
    "task3_start": "thesis",
    "feature_rate": "0.05",
}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=128)
    parser.add_argument("--first-seed", type=int, default=10_000)
    parser.add_argument("--passes", type=int, default=4)
    parser.add_argument("--check-first-seed", type=int, default=20_000, help="a second calibration block")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results" / "choose_readings.json"))
    args = parser.parse_args(argv)
    seeds = np.arange(args.first_seed, args.first_seed + args.seeds, dtype=np.uint32)
    started = time.perf_counter()
    run = _cached_runner()
    previous = Readings(**PREVIOUS)
    previous_measured = reproduce.measures(run(seeds, previous), previous)
    print(f"previous defaults {previous.changed()}: objective {previous_measured['objective']:.3f}", flush=True)
    current = _start()
    results = run(seeds, current)
    measured = reproduce.measures(results, current)
    evaluations = [_row(previous, previous_measured), _row(current, measured)]
    print(f"start {current.changed()}: objective {measured['objective']:.3f}", flush=True)
    # the heading conventions that face every thesis start toward a free cell
    headings = [Readings().headings] + [c for n, c in reproduce.alternatives() if n == "headings"]
    for sweep in range(args.passes):
        changed = False
        for name, reading in READINGS.items():
            if name in TEXT_DECIDES:
                continue
            options = headings if name == "headings" else list(reading.choices)
            options = [c for c in options if c not in RULED_OUT.get(name, ())]
            best = (measured["objective"], getattr(current, name), results, measured)
            for choice in options:
                if choice == getattr(current, name):
                    continue
                candidate = current.replace(**{name: choice})
                rerun = run(seeds, candidate, keys=reproduce.affected(name))
                trial = {**results, **rerun}
                scored = reproduce.measures(trial, candidate)
                evaluations.append(_row(candidate, scored))
                print(
                    f"pass {sweep + 1} {name}={choice}: objective {scored['objective']:.3f} "
                    f"({time.perf_counter() - started:.0f} s)",
                    flush=True,
                )
                if scored["objective"] < best[0] - 1e-9:
                    best = (scored["objective"], choice, trial, scored)
            if best[1] != getattr(current, name):
                current = current.replace(**{name: best[1]})
                results, measured = best[2], best[3]
                changed = True
                print(f"  -> {name}={best[1]} (objective {measured['objective']:.3f})", flush=True)
        if not changed:
            break
    # the objective's noise: the start and the chosen sets on a second, disjoint calibration block
    check_seeds = np.arange(args.check_first_seed, args.check_first_seed + args.seeds, dtype=np.uint32)
    check, check_terms = {}, {}
    for label, readings in (("previous", previous), ("start", _start()), ("chosen", current)):
        scored = reproduce.measures(run(check_seeds, readings), readings)
        check[label], check_terms[label] = scored["objective"], scored["objective_terms"]
        print(f"check on seeds {check_seeds[0]}..: {label} {check[label]:.3f}", flush=True)
    ranked = sorted(
        {json.dumps(e["readings"], sort_keys=True): e for e in evaluations}.values(), key=lambda e: e["objective"]
    )
    out = {
        "seeds": [int(seeds[0]), int(seeds[-1])],
        "objective": "mean |log((1 + median) / (1 + thesis))| + mean |log((1 + mean) / (1 + thesis))| over the "
        "thesis's numbers + mean (1 - share of seeds as good as the thesis) + share of claims failing",
        "text_decides": TEXT_DECIDES,
        "ruled_out": RULED_OUT,
        "previous": previous.changed(),
        "previous_objective": previous_measured["objective"],
        "previous_terms": previous_measured["objective_terms"],
        "chosen": current.changed(),
        "chosen_objective": measured["objective"],
        "chosen_terms": measured["objective_terms"],
        "check_seeds": [int(check_seeds[0]), int(check_seeds[-1])],
        "check_objective": check,
        "check_terms": check_terms,
        "runners_up": ranked[:6],
        "evaluations": evaluations,
        "seconds": round(time.perf_counter() - started, 1),
    }
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(reproduce._json(out), indent=2) + "\n")
    print(f"chosen: {current.changed()} objective {measured['objective']:.3f}; wrote {args.out}")
    return 0


def _cached_runner():
    """``reproduce.run_vehicles`` that runs each vehicle once per (seeds, the readings it depends
    on): a vehicle's results depend only on the readings of its task and of those it is trained on
    (``Reading.tasks``, ``reproduce.tasks_of``), so a candidate that changes a task-4 reading
    reuses the other tasks' runs (the same arrays)."""
    cache = {}

    def run(seeds, readings: Readings, keys=None) -> dict:
        out = {}
        for key in keys if keys is not None else reproduce.vehicles(readings):
            depends = set(reproduce.tasks_of(key))
            own = tuple((n, getattr(readings, n)) for n, r in READINGS.items() if depends & set(r.tasks))
            signature = (int(seeds[0]), len(seeds), key, own)
            if signature not in cache:
                cache[signature] = reproduce.run_vehicles(seeds, readings, keys=(key,))[key]
            out[key] = cache[signature]
        return out

    return run


def _start() -> Readings:
    """The descent's start: the defaults with the text-decided readings at the text's choice and
    the blocked move that the text leaves (deflect) only where the previous default's stay is
    ruled out, task 4's performance phase."""
    return Readings(**TEXT_DECIDES, blocked_da_move="deflect-in-performance")


def _row(readings: Readings, measured: dict) -> dict:
    return {
        "readings": readings.changed(),
        "objective": measured["objective"],
        "terms": measured["objective_terms"],
        "claims_holding": sum(c["holds"] for c in measured["claims"]),
        "claims": len(measured["claims"]),
        "medians": [round(n["median"], 3) for n in measured["numbers"]],
    }


if __name__ == "__main__":
    sys.exit(main())
