"""One control step of every controller side by side (Indy7), next to the shipped baselines and
Pinocchio's floor for the same quantities, at 1/10/50/100 control points; and the compile time
per point count.

    python benchmarks/bench_step.py [--points 1,10,50,100] [--rounds 15] [--batch 50] [--strict] [--cpu]
                                    [--compile | --compile-only]

The code measured is the one imported: ``PYTHONPATH=<another checkout> python benchmarks/bench_step.py``
times that checkout with this script (the before/after table of README's Performance paragraph).

Controllers (each built once per point count, then timed *interleaved*: every round times a batch
of steps of each in turn, the table shows the median over rounds of the per-step time, so a load
change of the machine hits all columns alike and the ratios are measured in one run):

* ``inv-osqp``: the invariance controller (ch. 5) with the kinetostatic danger field (5.4.31) and
  its preparatory constraint (5.3.23) on every point (the points of bench_invariance_control.py: on
  the tool, 1 cm apart, one object 6 cm away approaching, so the repulsive rows are active and the
  corrective QP (5.2.15) runs every step, OSQP);
* ``inv-daqp``: the same problem, the corrective QP by DAQP (dual active set) instead of OSQP;
* ``inv-daqp-limits`` / ``inv-daqp-limits-unweighted``: ``inv-daqp`` given Indy7's joint limits, as the
  experiment runner gives them (the joint-limit box of joint_box.py every step), with and without the
  joint-limit weights of the corrective QP (joint_weights.py; at this state every joint but the
  fifth moves toward its nearer limit, so every step is weighted);
* ``inv-daqp-lookahead``: ``inv-daqp-limits`` with the object's look-ahead copy (lookahead.py, the
  runner's default: its path 0.5 s ahead, swept): twice the rows of the object, one more mapped
  call in the constraint kernel; ``inv-daqp-lookahead-point`` the same with a point copy (``swept=False``);
* ``inv-analytic`` / ``inv-osqp-df``: the same with the danger field only (no preparatory row) and
  the same state, analytic (5.2.16) / OSQP. With the preparatory rows the analytic solution never
  applies here: (5.2.16) holds every enforced row at equality, and the considered preparatory row
  (y_p ≈ -8.8, rate bound -y_p/T ≈ 8800) is not binding at the QP's solution, so its equality asks
  for more than the bounds ±1e3 (flag ``analytic_violates_bounds``) and every step ran OSQP as
  well (the ``inv-analytic`` of the earlier tables). At 10 points and more the active rows
  outnumber the joints (or are nearly parallel, 1 cm apart), so (5.2.16) does not apply at all;

Every case names the solver it must use; the solver each step reports (``info.solver``) is
checked on the warm-up steps and after the timing, and a case whose solver is another one (e.g.
the analytic case falling back to OSQP) is not timed: its column shows ``n/a`` and a line below
the table says which solver ran and why (the step's flags; ``--strict``: exit status 1 then).
Under each row, the solvers the cases' steps reported (the baselines: ``osqp``, or ``nominal``
when the clipped nominal input meets their rows and no QP is solved).
* ``hier-rep`` / ``hier-kin`` / ``hier-dyn``: the hierarchical controller (4.4), repulsive only,
  + kinematic PSD, + dynamic PSD preparatory potential (the points of bench_hierarchical.py: the
  tool and points on every link);
* ``cbf`` / ``damper``: the distance CBF and the velocity damper (persistent OSQP) on the
  invariance controller's points and object;
* ``pin-J,J̇`` (the invariance controllers' floor: computeJointJacobiansTimeVariation, the frame
  placements, each point's J and J̇ as a Pinocchio frame), ``pin-J`` (repulsive and kinematic PSD:
  computeJointJacobians and each point's J), ``pin-J,J̇,M⁻¹`` (+ computeMinverse, the dynamic PSD).

``--compile``: for each point count, a fresh process with an empty kernel cache builds each
controller and takes its first step (generation + gcc + load), and the same with the cache warm.
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
import pinocchio as pin

Q = np.array([0.1, -0.5, 1.2, 0.2, 0.8, 0.1])
DQ = np.array([0.1, -0.2, 0.1, 0.3, -0.1, 0.2])


def tool_points(P):
    """The invariance controller's points: on the tool, 1 cm apart (bench_invariance_control.py)."""
    from invariance.measures.control_points import ControlPoint

    return [ControlPoint(frame="tool", offset=(0.0, 0.0, -0.01 * i), name=f"p{i}") for i in range(P)]


