"""Run an experiment from Python and plot a time series.

    python examples/plot_a_time_series.py [--duration 3.0] [--out distance.png]

Runs the default experiment (``indy7_singular_approach``) in memory and plots, for each controller
in its colour, the true robot-ball distance (PyBullet) and the directional manipulability μ at the
control point on link 5 over time; every recorded column is in ``result.series[label]``
(``sim.recorder`` lists them).
"""
from __future__ import annotations

import argparse

from matplotlib.figure import Figure

from sim import Experiment
from sim.plots import controller_colors


def main() -> None:
    """Run, then plot two columns of every controller's time series."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=3.0, help="simulated seconds (default 3)")
    parser.add_argument("--out", default="distance.png", help="the PNG written (default distance.png)")
    args = parser.parse_args()

    exp = Experiment.load("indy7_singular_approach", {"duration": args.duration})
    result = exp.run()
    colors = controller_colors(exp.spec.controller_specs())
    fig = Figure(figsize=(7, 5), layout="constrained")
    dist, mu = fig.subplots(2, 1, sharex=True)
    for label, s in result.series.items():  # label -> {column: numpy array}
        dist.plot(s["t"], s["d_ball"], color=colors[label], label=label)
        mu.plot(s["t"], s["mu_cp5"], color=colors[label])
        print(f"{label:<16} {len(s['t'])} rows; closest {s['d_ball'].min():+.3f} m at t = "
              f"{s['t'][s['d_ball'].argmin()]:.3f} s; final μ {s['mu_cp5'][-1]:.3f}")
    dist.axhline(0.0, color="tab:red", lw=1.0)
    dist.set(ylabel="robot-ball distance [m]", title=exp.name)
    mu.set(xlabel="time [s]", ylabel="μ at cp5")
    dist.legend()
    fig.savefig(args.out, dpi=100)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
