"""The progress bar of ``ridax.run(progress=True)`` and of sweeps: seeds done, vehicle-steps per second."""

from __future__ import annotations

import sys
import time


class _Progress:
    """tqdm on stderr: seeds done (x grid points), vehicle-steps per second, time left."""

    def __init__(self, enabled: bool, total: int, initial: int, steps: int, n_points: int, desc: str = "sweep"):
        self.steps, self.bar, self.done, self.start = steps, None, 0, time.perf_counter()
        if enabled:
            from tqdm.auto import tqdm

            unit = "seed" if n_points == 1 else "seed-point"
            self.bar = tqdm(
                total=total,
                initial=initial,
                unit=unit,
                unit_scale=total >= 1000,  # "7/7 seeds", not "7.00/7.00"
                file=sys.stderr,
                desc=desc,
                dynamic_ncols=True,
                smoothing=0.1,
                mininterval=0.5 if sys.stderr.isatty() else 10.0,
            )

    def update(self, runs: int):
        self.done += runs
        if self.bar is not None:
            rate = self.done * self.steps / max(time.perf_counter() - self.start, 1e-9)
            self.bar.set_postfix_str(f"{rate / 1e6:.2f}M vehicle-steps/s", refresh=False)
            self.bar.update(runs)

    def close(self):
        if self.bar is not None:
            self.bar.close()