def link_points(model, P):
    """The hierarchical controller's points: the tool and points on every link (bench_hierarchical.py)."""
    from invariance.measures.control_points import ControlPoint

    rng = np.random.default_rng(0)
    return [ControlPoint(frame="tool")] + [
        ControlPoint(link=1 + i % model.nv, offset=tuple(rng.uniform(-0.1, 0.1, 3))) for i in range(P - 1)]


def object_near_tool(robot):
    """One object 6 cm from the tool point, approaching it at 0.5 m/s."""
    from invariance.objects import ObjectState

    p_tool = robot.tool_pose(Q)[:3, 3]
    return ObjectState.many(p_tool[None] + np.array([[0.06, 0.02, 0.0]]), np.array([[-0.5, 0.0, 0.0]]))


def invariance_controller(model, points, solver, preparatory=True, limits=None, weights=True, lookahead=(),
                          swept=None):
    """The ch. 5 controller of the module docstring (danger field, + preparatory on every point); with
    ``limits`` the robot's joint limits (the box of joint_box.py, and the joint-limit weights if ``weights``);
    ``lookahead``, ``swept``: the object's look-ahead copies (lookahead.py; swept None: the default)."""
    from invariance.constraints.constraint_set import ConstraintSet
    from invariance.constraints.danger_fields import kinetostatic_danger_field
    from invariance.constraints.preparatory import PreparatoryConstraint
    from invariance.control.invariance_control import InvarianceController, InvarianceSettings

    df = kinetostatic_danger_field(k1=0.05, k2=0.05, gamma=1.0, threshold=1.0)
    cs = ConstraintSet(model, points, 1, lookahead=lookahead, swept=swept).add(df)
    if preparatory:
        cs = cs.add(PreparatoryConstraint(df, lam_tar=2.0, threshold=10.0))
    ev = cs.build()
    return InvarianceController(ev, lambda q_, dq_, t: -4.0 * dq_, InvarianceSettings(
        solver=solver, accel_lower=-1e3, accel_upper=1e3, joint_limit_weights=weights), limits=limits)


def hierarchical_controller(model, points, case):
    """The 4.4 controller: repulsive only ("rep"), + kinematic ("kin") or dynamic ("dyn") PSD."""
    from invariance.control.hierarchical import HierarchicalController, HierarchicalParams

    pot, weight = {"rep": (None, "kinematic"), "kin": ("psd_distance", "kinematic"),
                   "dyn": ("psd_distance", "dynamic")}[case]
    return HierarchicalController(model, points, HierarchicalParams(potential=pot, weight=weight, v_danger=1.0,
                                                                    v_emergency=4.0))


def pinocchio_floor(model, points, what):
    """A step of Pinocchio alone for the quantities a method needs (module docstring): the points as frames."""
    from invariance.measures.control_points import ControlPointSet

    cps = ControlPointSet(model, points, compiled=False)
    m = pin.Model(model)
    fids = []
    for i, (jid, loc) in enumerate(zip(cps.parent_joint, cps.local_positions)):
        fids.append(m.addFrame(pin.Frame(f"bench_cp{i}", int(jid), 0, pin.SE3(np.eye(3), loc), pin.FrameType.OP_FRAME)))
    d = m.createData()
    ref = pin.LOCAL_WORLD_ALIGNED

    def j_only():
        pin.computeJointJacobians(m, d, Q)
        pin.updateFramePlacements(m, d)
        for f in fids:
            pin.getFrameJacobian(m, d, f, ref)

    def j_jdot():
        pin.computeJointJacobiansTimeVariation(m, d, Q, DQ)
        pin.updateFramePlacements(m, d)
        for f in fids:
            pin.getFrameJacobian(m, d, f, ref)
            pin.getFrameJacobianTimeVariation(m, d, f, ref)

    def j_jdot_minv():
        j_jdot()
        pin.computeMinverse(m, d, Q)

    return {"J": j_only, "JdJ": j_jdot, "JdJM": j_jdot_minv}[what]


def solver_of(result) -> tuple[str | None, tuple]:
    """(the solver a step reports, its flags): ``info.solver`` of a controller's (u, info), None for
    a step without one (the hierarchical controller, Pinocchio)."""
    info = result[1] if isinstance(result, tuple) and len(result) == 2 else None
    return getattr(info, "solver", None), tuple(getattr(info, "flags", ()) or ())


