"""``ridax walker trial``: the SOLENODON trials from the command line.

    ridax walker trial --strategy 1..5 --drivers 4 --seeds 8 --out results/walker

Prints each strategy's sensor contacts, collisions and time with 95% CIs next to the thesis's
Tables 5-1 to 5-5, and whether the thesis's ordering holds. With ``--out`` it writes
``walker_trials.json`` (per strategy ``sensor_contacts``, ``collisions`` and ``time_s``, each
with its ``mean`` and ``ci95``) and ``course.png`` (one walker's path and its contacts), both
only once every trial has run. Bad input is one line and exit status 2, before compiling.
"""

from __future__ import annotations

import json
import re
import sys

#: The choices of --driver-during-override and --erratic (ridax.worlds.walker.drivers' own,
#: repeated so that ``ridax --help`` does not import jax; a test keeps them equal).
DURING_OVERRIDE = ("steer", "hold", "release")
ERRATIC = ("driver", "vehicle")


def add_parser(sub) -> None:
    walker = sub.add_parser(
        "walker",
        help="the six-legged walker SOLENODON IV on Brax/MJX (thesis 5.3)",
        description="The walking vehicle of the thesis's chapter 5 on Brax's MJX pipeline.",
    )
    wsub = walker.add_subparsers(dest="walker_command", required=True)
    trial = wsub.add_parser(
        "trial",
        help="drive the course under RI strategies 1-5 (Tables 5-1 to 5-5)",
        description="Simulated drivers steer the walker through the pylon course under each RI "
        "strategy (1 none, 2/3 shunted short/long sustain, 4/5 cross-connected short/long), one "
        "trial per driver profile and seed; prints sensor contacts, collisions and time with 95% "
        "CIs next to the thesis's tables, and whether its ordering holds.",
    )
    trial.add_argument("--strategy", default="1..5", help="strategies: 4, 1,4 or 1..5 (default 1..5)")
    trial.add_argument("--drivers", default="4", help="driver profiles, 1 to 4 (default 4)")
    trial.add_argument("--seeds", default="4", help="trials per driver and strategy (default 4)")
    trial.add_argument("--first-seed", default="0", help="the first seed (default 0)")
    trial.add_argument("--max-time", default="90", help="seconds a trial may last (default 90)")
    trial.add_argument(
        "--short-sustain",
        default="0.15",
        help="seconds strategies 2 and 4 hold after the last touch (default 0.15, the walker objective's "
        'choice). The RI should "break contact '
        "... and veer the vehicle to one side\" for \"a brief 'sustain' period governed by the RC constant of the "
        'circuit (< 1 sec)" (5.3.4); "A short sustain period tends to be quite helpful" (5.3.6). The walker '
        "turns at about 2.7 rad/s (the other train forward at full; half that when it stands), so 0.5 s veers it "
        "some 40-80 degrees, 0.15 s some 12-23 degrees",
    )
    trial.add_argument(
        "--long-sustain",
        default="1.5",
        help='seconds strategies 3 and 5 hold (default 1.5): "the sustain time was increased to about 1.5 '
        'seconds" (5.3.4); some 115-230 degrees of turn at 2.7 rad/s',
    )
    trial.add_argument("--backup", default="1", help="the cross-connection's reverse speed, 0-1 (default 1: full)")
    trial.add_argument(
        "--whisker-reach",
        default=None,
        metavar="M",
        help="metres the whisker tips stand beyond the body's sides, each moved along its own line (default: the "
        'body\'s MJCF as it is, 3 mm for the packaged body). The vehicle is "16 cm wide (whisker to whisker)" '
        '(5.3.5); its RI keeps "the body of the vehicle from touching any vertical surfaces which would be '
        'detected by whisker sensors" (5.3.1)',
    )
    trial.add_argument(
        "--feet-collide",
        action="store_true",
        help="the feet collide with pylons and the wall and count as collisions (default: they pass through, "
        "though they reach 9.4 cm out, wider than the whiskers' 8.3 cm; the legs' reach, 8 cm out, collides). A "
        'collision is "any non-sensor contact with a vertical surface" (5.3.5)',
    )
    trial.add_argument(
        "--driver-during-override",
        choices=DURING_OVERRIDE,
        default="steer",
        help="what a simulated driver does while an RI holds control: steer (default: keeps steering, and a "
        "shunted RI reverses it: \"the control signals they were supplying were being reversed by the vehicle's "
        'RI circuit", 5.3.5.2), hold (holds its last command) or release (lets go: 0, 0; "Most drivers '
        'learned quickly that they could stop the vehicle by releasing the controls", 5.3.5.3)',
    )
    trial.add_argument(
        "--erratic",
        choices=ERRATIC,
        default=None,
        help="where the erratic turns (a driver profile's lapses) act: driver (in its steering) or "
        "vehicle (the default for profile drivers: added to the executed command, after the RIs, so also during "
        'an override). "Most collisions '
        "were caused by 'unexpected' turns of the vehicle as it walked erratically\" (5.3.5.1)",
    )
    trial.add_argument(
        "--start-back",
        default="0",
        metavar="M",
        help="metres the start stands back along lane 1 from the first pair of pylons (default 0: level with "
        "them, the 16 cm body 2 cm clear of each side of the 23 cm lane; from 0.16 all of it starts behind "
        'them). The thesis gives the lane ("a minimum width of 23 cm", 5.3.5) but not the start',
    )
    trial.add_argument(
        "--start-noise",
        default="0.02",
        metavar="M",
        help="the start's uniform +- jitter per seed, metres in x and y and radians in yaw (default 0.02: +-2 cm, "
        "the start's clearance at --start-back 0)",
    )
    trial.add_argument("--mjcf", default=None, help="the walker body's MJCF (default: the packaged SOLENODON IV)")
    trial.add_argument("--devices", default=None, help="shard over the first N local devices (default: all)")
    trial.add_argument("--out", default=None, help="directory for walker_trials.json and course.png")
    trial.add_argument("--no-progress", action="store_true", help="no progress bar")


