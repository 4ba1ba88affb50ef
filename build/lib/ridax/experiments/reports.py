"""The light tasks' reports (tasks 2, 3 and 4) and trained-DA checkpoints for the command line.

Each report runs its vehicles over seeds, reduces them to the thesis's measures with 95 %
confidence intervals, and returns (text lines, JSON-able summary, per-seed arrays).
"""

from __future__ import annotations

import dataclasses

import jax
import numpy as np

from ridax.io import checkpoint
from ridax.runner import engine
from ridax.experiments import tasks
from ridax.io.files import human_size
from ridax.experiments.readings import Readings
from ridax.experiments.stats import (
    bootstrap_ci,
    censored_summary,
    format_ci,
    format_quantiles,
    mean_summary,
    proportion_summary,
)

LIGHT_TASKS = ("task2", "task3", "task4")


def _stat(x) -> dict:
    """Mean [95 % CI] over seeds of a count, rate or time (never below 0, never zero-width)."""
    return mean_summary(x, lower=0.0)


def _fmt(stat: dict, digits: int = 1, width: int = 7) -> str:
    return format_ci(stat["mean"], stat["ci95"], digits, width=width, n=stat.get("n"))


def trapped_summary(collisions, trapped: int = tasks.TASK4_TRAPPED, thesis: int = 1) -> dict:
    """Task 4's performance phase over seeds: the mean [95 % CI], the median [quartiles], the share
    of seeds trapped (at least ``trapped`` collisions) and the share at least as good as the
    thesis's ``thesis`` collision(s), each share with its Wilson interval."""
    c = np.asarray(collisions, np.float64)
    q25, median, q75 = (float(v) for v in np.percentile(c, [25, 50, 75]))
    return {
        "mean": _stat(c),
        "median": median,
        "q25": q25,
        "q75": q75,
        "trapped": proportion_summary(c >= trapped),
        "trapped_at": trapped,
        "as_good_as_thesis": proportion_summary(c <= thesis),
        "thesis": thesis,
    }


def format_trapped(summary: dict) -> str:
    """One line of :func:`trapped_summary`."""
    trapped, good = summary["trapped"], summary["as_good_as_thesis"]
    return (
        f"mean {_fmt(summary['mean'], width=0)}, median {summary['median']:.0f} [{summary['q25']:.0f}, "
        f"{summary['q75']:.0f}], trapped (>= {summary['trapped_at']}) {trapped['share']:.0%} "
        f"[{trapped['ci95'][0]:.0%}, {trapped['ci95'][1]:.0%}], at most the thesis's {summary['thesis']} "
        f"{good['share']:.0%} [{good['ci95'][0]:.0%}, {good['ci95'][1]:.0%}]"
    )


def light_ri_legs(result) -> tuple[np.ndarray, np.ndarray]:
    """(engagements, jogs), int [S, legs], of task 2's light-seeking RI (rank 1) in each leg, from a
    ``record="full"`` run: the steps it was in control (active and not inhibited by the collision
    RI), and those on which it had to jog the vehicle, which are the steps it sent -1 (7.5.1: "If
    the DA attempts to move away from the light the RI takes over, jogs the vehicle, and sends a
    negative reinforcement signal"). A leg the run did not reach counts 0 of each."""
    if result.winner is None or result.steps_to_light is None:
        raise ValueError("light_ri_legs: needs a record='full' run of a legs protocol (task 2)")
    winner, reinforcement = np.asarray(result.winner), np.asarray(result.reinforcement)
    legs = np.asarray(result.steps_to_light)
    ends = np.cumsum(np.maximum(legs, 0), 1)  # each leg's last step (legs are contiguous)
    t = np.arange(1, winner.shape[1] + 1)
    leg_of = (t[None, :, None] > ends[:, None, :]).sum(-1)  # [S, T]: the leg step t belongs to
    in_control = winner == 1
    engagements = np.zeros(legs.shape, np.int64)
    jogs = np.zeros(legs.shape, np.int64)
    for leg in range(legs.shape[1]):
        on = (leg_of == leg) & (legs[:, leg : leg + 1] >= 0) & in_control
        engagements[:, leg] = on.sum(1)
        jogs[:, leg] = (on & (reinforcement < 0)).sum(1)
    return engagements, jogs


