"""The arm's geometry a sweep draws scenarios from: the robot, its skeleton, distances to it,
near-singular configurations.

- :func:`robot_model`: a robot name's assembly and Pinocchio model, once per process;

- :func:`skeleton`: the segments between consecutive joint origins (and from the last joint to
  the tool frames) at q, a cheap stand-in for the collision shapes (an object that starts farther
  than radius + margin from every segment starts clear of the arm when the margin exceeds the
  links' radii);
- :func:`distance_to_segments`: the distance of a point to a set of segments;
- :func:`point_on_skeleton`: a random point on the skeleton, segments weighted by their length;
- :func:`near_singular`: starting from q, each joint that moves a control point is scanned over
  its range in turn (the others held) to minimise σ_min of the point's translational Jacobian
  J_v (3 x n), then refined on finer grids around the result; that gives the stretched elbow or
  the aligned wrist of any serial arm.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
import pinocchio as pin

from invariance.measures.control_points import ControlPointSet


def config_key() -> tuple[str, ...]:
    """The configuration directories in force (robot names resolve against them)."""
    from modules.config_paths import config_dirs

    return tuple(str(d) for d in config_dirs())


@lru_cache(maxsize=32)
def _robot_model(name: str, key: tuple[str, ...]):
    from modules import assemble

    robot = assemble(name)
    return robot, robot.to_pinocchio()


def robot_model(name: str):
    """``(robot, pinocchio model)`` of a robot name at the identity base pose, assembled once per
    process (and per set of configuration directories)."""
    return _robot_model(name, config_key())


def skeleton(model, q: np.ndarray, tool_frames=("tool",), base: bool = True) -> np.ndarray:
    """(S, 2, 3) segments between each joint's origin and its parent's (the base origin for the
    first), and from a tool frame's joint to the frame, at q (world frame). ``base=False`` leaves
    out the segments from the base to the first joints (they never move: a path aimed there is
    one no controller can avoid)."""
    data = model.createData()
    pin.forwardKinematics(model, data, np.asarray(q, float))
    pin.updateFramePlacements(model, data)
    segs = [(data.oMi[int(model.parents[i])].translation.copy(), data.oMi[i].translation.copy())
            for i in range(1, model.njoints) if base or int(model.parents[i]) != 0]
    for name in tool_frames:
        if model.existFrame(name):
            fid = model.getFrameId(name)
            segs.append((data.oMi[int(model.frames[fid].parentJoint)].translation.copy(),
                         data.oMf[fid].translation.copy()))
    return np.array(segs, float).reshape(-1, 2, 3)


def distance_to_segments(p: np.ndarray, segments: np.ndarray) -> float:
    """Smallest distance from point p (3,) to the segments (S, 2, 3)."""
    a, b = segments[:, 0], segments[:, 1]
    ab = b - a
    den = np.einsum("ij,ij->i", ab, ab)
    t = np.where(den > 0, np.einsum("ij,ij->i", np.asarray(p, float) - a, ab) / np.where(den > 0, den, 1.0), 0.0)
    closest = a + np.clip(t, 0.0, 1.0)[:, None] * ab
    return float(np.min(np.linalg.norm(closest - p, axis=1)))


def point_on_skeleton(segments: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A point drawn on the skeleton: a segment with probability ∝ its length, uniform along it."""
    lengths = np.linalg.norm(segments[:, 1] - segments[:, 0], axis=1)
    s = int(rng.choice(len(segments), p=lengths / lengths.sum()))
    t = float(rng.random())
    return segments[s, 0] + t * (segments[s, 1] - segments[s, 0])


def unit_vector(rng: np.random.Generator) -> np.ndarray:
    """A direction drawn uniformly on the unit sphere."""
    v = rng.normal(size=3)
    while np.linalg.norm(v) < 1e-9:
        v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def perpendicular(d: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A unit vector perpendicular to the unit vector d, drawn uniformly on that circle."""
    while True:
        v = unit_vector(rng)
        v = v - (v @ d) * d
        if np.linalg.norm(v) > 1e-6:
            return v / np.linalg.norm(v)


def sigma_min(cps: ControlPointSet, q: np.ndarray, point: int = 0) -> float:
    """Smallest singular value of the translational Jacobian J_v (3 x n) of control point `point`."""
    J = cps.kinematics(q).jacobians[point, 3:]
    return float(np.linalg.svd(J, compute_uv=False)[-1])


def near_singular(cps: ControlPointSet, q: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                  steps: int = 72, point: int = 0, passes: int = 3) -> np.ndarray:
    """q with each joint that moves control point `point` set in turn (joint 1 first) to the value
    of a ``steps``-point grid over its limits that minimises σ_min(J_v); then ``passes - 1`` more
    rounds over the joints, each on a grid of 25 points spanning two cells of the previous one
    around the current value (coordinate descent, module docstring)."""
    q = np.array(q, float)
    moving = np.flatnonzero(cps.support[point] > 0)
    half = None
    for _ in range(passes):
        for j in moving:
            if half is None:
                grid = np.linspace(lower[j], upper[j], steps)
            else:
                grid = np.clip(np.linspace(q[j] - half[j], q[j] + half[j], 25), lower[j], upper[j])
            values = []
            for g in grid:
                q[j] = g
                values.append(sigma_min(cps, q, point))
            q[j] = grid[int(np.argmin(values))]
        half = (upper - lower) / (steps - 1) if half is None else half / 12
    return q
