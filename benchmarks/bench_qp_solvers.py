"""The corrective QP (5.2.15) of closed-loop runs through each solver of the QP layer: CPU time per
solve, agreement of the solutions and of the statuses.

    python benchmarks/bench_qp_solvers.py [--experiments indy7_invariance_safe,...] [--reps 5]

The problems are recorded as in bench_osqp_settings.py (every (U_nom, A, b) the persistent OSQP
object of each controller is given, in order, from closed-loop runs of the experiments and 200 steps
of bench_step.py's ``inv-osqp`` state at 1 and 10 points), then replayed through a fresh OSQP
(:class:`~invariance.control.qp.OsqpCorrection`), DAQP (:class:`~invariance.control.qp.DaqpCorrection`)
and Clarabel (:class:`~invariance.control.qp.ClarabelCorrection`, interior point at 1e-9, the
reference), the solvers interleaved ``--reps`` times. Per sequence and solver: CPU µs per solve
(fastest replay; the machine may be shared), max |U - U_clarabel| / max(1, |U_clarabel|) over the
problems both solved, the largest violation of a row or bound, and the number of statuses that differ
from Clarabel's. (The baselines' OSQP objects have slack variables and other weights: they are
replayed too, with the same weights.)
"""
from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import bench_osqp_settings as bos  # noqa: E402

import invariance.control.qp as qp  # noqa: E402


def solvers(args_kw: tuple) -> dict:
    """name -> a fresh solver for the problems of one recorded OSQP object (its n, bounds, weights)."""
    a, k = args_kw
    n, lb, ub = a[0], (a[2] if len(a) > 2 else k.get("lb")), (a[3] if len(a) > 3 else k.get("ub"))
    w = k.get("weights")
    out = {"osqp": lambda: qp.OsqpCorrection(*a, **k), "daqp": lambda: qp.DaqpCorrection(n, lb, ub, weights=w)}
    if w is None:  # ClarabelCorrection has unit weights only
        out["clarabel"] = lambda: qp.ClarabelCorrection(n, lb, ub)
    return out


def replay(make, problems: list):
    """(CPU seconds, solutions, statuses) of the problems through a fresh solver."""
    s = make()
    us, sts = [], []
    c0 = time.process_time()
    for u_nom, A, b in problems:
        r = s.solve(u_nom, A, b)
        us.append(r.u)
        sts.append(r.status)
    return time.process_time() - c0, us, sts


def violation(u, A, b, lb, ub) -> float:
    """The largest violation of A U ≤ b and lb ≤ U ≤ ub."""
    return max(float(np.max(A @ u - b, initial=0.0)), float(np.max(lb - u, initial=0.0)),
               float(np.max(u - ub, initial=0.0)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--experiments", default="indy7_invariance_safe,indy7_invariance_dangerous,indy7_baselines")
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args()
    seqs = bos.record([e for e in args.experiments.split(",") if e])
    print(f"{len(seqs)} recorded sequences; CPU µs per solve = fastest of {args.reps} replays; ΔU against "
          "Clarabel (or OSQP where Clarabel has no weights)")
    print(f"{'sequence':34} {'QPs':>5} {'solver':>9} {'CPU µs':>7} {'median':>7} {'max|ΔU|':>8} {'max viol':>8} "
          f"{'status≠':>7}")
    for label, args_kw, problems in seqs:
        makes = solvers(args_kw)
        cpu: dict[str, list[float]] = {v: [] for v in makes}
        last: dict[str, tuple] = {}
        for _ in range(args.reps):
            for v, make in makes.items():
                t, us, sts = replay(make, problems)
                cpu[v].append(t)
                last[v] = (us, sts)
        ref = "clarabel" if "clarabel" in makes else "osqp"
        u0, s0 = last[ref]
        probe = makes["osqp"]()
        lb, ub = probe.lb, probe.ub
        for v in makes:
            us, sts = last[v]
            both = [(x, y, p) for x, y, sx, sy, p in zip(us, u0, sts, s0, problems)
                    if x is not None and y is not None and sx == sy == qp.SolveStatus.SOLVED]
            du = max((float(np.abs(x - y).max() / max(1.0, float(np.abs(y).max()))) for x, y, _ in both),
                     default=0.0)
            viol = max((violation(x, p[1], p[2], lb, ub) for x, _, p in both), default=0.0)
            nst = sum(x != y for x, y in zip(sts, s0))
            n = len(problems)
            print(f"{label:34} {n:>5} {v:>9} {1e6 * min(cpu[v]) / n:>7.1f} "
                  f"{1e6 * statistics.median(cpu[v]) / n:>7.1f} {du:>8.1e} {viol:>8.1e} {nst:>7}", flush=True)


if __name__ == "__main__":
    main()