def jog_shares(result) -> np.ndarray:
    """float [S, legs]: the share of the light RI's engagements in each leg that needed a jog
    (:func:`light_ri_legs`); NaN where it was not engaged in that leg."""
    engagements, jogs = light_ri_legs(result)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(engagements > 0, jogs / np.maximum(engagements, 1), np.nan)


def _static_learner_config(learner) -> dict:
    """The learner's static fields: those that are not traced hyperparameters of ``params()``."""
    numeric = (
        {f.name for f in dataclasses.fields(learner.params())} if dataclasses.is_dataclass(learner.params()) else set()
    )
    return {k: v for k, v in dataclasses.asdict(learner).items() if k not in numeric}


def da_metadata(config: engine.VehicleConfig) -> dict:
    """What a DA checkpoint must agree on with the run that loads it: the learner (its name and
    static fields) and its input layout."""
    return {
        "kind": "ridax-da",
        "learner": config.learner.name,
        "learner_static": _static_learner_config(config.learner),
        "da_inputs": list(config.da_inputs),
        "n_inputs": config.n_inputs,
    }


def save_da(path, config: engine.VehicleConfig, result: engine.Result, history) -> None:
    """Save the trained DAs of a run (leading seed axis) with the seeds they belong to.

    history: [{"task": name, "steps": n}, ...], what the DAs were trained on, in order. The
    learner's hyperparameters are recorded too (``learner_config``); a run that loads the DAs
    goes on with its own."""
    metadata = dict(
        da_metadata(config),
        seeds=[int(s) for s in np.asarray(result.seeds)],
        task=config.name,
        learner_config=dataclasses.asdict(config.learner),
        history=list(history),
    )
    checkpoint.save(path, jax.device_get(result.final.learner), metadata)


def load_da(path, config: engine.VehicleConfig, seeds: np.ndarray, flag: str = "--load-da"):
    """(trained DAs, metadata) for `config` and exactly these `seeds`; ValueError names a mismatch
    (its message starts with `flag`)."""
    try:
        metadata = checkpoint.read_metadata(path)
    except ValueError as error:
        raise ValueError(f"{flag}: {error}") from None
    if metadata.get("kind") != "ridax-da":
        raise ValueError(f"{flag}: {path} is a ridax checkpoint but not of trained DAs (kind {metadata.get('kind')!r})")
    stored_seeds = metadata.get("seeds")
    if not isinstance(stored_seeds, list) or len(stored_seeds) != len(seeds):
        raise ValueError(f"{flag}: {path} holds DAs for {len(stored_seeds or [])} seeds, this run has {len(seeds)}")
    template = jax.tree.map(
        lambda s: jax.ShapeDtypeStruct((len(seeds),) + s.shape, s.dtype), engine.learner_template(config)
    )
    try:
        learner, _ = checkpoint.load(path, template, expect=da_metadata(config))
    except ValueError as error:
        raise ValueError(f"{flag}: {error}") from None
    if [int(s) for s in seeds] != stored_seeds:
        raise ValueError(f"{flag}: {path} was trained on other seeds than this run's")
    return learner, metadata


def describe_history(history) -> str:
    """'task2 200 steps, then task3 100 steps' for a checkpoint's history."""
    return ", then ".join(f"{h.get('task')} {h.get('steps')} steps" for h in history or []) or "an unknown history"


def _run(config, seeds, steps, learner=None, progress=None, label="", policy_states=None):
    """engine.run, announced through ``progress`` (a callback taking a line; with a true
    ``bar`` attribute a progress bar shows too) with the memory the results will take; a
    ``recorder`` attribute (:class:`ridax.telemetry.Recorder`) records its chosen seeds."""
    if progress is not None:
        engine.check_memory(config, len(seeds), steps)
        need = engine.bytes_per_seed(config, steps) * len(seeds)
        progress(
            f"running {label or config.name}: {len(seeds)} seeds x {steps} steps (about {human_size(need)} of results)"
        )
    bar = bool(getattr(progress, "bar", False))
    result = engine.run(config, seeds=seeds, steps=steps, learner=learner, policy_states=policy_states, progress=bar)
    recorder = getattr(progress, "recorder", None)
    if recorder is not None:
        recorder.add(label or config.name, config, seeds, steps, learner, policy_states)
    return result


