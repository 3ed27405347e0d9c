"""OSQP settings of the persistent QP (invariance.control.qp.OsqpCorrection) on the problems the
controllers really solve: iterations and CPU time per solve, and how far the solutions move.

    python benchmarks/bench_osqp_settings.py [--experiments indy7_invariance_safe,...] [--reps 5]
                                             [--settings "check_termination=10;check_termination=5"]

Every OSQP problem (U_nom, A, b) of each solver object is recorded, in order, from closed-loop runs
of the experiments (default settings), and from 200 steps of bench_step.py's ``inv-osqp`` state at
1 and 10 points (the same problem every step: warm-started, OSQP converges at once and stops at its
first termination check). Each recorded sequence is then replayed through fresh OsqpCorrection
objects, one per settings variant (``update_settings`` after the setup), the variants interleaved
``--reps`` times; the table shows per variant the mean and 95th percentile of the iterations, the
CPU time per solve (fastest replay: the machine may be shared), max |ΔU| / max(1, |U|) against the
default settings' solutions, and how many statuses differ. A replay after the first step feeds the
recorded problems, not the ones the variant's own inputs would lead to (the closed-loop effect of a
variant is what ``invariance regress`` checks).
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import invariance.control.qp as qp

DEFAULT_VARIANTS = "check_termination=10;check_termination=5;check_termination=1;" \
                   "check_termination=5,adaptive_rho_interval=25"


def parse_variants(text: str) -> dict[str, dict]:
    """"k=v,k=v;k=v" -> {label: settings}, the default settings first."""
    out: dict[str, dict] = {"default": {}}
    for part in filter(None, (p.strip() for p in text.split(";"))):
        kv = {}
        for item in part.split(","):
            k, v = item.split("=")
            kv[k.strip()] = float(v) if "." in v or "e" in v else int(v)
        out[part] = kv
    return out


def record(experiments: list[str]) -> list[tuple[str, tuple, list]]:
    """(label, OsqpCorrection arguments, [(U_nom, A, b)]) of every solver object that solved."""
    seqs: dict[int, tuple[str, tuple, list]] = {}
    label = [""]
    init, solve = qp.OsqpCorrection.__init__, qp.OsqpCorrection.solve

    def rec_init(self, *a, **k):
        init(self, *a, **k)
        seqs[id(self)] = (label[0], (a, k), [])

    def rec_solve(self, u_nom, A, b):
        seqs[id(self)][2].append((np.array(u_nom, float), np.array(A, float), np.array(b, float)))
        return solve(self, u_nom, A, b)

    qp.OsqpCorrection.__init__, qp.OsqpCorrection.solve = rec_init, rec_solve  # type: ignore[method-assign]
    try:
        from sim.experiment import Experiment

        for e in experiments:
            label[0] = e
            with tempfile.TemporaryDirectory() as out:
                Experiment.load(e, []).run(Path(out), plots=False)
        sys.path.insert(0, str(Path(__file__).parent))
        import bench_step as bs

        from modules import assemble

        robot = assemble("indy7")
        model = robot.to_pinocchio()
        ob = bs.object_near_tool(robot)
        for P in (1, 10):
            label[0] = f"bench_step inv-osqp {P} pt"
            c = bs.invariance_controller(model, bs.tool_points(P), "osqp")
            for _ in range(200):
                c.step(bs.Q, bs.DQ, ob)
    finally:
        qp.OsqpCorrection.__init__, qp.OsqpCorrection.solve = init, solve  # type: ignore[method-assign]
    return [s for s in seqs.values() if s[2]]


def replay(args_kw: tuple, problems: list, settings: dict):
    """(CPU seconds, iterations, solutions, statuses) of the problems through a fresh solver."""
    a, k = args_kw
    s = qp.OsqpCorrection(*a, **k)
    if settings:
        s.solver.update_settings(**settings)
    us, its, sts = [], [], []
    c0 = time.process_time()
    for u_nom, A, b in problems:
        r = s.solve(u_nom, A, b)
        us.append(r.u)
        its.append(r.iterations)
        sts.append(r.status)
    return time.process_time() - c0, np.array(its), us, sts


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--experiments", default="indy7_invariance_safe,indy7_invariance_dangerous,indy7_baselines")
    ap.add_argument("--settings", default=DEFAULT_VARIANTS)
    ap.add_argument("--reps", type=int, default=5)
    args = ap.parse_args()
    variants = parse_variants(args.settings)
    seqs = record([e for e in args.experiments.split(",") if e])
    import osqp

    print(f"OSQP {osqp.__version__}: {len(seqs)} recorded sequences; CPU µs per solve = fastest of {args.reps} replays")
    print(f"{'sequence':34} {'QPs':>5} {'variant':44} {'it mean':>7} {'p95':>5} {'CPU µs':>7} "
          f"{'max|ΔU|':>8} {'status≠':>7}")
    for label, args_kw, problems in seqs:
        cpu: dict[str, list[float]] = {v: [] for v in variants}
        last: dict[str, tuple] = {}
        for _ in range(args.reps):
            for v, st in variants.items():
                t, its, us, sts = replay(args_kw, problems, st)
                cpu[v].append(t)
                last[v] = (its, us, sts)
        _, u0, s0 = last["default"]
        for v in variants:
            its, us, sts = last[v]
            du = max((float(np.abs(x - y).max() / max(1.0, float(np.abs(y).max())))
                      for x, y, sx, sy in zip(us, u0, sts, s0)
                      if x is not None and y is not None and sx == sy == qp.SolveStatus.SOLVED), default=0.0)
            nst = sum(x != y for x, y in zip(sts, s0))
            n = len(problems)
            print(f"{label:34} {n:>5} {v:44} {its.mean():>7.1f} {np.percentile(its, 95):>5.0f} "
                  f"{1e6 * min(cpu[v]) / n:>7.1f} {du:>8.1e} {nst:>7}", flush=True)
        print(f"{'':34} (median CPU µs: " + ", ".join(
            f"{v} {1e6 * statistics.median(cpu[v]) / len(problems):.1f}" for v in variants) + ")")


if __name__ == "__main__":
    main()
