"""The safety-experiment runner (``kind: safety``): side-by-side simulations, metrics, time series.

For every controller of the experiment a fresh PyBullet world is built from the robot's URDF
export, the objects follow their scripted trajectories, the controller runs at 1/dt Hz with the
objects' positions, velocities and accelerations (or, with ``sensing:``, what a fresh
:class:`~sim.sensing.ObjectSensor` delivers: the same noise for every controller), its command is
followed exactly (``mode: kinematic``) or tracked by the joint PID in PyBullet (``mode: dynamic``,
:class:`~sim.joint_control.servo.JointServo`), and a :class:`~sim.recorder.Recorder` collects
the rows. :func:`simulate` runs in memory and returns an :class:`~sim.experiment.ExperimentResult`
({controller label: metrics}, recorders, the config with λ_tar and object starts resolved);
:class:`sim.experiment.Experiment` writes the files (``DIR`` = ``--out``):

    DIR/config.resolved.yaml            the experiment as run (overrides, λ_tar and object starts resolved)
    DIR/metrics.json                    {controller label: metrics} (see sim.recorder)
    DIR/<slug>/timeseries.csv|parquet   one time series per controller
    DIR/<slug>/metrics.json
    DIR/<plot>.png                      all controllers on the same axes
    DIR/<robot>.urdf                    the URDF export the worlds loaded
"""
from __future__ import annotations

import dataclasses
import logging
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from invariance.control.baselines import DistanceCBF, DistanceCBFParams, VelocityDamper, VelocityDamperParams
from invariance.control.hierarchical import HierarchicalController, HierarchicalParams, joint_space_nominal
from invariance.control.manipulability_control import ManipulabilityController, ManipulabilityParams
from invariance.control.protocol import Controller
from invariance.measures.control_points import ControlPoint, ControlPointSet
from invariance.measures.lambda_search import lambda_supremum
from invariance.measures.manipulability import manipulability
from modules import assemble, lie

from .experiment_config import (
    ActuationSpec,
    ControllerSpec,
    ExperimentConfigError,
    ExperimentSpec,
    LambdaTarget,
    RelativeThreshold,
)
from .experiment_files import slug
from .experiment_result import ExperimentResult
from .joint_control.servo import JointServo
from .loop import run_loop
from .measurements import Measurer
from .objects import Approach, Box, Capsule, Line, SimObject, Sphere, Static, Trajectory, Waypoints
from .recorder import Recorder
from .sensing import ObjectSensor, SensorParams
from .world import World

if TYPE_CHECKING:  # coal is imported only for whole-body controllers
    from invariance.measures.whole_body import WholeBody

log = logging.getLogger(__name__)




def _q0(spec: ExperimentSpec, dof: int) -> np.ndarray:
    if spec.q0 is not None:
        q0 = np.asarray(spec.q0, float)
    elif spec.q0_deg is not None:
        q0 = np.radians(spec.q0_deg)
    else:
        q0 = np.zeros(dof)
    if q0.shape != (dof,):
        raise ExperimentConfigError(f"q0: the robot has {dof} joints, got {q0.size} values")
    return q0


def singular_direction(model, point: ControlPoint, q0, weight: str, sign: int, hint, axis="singular") -> np.ndarray:
    """The unit direction of a ``singular_approach`` (start = point + distance · direction): the
    eigenvector of the smallest (``axis: major``: largest) eigenvalue of the point's manipulability
    matrix at q0, turned along ``hint`` if given, times ``sign``."""
    st = manipulability(ControlPointSet(model, [point]), q0, weight=weight)
    u = st.U[0, :, -1 if axis == "singular" else 0]  # eigenvector of the smallest (largest) eigenvalue
    if hint is not None:
        u = u * (1.0 if u @ np.asarray(hint, float) >= 0 else -1.0)
    return sign * u