def parse_strategies(text: str) -> tuple[int, ...]:
    from ridax.worlds.walker.reflexes import check_strategy

    text = str(text).strip()
    span = re.fullmatch(r"(\d+)\s*(?:\.\.|-)\s*(\d+)", text)
    try:
        if span:
            lo, hi = int(span.group(1)), int(span.group(2))
            values = list(range(lo, hi + 1))
        else:
            values = [int(v) for v in text.split(",")]
    except ValueError:
        raise ValueError(f"--strategy: {text!r}; expected 1 to 5, as 4, 1,4 or 1..5") from None
    if span and lo > hi:  # it ran the two ends only
        raise ValueError(f"--strategy: {text!r} runs downward; write {hi}..{lo}, or {lo},{hi} for those two")
    for v in values:
        try:
            check_strategy(v)
        except ValueError:
            raise ValueError(f"--strategy: {v} is not a strategy; expected 1 to 5") from None
    if len(set(values)) != len(values):
        raise ValueError(f"--strategy: {text!r} repeats a strategy")
    return tuple(values)


def _int(name: str, text, lo: int) -> int:
    try:
        value = int(str(text))
    except ValueError:
        raise ValueError(f"{name}: {text!r}; expected an integer") from None
    if value < lo:
        raise ValueError(f"{name}: {value}; expected at least {lo}")
    return value


def _float(name: str, text) -> float:
    try:
        return float(str(text))
    except ValueError:
        raise ValueError(f"{name}: {text!r}; expected a number") from None


def _flagged(error: ValueError, flags: dict) -> str:
    """The error's message with the field it names at its start (or after "reflex ...: ") as
    its command-line flag."""
    text = str(error)
    for field, flag in flags.items():
        if text.startswith(field):
            return flag + text[len(field) :]
    return text


