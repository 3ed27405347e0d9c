"""Objects (spheres, boxes, capsules) and their scripted trajectories.

A trajectory gives, at time t, the object's position, velocity and acceleration (a
:class:`~invariance.objects.ObjectState`): exactly what a controller is allowed to know about the object. The
world (:meth:`sim.world.World.place_objects`) moves the PyBullet body accordingly; the bodies are
massless and, by default, do not collide physically with the robot.

Trajectories (all times in seconds, ``t_start`` delays the motion, the object waits at its start
before):

- :class:`Static`: a fixed point.
- :class:`Line`: from ``start`` along ``direction`` at ``speed``, optionally stopping at ``t_end``.
- :class:`Approach`: from ``start`` toward a target at ``speed``, stopping ``stop_distance`` from
  it. The target is a world point (closed form) or a callable ``target(t)`` returning a position,
  or ``(position, velocity)``, e.g. a control point on the robot. A moving target is pursued:
  the position is integrated step by step with the direction of the previous sample (explicit
  Euler over the sampling intervals), so samples must come at non-decreasing times (call
  :meth:`Approach.reset` to start again). The velocity is ``speed * u`` with u the unit vector to
  the target, and the acceleration its exact derivative ``speed / |d| (I - u uᵀ) (ġ - v)``; ġ is
  the target velocity when the callable returns it, else a backward difference of its samples.
- :class:`Waypoints`: through the given points at ``speed``: piecewise linear (constant speed on
  each segment, zero acceleration, velocity jumps at the waypoints) or ``smooth=True``: a C²
  cubic spline through the waypoints at the times the linear path would reach them, with zero
  velocity at both ends (so its speed only approximates ``speed``). Holds the last point after.

Velocity jumps (start/stop of :class:`Line`, :class:`Approach`, corners of piecewise-linear
:class:`Waypoints`) are impulses in acceleration; the acceleration reported there is 0.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Protocol, Sequence, Union

import numpy as np
from scipy.interpolate import CubicSpline

from invariance.objects import ObjectState
from modules import lie


def _vec3(x, name: str) -> np.ndarray:
    a = np.asarray(x, dtype=float).reshape(-1)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name}={x!r}: expected 3 finite numbers")
    return a


def _positive(x: float, name: str) -> float:
    if not x > 0:
        raise ValueError(f"{name}={x!r}: must be positive")
    return float(x)


# ---------------------------------------------------------------------------- shapes
@dataclass(frozen=True)
class Sphere:
    """A sphere of the given radius [m], centred on the object position."""

    radius: float

    def __post_init__(self) -> None:
        _positive(self.radius, "radius")


@dataclass(frozen=True)
class Box:
    """A box with the given half extents [m], centred on the object position."""

    half_extents: tuple[float, float, float]

    def __post_init__(self) -> None:
        he = tuple(float(v) for v in self.half_extents)
        if len(he) != 3 or min(he) <= 0:
            raise ValueError(f"half_extents={self.half_extents!r}: expected 3 positive numbers")
        object.__setattr__(self, "half_extents", he)


@dataclass(frozen=True)
class Capsule:
    """A capsule (e.g. a forearm): the points within ``radius`` [m] of a segment of ``length`` [m] along
    the unit ``axis`` (world frame), centred on the object position."""

    radius: float
    length: float
    axis: tuple[float, float, float] = (0.0, 0.0, 1.0)

    def __post_init__(self) -> None:
        _positive(self.radius, "radius")
        _positive(self.length, "length")
        a = _vec3(self.axis, "axis")
        n = float(np.linalg.norm(a))
        if n == 0:
            raise ValueError("axis: must be non-zero")
        object.__setattr__(self, "axis", tuple(float(v) for v in a / n))


Shape = Union[Sphere, Box, Capsule]


# ---------------------------------------------------------------------------- states
class Trajectory(Protocol):
    """Anything with ``state(t) -> ObjectState``: a scripted object motion."""

    def state(self, t: float) -> ObjectState:
        """Position, velocity and acceleration of the object at time t."""
        ...


def _state(p, v=None, a=None) -> ObjectState:
    z = np.zeros(3)
    return ObjectState(np.array(p, dtype=float), z.copy() if v is None else np.array(v, dtype=float),
                           z.copy() if a is None else np.array(a, dtype=float))


# ---------------------------------------------------------------------------- trajectories
@dataclass(frozen=True)
class Static:
    """An object at rest at ``position``."""

    position: Sequence[float]

    def state(self, t: float) -> ObjectState:
        """The object at rest at ``position`` (any t)."""
        return _state(_vec3(self.position, "position"))


@dataclass(frozen=True)
class Line:
    """p(t) = start + speed * (t - t_start) * direction/|direction| for t_start <= t <= t_end."""

    start: Sequence[float]
    direction: Sequence[float]
    speed: float
    t_start: float = 0.0
    t_end: float | None = None

    def state(self, t: float) -> ObjectState:
        """Position and velocity on the line at t (at rest before t_start and after t_end)."""
        p0, d = _vec3(self.start, "start"), _vec3(self.direction, "direction")
        n = np.linalg.norm(d)
        if n == 0:
            raise ValueError("direction: must be non-zero")
        v = self.speed * d / n
        t_end = np.inf if self.t_end is None else self.t_end
        tau = float(np.clip(t, self.t_start, t_end)) - self.t_start
        moving = self.t_start <= t < t_end
        return _state(p0 + v * tau, v if moving else None)


TargetFn = Callable[[float], Union[Sequence[float], tuple]]


@dataclass
class Approach:
    """Move from ``start`` toward a target at ``speed`` until ``stop_distance`` from it.

    ``target`` is a fixed point (3 numbers) or a callable ``target(t)`` returning the target
    position, or a tuple ``(position, velocity)``. See the module docstring for the pursuit rule.
    """

    start: Sequence[float] | np.ndarray
    target: Union[Sequence[float], np.ndarray, TargetFn]
    speed: float
    stop_distance: float = 0.0
    t_start: float = 0.0
    _p: np.ndarray | None = field(default=None, init=False, repr=False)
    _t: float | None = field(default=None, init=False, repr=False)
    _g: np.ndarray | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        _positive(self.speed, "speed")
        if self.stop_distance < 0:
            raise ValueError(f"stop_distance={self.stop_distance!r}: must be >= 0")

    def reset(self) -> None:
        """Forget the pursuit history (moving targets)."""
        self._p = self._t = self._g = None

    def _target(self, t: float) -> tuple[np.ndarray, np.ndarray | None]:
        if not callable(self.target):
            return _vec3(self.target, "target"), np.zeros(3)
        out = self.target(t)
        if isinstance(out, tuple) and len(out) == 2:
            return _vec3(out[0], "target position"), _vec3(out[1], "target velocity")
        return _vec3(out, "target position"), None

    def _motion(self, p: np.ndarray, g: np.ndarray, g_dot: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d = g - p
        n = float(np.linalg.norm(d))
        if n <= self.stop_distance or n == 0.0:
            return np.zeros(3), np.zeros(3)
        u = d / n
        v = self.speed * u
        a = self.speed / n * (g_dot - v - u * (u @ (g_dot - v)))
        return v, a

    def state(self, t: float) -> ObjectState:
        """Position, velocity and acceleration of the approach at t (closed form or pursuit, module docstring)."""
        if not callable(self.target):
            return self._static_state(t)
        return self._pursuit_state(t)

    def _static_state(self, t: float) -> ObjectState:
        p0, g = _vec3(self.start, "start"), _vec3(self.target, "target")
        d = g - p0
        n = float(np.linalg.norm(d))
        travel = max(n - self.stop_distance, 0.0)
        s = min(self.speed * max(t - self.t_start, 0.0), travel)
        u = d / n if n > 0 else np.zeros(3)
        moving = t >= self.t_start and s < travel
        return _state(p0 + s * u, self.speed * u if moving else None)

    def _pursuit_state(self, t: float) -> ObjectState:
        g, g_dot = self._target(t)
        if self._p is None:
            self._p, self._t = _vec3(self.start, "start"), float(t)
        assert self._t is not None  # set together with _p
        if t < self._t:
            raise ValueError(f"Approach with a moving target sampled backwards in time "
                             f"(t={t} < {self._t}); call reset() first")
        elif t > self._t:
            h = t - self._t
            if self._t >= self.t_start:
                d = self._g - self._p
                n = float(np.linalg.norm(d))
                step = min(self.speed * h, max(n - self.stop_distance, 0.0))
                if n > 0:
                    self._p = self._p + step * d / n
            if g_dot is None:
                g_dot = (g - self._g) / h
            self._t = float(t)
        if g_dot is None:
            g_dot = np.zeros(3)
        self._g = g
        if t < self.t_start:
            return _state(self._p)
        v, a = self._motion(self._p, g, g_dot)
        return _state(self._p, v, a)


@dataclass(frozen=True)
class Waypoints:
    """Through ``points`` (N x 3, N >= 2) at ``speed``: piecewise linear, or a C² spline if ``smooth``."""

    points: Sequence[Sequence[float]]
    speed: float
    smooth: bool = False
    t_start: float = 0.0
    # derived in __post_init__ (not arguments, not compared); _spline only when smooth
    _pts: np.ndarray = field(init=False, repr=False, compare=False)
    _times: np.ndarray = field(init=False, repr=False, compare=False)
    _spline: CubicSpline = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        pts = np.asarray(self.points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or pts.shape[0] < 2:
            raise ValueError(f"points: expected N >= 2 points of 3 coordinates, got shape {pts.shape}")
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        if np.any(seg == 0):
            raise ValueError(f"points: consecutive waypoints {int(np.argmin(seg))} and "
                             f"{int(np.argmin(seg)) + 1} coincide")
        _positive(self.speed, "speed")
        times = np.concatenate([[0.0], np.cumsum(seg) / self.speed])
        object.__setattr__(self, "_pts", pts)
        object.__setattr__(self, "_times", times)
        if self.smooth:
            object.__setattr__(self, "_spline", CubicSpline(times, pts, bc_type="clamped"))

    @property
    def duration(self) -> float:
        """Time from t_start to the last waypoint."""
        return float(self._times[-1])

    def state(self, t: float) -> ObjectState:
        """Position, velocity and acceleration along the waypoints at t (at rest before and after)."""
        tau = t - self.t_start
        times, pts = self._times, self._pts
        if tau <= 0.0:
            return _state(pts[0])
        if tau >= times[-1]:
            return _state(pts[-1])
        if self.smooth:
            sp = self._spline
            return _state(sp(tau), sp(tau, 1), sp(tau, 2))
        k = int(np.searchsorted(times, tau, side="right")) - 1
        v = (pts[k + 1] - pts[k]) / (times[k + 1] - times[k])
        return _state(pts[k] + v * (tau - times[k]), v)


# ---------------------------------------------------------------------------- objects
@dataclass(frozen=True)
class SimObject:
    """A named object: a shape following a trajectory (orientation fixed, quaternion x, y, z, w; a
    capsule's orientation is its axis: the rotation taking z to it, whatever ``orientation`` says)."""

    name: str
    shape: Shape
    trajectory: Trajectory
    color: tuple[float, float, float, float] = (0.9, 0.2, 0.2, 0.7)
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)

    def __post_init__(self) -> None:
        if isinstance(self.shape, Capsule):
            from invariance.measures.body_geometry import rotation_z_to  # (coal only where capsules are used)

            R = rotation_z_to(np.asarray(self.shape.axis, float))
            object.__setattr__(self, "orientation", tuple(float(v) for v in lie.quaternion_from_matrix(R)))

    @property
    def radius(self) -> float:
        """Radius of the sphere bounding the shape [m]."""
        if isinstance(self.shape, Sphere):
            return self.shape.radius
        if isinstance(self.shape, Capsule):
            return self.shape.radius + 0.5 * self.shape.length
        return float(np.linalg.norm(self.shape.half_extents))

    def state(self, t: float) -> ObjectState:
        """The trajectory's state at t, with this object's name, shape and bounding radius."""
        s = self.trajectory.state(t)
        return ObjectState(s.position, s.velocity, s.acceleration, radius=self.radius, shape=self.shape,
                           name=self.name)