def _build_objects(spec: ExperimentSpec, model, points: dict, q0) -> tuple[list[SimObject], list[dict]]:
    cps = ControlPointSet(model, list(points.values()))
    pos0 = dict(zip(points, cps.kinematics(q0).positions))
    objects, resolved = [], []
    for o in spec.objects:
        tr = o.trajectory
        entry = o.model_dump()
        traj: Trajectory
        if tr.kind == "static":
            traj = Static(tr.position)
        elif tr.kind == "line":
            traj = Line(tr.start, tr.direction, tr.speed, tr.t_start)
        elif tr.kind == "waypoints":
            traj = Waypoints(tr.points, tr.speed, tr.smooth, tr.t_start)
        else:
            name = tr.point if tr.kind == "singular_approach" else (tr.target if isinstance(tr.target, str) else None)
            if name is not None and name not in points:
                raise ExperimentConfigError(f"objects.{o.name}.trajectory: unknown control point {name!r} "
                                            f"(control points: {list(points)})")
            if tr.kind == "singular_approach":
                u = singular_direction(model, points[name], q0, tr.weight, tr.sign, tr.hint, tr.axis)
                target = pos0[name]
                start = target + tr.distance * u
                entry["trajectory"]["resolved_start"] = start.tolist()
                entry["trajectory"]["resolved_direction"] = (-u).tolist()
                if tr.speed <= 0:
                    traj = Static(start)
                elif tr.pass_through:
                    traj = Line(start.tolist(), (-u).tolist(), tr.speed, tr.t_start)
                else:
                    traj = Approach(start, target, tr.speed, tr.stop_distance, tr.t_start)
            else:
                target = pos0[name] if name is not None else np.asarray(tr.target, float)
                if (tr.start is None) == (tr.start_offset is None):
                    raise ExperimentConfigError(f"objects.{o.name}.trajectory: give start or start_offset")
                start = np.asarray(tr.start, float) if tr.start is not None else target + np.asarray(tr.start_offset)
                entry["trajectory"]["resolved_start"] = start.tolist()
                traj = Approach(start, target, tr.speed, tr.stop_distance, tr.t_start)
        shape: Sphere | Box | Capsule
        if o.shape == "capsule":
            assert o.length is not None  # required by the schema
            shape = Capsule(o.radius, o.length, o.axis or (0.0, 0.0, 1.0))
        else:
            shape = Sphere(o.radius) if o.shape == "sphere" else Box(o.size or (2 * o.radius,) * 3)
        objects.append(SimObject(o.name, shape, traj))
        resolved.append(entry)
    return objects, resolved


def _supremum(c: ControllerSpec, model, points, robot, cache: dict, body: WholeBody | None = None) -> np.ndarray:
    """sup λ1 per control point, or with ``body`` per link (whole_body.body_lambda_supremum)."""
    samples = c.lam_tar.samples if isinstance(c.lam_tar, LambdaTarget) else LambdaTarget().samples
    key = (robot.name, tuple(points), c.weight, samples, body is not None)
    if key not in cache:
        lo, hi = robot.lower_limits, robot.upper_limits
        if body is not None:
            from invariance.measures.whole_body import body_lambda_supremum
        cache[key] = (lambda_supremum(ControlPointSet(model, points), lo, hi, weight=c.weight, samples=samples)
                      if body is None else body_lambda_supremum(body, lo, hi, weight=c.weight, samples=samples))
    return cache[key]


def _lam_tar(c: ControllerSpec, model, points, robot, cache: dict, body: WholeBody | None = None):
    if isinstance(c.lam_tar, (int, float)):
        return float(c.lam_tar)
    if isinstance(c.lam_tar, list):
        return np.asarray(c.lam_tar, float)
    return c.lam_tar.factor * _supremum(c, model, points, robot, cache, body)


def _mu_threshold(c: ControllerSpec, model, points, robot, cache: dict, body: WholeBody | None = None):
    if isinstance(c.mu_threshold, RelativeThreshold):
        return c.mu_threshold.factor * np.sqrt(_supremum(c, model, points, robot, cache, body))
    return c.mu_threshold


def _invariance_config(c: ControllerSpec, spec: ExperimentSpec, q0, model=None, robot=None,
                       body: WholeBody | None = None) -> dict:
    """The plain dict of :func:`invariance.control.invariance_config.controller_from_config` for an entry:
    the experiment's control points and objects, q_ref = q0, dt, and a preparatory ``lam_tar: {factor,
    samples}`` resolved to factor · sup λ1 per control point (per link with ``body``)."""
    cfg = dict(c.invariance)
    cons = []
    for entry in cfg.get("constraints", []):
        prep = entry.get("preparatory") if isinstance(entry, dict) else None
        if isinstance(prep, dict) and isinstance(prep.get("lam_tar"), dict):
            prep = dict(prep, lam_tar=_prep_lam_tar(prep, spec, model, robot, body).tolist())
            entry = dict(entry, preparatory=prep)
        cons.append(entry)
    if cons:
        cfg["constraints"] = cons
    cfg["points"] = [{"name": p.name, "frame": p.frame, "link": p.link, "offset": list(p.offset)}
                     for p in spec.control_points]
    cfg["n_objects"] = max(1, len(spec.objects))
    nominal = dict(cfg.get("nominal", {}))
    nominal.setdefault("type", "pd")
    if nominal.get("q_ref", "q0") == "q0":
        nominal["q_ref"] = list(q0)
    cfg["nominal"] = nominal
    cfg["controller"] = {"dt": spec.dt, **dict(cfg.get("controller", {}))}  # the sampled rule's control period
    return cfg