def cases(P):
    """name -> (a zero-argument step function, the solver its steps must report or None: not
    checked, only reported), for P points (all built before timing)."""
    from invariance.control.baselines.distance_cbf import DistanceCBF, DistanceCBFParams
    from invariance.control.baselines.velocity_damper import VelocityDamper, VelocityDamperParams
    from modules import assemble

    robot = assemble("indy7")
    model = robot.to_pinocchio()
    tp, lp = tool_points(P), link_points(model, P)
    ob = object_near_tool(robot)
    obj_h = ob  # the hierarchical controller sees the same object
    out: dict = {}
    for name, solver, prep in (("inv-osqp", "osqp", True), ("inv-daqp", "daqp", True),
                               ("inv-analytic", "analytic", False),
                               ("inv-osqp-df", "osqp", False)):
        c = invariance_controller(model, tp, solver, prep)
        out[name] = ((lambda c=c: c.step(Q, DQ, ob)), solver)
    from invariance.constraints.lookahead import DEFAULT_LOOKAHEAD
    from invariance.control.joint_box import JointLimits

    limits = JointLimits(robot.lower_limits, robot.upper_limits, robot.velocity_limits)
    for name, weights, look, swept in (("inv-daqp-limits", True, (), None),
                                       ("inv-daqp-limits-unweighted", False, (), None),
                                       ("inv-daqp-lookahead", True, DEFAULT_LOOKAHEAD, None),
                                       ("inv-daqp-lookahead-point", True, DEFAULT_LOOKAHEAD, False)):
        c = invariance_controller(model, tp, "daqp", True, limits, weights, look, swept)
        out[name] = ((lambda c=c: c.step(Q, DQ, ob)), "daqp")
    for case in ("rep", "kin", "dyn"):
        c = hierarchical_controller(model, lp, case)
        out[f"hier-{case}"] = ((lambda c=c: c.step(Q, DQ, obj_h, 0.0)), None)
    nominal = lambda q_, dq_, t: -4.0 * dq_  # noqa: E731
    cbf = DistanceCBF(model, tp, DistanceCBFParams(), nominal=nominal)
    out["cbf"] = (lambda: cbf.step(Q, DQ, ob)), None  # osqp, or nominal when the clipped nominal meets the rows
    damper = VelocityDamper(model, tp, VelocityDamperParams(), nominal=nominal)
    out["damper"] = (lambda: damper.step(Q, DQ, ob)), None
    out["pin-J"] = pinocchio_floor(model, lp, "J"), None
    out["pin-J,J̇"] = pinocchio_floor(model, tp, "JdJ"), None
    out["pin-J,J̇,M⁻¹"] = pinocchio_floor(model, lp, "JdJM"), None
    return out


def check_solvers(cs: dict) -> tuple[dict, dict]:
    """Warm up every case (build / load its kernels, warm its solver: 20 steps) and check that each
    step reports the solver the case names (if it names one): ({name: step function} of the cases
    that do, {name: (solvers used, flags)} of all)."""
    ok, used = {}, {}
    for name, (f, want) in cs.items():
        seen = [solver_of(f()) for _ in range(20)]
        solvers = sorted({s or "-" for s, _ in seen})
        used[name] = (solvers, seen[-1][1])
        if want is None or solvers == [want]:
            ok[name] = f
    return ok, used


def recheck(cs: dict, used: dict, timed) -> list[str]:
    """The cases timed whose step, after the timing, reports another solver than the named one."""
    bad = []
    for name in timed:
        f, want = cs[name]
        s, flags = solver_of(f())
        if want is not None and s != want:
            used[name] = (sorted({*used[name][0], s or "-"}), flags)
            bad.append(name)
    return bad


def interleaved(fns: dict, rounds: int, batch: int, cpu: bool = False) -> dict:
    """Median over rounds of the per-step wall time [µs] of each function, the functions timed in turn
    (``cpu``: the fastest round's CPU time of this process instead, less sensitive to a shared machine)."""
    clock = time.process_time if cpu else time.perf_counter
    ts: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(rounds):
        for k, f in fns.items():
            t0 = clock()
            for _ in range(batch):
                f()
            ts[k].append((clock() - t0) / batch)
    return {k: 1e6 * (min(v) if cpu else statistics.median(v)) for k, v in ts.items()}


