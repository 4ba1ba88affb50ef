"""Learning-curve plots (PNG, headless).

Uses ``matplotlib.figure.Figure`` with the Agg canvas directly, so it never
touches pyplot or the global backend and never opens a window.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np

from ridax._io import atomic_write
from ridax.stats import mean_ci

__all__ = ["plot_learning_curves"]


#: Characters per line of a plot's title before it wraps.
TITLE_WIDTH = 64


def plot_learning_curves(
    curves: dict[str, np.ndarray],
    path,
    xlabel: str = "time step",
    ylabel: str = "collisions per 10 steps",
    bin_steps: int = 10,
    title: str | None = None,
    reference: dict[str, list[float]] | None = None,
) -> Path:
    """Plot mean learning curves with 95% t-intervals and save a PNG.

    Args:
      curves: name -> ``[seeds, bins]`` array (a ``[bins]`` array is one seed).
        Each is drawn as its per-bin mean over seeds with a shaded 95% CI band
        (:func:`ridax.stats.mean_ci`).
      path: output file (``.png``); parent directories are created. The file is
        written to a temporary file in the same directory and moved into place
        with ``os.replace``, so readers never see a partial PNG.
      xlabel, ylabel, title: axis labels and optional title.
      bin_steps: steps per bin; bin ``b`` is plotted at x = ``(b + 1) * bin_steps``
        (the step at which the bin ends).
      reference: optional name -> per-bin values (e.g. published thesis points),
        drawn dashed with markers at the same x positions; a reference whose
        name matches a curve reuses that curve's colour.

    Returns:
      ``pathlib.Path`` of the written PNG.
    """
    if not isinstance(curves, dict) or not curves:
        raise ValueError("curves must be a non-empty dict of name -> [seeds, bins] arrays")
    if isinstance(bin_steps, bool) or not isinstance(bin_steps, (int, np.integer)) or bin_steps < 1:
        raise ValueError(f"bin_steps must be an integer >= 1, got {bin_steps!r}")
    data = {}
    for name, arr in curves.items():
        a = np.asarray(arr, dtype=np.float64)
        if a.ndim == 1:
            a = a[None, :]
        if a.ndim != 2 or a.size == 0:
            raise ValueError(f"curves[{name!r}] must be a non-empty [seeds, bins] array, got shape {a.shape}")
        data[str(name)] = mean_ci(a, confidence=0.95, axis=0)
    refs = {}
    for name, vals in (reference or {}).items():
        r = np.asarray(vals, dtype=np.float64)
        if r.ndim != 1 or r.size == 0:
            raise ValueError(f"reference[{name!r}] must be a non-empty list of floats")
        refs[str(name)] = r

    fig = _figure(data, refs, curves, xlabel, ylabel, bin_steps, title)

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(out, lambda fh: fig.savefig(fh, format="png"))
    return out


def _figure(data, refs, curves, xlabel, ylabel, bin_steps, title):
    """The learning-curve Figure (matplotlib's object API: no global pyplot state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7.0, 4.2), dpi=120)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    colours = {}
    cycle = iter(f"C{i}" for i in range(10_000))
    for name, (m, lo, hi) in data.items():
        colour = colours[name] = next(cycle)
        xs = (np.arange(m.size) + 1) * bin_steps
        n = np.asarray(curves[name]).shape[0] if np.ndim(curves[name]) == 2 else 1
        ax.plot(xs, m, color=colour, lw=1.8, label=f"{name} (n={n})")
        ax.fill_between(xs, lo, hi, color=colour, alpha=0.25, lw=0)
    for name, r in refs.items():
        colour = colours.get(name) or next(cycle)
        xs = (np.arange(r.size) + 1) * bin_steps
        ax.plot(xs, r, color=colour, ls="--", marker="o", ms=3, lw=1.2, label=f"{name} (reference)")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:  # wrapped, so a long title is never cut off at the figure's edges
        ax.set_title("\n".join(textwrap.wrap(title, TITLE_WIDTH)), fontsize="medium")
    ax.set_ylim(bottom=min(0.0, ax.get_ylim()[0]))
    ax.grid(True, alpha=0.3)
    ax.legend(frameon=False, fontsize="small")
    fig.tight_layout()
    return fig
