"""Scenario k of a sweep: an ordinary safety experiment (plain data) and its slice labels.

:func:`scenario` is a pure function of (sweep, k): every draw comes, in a fixed order, from
``numpy.random.default_rng([seed, k])``, so scenario k is the same on any machine, worker or run,
alone (``invariance sweep SWEEP --only k``) or written out as an experiment file
(``--export k FILE.yaml``; ``invariance run FILE.yaml`` runs it identically).

The draws (:mod:`sim.sweep_config` for the axes):

1. the robot (by weight), the approach kind (by weight), the speed, the object count, whether the
   start is near-singular;
2. the start: q0 uniform within the joint limits (within ±180°) and a focus control point (for a
   near-singular start, one whose J_v has full rank at that q0); near-singular starts are moved by
   :func:`sim.sweep_geometry.near_singular` for the focus point, then perturbed by
   N(0, perturb_deg) per joint (clipped to the limits);
3. per object: radius, start distance D and the path of its kind, all at the scenario's speed:

   - ``singular``: ``singular_approach`` of a control point (the focus point for the first object)
     along its singular direction (random sign), from D;
   - ``point``: ``approach`` toward a control point from D along a random direction;
   - ``link``: ``approach`` toward a random point of the arm's skeleton (:func:`skeleton`, without
     the base segments that never move) from D;
   - ``crossing``: a ``line`` through a point within ``miss`` of that skeleton, from D before it;
   - ``waypoints``: a smooth ``waypoints`` path from D before a point within ``miss`` of that
     skeleton, through it, and D on along a bent direction;

   an object whose start is within radius + margin of the skeleton is drawn again (up to 20
   times), then the whole start is drawn again (up to 50 times);
4. sensing (a share ideal, else rate, latency, noise, a seed) and actuation (kinematic or dynamic),
   if the sweep has those axes.

The scenario runs until its last object arrives (D / speed) plus ``after_arrival``, at most the
base duration.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from invariance.measures.control_points import ControlPoint, ControlPointSet

from .sweep_config import Sweep
from .sweep_geometry import (
    config_key,
    distance_to_segments,
    near_singular,
    perpendicular,
    point_on_skeleton,
    robot_model,
    sigma_min,
    skeleton,
    unit_vector,
)

OBJECT_TRIES = 20
START_TRIES = 50


class ScenarioError(ValueError):
    """A scenario could not be drawn (e.g. no clear start within the tries)."""


@dataclass(frozen=True)
class Scenario:
    """Scenario ``k``: its experiment (plain data, as an experiment file holds it) and slice labels."""

    k: int
    data: dict
    labels: dict


@lru_cache(maxsize=64)
def _point_set(name: str, points: tuple[ControlPoint, ...], key: tuple[str, ...]) -> ControlPointSet:
    return ControlPointSet(robot_model(name)[1], list(points), compiled=False)


def control_points(sweep: Sweep) -> tuple[ControlPoint, ...]:
    """The base's control points as :class:`ControlPoint`."""
    return tuple(ControlPoint(frame=p.get("frame"), link=p.get("link"), offset=tuple(p.get("offset", (0, 0, 0))),
                              name=p["name"]) for p in sweep.spec.base.control_points)


def _pick(rng: np.random.Generator, weights: dict) -> str:
    """A name of a sweep file's weighted axis: its names in sorted order, so that the draw does not
    depend on the order of the keys in the file (the workers get the sweep as JSON with sorted keys)."""
    names = sorted(weights)
    return _choice(rng, names, [weights[n] for n in names])


def _choice(rng: np.random.Generator, names: list[str], weights: list[float]) -> str:
    w = np.array(weights, float)
    return names[int(rng.choice(len(names), p=w / w.sum()))]


def _uniform(rng: np.random.Generator, lo_hi) -> float:
    lo, hi = lo_hi
    return float(lo + (hi - lo) * rng.random())