def finite_seeds(results: dict):
    """(results of the seeds whose vehicle stayed healthy in every vehicle, {vehicle: non-finite
    seeds}, note lines). Statistics use the first, so a vehicle whose DA went NaN, or that was
    given an action outside the world's range (``Result.invalid_action_at``; either stops it),
    never passes for a good performer; the note names the counts. ValueError if fewer than 2
    seeds are left."""
    finite = {name: np.asarray(r.finite) for name, r in results.items()}
    valid = {name: np.asarray(r.valid_actions) for name, r in results.items()}
    counts = {name: int((~f).sum()) for name, f in finite.items()}
    invalid = {name: int((~v).sum()) for name, v in valid.items()}
    if not any(counts.values()) and not any(invalid.values()):
        return results, counts, []
    keep = np.logical_and.reduce([finite[name] & valid[name] for name in results])
    n = int(keep.size)
    if keep.sum() < 2:
        raise ValueError(
            f"every seed but {int(keep.sum())} of {n} had a DA that went non-finite or an action out of range "
            f"({', '.join(f'{k} {v}' + (f' + {invalid[k]}' if invalid[k] else '') for k, v in counts.items())}); "
            "nothing to report"
        )
    parts = []
    if any(counts.values()):
        first = {
            name: int(np.asarray(r.nonfinite_at)[~finite[name]].min()) for name, r in results.items() if counts[name]
        }
        parts.append(
            "non-finite DAs (NaN or inf in the state): "
            + ", ".join(
                f"{name} {counts[name]} of {n} seeds" + (f" (first at step {first[name]})" if counts[name] else "")
                for name in results
            )
        )
    if any(invalid.values()):
        first = {
            name: int(np.asarray(r.invalid_action_at)[~valid[name]].min())
            for name, r in results.items()
            if invalid[name]
        }
        parts.append(
            "actions outside the world's range (the vehicle stopped): "
            + ", ".join(
                f"{name} {invalid[name]} of {n} seeds" + (f" (first at step {first[name]})" if invalid[name] else "")
                for name in results
            )
        )
    note = "; ".join(parts) + f"; the figures above use the {int(keep.sum())} seeds healthy in every vehicle"
    if not any(invalid.values()):  # the wording of the reports before actions were checked
        note = note.replace("healthy in every vehicle", "finite in every vehicle")
    sliced = {name: jax.tree.map(lambda a: a[keep], r) for name, r in results.items()}
    return sliced, counts, [note]


def _ratio_of_means(samples) -> float:
    """mean(a) / mean(b) of samples [n, 2]; inf where b's mean is 0 (the ratio is unbounded)."""
    a, b = samples[:, 0].mean(), samples[:, 1].mean()
    return float("inf") if b == 0 else float(a / b)


def _finite_or_none(x: float):
    """x for JSON: None where it is not finite (JSON has no inf)."""
    return float(x) if np.isfinite(x) else None