def _prep_lam_tar(prep: dict, spec: ExperimentSpec, model, robot, body: WholeBody | None) -> np.ndarray:
    """factor · sup λ1 (the preparatory constraint's weight) per control point, or per link with ``body``
    (:func:`~invariance.measures.whole_body.body_lambda_supremum`); the searches are cached on disk."""
    if model is None or robot is None:
        raise ExperimentConfigError("preparatory lam_tar {factor, samples} needs the robot (model=, robot=)")
    target = LambdaTarget(**prep["lam_tar"])
    weight = prep.get("weight", "kinematic")
    lo, hi = robot.lower_limits, robot.upper_limits
    if body is not None:
        from invariance.measures.whole_body import body_lambda_supremum

        sup = body_lambda_supremum(body, lo, hi, weight=weight, samples=target.samples)
    else:
        pts = [ControlPoint(frame=p.frame, link=p.link, offset=p.offset, name=p.name) for p in spec.control_points]
        sup = lambda_supremum(ControlPointSet(model, pts), lo, hi, weight=weight, samples=target.samples)
    return target.factor * np.asarray(sup, float)


def _nominal(c: ControllerSpec, q0):
    """The nominal task of a controller entry: q̇_t = K (q_goal - q) (``kind: joint``) or none."""
    if c.nominal.kind != "joint":
        return None
    goal = q0 if c.nominal.goal == "q0" else np.asarray(c.nominal.goal, float)
    return joint_space_nominal(goal, c.nominal.gain, c.nominal.max_speed)


def whole_body(c: ControllerSpec, model, robot, spec: ExperimentSpec | None = None) -> WholeBody | None:
    """The links' collision geometry of a ``whole_body: true`` controller entry (None otherwise)."""
    if not c.whole_body:
        return None
    from invariance.measures.whole_body import WholeBody

    return WholeBody.from_robot(robot, model, max_objects=max(1, len(spec.objects) if spec else 1))


def build_controller(c: ControllerSpec, model, points, robot, q0, lam_tar, mu_threshold=None,
                     spec: ExperimentSpec | None = None, body: WholeBody | None = None) -> Controller:
    """The controller an experiment's controller entry describes (any of them implements
    :class:`invariance.control.protocol.Controller`); with ``whole_body: true`` it protects every link
    (``body``, default :func:`whole_body`) instead of the control points."""
    if body is None:
        body = whole_body(c, model, robot, spec)
    if c.type == "invariance":
        from invariance.control.invariance_config import controller_from_config

        if spec is None:  # its control points and objects make the constraint set
            raise ExperimentConfigError(f"controller {c.label!r}: an invariance controller needs the experiment "
                                        "(spec=)")
        try:
            from invariance.control.joint_box import JointLimits

            limits = JointLimits(robot.lower_limits, robot.upper_limits, robot.velocity_limits)
            return controller_from_config(model, _invariance_config(c, spec, q0, model, robot, body), body=body,
                                          limits=limits)
        except (TypeError, ValueError, KeyError) as exc:
            raise ExperimentConfigError(f"controller {c.label!r}: invariance: {exc}") from None
    if c.type == "preparatory":
        if c.potential is None:
            raise ExperimentConfigError(f"controller {c.label!r}: a preparatory controller needs a potential")
        mparams = ManipulabilityParams(potential=c.potential, weight=c.weight, k_p=c.k_p, k=c.k, gamma=c.gamma,
                                       lam_tar=lam_tar, direction=c.direction,
                                       selection=c.selection if c.selection is not None else "translational",
                                       velocity_limits=robot.velocity_limits)
        return ManipulabilityController(model, points, mparams)
    nominal = _nominal(c, q0)
    if c.type in ("velocity_damper", "distance_cbf"):  # the distance-only peers: same points, nominal, limits
        shared = dict(velocity_limits=robot.velocity_limits, max_objects=max(1, len(spec.objects) if spec else 1))
        if c.type == "velocity_damper":
            vd = c.velocity_damper
            return VelocityDamper(model, points, VelocityDamperParams(d_i=vd.d_i, d_s=vd.d_s, xi=vd.xi, rho=vd.rho,
                                                                      rho_linear=vd.rho_linear, **shared), nominal,
                                  body=body)
        cb = c.distance_cbf
        return DistanceCBF(model, points, DistanceCBFParams(d_safe=cb.d_safe, alpha=cb.alpha, rho=cb.rho,
                                                            rho_linear=cb.rho_linear, **shared), nominal, body=body)
    params = HierarchicalParams(potential=c.potential, weight=c.weight, k_r=c.k_r, k_p=c.k_p,
                                v_danger=c.v_danger, v_emergency=c.v_emergency,
                                mu_threshold=(_mu_threshold(c, model, points, robot, {}, body) if mu_threshold is None
                                              else mu_threshold),
                                lam_tar=lam_tar, k=c.k, gamma=c.gamma, velocity_limits=robot.velocity_limits)
    return HierarchicalController(model, points, params, nominal=nominal, body=body)


