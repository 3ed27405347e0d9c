"""Ground-truth measurements of a :class:`~sim.world.World` at the current step.

- Joint state q, dq (the world's float64 state).
- Control points: world positions (and velocities) of points given in the **URDF link frame**
  of a link (``getLinkState(..., computeForwardKinematics=1)`` items 4-5; not the COM frame).
  PyBullet's link poses carry ~1e-7 m of single-precision rounding.
- For each object, the true minimum signed distance between the robot's collision geometry (all
  links) and the object, from ``getClosestPoints(robot, object, max_distance)``: the closest pair
  (points on the robot and on the object, the robot link) is reported; negative = penetration
  depth; +inf (with NaN points) if nothing is within ``max_distance``.
- Contact: distance <= ``contact_distance`` (default 0).

Accuracy (measured in tests/sim/test_measurements.py): sphere-sphere distances are exact to
PyBullet's pose rounding (~1e-7 m). Boxes and cylinders get Bullet's URDF collision margin of
1 mm as rounded edges: distances to their faces are exact to ~1e-6 m, but near an edge or corner
PyBullet over-estimates the distance by up to 1 mm·(√2-1) ≈ 0.41 mm (edge) or 1 mm·(√3-1) ≈
0.73 mm (box corner), so a contact at an edge is only seen once it is that deep.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from .bullet import pb
from .world import SimError, World


@dataclass(frozen=True)
class ControlPoint:
    """A point fixed in a link, given in the link's URDF frame."""

    link: str
    offset: tuple[float, ...] = (0.0, 0.0, 0.0)  # x, y, z


@dataclass(frozen=True)
class Distance:
    """Closest pair between the robot and one object."""

    distance: float  # signed [m]; +inf if farther than max_distance
    on_robot: np.ndarray  # (3,) world point on the robot (NaN if none)
    on_object: np.ndarray  # (3,) world point on the object (NaN if none)
    link: str | None  # robot link carrying the closest point
    contact: bool


@dataclass(frozen=True)
class Measurement:
    """Everything measured at one step."""

    t: float
    q: np.ndarray
    dq: np.ndarray
    points: dict[str, np.ndarray] = field(default_factory=dict)
    point_velocities: dict[str, np.ndarray] = field(default_factory=dict)
    distances: dict[str, Distance] = field(default_factory=dict)

    @property
    def min_distance(self) -> float:
        """Smallest distance over all objects (+inf without objects)."""
        return min((d.distance for d in self.distances.values()), default=np.inf)

    @property
    def contact(self) -> bool:
        """Whether any object touches or penetrates the robot."""
        return any(d.contact for d in self.distances.values())


def _as_point(p) -> ControlPoint:
    if isinstance(p, ControlPoint):
        return p
    if isinstance(p, str):
        return ControlPoint(p)
    link, offset = p
    return ControlPoint(link, tuple(float(x) for x in offset))


class Measurer:
    """Measures a world: control points (name -> ControlPoint, link name, or (link, offset))."""

    def __init__(self, world: World, points: Mapping[str, ControlPoint | str | tuple] | None = None,
                 *, max_distance: float = 1.0, contact_distance: float = 0.0,
                 point_velocities: bool = False) -> None:
        if not max_distance > 0:
            raise SimError(f"max_distance={max_distance!r}: must be positive")
        self.world = world
        self.points = {name: _as_point(p) for name, p in (points or {}).items()}
        for name, p in self.points.items():
            world.link_index(p.link)  # fail early on a wrong link name
        self._links = sorted({p.link for p in self.points.values()})
        self._link_rows = [self._links.index(p.link) for p in self.points.values()]
        self._offsets = [np.asarray(p.offset, dtype=float) for p in self.points.values()]
        self.max_distance = float(max_distance)
        self.contact_distance = float(contact_distance)
        self.point_velocities = point_velocities
        self._link_names = {idx: name for name, idx in ((n, world.link_index(n)) for n in world.link_names)}

    def distance(self, name: str) -> Distance:
        """Closest pair between the robot and the object ``name`` (see the module docstring)."""
        w = self.world
        pts = pb.getClosestPoints(w.robot, w.body_id(name), self.max_distance, physicsClientId=w.client)
        if not pts:
            nan = np.full(3, np.nan)
            return Distance(np.inf, nan, nan.copy(), None, False)
        best = min(pts, key=lambda c: c[8])
        d = float(best[8])
        return Distance(d, np.array(best[5]), np.array(best[6]), self._link_names.get(best[3]),
                        d <= self.contact_distance)

    def measure(self) -> Measurement:
        """Measure the world at its current state."""
        w = self.world
        points = {}
        if self.points:
            pos, rot = w.link_poses(self._links)
            for (n, p), k, off in zip(self.points.items(), self._link_rows, self._offsets):
                points[n] = pos[k] + rot[k] @ off
        vels = {n: w.point_velocity(p.link, p.offset) for n, p in self.points.items()} \
            if self.point_velocities else {}
        dists = {name: self.distance(name) for name in w.objects}
        return Measurement(w.time, w.q, w.dq, points, vels, dists)

