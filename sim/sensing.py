"""What the controllers see of the objects: a sampled, delayed, noisy position sensor.

The world, the recorder and the metrics keep using the truth (the objects' scripted states); only
the controller is given what :class:`ObjectSensor` delivers (``run_loop(..., sensor=)``, the
``sensing:`` entry of an experiment file, :class:`sim.experiment_config.SensingSpec`).

With f the sample rate [Hz], L the latency [s], σ the noise [m] and x(t) an object's true position:

    sample instants     s_k = k / f,                       k = 0, 1, 2, ...  (from the first call on)
    measurement         y_k = x(s_k) + n_k,                 n_k ~ N(0, σ² I₃), independent
    delivery            at s_k + L
    at control time t   k(t) = the newest sample delivered, the largest k with s_k + L <= t
    ``filter: kalman`` (default): every delivered sample updates an
    :class:`invariance.tracking.ObjectTracker` (a constant-velocity Kalman filter told the sensor's σ),
                        position      x̂(t), velocity v̂(t): the tracker's prediction to t (latency
                                      compensated), acceleration 0
                        radius        the object's + κ·σ_x(t), the tracker's position margin (99 %)
    ``filter: difference``: the raw samples,
                        position      x̂(t) = y_k(t)
                        velocity      v̂(t) = (y_k(t) - y_k(t)-1) f     (0 while only y_0 is delivered)
                        acceleration  0
    (the differenced velocity's noise is σ·√2·f: 7 m/s at σ = 5 mm and f = 1 kHz).

the name is the true object's, as are radius and shape without a tracker (with it: grown by the
margin, :func:`grown`). x(s_k) is the truth the world computed at the two control instants
t_n <= s_k <= t_n+1 around s_k, interpolated linearly (exact when s_k is a control instant, e.g.
f dividing 1/dt; otherwise within a·dt²/8 of the true position, ~1e-6 m at a = 10 m/s², dt = 1 ms);
the trajectories themselves are never evaluated out of time order. An
instant within ``EPS`` = 1e-9 s of a control instant counts as reached (s_k and t are floats).

Noise: one generator ``numpy.random.default_rng(seed)`` per sensor; sample k draws a (K, 3)
standard normal block (K objects in the order of the world's objects), so the noise of a run is a
pure function of (seed, rate, the objects); none is drawn when σ = 0.

Before the first delivery (t < L) nothing has been seen: the controller gets no objects (an
empty list), exactly as if the scene were empty. Every controller of :mod:`invariance.control`
takes an empty list (no repulsion, no distance rows; the invariance controller places absent
objects far away, :data:`invariance.constraints.constraint_set.FAR_AWAY`). All objects share the
sensor, so they appear together, at t = L.
"""
from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from invariance.objects import ObjectState
from invariance.tracking import ObjectTracker, TrackerParams

from .world import SimError

EPS = 1e-9  # [s] an instant this close to a control instant counts as reached


@dataclass(frozen=True)
class SensorParams:
    """Sample rate f [Hz] (> 0), latency L [s] (>= 0), noise σ [m] (>= 0) per axis, noise seed;
    ``filter``: ``kalman`` (an :class:`~invariance.tracking.ObjectTracker` with the objects' largest
    acceleration ``accel`` [m/s²] and speed ``max_speed`` [m/s], margin confidence ``confidence``)
    or ``difference`` (the raw samples, differenced)."""

    rate: float = 1000.0
    latency: float = 0.0
    noise: float = 0.0
    seed: int = 0
    filter: str = "kalman"
    accel: float = 10.0
    max_speed: float = 2.0
    confidence: float = 0.99

    def __post_init__(self) -> None:
        if self.filter not in ("kalman", "difference"):
            raise SimError(f"sensor filter={self.filter!r}: must be 'kalman' or 'difference'")
        for name, low, strict in (("rate", 0.0, True), ("latency", 0.0, False), ("noise", 0.0, False)):
            value = getattr(self, name)
            if not (math.isfinite(value) and (value > low if strict else value >= low)):
                raise SimError(f"sensor {name}={value!r}: must be {'positive' if strict else 'non-negative'} "
                               "and finite")