def simulate(spec: ExperimentSpec, data: dict | None = None, urdf_dir: str | Path | None = None,
             progress: Callable[[str, int, int, float], None] | None = None, *,
             robot=None, model=None, lam_cache: dict | None = None) -> ExperimentResult:
    """Run a safety experiment in memory (``data``: its plain config, default the spec's dump).

    PyBullet loads the robot's URDF export from ``urdf_dir/<robot>.urdf`` (kept and listed in
    ``result.files``; default: a temporary directory, removed after the run).

    ``robot`` and ``model`` (its Pinocchio model), if given, are the assembled ``spec.robot`` at
    ``spec``'s base pose (a caller that runs many experiments on one robot assembles it once), and
    ``lam_cache`` keeps the λ1 suprema between calls (keyed by robot, points, weight, samples)."""
    if urdf_dir is None:
        with tempfile.TemporaryDirectory() as tmp:
            return dataclasses.replace(simulate(spec, data, tmp, progress, robot=robot, model=model,
                                                lam_cache=lam_cache), files=[])
    if data is None:
        data = spec.model_dump(mode="json")
    base = lie.pose(spec.base_xyz, np.radians(spec.base_rpy_deg))
    if robot is None:
        robot = assemble(spec.robot, base_pose=base)
    if model is None:
        model = robot.to_pinocchio()
    urdf = Path(urdf_dir) / f"{slug(robot.name)}.urdf"
    robot.to_urdf(urdf)
    q0 = _q0(spec, robot.dof)
    if np.any(q0 < robot.lower_limits) or np.any(q0 > robot.upper_limits):
        raise ExperimentConfigError("q0 is outside the robot's joint limits")
    points = {p.name: ControlPoint(frame=p.frame, link=p.link, offset=p.offset, name=p.name)
              for p in spec.control_points}
    for p in points.values():
        ControlPointSet(model, [p])  # fail early on unknown frames/links
    lam_cache = {} if lam_cache is None else lam_cache
    metrics, recorders = {}, {}
    resolved = dict(data)
    resolved_controllers = []
    quat = lie.quaternion_from_matrix(base[:3, :3])  # x, y, z, w
    for c in spec.controller_specs():
        body = whole_body(c, model, robot, spec)
        # a whole-body controller without a preparatory potential uses neither: no λ search over its links
        used = body is None or (c.type == "hierarchical" and c.potential is not None)
        lam_tar = _lam_tar(c, model, list(points.values()), robot, lam_cache, body) if used else 1.0
        mu_th = _mu_threshold(c, model, list(points.values()), robot, lam_cache, body) if used else 1.0
        controller = build_controller(c, model, list(points.values()), robot, q0, lam_tar, mu_th, spec, body)
        objects, resolved_objects = _build_objects(spec, model, points, q0)
        entry = c.model_dump()
        entry["lam_tar_resolved"] = np.atleast_1d(lam_tar).tolist() if used else None
        entry["mu_threshold_resolved"] = np.atleast_1d(mu_th).tolist() if used else None
        resolved_controllers.append(entry)
        recorder = Recorder(spec.dt)
        with World(urdf, base_position=base[:3, 3], base_orientation=quat, dt=spec.dt, mode=spec.mode,
                   command=controller.command.value, q0=q0, acceleration_limits=spec.acceleration_limit) as world:
            if spec.mode == "dynamic":
                act = spec.actuation or ActuationSpec()
                JointServo(world, robot, pid_rate=act.pid_rate, bandwidth=act.bandwidth, feedforward=act.feedforward)
            sensor = ObjectSensor(SensorParams(**spec.sensing.model_dump())) if spec.sensing else None
            measurer = Measurer(world, max_distance=spec.max_distance)
            cb = (lambda k, n, t, _l=c.label: progress(_l, k, n, t)) if progress else None
            run_loop(world, objects, controller, spec.duration, recorder, cb, measurer=measurer,
                     progress_every=max(1, int(0.1 / spec.dt)),
                     columns=_point_columns(list(points) if body is None else list(body.names)),
                     sensor=sensor)
        thresholds: dict[str, Any] = {}
        if c.type == "hierarchical":
            thresholds = dict(danger_key="V_r_max", danger_level=c.v_danger, emergency_level=c.v_emergency)
        m = recorder.metrics(**thresholds)
        m.update(_path_metrics(recorder, robot, model))
        metrics[c.label] = m
        recorders[c.label] = recorder
    _deviation_from_first(metrics, recorders)
    resolved["controllers_resolved"] = resolved_controllers
    resolved["objects_resolved"] = resolved_objects if spec.objects else []
    return ExperimentResult(spec, None, metrics, recorders, resolved, files=[urdf])