def _r(x, digits: int = 6):
    return [round(float(v), digits) for v in np.atleast_1d(x)]


def scenario(sweep: Sweep, k: int) -> Scenario:
    """Scenario ``k`` of ``sweep`` (module docstring); :class:`ScenarioError` if no clear start is found."""
    spec = sweep.spec
    if not 0 <= k < spec.scenarios:
        raise ScenarioError(f"scenario {k}: the sweep has scenarios 0..{spec.scenarios - 1}")
    axes = spec.axes
    rng = np.random.default_rng([spec.seed, k])
    robot_name = _pick(rng, axes.robots)
    kind = _pick(rng, axes.approach.kinds)
    speed = _uniform(rng, axes.approach.speed)
    lo_n, hi_n = axes.objects.count
    n_objects = int(rng.integers(lo_n, hi_n + 1))
    near = bool(rng.random() < axes.start.near_singular)
    robot, model = robot_model(robot_name)
    points = control_points(sweep)
    cps = _point_set(robot_name, points, config_key())
    lower = np.maximum(robot.lower_limits, -np.pi)
    upper = np.minimum(robot.upper_limits, np.pi)
    for _ in range(START_TRIES):
        q0 = lower + (upper - lower) * rng.random(robot.dof)
        candidates = list(range(len(points)))
        if near:  # a point whose J_v has full rank somewhere (not one on a joint axis that J_v never spans)
            candidates = [p for p in candidates if sigma_min(cps, q0, p) > 1e-6] or candidates
        focus = candidates[int(rng.integers(len(candidates)))]
        if near:
            single = _point_set(robot_name, (points[focus],), config_key())
            q0 = near_singular(single, q0, lower, upper, axes.start.scan_steps)
            q0 = np.clip(q0 + np.radians(axes.start.perturb_deg) * rng.normal(size=robot.dof), lower, upper)
        q0 = np.clip(np.round(q0, 9), np.ceil(lower * 1e9) / 1e9, np.floor(upper * 1e9) / 1e9)  # within limits
        segments = skeleton(model, q0, robot.tool_frames)
        moving = skeleton(model, q0, robot.tool_frames, base=False)
        positions = cps.kinematics(q0).positions
        objects = []
        for i in range(n_objects):
            obj = _draw_object(rng, sweep, kind, speed, i, focus, points, model, q0, positions, segments, moving)
            if obj is None:
                break
            objects.append(obj)
        if len(objects) == n_objects:
            break
    else:
        raise ScenarioError(f"scenario {k}: no start clear of the arm in {START_TRIES} draws "
                            f"(robot {robot_name}, {kind}; lower axes.objects.margin or raise axes.approach.distance)")
    arrival = max(o.pop("_arrival") for o in objects)
    base = spec.base
    duration = max(base.dt, round(min(base.duration, arrival + base.after_arrival), 3))
    data: dict[str, Any] = {
        "name": f"{spec.name}_{k}",
        "description": f"scenario {k} of sweep {spec.name} (seed {spec.seed}): {robot_name}, {kind} approach at "
                       f"{speed:.3f} m/s, {n_objects} object(s), {'near-singular' if near else 'uniform'} start",
        "robot": robot_name,
        "q0": q0.tolist(),
        "duration": duration,
        "dt": base.dt,
        "mode": "kinematic",
        "max_distance": base.max_distance,
        "control_points": [dict(p) for p in base.control_points],
        "focus_point": points[focus].name,
        "objects": objects,
        "controller_defaults": dict(base.controller_defaults),
        "controllers": [dict(c) for c in spec.controller_entries()],
        "plots": ["distance"],
    }
    labels: dict[str, Any] = {
        "robot": robot_name, "approach": kind, "speed": round(speed, 6), "speed_band": spec.speed_band(speed),
        "near_singular": near, "sigma_min": round(sigma_min(cps, q0, focus), 9), "focus_point": points[focus].name,
        "n_objects": n_objects, "radius": objects[0]["radius"], "duration": duration,
    }
    labels.update(_sensing(rng, sweep, data))
    labels.update(_actuation(rng, sweep, data))
    return Scenario(k, data, labels)


