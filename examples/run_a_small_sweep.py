"""Run a small scenario sweep from Python and read its summary.

    python examples/run_a_small_sweep.py [--scenarios 4] [--workers 2] [--duration S] [--out runs/small_sweep]

Runs the first ``--scenarios`` scenarios of the shipped ``smoke`` sweep (three arms, five approach
kinds, sensing and actuation drawn per scenario; seven controllers in the same worlds) on a local
Dask cluster of ``--workers`` processes (0: in this process), writes the streamed table and the
report into ``--out``, prints each controller's collision count with its 95 % Wilson interval and
the scenario that came closest for each. ``--duration`` caps every scenario's simulated time (the
sweep's ``base.duration``: a changed sweep, with its own hash). The same from the command line:
``invariance sweep smoke --only 0-3 --workers 2 --out runs/small_sweep``.
"""
from __future__ import annotations

import argparse

from sim.sweep_config import load_sweep, sweep_from_data
from sim.sweep_report import write_report
from sim.sweep_run import run_sweep


def main() -> None:
    """Load the sweep, run a few scenarios, print the per-controller summary."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", type=int, default=4, help="how many scenarios of the smoke sweep (of 20)")
    parser.add_argument("--workers", type=int, default=2, help="local Dask worker processes (0: this process)")
    parser.add_argument("--duration", type=float, default=None, help="cap on each scenario's simulated seconds")
    parser.add_argument("--out", default="runs/small_sweep", help="output directory (results.csv, summary.*)")
    args = parser.parse_args()

    sweep = load_sweep("smoke")
    if args.duration is not None:  # an override: the same scenarios, shorter
        sweep = sweep_from_data({**sweep.data, "base": {**sweep.data["base"], "duration": args.duration}})
    rows = run_sweep(sweep, args.out, workers=args.workers, only=list(range(args.scenarios)), progress=False)
    summary, files = write_report(sweep, rows, args.out, plots=False)
    s = summary["scenarios"]
    print(f"{sweep.name}: {s['run']} scenarios run, {s['evaluated']} evaluated ({s['avoidable']} avoidable)")
    for label in summary["controllers_order"]:
        c = summary["controllers"][label]
        lo, hi = c["ci95"]
        closest = min((r for r in rows if r["controller"] == label and r.get("min_distance") is not None),
                      key=lambda r: r["min_distance"], default=None)
        where = f"closest {closest['min_distance']:+.3f} m in scenario {closest['scenario']}" if closest else ""
        print(f"{label:<26} {c['collisions']} / {c['n']} collisions  95 % CI [{lo:.2f}, {hi:.2f}]  {where}")
    print(f"wrote {', '.join(str(p) for p in files)}")


if __name__ == "__main__":
    main()