def _point_columns(names):
    """Name the per-point arrays of a step's recorded info after the control points (mu_cp5,
    V_r_cp2, ..., cp_<name>_x)."""

    def columns(info):
        out = {}
        for k, v in info.items():
            a = v if isinstance(v, np.ndarray) and np.issubdtype(v.dtype, np.number) else None
            if a is not None and a.ndim == 1 and a.size == len(names) and k != "cp_pos":
                for name, x in zip(names, a):
                    out[f"{k}_{name}"] = float(x)
            elif k == "cp_pos":
                for name, p in zip(names, np.asarray(v)):
                    for axis, x in zip("xyz", p):
                        out[f"cp_{name}_{axis}"] = float(x)
            else:
                out[k] = v
        return out

    return columns


def _tool_positions(robot, model, Q: np.ndarray) -> np.ndarray:
    """The tool frame's world position at each row of Q (Pinocchio; the robot's own PoE kinematics
    if the model has no such frame)."""
    import pinocchio as pin

    name = robot.tool_frames[0]
    if model is None or not model.existFrame(name):
        return np.array([robot.tool_pose(q)[:3, 3] for q in Q]).reshape(-1, 3)
    data, fid = model.createData(), model.getFrameId(name)
    out = np.empty((len(Q), 3))
    for i, q in enumerate(Q):
        pin.forwardKinematics(model, data, q)
        out[i] = pin.updateFramePlacement(model, data, fid).translation
    return out


def _path_metrics(recorder: Recorder, robot, model=None) -> dict:
    Q = recorder.matrix("q")
    a = recorder.arrays()
    joint_path = float(np.sum(np.linalg.norm(np.diff(Q, axis=0), axis=1))) if len(Q) > 1 else 0.0
    tool = _tool_positions(robot, model, Q[:: max(1, len(Q) // 500)]) if len(Q) else np.zeros((0, 3))
    tool_path = float(np.sum(np.linalg.norm(np.diff(tool, axis=0), axis=1))) if len(tool) > 1 else 0.0
    out = {"joint_path_length": joint_path, "tool_path_length_approx": tool_path}
    if "tracking_error" in a:  # mode: dynamic
        out["max_tracking_error"] = float(np.max(a["tracking_error"]))
    for key in ("V_r_max",):
        if key in a:
            out[f"max_{key}"] = float(np.nanmax(a[key]))
    if "solve_time" in a:
        st = a["solve_time"][np.isfinite(a["solve_time"])]
        out.update(solve_time_mean=float(st.mean()), solve_time_p99=float(np.percentile(st, 99)))
    return out


def _deviation_from_first(metrics: dict, recorders: dict) -> None:
    """max_t ‖q(t) - q_first(t)‖_∞ against the first controller: how far the runs agree."""
    labels = list(recorders)
    if len(labels) < 2:
        return
    Q0 = recorders[labels[0]].matrix("q")
    for label in labels[1:]:
        Q = recorders[label].matrix("q")
        k = min(len(Q), len(Q0))
        metrics[label][f"max_joint_deviation_from_{slug(labels[0])}"] = float(np.max(np.abs(Q[:k] - Q0[:k])))