def _sensing(rng: np.random.Generator, sweep: Sweep, data: dict) -> dict:
    axis = sweep.spec.axes.sensing
    if axis is None or rng.random() < axis.ideal:
        return {"sensing": "ideal", "sensing_rate": None, "sensing_latency": None, "sensing_noise": None}
    sensing = {"rate": round(_uniform(rng, axis.rate), 3), "latency": round(_uniform(rng, axis.latency), 6),
               "noise": round(_uniform(rng, axis.noise), 6), "seed": int(rng.integers(2**31 - 1))}
    data["sensing"] = sensing
    return {"sensing": "sensed", "sensing_rate": sensing["rate"], "sensing_latency": sensing["latency"],
            "sensing_noise": sensing["noise"]}


def _actuation(rng: np.random.Generator, sweep: Sweep, data: dict) -> dict:
    axis = sweep.spec.axes.actuation
    if axis is None:
        return {"mode": "kinematic"}
    mode = _choice(rng, ["kinematic", "dynamic"], [axis.kinematic, axis.dynamic])
    data["mode"] = mode
    if axis.acceleration_limit is not None:
        data["acceleration_limit"] = axis.acceleration_limit
    if mode == "dynamic":
        data["actuation"] = {"pid_rate": axis.pid_rate, "bandwidth": axis.bandwidth}
    return {"mode": mode}


def _draw_object(rng, sweep: Sweep, kind: str, speed: float, i: int, focus: int, points, model, q0,
                 positions, segments, moving) -> dict | None:
    """Object i of the scenario (module docstring, step 3), or None if no clear start was drawn."""
    from .runner import singular_direction

    axes = sweep.spec.axes
    for _ in range(OBJECT_TRIES):
        radius = round(_uniform(rng, axes.objects.radius), 4)
        D = _uniform(rng, axes.approach.distance)
        cp = focus if i == 0 else int(rng.integers(len(points)))
        if kind == "singular":
            sign = 1 if rng.random() < 0.5 else -1
            u = singular_direction(model, points[cp], q0, "kinematic", sign, None)
            start = positions[cp] + D * u
            traj: dict = {"kind": "singular_approach", "point": points[cp].name, "distance": round(D, 6),
                          "speed": round(speed, 6), "sign": sign}
        elif kind == "point":
            offset = np.array(_r(D * unit_vector(rng)))
            start = positions[cp] + offset
            traj = {"kind": "approach", "target": points[cp].name, "start_offset": offset.tolist(),
                    "speed": round(speed, 6)}
        elif kind == "link":
            target = np.array(_r(point_on_skeleton(moving, rng)))
            start = np.array(_r(target + D * unit_vector(rng)))
            traj = {"kind": "approach", "target": target.tolist(), "start": start.tolist(), "speed": round(speed, 6)}
        else:  # crossing, waypoints: a path within `miss` of the skeleton
            d = unit_vector(rng)
            near_point = point_on_skeleton(moving, rng) + _uniform(rng, axes.approach.miss) * perpendicular(d, rng)
            start = np.array(_r(near_point - D * d))
            if kind == "crossing":
                traj = {"kind": "line", "start": start.tolist(), "direction": _r(d), "speed": round(speed, 6)}
            else:
                bent = d + 0.6 * unit_vector(rng)
                end = near_point + D * bent / np.linalg.norm(bent)
                traj = {"kind": "waypoints", "points": [start.tolist(), _r(near_point), _r(end)],
                        "speed": round(speed, 6), "smooth": True}
        if distance_to_segments(start, segments) > radius + axes.objects.margin:
            return {"name": f"ball{i}", "radius": radius, "trajectory": traj, "_arrival": D / speed}
    return None

