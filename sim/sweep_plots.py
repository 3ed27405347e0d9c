"""The plots of a sweep report (:mod:`sim.sweep_report`).

- ``heatmap_<controller>.png``: the success rate (no collision) of one controller per speed band
  (rows) and approach kind (columns) over the evaluated scenarios, each cell annotated with the
  rate and its n (grey: no scenario);
- ``min_distance_cdf.png``: the empirical CDF of the minimum distance of every controller on the
  same axes, a vertical line at 0 (left of it: collisions); a scenario in which nothing came within
  the measured range (distance +inf) lifts the curve only at the right end, never inside the axes.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .sweep_config import APPROACH_KINDS, Sweep


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_heatmap(summary: dict, label: str, bands: list[str], path: Path) -> Path:
    """The success-rate heat map of controller ``label`` (module docstring) at ``path``."""
    plt = _plt()
    cells = summary["speed_band_x_approach"][label]
    rate = np.full((len(bands), len(APPROACH_KINDS)), np.nan)
    fig, ax = plt.subplots(figsize=(1.5 * len(APPROACH_KINDS) + 1.5, 0.9 * len(bands) + 1.6))
    for i, band in enumerate(bands):
        for j, kind in enumerate(APPROACH_KINDS):
            c = cells.get(f"{band}|{kind}")
            if c:
                rate[i, j] = 1.0 - c["rate"]
                ax.text(j, i, f"{100 * rate[i, j]:.0f} %\nn={c['n']}", ha="center", va="center", fontsize=8)
    cmap = plt.get_cmap("RdYlGn").with_extremes(bad="lightgray")
    im = ax.imshow(np.ma.masked_invalid(rate), cmap=cmap, vmin=0.0, vmax=1.0, aspect="auto")
    ax.set_xticks(range(len(APPROACH_KINDS)), APPROACH_KINDS)
    ax.set_yticks(range(len(bands)), [f"{b} m/s" for b in bands])
    ax.set_xlabel("approach")
    ax.set_ylabel("speed")
    ax.set_title(f"{summary['sweep']}: success rate, {label}", fontsize=10)
    fig.colorbar(im, ax=ax, label="no collision")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_cdf(sweep: Sweep, rows: list[dict], summary: dict, path: Path) -> Path:
    """The minimum-distance CDFs of every controller (module docstring) at ``path``."""
    plt = _plt()
    evaluated = {int(k) for k in summary["outcomes"]}
    fig, ax = plt.subplots(figsize=(7, 4.2))
    hi = 0.0
    for label in summary["controllers_order"]:
        d = np.sort([r["min_distance"] for r in rows if r["controller"] == label and r["scenario"] in evaluated
                     and r.get("min_distance") is not None])
        if not d.size:
            continue
        y = np.arange(1, d.size + 1) / d.size
        finite = np.isfinite(d)
        hi = max(hi, float(d[finite].max()) if finite.any() else 0.0)
        ax.step(d[finite], y[finite], where="post", label=label)
    ax.axvline(0.0, color="k", lw=1)
    ax.set_xlim(right=max(hi, 0.05) * 1.05)
    ax.set_ylim(0, 1)
    ax.set_xlabel("minimum distance to the arm [m]")
    ax.set_ylabel("fraction of scenarios")
    ax.set_title(f"{sweep.name}: {summary['scenarios']['evaluated']} scenarios (left of 0: collision)", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