def task2_report(seeds, arena, load=None, leg_steps=None, jog=None, steps=None, progress=None, readings=None):
    """Task 2's report (Table 7-1, fig. 7-12). ``steps``: the run's length, by default every
    leg's cap (``5 * leg_steps``); legs a shorter run did not finish are left out of the table.
    ``leg_steps`` and ``jog`` default to ``readings`` (:class:`ridax.readings.Readings`)."""
    readings = readings or Readings()
    n_legs = len(tasks.TABLE_7_1_STARTS)
    leg_steps = int(readings.leg_cap) if leg_steps is None else leg_steps
    jog = jog or readings.jog
    steps = n_legs * leg_steps if steps is None else steps
    vehicles = {
        "RIDA": tasks.task2(arena=arena, leg_steps=leg_steps, jog=jog, readings=readings),
        "no-RI": tasks.task2(ri=False, arena=arena, leg_steps=leg_steps, jog=jog, readings=readings),
    }
    raw = {name: _run(cfg, seeds, steps, load(cfg) if load else None, progress, name) for name, cfg in vehicles.items()}
    results, nonfinite, health = finite_seeds(raw)
    lines = [
        f"Table 7-1: steps to find the light, median [quartiles] over the seeds whose leg ended "
        f"(a leg that does not find the light stops at {leg_steps} steps, so its steps are only a "
        f">{leg_steps}: never averaged), the share that found it [95% CI], the share at least as quick "
        f"as the thesis's one trial, and collisions per step, mean [95% CI] (thesis in parentheses)"
    ]
    summary = {"legs": [list(s) for s in tasks.TABLE_7_1_STARTS], "jog": jog, "leg_steps": leg_steps, "steps": steps}
    for name, result in results.items():
        taken, hits = np.asarray(result.steps_to_light), np.asarray(result.leg_collisions)
        found = np.asarray(result.light_found)
        rows = []
        lines.append(f"{name}:")
        for leg, start in enumerate(tasks.TABLE_7_1_STARTS):
            thesis_steps = tasks.TABLE_7_1[name]["steps"][leg]
            thesis_collisions = tasks.TABLE_7_1[name]["collisions"][leg]
            ended = taken[:, leg] >= 0
            began = ended | (taken[:, leg - 1] >= 0 if leg else True)  # still searching when the run ended
            row = {
                "start": list(start),
                "seeds_began": int(began.sum()),
                "seeds_ended": int(ended.sum()),
                "seeds_searching": int((began & ~ended).sum()),
                "thesis_steps": thesis_steps,
                "thesis_collisions": thesis_collisions,
                "thesis_collisions_per_step": round(thesis_collisions / thesis_steps, 3),
            }
            if not ended.any():
                rows.append(row)
                lines.append(f"  {str(start):<11} not reached within {steps} steps")
                continue
            leg_taken, leg_hits, leg_found = taken[ended, leg], hits[ended, leg], found[ended, leg]
            row.update(
                steps=censored_summary(leg_taken, leg_found, leg_steps, thesis=thesis_steps),
                collisions=_stat(leg_hits),
                collisions_per_step=_stat(leg_hits / np.maximum(leg_taken, 1)),
            )
            # found: over every seed that began the leg; one still searching has not found it (yet)
            row["found"] = proportion_summary(found[began, leg] & ended[began])
            rows.append(row)
            found_share, as_good = row["found"], row["steps"]["as_good_as_thesis"]
            searching = f", {row['seeds_searching']} still searching" if row["seeds_searching"] else ""
            lines.append(
                f"  {str(start):<11} steps {format_quantiles(row['steps']):>17} ({thesis_steps:>3})  found "
                f"{found_share['share']:4.0%} [{found_share['ci95'][0]:.0%}, {found_share['ci95'][1]:.0%}] "
                f"of {row['seeds_began']}  as quick as the thesis {as_good['share']:4.0%}  per step "
                f"{format_ci(row['collisions_per_step']['mean'], row['collisions_per_step']['ci95'], 3)} "
                f"({row['thesis_collisions_per_step']:.2f})  "
                f"over the {row['seeds_ended']} seeds that ended it{searching}"
            )
        summary[name] = rows
    rida = results["RIDA"]
    jogs = np.asarray(rida.overrides_per_bin)[:, :, 1].mean(0)
    positive = np.asarray(rida.positive_per_bin).mean(0)
    summary["fig_7_12"] = {
        "light_ri_activations_per_10": jogs.round(3).tolist(),
        "positive_reinforcement_per_10": positive.round(3).tolist(),
    }
    lines.append("fig. 7-12, RIDA per 10 steps, first 20 bins: light-RI activations / positive reinforcement")
    lines.append("  " + " ".join(f"{j:.2f}/{p:.2f}" for j, p in zip(jogs[:20], positive[:20])))
    summary["nonfinite_seeds"] = nonfinite
    return lines + health, summary, raw


