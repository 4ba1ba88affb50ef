"""Learning curves, score distributions and interval estimates (PNG, headless).

Uses ``matplotlib.figure.Figure`` with the Agg canvas directly, so it never
touches pyplot or the global backend and never opens a window.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np

from ridax.io.files import atomic_write
from ridax.experiments.stats import mean_ci

__all__ = ["plot_intervals", "plot_learning_curves", "plot_score_distributions", "score_distribution"]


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


def _canvas(figsize):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=120)
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path) -> Path:
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(out, lambda fh: fig.savefig(fh, format="png"))
    return out


def score_distribution(values, thresholds, reps: int = 1000, seed: int = 0, confidence: float = 0.95):
    """The score distribution of ``values`` [n] (rliable's performance profile, for a measure
    where lower is better): ``F(tau)`` = the share of seeds whose value exceeds each threshold
    tau [k], with a percentile-bootstrap band over seeds. Returns (F, lo, hi), each [k]."""
    x = np.asarray(values, np.float64).reshape(-1)
    if x.size == 0 or not np.isfinite(x).all():
        raise ValueError("values: expected a non-empty array of finite numbers")
    taus = np.asarray(thresholds, np.float64).reshape(-1)
    curve = (x[:, None] > taus[None]).mean(axis=0)
    idx = np.random.default_rng(seed).integers(0, x.size, size=(int(reps), x.size))
    boot = (x[idx][:, :, None] > taus[None, None]).mean(axis=1)  # [reps, k]
    alpha = 1.0 - confidence
    lo, hi = np.percentile(boot, [100 * alpha / 2, 100 * (1 - alpha / 2)], axis=0)
    return curve, lo, hi


def plot_score_distributions(
    values: dict[str, np.ndarray], path, xlabel: str = "total collisions", reps: int = 1000, seed: int = 0
) -> Path:
    """Each variant's :func:`score_distribution` over thresholds spanning every value, with its
    95 % band, in one PNG at ``path`` (written atomically)."""
    if not isinstance(values, dict) or not values:
        raise ValueError("values must be a non-empty dict of name -> [seeds] arrays")
    top = max(float(np.max(v)) for v in values.values())
    taus = np.linspace(0.0, max(top, 1.0), 200)
    fig = _canvas((6.0, 4.0))
    ax = fig.add_subplot(1, 1, 1)
    for i, (name, v) in enumerate(values.items()):
        curve, lo, hi = score_distribution(v, taus, reps=reps, seed=seed + i)
        ax.plot(taus, curve, color=f"C{i}", lw=1.8, label=f"{name} (n={np.size(v)})")
        ax.fill_between(taus, lo, hi, color=f"C{i}", alpha=0.25, lw=0)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("share of seeds above (lower is better)")
    ax.set_ylim(0.0, 1.02)
    ax.grid(True, alpha=0.3)
    ax.legend(frameon=False, fontsize="small")
    fig.tight_layout()
    return _save(fig, path)


def plot_intervals(report: dict, path) -> Path:
    """Interval estimates from a :func:`ridax.compare.compare_variants` report: for each measure
    a panel, for each variant its mean, median and IQM with their 95 % bootstrap intervals."""
    measures = report["measures"]
    stats_ = (("mean", "mean_boot_ci"), ("median", "median_boot_ci"), ("iqm", "iqm_boot_ci"))
    fig = _canvas((3.2 * len(measures), 0.6 + 0.45 * len(report["variants"]) * len(stats_)))
    for j, (key, entry) in enumerate(measures.items()):
        ax = fig.add_subplot(1, len(measures), j + 1)
        labels = []
        for i, (label, s) in enumerate(entry["variants"].items()):
            for k, (name, ci) in enumerate(stats_):
                y = -(i * (len(stats_) + 1) + k)
                lo, hi = s[ci]
                ax.plot([lo, hi], [y, y], color=f"C{k}", lw=4, alpha=0.6, solid_capstyle="butt")
                ax.plot([s[name]], [y], "|", color="black", ms=10)
                labels.append((y, f"{label} {name.upper() if name == 'iqm' else name}"))
        ax.set_yticks([y for y, _ in labels], [t for _, t in labels], fontsize="x-small")
        ax.set_title("\n".join(textwrap.wrap(entry["name"], 28)), fontsize="small")
        ax.grid(True, axis="x", alpha=0.3)
    fig.tight_layout()
    return _save(fig, path)
