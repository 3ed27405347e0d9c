"""Object tracking: position samples of a sensor -> the object states a controller should use.

A sensor delivers an object's position sampled at rate f, L seconds late, with noise σ per axis.
Differencing two samples gives a velocity whose noise is σ·√2·f (7 m/s at σ = 5 mm, f = 1 kHz):
the velocity-dependent constraints then react to noise, not to the object. :class:`ObjectTracker`
is the standard remedy, a constant-velocity Kalman filter per object and axis (Bar-Shalom, Li,
Kirubarajan, *Estimation with Applications to Tracking and Navigation*, 2001, sec. 6.3.3: the
discrete white-noise acceleration model), with the prediction to the control instant as latency
compensation and a position margin that follows from the stated noise, rate, latency and the
objects' largest acceleration:

    state per axis     z = (x, ẋ),   measured y_k = x(s_k) + n_k,  n_k ~ N(0, σ²)
    model              z(s + τ) = F(τ) z(s) + w,  F(τ) = [[1, τ], [0, 1]],
                       Q(τ) = a² [[τ⁴/4, τ³/2], [τ³/2, τ²]]   (a: the largest acceleration [m/s²])
    first sample       x̂ = y_0, ẋ̂ = 0,  P = diag(σ², v_max²)   (v_max: the largest speed [m/s])
    update at s_k      predict P, ẑ over τ = s_k - s_(k-1); gain K = P Hᵀ / (H P Hᵀ + σ²), H = [1, 0]
    at control time t  x̂(t) = x̂ + (t - s_k) ẋ̂,  ẋ̂(t) = ẋ̂,  P(t) = F P Fᵀ + Q  over τ = t - s_k
    margin             the object's radius grows by κ·√P(t)₀₀, κ = √χ²₃⁻¹(c): the ball holding the
                       true position with probability c (the confidence, default 0.99: κ = 3.37)

Every axis of every object sees the same sample instants and σ, so P is one 2×2 matrix for all of
them (it does not depend on the measurements) and the filter is a few numpy operations on (K, 3)
arrays per sample, none per control step beyond the prediction.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from invariance.errors import ConfigurationError


@dataclass(frozen=True)
class TrackerParams:
    """The sensor's stated noise σ [m] per axis; the objects' largest acceleration [m/s²] and
    speed [m/s]; the confidence c of the position margin (0: no margin; below 1)."""

    noise: float = 0.0
    accel: float = 10.0
    max_speed: float = 2.0
    confidence: float = 0.99

    def __post_init__(self) -> None:
        for name, strict in (("noise", False), ("accel", True), ("max_speed", True), ("confidence", False)):
            value = getattr(self, name)
            if not (math.isfinite(value) and (value > 0.0 if strict else value >= 0.0)):
                raise ConfigurationError(f"tracker {name}={value!r}: must be {'positive' if strict else 'non-negative'}"
                                         " and finite")
        if self.confidence >= 1.0:
            raise ConfigurationError(f"tracker confidence={self.confidence!r}: a probability below 1 (e.g. 0.99)")

    @property
    def kappa(self) -> float:
        """κ = √χ²₃⁻¹(c): the margin in units of the per-axis position σ (χ²_k⁻¹(c) = 2 P⁻¹(k/2, c), P the
        regularized lower incomplete gamma function: what ``scipy.stats.chi2.ppf`` computes, without
        importing scipy.stats, a second or more of a cold start)."""
        from scipy.special import gammaincinv

        return math.sqrt(float(2 * gammaincinv(1.5, self.confidence))) if self.confidence > 0.0 else 0.0


_MAX_CACHED_TAUS = 256


def cv_model(tau: float, accel: float) -> tuple[np.ndarray, np.ndarray]:
    """F(τ) = [[1, τ], [0, 1]] and Q(τ) = a² [[τ⁴/4, τ³/2], [τ³/2, τ²]] of the constant-velocity
    model (module docstring; Bar-Shalom et al. 2001, sec. 6.3.3), built afresh."""
    a2 = accel ** 2
    F = np.array([[1.0, tau], [0.0, 1.0]])
    Q = a2 * np.array([[tau ** 4 / 4, tau ** 3 / 2], [tau ** 3 / 2, tau ** 2]])
    return F, Q


class ObjectTracker:
    """The constant-velocity Kalman filter of the module docstring for K objects at once."""

    def __init__(self, params: TrackerParams | None = None, **kwargs) -> None:
        self.params = params if params is not None else TrackerParams(**kwargs)
        self._kappa = self.params.kappa
        self._fq: dict[float, tuple[np.ndarray, np.ndarray]] = {}  # τ -> (F, Q) (transition)
        self.reset()

    def reset(self) -> None:
        """Forget every sample."""
        self._s: float | None = None  # the newest sample's instant
        self._x = np.zeros((0, 3))  # (K, 3) positions at _s
        self._v = np.zeros((0, 3))  # (K, 3) velocities
        self._P = np.zeros((2, 2))  # the shared per-axis covariance at _s

    @property
    def started(self) -> bool:
        """A sample has been given."""
        return self._s is not None

    def _propagate(self, P: np.ndarray, tau: float) -> np.ndarray:
        """F(τ) P F(τ)ᵀ + Q(τ) (module docstring), F and Q from :meth:`transition`."""
        F, Q = self.transition(tau)
        return F @ P @ F.T + Q

    def transition(self, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """(F(τ), Q(τ)) of the constant-velocity model, kept per τ: a loop asks for a few τ only (the
        sample period, the control instants' offsets from the newest sample), so they are built
        once each, by :func:`cv_model` (the same arrays bit for bit). Do not modify them."""
        fq = self._fq.get(tau)
        if fq is None:
            if len(self._fq) >= _MAX_CACHED_TAUS:  # a loop whose τ never repeats: start over
                self._fq.clear()
            fq = self._fq[tau] = cv_model(tau, self.params.accel)
        return fq

    def update(self, s: float, y: np.ndarray) -> None:
        """The sample taken at instant ``s`` [s] (increasing): positions ``y`` (K, 3) [m]."""
        y = np.asarray(y, dtype=float).reshape(-1, 3)
        r = max(self.params.noise ** 2, 1e-18)  # σ = 0: exact samples (a floor keeps the gain finite)
        if self._s is None or y.shape != self._x.shape:
            self._s, self._x, self._v = s, y.copy(), np.zeros_like(y)
            self._P = np.diag([r, self.params.max_speed ** 2])
            return
        tau = s - self._s
        if tau < 0.0:
            raise ConfigurationError(f"tracker: sample instant went back from {self._s!r} to {s!r}")
        P = self._propagate(self._P, tau)
        x = self._x + tau * self._v
        gain = P[:, 0] / (P[0, 0] + r)
        innovation = y - x
        self._x = x + gain[0] * innovation
        self._v = self._v + gain[1] * innovation
        self._P = P - np.outer(gain, P[0, :])
        self._P = 0.5 * (self._P + self._P.T)
        self._s = s

    def predict(self, t: float) -> tuple[np.ndarray, np.ndarray, float]:
        """At control instant ``t`` >= the newest sample's: positions (K, 3), velocities (K, 3) and
        the position margin κ·σ_x [m] (module docstring)."""
        if self._s is None:
            raise ConfigurationError("tracker: predict before the first sample")
        tau = max(0.0, t - self._s)
        P = self._propagate(self._P, tau)
        return self._x + tau * self._v, self._v.copy(), self._kappa * math.sqrt(max(P[0, 0], 0.0))