def run(args) -> int:
    import math
    from pathlib import Path

    strategies = parse_strategies(args.strategy)
    n_drivers = _int("--drivers", args.drivers, 1)
    n_seeds = _int("--seeds", args.seeds, 1)
    first = _int("--first-seed", args.first_seed, 0)
    if first + n_drivers * n_seeds > 2**32 - 1:
        raise ValueError("--first-seed: seeds must stay below 2**32")
    try:
        max_time = float(args.max_time)
    except ValueError:
        raise ValueError(f"--max-time: {args.max_time!r}; expected seconds") from None
    if not (math.isfinite(max_time) and max_time > 0):
        raise ValueError(f"--max-time: {args.max_time}; expected a positive number of seconds")
    devices = None if args.devices is None else _int("--devices", args.devices, 1)
    from ridax.worlds.walker.reflexes import Readings

    readings = Readings(
        short=_float("--short-sustain", args.short_sustain),
        long=_float("--long-sustain", args.long_sustain),
        backup=_float("--backup", args.backup),
    )
    whisker_reach = None if args.whisker_reach is None else _float("--whisker-reach", args.whisker_reach)
    start_back = _float("--start-back", args.start_back)
    start_noise = _float("--start-noise", args.start_noise)
    out = Path(args.out) if args.out is not None else None
    from ridax.io import files as _io

    if out is not None:
        _io.check_output_dir(out)  # tried before the trials run

    from ridax._version import versions
    from ridax.experiments import walker as experiment
    from ridax.worlds.walker.env import WalkerEnv
    from ridax.runner.walker_trial import TrialSpec, n_steps

    experiment.check_counts(n_drivers, n_seeds)
    from ridax.worlds.walker.course import Course

    flags = {
        "max_time:": "--max-time:",
        "driver_during_override:": "--driver-during-override:",
        "erratic:": "--erratic:",
        "Course.start_back:": "--start-back:",
        "start_noise:": "--start-noise:",
        "whisker_reach:": "--whisker-reach:",
    }
    try:
        spec = TrialSpec(
            max_time=max_time,
            driver_during_override=args.driver_during_override,
            erratic=args.erratic,
        )
        course = Course(start_back=start_back)
    except ValueError as error:
        raise ValueError(_flagged(error, flags)) from None
    if devices is not None:
        from ridax.runner import devices as devices_lib

        devices_lib.resolve(devices)
    try:
        env = WalkerEnv(
            course=course,
            body=args.mjcf,
            start_noise=start_noise,
            whisker_reach=whisker_reach,
            feet_collide=args.feet_collide,
        )
    except ValueError as error:
        raise ValueError(_flagged(error, flags)) from None
    try:
        n_steps(env, spec)
    except ValueError as error:
        raise ValueError(str(error).replace("max_time:", "--max-time:", 1)) from None
    results = experiment.run_trials(
        strategies,
        n_drivers,
        n_seeds,
        spec,
        env,
        first_seed=first,
        devices=devices,
        progress=not args.no_progress,
        readings=readings,
    )
    rows = experiment.table(results)
    claims = experiment.ordering(results)
    print(
        f"ridax walker trial: strategies {','.join(map(str, strategies))}, {n_drivers} driver profile(s) "
        f"({', '.join(results['drivers'].tolist())}) x {n_seeds} seed(s), at most {max_time:g} s each"
    )
    print(experiment.format_table(rows, claims))
    if out is not None:
        report = {
            "strategies": rows,
            "ordering": claims,
            "drivers": results["drivers"].tolist(),
            "seeds": results["seeds"].tolist(),
            "max_time_s": max_time,
            "control_dt_s": float(results["dt"]),
            "readings": {
                "short_sustain_s": readings.short,
                "long_sustain_s": readings.long,
                "backup": readings.backup,
                "whisker_reach_m": env.scene.whisker_reach,  # measured on the body as loaded
                "feet_collide": env.scene.feet_collide,
                "driver_during_override": spec.driver_during_override,
                "erratic": spec.erratic,
                "start_back_m": env.course.start_back,
                "start_noise": env.start_noise,
            },
            "versions": versions(),
        }
        # the picture: strategy 4 where run (the thesis's best), else the first; driver 1, first seed
        i = strategies.index(4) if 4 in strategies else 0
        with _io.staged_directory(out) as stage:
            (stage / "walker_trials.json").write_text(json.dumps(report, indent=2) + "\n")
            experiment.plot_course(
                env,
                results["path"][i, 0, 0],
                results["events"][i, 0, 0],
                float(results["dt"]),
                spec.record_every,
                stage / "course.png",
                title=f"strategy {strategies[i]} ({experiment.NAMES[strategies[i]]}), driver "
                f"{results['drivers'][0]}, seed {int(results['seeds'][0, 0])}: "
                f"{int(results['collisions'][i, 0, 0])} collisions, {int(results['sensor_contacts'][i, 0, 0])} "
                f"whisker touches, {float(results['time_s'][i, 0, 0]):.1f} s",
            )
        print(f"wrote {out / 'walker_trials.json'} and {out / 'course.png'}", file=sys.stderr)
    return 0
