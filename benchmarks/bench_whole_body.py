"""Per-step cost of whole-body coverage (invariance/measures/whole_body.py) on the Indy7-like arm:
6 links (7 primitives) against 1 and 2 objects, next to the fixed control points (cp2, cp3, cp5)
of the same controllers, measured in the same run, interleaved, the fastest of the repeats.

Rows: the distance query alone (``WholeBody.evaluate``: link poses, one coal call for every
(primitive, object) pair, witness points; + ``rows``: ∂d/∂q of every pair), and one ``step`` of the
velocity damper, the distance CBF, the hierarchical controller (repulsive only, and + dynamic
PSD) and the invariance controller (ch. 5: danger field (5.4.31) + preparatory constraint (5.3.23)
per point, OSQP; whole body: per (link, object), invariance.control.whole_body_invariance) with
``whole_body`` off (fixed points) and on. The objects are within reach of several links,
so the filters have active rows (and solve their QP) in both modes.

Run: ``python benchmarks/bench_whole_body.py``
"""
from __future__ import annotations

import timeit

import numpy as np

from invariance.control.baselines import DistanceCBF, DistanceCBFParams, VelocityDamper, VelocityDamperParams
from invariance.control.hierarchical import HierarchicalController, HierarchicalParams
from invariance.measures.control_points import ControlPoint
from invariance.measures.whole_body import WholeBody
from invariance.objects import ObjectState
from modules import assemble

POINTS = [ControlPoint(link=2, name="cp2"), ControlPoint(link=3, name="cp3"), ControlPoint(link=5, name="cp5")]


def best(fn, number: int = 300, repeat: int = 7) -> float:
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


INVARIANCE = {"n_objects": 1, "constraints": [
    {"type": "danger_field", "k1": 0.15, "k2": 0.05, "gamma": 1.0, "eps": 0.001, "threshold": 1.0,
     "preparatory": {"k": 0.0, "lam_tar": 1.0, "threshold": 0.3}}],
    "controller": {"solver": "osqp", "socp_radius": 20.0, "accel_lower": -40.0, "accel_upper": 40.0},
    "nominal": {"q_ref": [0.0, -0.5, 1.5, 0.0, 1.0, 0.0], "kp": 4.0, "kd": 4.0}}


def invariance(model, K: int, body, use_preparatory: bool = True):
    from invariance.control.invariance_config import controller_from_config

    cfg = dict(INVARIANCE, n_objects=K, points=[{"link": p.link, "name": p.name} for p in POINTS])
    cfg["controller"] = dict(cfg["controller"], use_preparatory=use_preparatory)
    return controller_from_config(model, cfg, body=body)


def controllers(robot, model, K: int):
    vel = robot.velocity_limits
    hp = dict(k_r=0.02, v_danger=2.5, v_emergency=6.0, mu_threshold=0.2, lam_tar=0.3, velocity_limits=vel)
    make = {
        "velocity damper": lambda body: VelocityDamper(model, POINTS, VelocityDamperParams(
            velocity_limits=vel, max_objects=K), body=body),
        "distance CBF": lambda body: DistanceCBF(model, POINTS, DistanceCBFParams(
            velocity_limits=vel, max_objects=K), body=body),
        "hierarchical, repulsive": lambda body: HierarchicalController(
            model, POINTS, HierarchicalParams(potential=None, **hp), body=body),
        "hierarchical, + dyn PSD": lambda body: HierarchicalController(
            model, POINTS, HierarchicalParams(potential="psd_distance", weight="dynamic", **hp), body=body),
        "invariance, danger only": lambda body: invariance(model, K, body, False),
        "invariance, danger + prep": lambda body: invariance(model, K, body),
    }
    return {name: (f(None), f(WholeBody.from_robot(robot, model, K))) for name, f in make.items()}


def main() -> None:
    robot = assemble("indy7")
    model = robot.to_pinocchio()
    q = np.radians([0, -30, 90, 0, 60, 0])
    dq = np.zeros(6)
    balls = [ObjectState(np.array([0.45, 0.05, 0.75]), np.array([-0.3, 0.0, 0.0]), radius=0.05),
             ObjectState(np.array([0.25, -0.25, 0.9]), np.array([0.0, 0.3, 0.0]), radius=0.08)]
    print(f"{'':>26} {'K':>2} {'fixed points [ms]':>18} {'whole body [ms]':>16} {'ratio':>6}")
    for K in (1, 2):
        objs = balls[:K]
        body = WholeBody.from_robot(robot, model, K)
        t_q = best(lambda: body.evaluate(q, objs), 2000)
        t_r = best(lambda: body.evaluate(q, objs).rows, 2000)
        print(f"{'distance query':>26} {K:>2} {'':>18} {t_q * 1e3:>16.3f}")
        print(f"{'  + rows nᵀJ_v':>26} {K:>2} {'':>18} {t_r * 1e3:>16.3f}")
        for name, (fixed, whole) in controllers(robot, model, K).items():
            fixed.step(q, dq, objs, 0.0)  # build / load the compiled kernels, set up OSQP
            whole.step(q, dq, objs, 0.0)
            t_f, t_w = [], []
            for _ in range(5):  # interleaved: the load of the machine hits both alike
                t_f.append(best(lambda: fixed.step(q, dq, objs, 0.0), 200, 1))
                t_w.append(best(lambda: whole.step(q, dq, objs, 0.0), 200, 1))
            f, w = min(t_f), min(t_w)
            mode = ""
            if name.startswith("invariance"):  # what the step did: the modes of the two
                modes = [c.step(q, dq, objs, 0.0)[1].mode.value for c in (fixed, whole)]
                mode = f"  ({modes[0]} / {modes[1]})"
            print(f"{name:>26} {K:>2} {f * 1e3:>18.3f} {w * 1e3:>16.3f} {w / f:>6.2f}{mode}", flush=True)


if __name__ == "__main__":
    main()