def task3_report(
    seeds,
    arena,
    load=None,
    steps=100,
    start="thesis",
    jog=None,
    reinforce=None,
    own_history=False,
    progress=None,
    readings=None,
):
    """Task 3's report. ``load``: config -> trained DAs to start from instead of the task-2
    pretraining. ``own_history``: the no-RI vehicle starts from a DA trained on task 2
    without RIs (each vehicle keeps its own history) instead of the RIDA vehicle's."""
    if load and own_history:
        raise ValueError(
            "--load-da: a checkpoint holds one set of task-2 DAs; it cannot give each vehicle its own history"
        )
    readings = readings or Readings()
    jog, reinforce = jog or readings.jog, reinforce or readings.reinforce
    options = dict(arena=arena, start=start, jog=jog, reinforce=reinforce, readings=readings)
    if load:  # start from loaded task-2 DAs instead of training them here
        options["pretrain_steps"] = 0
    vehicles = {
        "RIDA": tasks.task3(**options),
        "no-RI": tasks.task3(ri=False, pretrained_with_ri=not own_history, **options),
    }
    start = vehicles["RIDA"].start
    raw = {name: _run(cfg, seeds, steps, load(cfg) if load else None, progress, name) for name, cfg in vehicles.items()}
    results, nonfinite, health = finite_seeds(raw)
    positive = {name: np.asarray(r.positive_per_bin).sum(1) * 10.0 / steps for name, r in results.items()}
    ratio = bootstrap_ci(
        np.stack([positive["RIDA"], positive["no-RI"]], 1), statistic=_ratio_of_means, reps=1000, seed=0
    )
    rida = results["RIDA"]
    summary = {
        "readings": {
            "start": None if start is None else list(start),
            "jog": jog,
            "reinforce": reinforce,
            "own_history": own_history,
            "steps": steps,
            "pretrain": "loaded" if load else f"{tasks.TASK3_PRETRAIN_STEPS} steps of task 2",
        },
        "positive_per_10": {name: _stat(p) for name, p in positive.items()},
        "ratio_rida_over_no_ri": {
            "point": _finite_or_none(ratio[0]),
            "ci95": [_finite_or_none(ratio[1]), _finite_or_none(ratio[2])],
            "thesis": 2.0,
            "note": "null: unbounded, a mean of the no-RI vehicle was 0",
        },
        "fig_7_14": {
            "positive_per_10": np.asarray(rida.positive_per_bin).mean(0).round(3).tolist(),
            "light_ri_activations_per_10": np.asarray(rida.overrides_per_bin)[:, :, 1].mean(0).round(3).tolist(),
            "collision_ri_activations_per_10": np.asarray(rida.overrides_per_bin)[:, :, 2].mean(0).round(3).tolist(),
        },
    }
    lines = [
        f"readings: jog {jog}, reinforce {reinforce}, start {start}, no-RI's task-2 DA "
        f"{'its own (no RI)' if own_history else 'the RIDA one'}",
        f"positive reinforcement per 10 steps over {steps} steps, mean [95% CI]:",
    ]
    lines += [f"  {name:<6} {_fmt(summary['positive_per_10'][name], 2)}" for name in positive]
    lines.append(f"  RIDA / no-RI = {ratio[0]:.2f} [{ratio[1]:.2f}, {ratio[2]:.2f}] (thesis: about 2)")
    fig = summary["fig_7_14"]
    lines.append("fig. 7-14, RIDA per 10 steps: positive / light-RI / collision-RI activations")
    lines.append(
        "  "
        + " ".join(
            f"{p:.2f}/{j:.2f}/{c:.2f}"
            for p, j, c in zip(
                fig["positive_per_10"], fig["light_ri_activations_per_10"], fig["collision_ri_activations_per_10"]
            )
        )
    )
    summary["nonfinite_seeds"] = nonfinite
    return lines + health, summary, raw