def grown(shape, margin: float):
    """``shape`` (:mod:`sim.objects`) grown by ``margin`` [m]: a sphere's or capsule's radius, a box's
    half extents (a box holding the shape's points within ``margin``); None stays None."""
    if shape is None or margin <= 0.0:
        return shape
    if hasattr(shape, "half_extents"):
        return dataclasses.replace(shape, half_extents=tuple(float(h) + margin for h in shape.half_extents))
    return dataclasses.replace(shape, radius=float(shape.radius) + margin)


class ObjectSensor:
    """The sensor of the module docstring; call :meth:`observe` once per control step, t increasing."""

    def __init__(self, params: SensorParams | None = None, **kwargs) -> None:
        self.params = params if params is not None else SensorParams(**kwargs)
        p = self.params
        self.tracker = (ObjectTracker(TrackerParams(noise=p.noise, accel=p.accel, max_speed=p.max_speed,
                                                    confidence=p.confidence)) if p.filter == "kalman" else None)
        self.reset()

    def reset(self) -> None:
        """Forget every sample (the noise generator restarts from the seed)."""
        self._rng = np.random.default_rng(self.params.seed)
        self._names: tuple[str, ...] | None = None
        self._prev: tuple[float, np.ndarray] | None = None  # (t, true positions (K, 3)) of the last call
        self._next = 0  # index of the next sample to take
        self._pending: deque[tuple[int, np.ndarray]] = deque()  # (k, y_k) taken, not yet delivered
        self._last: tuple[int, np.ndarray] | None = None  # the newest delivered sample
        self._before: np.ndarray | None = None  # the one delivered before it
        self._seen: list[ObjectState] = []
        if self.tracker is not None:
            self.tracker.reset()

    @property
    def delivered(self) -> int | None:
        """Index k of the newest delivered sample (None before the first delivery)."""
        return None if self._last is None else self._last[0]

    def seen_positions(self) -> dict[str, np.ndarray]:
        """The position the controller was last given, per object (NaN before the first delivery)."""
        if self._names is None:
            return {}
        if self._last is None:
            return {n: np.full(3, np.nan) for n in self._names}
        return {n: s.position for n, s in zip(self._names, self._seen)}

    def observe(self, t: float, truth: Mapping[str, ObjectState]) -> list[ObjectState]:
        """The objects as delivered by time t, given the true states at t (see the module docstring)."""
        p = self.params
        names = tuple(truth)
        if self._names is None:
            self._names = names
        elif names != self._names:
            raise SimError(f"sensor: the objects changed from {list(self._names)} to {list(names)}")
        states = list(truth.values())
        X = np.array([s.position for s in states], dtype=float).reshape(-1, 3)
        if self._prev is not None and t < self._prev[0]:
            raise SimError(f"sensor: time went back from {self._prev[0]!r} to {t!r}")
        if self._prev is None:  # the sensor starts with the first call: its first sample is the first s_k >= t
            self._next = max(0, math.ceil((t - EPS) * p.rate))
        # take every sample s_k <= t: the truth interpolated between the last call and this one
        while self._next / p.rate <= t + EPS:
            s = self._next / p.rate
            if self._prev is None or t - self._prev[0] <= EPS or s >= t:
                x = X.copy()
            else:
                t0, X0 = self._prev
                w = max(0.0, (s - t0) / (t - t0))
                x = X0 + w * (X - X0)
            if p.noise > 0.0:
                x = x + p.noise * self._rng.standard_normal(x.shape)
            self._pending.append((self._next, x))
            self._next += 1
        self._prev = (t, X)
        # deliver every sample with s_k + L <= t
        new = False
        while self._pending and self._pending[0][0] / p.rate + p.latency <= t + EPS:
            k, y = self._pending.popleft()
            self._before = None if self._last is None else self._last[1]  # y_k-1: samples come in order
            self._last = (k, y)
            if self.tracker is not None:
                self.tracker.update(k / p.rate, y)
            new = True
        if self.tracker is not None:
            if self._last is None:
                return []
            x, v, margin = self.tracker.predict(t)
            self._seen = [ObjectState(x[i], v[i], radius=s.radius + margin, shape=grown(s.shape, margin), name=s.name)
                          for i, s in enumerate(states)]
            return list(self._seen)
        if new:
            assert self._last is not None
            y = self._last[1]
            v = (y - self._before) * p.rate if self._before is not None else np.zeros_like(y)
            self._seen = [ObjectState(y[i], v[i], radius=s.radius, shape=s.shape, name=s.name)
                          for i, s in enumerate(states)]
        return list(self._seen)