def compile_child(P: int, which: str) -> None:
    """(child process) build one controller at P points and take its first step; print the seconds."""
    t0 = time.perf_counter()
    from modules import assemble

    robot = assemble("indy7")
    model = robot.to_pinocchio()
    t1 = time.perf_counter()
    if which.startswith("inv"):
        c = invariance_controller(model, tool_points(P), "osqp")
        c.step(Q, DQ, object_near_tool(robot))
    else:
        c = hierarchical_controller(model, link_points(model, P), which.split("-")[1])
        c.step(Q, DQ, object_near_tool(robot), 0.0)
    print(json.dumps({"build_and_first_step": time.perf_counter() - t1, "with_imports": time.perf_counter() - t0}))


def compile_times(points) -> None:
    """Cold (empty cache) and warm build + first step per point count, each in a fresh process."""
    print(f"\ncompile: build + first step in a fresh process [s], load: {os.getloadavg()[0]:.2f}")
    print(f"{'points':>6} {'controller':>10} {'cold':>8} {'warm':>8}")
    for P in points:
        for which in ("inv-osqp", "hier-dyn"):
            with tempfile.TemporaryDirectory() as cache:
                env = dict(os.environ, INVARIANCE_CACHE=cache)
                res = []
                for _ in range(2):  # cold, then warm (the same cache)
                    r = subprocess.run([sys.executable, __file__, "--child", str(P), which], env=env,
                                       capture_output=True, text=True, check=True)
                    res.append(json.loads(r.stdout.strip().splitlines()[-1])["build_and_first_step"])
            print(f"{P:>6} {which:>10} {res[0]:>8.2f} {res[1]:>8.2f}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--points", default="1,10,50,100")
    ap.add_argument("--rounds", type=int, default=15)
    ap.add_argument("--batch", type=int, default=50)
    ap.add_argument("--compile", action="store_true", help="also the compile times (fresh processes)")
    ap.add_argument("--compile-only", action="store_true", help="only the compile times")
    ap.add_argument("--strict", action="store_true", help="exit 1 if a case used another solver than its own")
    ap.add_argument("--cpu", action="store_true", help="the fastest round's CPU time instead of the median wall time")
    ap.add_argument("--child", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        compile_child(int(args.child[0]), args.child[1])
        return
    points = [int(p) for p in args.points.split(",")]
    if args.compile_only:
        compile_times(points)
        return
    what = "CPU time, fastest" if args.cpu else "medians"
    print(f"one step [µs], {what} of {args.rounds} interleaved rounds of {args.batch} steps; load "
          f"{os.getloadavg()[0]:.2f} ({os.cpu_count()} cores); n/a: the case's step used another solver "
          "than the named one (not timed, see below)")
    head = None
    notes, mismatch = [], False
    nan = float("nan")
    for P in points:
        cs = cases(P)
        fns, used = check_solvers(cs)
        t = interleaved(fns, args.rounds, args.batch, args.cpu)
        for name in recheck(cs, used, list(fns)):
            t[name] = nan  # the solver changed during the timing: not a figure of the named solver
        if head is None:
            head = list(cs)
            print(f"{'points':>6} " + " ".join(f"{k:>12}" for k in head)
                  + f" {'cbf/inv-o':>10} {'an/osqp-df':>10}")
        cell = {k: (f"{t[k]:>12.1f}" if t.get(k, nan) == t.get(k, nan) else f"{'n/a':>12}") for k in head}
        ratio = [t.get("cbf", nan) / t.get("inv-osqp", nan), t.get("inv-analytic", nan) / t.get("inv-osqp-df", nan)]
        print(f"{P:>6} " + " ".join(cell[k] for k in head) + "".join(
            f" {r:>10.2f}" if r == r else f" {'n/a':>10}" for r in ratio), flush=True)
        for name, (f, want) in cs.items():
            solvers, flags = used[name]
            if want is not None and solvers != [want]:
                mismatch = True
                notes.append(f"!! {name} at {P} points: the step used {'/'.join(solvers)}, not {want} "
                             f"(flags {', '.join(flags) or 'none'}): not timed")
        print("       solvers: " + ", ".join(f"{k} {'/'.join(used[k][0])}" for k in head if used[k][0] != ["-"]))
    for line in notes:
        print(line)
    if args.compile:
        compile_times(points)
    if mismatch and args.strict:
        sys.exit(1)


if __name__ == "__main__":
    main()
