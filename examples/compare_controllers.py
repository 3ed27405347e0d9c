"""Compare controllers on a shipped experiment, with an override.

    python examples/compare_controllers.py [--speed 0.45] [--duration 3.0]

Runs ``indy7_baselines`` (the Indy7-like arm, a ball coming at the control point on link 5 along
its singular direction; the hierarchical controller repulsive-only and with the PSD potential, a
velocity damper and a distance CBF) with the ball faster than shipped (``--speed``, the override
``objects.0.trajectory.speed``) and prints the summary table of ``invariance run``.
The same from the command line:
``invariance run indy7_baselines --set objects.0.trajectory.speed=0.45``.
"""
from __future__ import annotations

import argparse

from sim import Experiment
from sim.console import safety_table


def main() -> None:
    """Load, override, run in memory, print the table and who kept clear."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speed", type=float, default=0.45, help="ball speed [m/s] (shipped: 0.3)")
    parser.add_argument("--duration", type=float, default=3.0, help="simulated seconds (shipped: 3)")
    args = parser.parse_args()

    exp = Experiment.load("indy7_baselines", {"objects.0.trajectory.speed": args.speed, "duration": args.duration})
    print(f"{exp.name}: ball at {args.speed} m/s for {args.duration} s; controllers: "
          f"{', '.join(c.label for c in exp.spec.controller_specs())}")
    result = exp.run()  # in memory; exp.run(out="runs/faster", plots=True) would write the files and plots
    print(safety_table(result.metrics))
    clear = [label for label, m in result.metrics.items() if not m["collision"]]
    print(f"no contact: {', '.join(clear) if clear else 'none'}")


if __name__ == "__main__":
    main()
