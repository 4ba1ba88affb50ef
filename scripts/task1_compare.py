"""Compare RIDA, the reflexes alone and the DA alone on task 1, and draw the results.

    python scripts/task1_compare.py --seeds 4096 --steps 100 --out results/task1

Writes learning curves with 95 % CI bands, one run of each vehicle as a GIF and a still
picture (the thesis's figs. 7-8 and 7-10), and prints the statistics of RIDA vs DA-only.
"""

import argparse
from pathlib import Path

import numpy as np

import ridax
from ridax.views import playback
from ridax.experiments import stats
from ridax.experiments import tasks
from ridax.views.plots import plot_learning_curves


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=4096)
    parser.add_argument("--steps", type=int, default=100)
    parser.add_argument("--out", default="results/task1")
    args = parser.parse_args()
    out = Path(args.out)

    vehicles = {"RIDA": tasks.task1(), "RI-only": tasks.task0(), "DA-only": tasks.task1(ri=False)}
    results = {name: ridax.run(config, seeds=args.seeds, steps=args.steps) for name, config in vehicles.items()}

    curves = {name: np.asarray(r.collisions_per_bin) for name, r in results.items()}
    plot_learning_curves(curves, out / "collisions_per_10.png", title=f"task 1, {args.seeds} seeds")
    images = []
    for name, result in results.items():
        poses = np.asarray(result.poses[0]).astype(int)
        arena = vehicles[name].arena
        args_pic = (arena.walls, poses[:, 0], poses[:, 1], poses[:, 2])
        playback.save_gif(
            out / f"{name}.gif",
            *args_pic,
            collided=np.asarray(result.collisions[0]),
            winner=np.asarray(result.winner[0]),
        )
        images.append(playback.render_path(*args_pic, collided=np.asarray(result.collisions[0])))
    side = playback.side_by_side(images, list(results))
    side.save(out / "paths_seed0.png")

    totals = {name: np.asarray(r.total_collisions, float) for name, r in results.items()}
    report = stats.compare(totals["RIDA"], totals["DA-only"], lower_is_better=True, reps=500)
    print({name: round(float(t.mean()), 2) for name, t in totals.items()})
    print("P(RIDA better than DA-only) =", round(report["probability_of_improvement"]["point"], 3))
    print("Welch p =", report["welch"]["p_value"], " Mann-Whitney p =", report["mann_whitney"]["p_value"])
    print(f"wrote {out}/")


if __name__ == "__main__":
    main()
