"""``invariance compile ROBOT``: every compiled kernel (and λ1 supremum) a run on ROBOT needs, built ahead
of time into the kernel cache (``$INVARIANCE_CACHE``), so that no run waits for gcc.

For each safety experiment (shipped and from ``--configs``) whose robot is ROBOT, each controller entry
is built as :func:`sim.runner.simulate` builds it (λ1 suprema included, kept on disk by
:mod:`invariance.measures.lambda_search`) and takes one step at the experiment's q0 with its objects
placed 0.3 m from the first control point: the kernels the constructors and the first step compile
are then in the cache. With ``points`` (a list of counts), the default controllers (hierarchical:
repulsive, + kinematic PSD, + dynamic PSD; invariance: danger field + preparatory) on that many
points of the last link are built too. The kernels are per-point functions mapped over the points
(:mod:`invariance.codegen.mapped_kernel`), so each takes about the same time at any point count.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from modules.config_paths import find_config, list_configs


@dataclass(frozen=True)
class CompiledEntry:
    """One controller built: where it comes from, its label and the seconds its build and first step took."""

    source: str  # an experiment's name, or "default (P points)"
    controller: str
    seconds: float


def _experiments_on(robot: str) -> list:
    """The safety experiments (loaded) whose robot is ``robot``; files that do not load are skipped."""
    from sim.experiment import Experiment

    out = []
    for name in list_configs("experiments"):
        try:
            exp = Experiment.load(name)
        except Exception:  # noqa: BLE001 - a broken user file is `invariance run`'s to report, not ours
            continue
        if exp.kind == "safety" and getattr(exp.spec, "robot", None) == robot:
            out.append(exp)
    return out


def _objects_near(x: np.ndarray, count: int) -> list:
    """``count`` object states 0.3 m from x (every kernel is evaluated; none is at a point)."""
    from invariance.objects import ObjectState

    return [ObjectState(np.asarray(x, float) + np.array([0.3, 0.05 * k, 0.0]), name=f"o{k}") for k in range(count)]


def _experiment_controllers(exp, report: Callable[[CompiledEntry], None]) -> None:
    from invariance.measures.control_points import ControlPoint, ControlPointSet
    from modules import assemble, lie
    from sim import runner

    spec = exp.spec
    robot = assemble(spec.robot, base_pose=lie.pose(spec.base_xyz, np.radians(spec.base_rpy_deg)))
    model = robot.to_pinocchio()
    q0 = runner._q0(spec, robot.dof)
    points = [ControlPoint(frame=p.frame, link=p.link, offset=p.offset, name=p.name) for p in spec.control_points]
    x0 = ControlPointSet(model, points[:1], compiled=False).kinematics(q0).positions[0] if points else np.zeros(3)
    objects = _objects_near(x0, max(1, len(spec.objects)))
    cache: dict = {}
    for c in spec.controller_specs():
        t0 = time.perf_counter()
        body = runner.whole_body(c, model, robot, spec)
        used = body is None or (c.type == "hierarchical" and c.potential is not None)
        lam_tar = runner._lam_tar(c, model, points, robot, cache, body) if used else 1.0
        mu_th = runner._mu_threshold(c, model, points, robot, cache, body) if used else 1.0
        ctl = runner.build_controller(c, model, points, robot, q0, lam_tar, mu_th, spec, body)
        ctl.step(q0, np.zeros(robot.dof), objects, 0.0)
        report(CompiledEntry(exp.name, c.label, time.perf_counter() - t0))


def _default_controllers(robot_name: str, P: int, report: Callable[[CompiledEntry], None]) -> None:
    from invariance.constraints.constraint_set import ConstraintSet
    from invariance.constraints.danger_fields import kinetostatic_danger_field
    from invariance.constraints.preparatory import PreparatoryConstraint
    from invariance.control.hierarchical import HierarchicalController, HierarchicalParams
    from invariance.control.invariance_control import InvarianceController
    from invariance.measures.control_points import ControlPoint, ControlPointSet
    from modules import assemble

    robot = assemble(robot_name)
    model = robot.to_pinocchio()
    n = model.nv
    q = 0.5 * (np.clip(robot.lower_limits, -np.pi, np.pi) + np.clip(robot.upper_limits, -np.pi, np.pi))
    points = [ControlPoint(link=n, offset=(0.0, 0.0, 0.01 * i), name=f"p{i}") for i in range(P)]
    x0 = ControlPointSet(model, points[:1], compiled=False).kinematics(q).positions[0]
    objects = _objects_near(x0, 1)
    source = f"default ({P} point{'s' if P > 1 else ''})"
    for label, pot, weight in (("hierarchical", None, "kinematic"), ("hierarchical + kin PSD", "psd_distance",
                                                                      "kinematic"),
                               ("hierarchical + dyn PSD", "psd_distance", "dynamic")):
        t0 = time.perf_counter()
        HierarchicalController(model, points, HierarchicalParams(potential=pot, weight=weight)).step(
            q, np.zeros(n), objects, 0.0)
        report(CompiledEntry(source, label, time.perf_counter() - t0))
    for weight in ("kinematic", "dynamic"):
        t0 = time.perf_counter()
        df = kinetostatic_danger_field()
        ev = ConstraintSet(model, points, 1).add(df).add(PreparatoryConstraint(df, weight=weight)).build()
        InvarianceController(ev, lambda q_, dq_, t: np.zeros(n)).step(q, np.zeros(n), objects)
        report(CompiledEntry(source, f"invariance ({weight} preparatory)", time.perf_counter() - t0))


def compile_robot(robot: str, points: list[int] | None = None,
                  report: Callable[[CompiledEntry], None] | None = None) -> list[CompiledEntry]:
    """Build (module docstring) every kernel of ROBOT's experiments (and of the default controllers at
    each of ``points`` points); the entries built, in order. An unknown robot raises
    :class:`~modules.config_paths.ConfigNotFoundError` (with the did-you-mean names)."""
    find_config("robots", robot)  # unknown name: the one error, with suggestions
    done: list[CompiledEntry] = []

    def note(e: CompiledEntry) -> None:
        done.append(e)
        if report is not None:
            report(e)

    for exp in _experiments_on(robot):
        _experiment_controllers(exp, note)
    for P in points or []:
        _default_controllers(robot, int(P), note)
    return done