def task4_report(
    seeds,
    arena,
    load=None,
    training_steps=tasks.TASK4_TRAINING_STEPS,
    performance_steps=tasks.TASK4_PERFORMANCE_STEPS,
    progress=None,
    instructor=None,
    readings=None,
):
    """Task 4's report. ``instructor``: trained RRNN states [seeds, ...] (a task-1 or task-2 DA as
    ``readings.teacher`` says, e.g. loaded) to act as the instructor, instead of training one
    500 steps in the program."""
    readings = readings or Readings()
    steps_kw = {"teacher_steps": 0, "readings": readings} if instructor is not None else {"readings": readings}
    vehicles = {
        "training": (tasks.task4_training(arena=arena, **steps_kw), training_steps),
        "performance": (tasks.task4(arena=arena, training_steps=training_steps, **steps_kw), performance_steps),
        "untaught": (
            tasks.task4(arena=arena, training_steps=training_steps, taught=False, readings=readings),
            performance_steps,
        ),
    }
    policy_states = (
        {"training": {"teacher": instructor}, "performance": {"teacher": instructor}} if instructor is not None else {}
    )
    raw = {
        name: _run(cfg, seeds, steps, progress=progress, label=name, policy_states=policy_states.get(name))
        for name, (cfg, steps) in vehicles.items()
    }
    results, nonfinite, health = finite_seeds(raw)
    training = results["training"]
    caught = np.asarray(training.overrides_per_bin)[:, :, 2].sum(1)
    performance = np.asarray(results["performance"].total_collisions)
    summary = {
        "instructor_failures_caught": _stat(caught),
        "training_collisions_per_10": np.asarray(training.collisions_per_bin).mean(0).round(3).tolist(),
        "performance_collisions": _stat(performance),
        "performance": trapped_summary(performance, trapped=max(performance_steps // 2, 1)),
        "untaught_collisions": _stat(results["untaught"].total_collisions),
        "performance_collisions_per_10": np.asarray(results["performance"].collisions_per_bin)
        .mean(0)
        .round(3)
        .tolist(),
        "thesis": {"instructor_failures": 1, "performance_collisions": 1},
        "training_steps": training_steps,
        "performance_steps": performance_steps,
    }
    lines = [
        f"training ({training_steps} steps): instructor failures caught by the collision RI "
        f"{_fmt(summary['instructor_failures_caught'])} (thesis: 1)",
        "  perceptron collisions per 10 steps (fig. 7-16): "
        + " ".join(f"{c:.2f}" for c in summary["training_collisions_per_10"]),
        f"performance ({performance_steps} steps, no RI): collisions {_fmt(summary['performance_collisions'])} "
        f"(thesis: 1); untaught perceptron {_fmt(summary['untaught_collisions'])}",
        f"  taught: {format_trapped(summary['performance'])} (thesis: 1)",
        "  collisions per 10 steps (fig. 7-17): "
        + " ".join(f"{c:.2f}" for c in summary["performance_collisions_per_10"]),
    ]
    summary["nonfinite_seeds"] = nonfinite
    return lines + health, summary, raw


def figures(task: str, results: dict) -> dict:
    """The thesis's figures for a light task's `results` (a report's third value):
    PNG file name -> (curves {name: [seeds, bins]}, y label, title), over the seeds whose DA
    stayed finite (:func:`finite_seeds`)."""
    results = finite_seeds(results)[0]
    per_10 = "per 10 steps"
    if task == "task2":
        rida = results["RIDA"]
        return {
            "fig_7_12.png": (
                {
                    "light-RI activations": np.asarray(rida.overrides_per_bin)[:, :, 1],
                    "positive reinforcement": np.asarray(rida.positive_per_bin),
                },
                per_10,
                "task 2, RIDA: light-RI activations and positive reinforcement (fig. 7-12)",
            )
        }
    if task == "task3":
        rida, no_ri = results["RIDA"], results["no-RI"]
        return {
            "fig_7_14.png": (
                {
                    "positive reinforcement, RIDA": np.asarray(rida.positive_per_bin),
                    "positive reinforcement, no-RI": np.asarray(no_ri.positive_per_bin),
                    "light-RI activations, RIDA": np.asarray(rida.overrides_per_bin)[:, :, 1],
                    "collision-RI activations, RIDA": np.asarray(rida.overrides_per_bin)[:, :, 2],
                },
                per_10,
                "task 3: positive reinforcement and RI activations (fig. 7-14)",
            )
        }
    if task == "task4":
        return {
            "fig_7_16.png": (
                {"perceptron collisions, training": np.asarray(results["training"].collisions_per_bin)},
                f"collisions {per_10}",
                "task 4, training phase (fig. 7-16)",
            ),
            "fig_7_17.png": (
                {
                    "taught perceptron": np.asarray(results["performance"].collisions_per_bin),
                    "untaught perceptron": np.asarray(results["untaught"].collisions_per_bin),
                },
                f"collisions {per_10}",
                "task 4, performance phase, no RI (fig. 7-17)",
            ),
        }
    raise ValueError(f"task: no figures for {task!r}; light tasks are {', '.join(LIGHT_TASKS)}")


REPORTS = {"task2": task2_report, "task3": task3_report, "task4": task4_report}
#: The config whose DA a task's --save-da writes and --load-da reads.
REPORTS_CONFIG = {
    "task2": lambda arena, readings=None: tasks.task2(arena=arena, readings=readings),
    "task3": lambda arena, readings=None: tasks.task3(arena=arena, pretrain_steps=0, readings=readings),
    "task4": lambda arena, readings=None: tasks.task4(arena=arena, readings=readings),
}
