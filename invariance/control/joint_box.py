"""The acceleration bounds that the joint limits leave this step: a state-dependent box for U = q̈.

The QP (5.2.15) and the SOCP (5.3.29) bound U by a fixed box lb ≤ q̈ ≤ ub. A real arm also has
position limits q⁻ ≤ q ≤ q⁺ and velocity limits |q̇| ≤ v̄; where the arm reaches them it stops (the
simulator's joints stop inelastically at a position limit and saturate at v̄), so an input the
controller predicted to move a joint does not, and every rate ẏ_min,i = min_{lb≤U≤ub} A_i U - b_i
computed from the fixed box is an over-promise. :class:`JointLimitBox` gives the box of the inputs
after which the joint limits can still be kept, per joint j (T the control period, a⁻ < 0 < a⁺ the
fixed box):

* velocity, within one step: (-v̄ - q̇)/T ≤ q̈ ≤ (v̄ - q̇)/T;
* position, viability (the state after the step can still brake to rest before the limit with
  the full deceleration of the fixed box): with q' = q + T q̇ + ½T² q̈ and q̇' = q̇ + T q̈ (the exact
  constant-acceleration step),

      q' + max(q̇', 0)² / (2 |a⁻|) ≤ q⁺   and   q' - min(q̇', 0)² / (2 a⁺) ≥ q⁻.

  For q̇' ≥ 0 the first is f(q̈) = α₂ q̈² + α₁ q̈ + α₀ ≤ 0 with α₂ = T²/(2|a⁻|), α₁ = T²/2 + T q̇/|a⁻|,
  α₀ = q + T q̇ + q̇²/(2|a⁻|) - q⁺, increasing in q̈ there: q̈ ≤ the larger root
  (-α₁ + √(α₁² - 4α₂α₀))/(2α₂). If even the vertex of f is positive (the state cannot stop in time
  any more), q̈ ≤ 2(q⁺ - q - T q̇)/T², the one step that does not pass the limit. The lower limit
  is the mirror image (q → -q, a⁻ ↔ -a⁺).

lb_k = max(lb, both lower bounds), ub_k = min(ub, both upper bounds); where they cross (a state
that violates its limits in both directions at once, or whose braking already exceeds the box) both
become their mean clipped to [lb, ub]. A joint whose fixed box is not finite with lb < 0 < ub keeps
its fixed box; an infinite limit gives no bound on its side. Used with U = q̈ only (the torque
input's box holds torques: no such bound follows).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy import count_nonzero

from invariance.errors import SolverError


@dataclass(frozen=True)
class JointLimits:
    """A robot's joint limits: positions [lower, upper] (rad or m; ±inf: none) and speeds |q̇| ≤ velocity
    (inf: none), e.g. ``JointLimits(robot.lower_limits, robot.upper_limits, robot.velocity_limits)``."""

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray


class JointLimitBox:
    """lb_k(q, q̇) ≤ q̈ ≤ ub_k(q, q̇) from the fixed box [lb, ub], the position limits [lower, upper],
    the velocity limits ``velocity`` (|q̇| ≤ v̄; inf: none) and the control period ``dt`` (module docstring)."""

    def __init__(self, lb, ub, lower, upper, velocity, dt: float):
        lb, ub = np.asarray(lb, float), np.asarray(ub, float)
        n = lb.shape[0]
        self.lb, self.ub = lb.copy(), ub.copy()
        self.lower = np.broadcast_to(np.asarray(lower, float), (n,)).copy()
        self.upper = np.broadcast_to(np.asarray(upper, float), (n,)).copy()
        self.vmax = np.broadcast_to(np.asarray(velocity, float), (n,)).copy()
        if not (np.isfinite(dt) and dt > 0):
            raise SolverError(f"joint limits: dt must be a positive control period, got {dt!r}")
        if np.any(self.lower > self.upper) or np.any(np.isnan(self.lower)) or np.any(np.isnan(self.upper)):
            bad = np.flatnonzero(~(self.lower <= self.upper))
            raise SolverError(f"joint limits: lower > upper (or NaN) at joints {bad.tolist()}")
        if np.any(~(self.vmax > 0)):
            raise SolverError(f"joint limits: velocity limits must be > 0, got {self.vmax.tolist()}")
        self.dt = float(dt)
        # only joints whose fixed box is finite and holds 0 inside (the box's finite entries never change,
        # which the solvers' structures need); the position rule also needs a finite limit
        self._on = np.isfinite(self.lb) & np.isfinite(self.ub) & (self.lb < 0) & (self.ub > 0)
        self._up = self._on & np.isfinite(self.upper)
        self._lo = self._on & np.isfinite(self.lower)
        self._any_up, self._any_lo = bool(self._up.any()), bool(self._lo.any())
        self._brake_up = np.where(self._up, -self.lb, 1.0)  # |a⁻|
        self._brake_lo = np.where(self._lo, self.ub, 1.0)  # a⁺
        # the quick test of :meth:`binds`: from |q̇| the largest step and braking distance any input gives
        a = np.where(self._on, np.maximum(-self.lb, self.ub), 0.0)
        self._a_dt = self.dt * a
        self._inv2b = 1.0 / (2.0 * np.where(self._on, np.minimum(-self.lb, self.ub), 1.0))
        hi = np.where(self._up, self.upper, np.inf)
        lo = np.where(self._lo, self.lower, -np.inf)
        both = np.isfinite(hi) & np.isfinite(lo)
        with np.errstate(invalid="ignore"):  # inf - inf where a limit is missing: not used there
            self._mid = np.where(both, 0.5 * (hi + lo), 0.0)
            self._half = np.where(both, 0.5 * (hi - lo), np.inf)
        # one-sided limits: |q - limit| ≥ reach is necessary but not sufficient (the free side): those joints
        # are checked exactly in bounds(); they are rare (a joint with one finite limit)
        self._one_sided = bool((np.isfinite(hi) ^ np.isfinite(lo)).any())
        self._vq = np.where(self._on, self.vmax, np.inf)

    def binds(self, q, dq) -> bool:
        """False when no input of the fixed box can bring a joint to its limits this step (then
        :meth:`bounds` is the fixed box): with v = |q̇| + T a (a the largest acceleration of the box, a_b
        the smallest), v < v̄ and |q - q_mid| + T v + v²/(2 a_b) < (q⁺ - q⁻)/2 for every joint."""
        if self._one_sided:
            return True
        v = np.abs(dq) + self._a_dt
        reach = v * (self.dt + v * self._inv2b)  # ≥ T|q̇| + ½T²a + q̇'²/(2 a_b)
        return bool(count_nonzero(np.abs(q - self._mid) + reach >= self._half) or count_nonzero(v >= self._vq))

    def _position_upper(self, q, dq, limit, brake, on):
        """The largest q̈ after which q' + max(q̇', 0)²/(2 brake) ≤ limit (module docstring); inf where not ``on``."""
        T = self.dt
        a2 = T * T / (2.0 * brake)
        a1 = 0.5 * T * T + T * dq / brake
        a0 = q + T * dq + dq * dq / (2.0 * brake) - limit
        disc = a1 * a1 - 4.0 * a2 * a0  # finite inputs (the controller's contract): no invalid value below
        root = (-a1 + np.sqrt(np.maximum(disc, 0.0))) / (2.0 * a2)
        one_step = 2.0 * (limit - q - T * dq) / (T * T)
        out = np.where(disc >= 0.0, root, one_step)
        return np.where(on, out, np.inf)

    def bounds(self, q, dq) -> tuple[np.ndarray, np.ndarray]:
        """(lb_k, ub_k) for the state (q, q̇) (module docstring)."""
        q, dq = np.asarray(q, float), np.asarray(dq, float)
        T = self.dt
        ub = np.where(self._on, np.minimum(self.ub, (self.vmax - dq) / T), self.ub)  # (v̄ = inf: inf)
        lb = np.where(self._on, np.maximum(self.lb, (-self.vmax - dq) / T), self.lb)
        if self._any_up:
            ub = np.minimum(ub, self._position_upper(q, dq, self.upper, self._brake_up, self._up))
        if self._any_lo:  # the mirror image: q → -q
            lb = np.maximum(lb, -self._position_upper(-q, -dq, -self.lower, self._brake_lo, self._lo))
        cross = lb > ub
        if count_nonzero(cross):  # (both finite where they cross)
            with np.errstate(invalid="ignore"):
                mid = np.clip(0.5 * (lb + ub), self.lb, self.ub)
            lb, ub = np.where(cross, mid, lb), np.where(cross, mid, ub)
        lo, hi = self.lb, self.ub  # lb ≥ lo and ub ≤ hi already: only the other side can leave the box
        return np.minimum(lb, hi), np.maximum(ub, lo)
