"""Joint-limit weights of the corrective input: the weighted least-norm rule of Chan & Dubey (1995).

The corrective QP (5.2.15) takes the input closest to U_nom in the Euclidean norm, min ‖U - U_nom‖²,
so every joint pays the same for the correction. Along a repulsive row that means fleeing the object
with whatever joints the gradient favours, including a joint already near its position limit: the
joint-limit box (:mod:`invariance.control.joint_box`) then stops it, the row loses the authority the
rates c_i were computed with, and the object reaches the point. On the random safe starts
(``tools/invariance_starts.py``, README) that is where 83 of 94 lost starts had a joint, and the
trajectory-optimization oracle (``tools/escape_oracle.py``) found an escape within the same bounds
and limits for every one it was given: the arm could have fled with other joints.

The weighted least-norm (WLN) rule of T. F. Chan and R. V. Dubey, "A weighted least-norm solution
based redundancy resolution scheme for redundant robot manipulators", IEEE Trans. Robot. Autom.
11(2), 1995, makes a joint expensive while it moves toward its limit. With the joint-limit
performance criterion

    H(q) = Σ_j (q⁺_j - q⁻_j)² / (4 (q⁺_j - q_j)(q_j - q⁻_j))       (1 at mid-range, ∞ at a limit)

    ∂H/∂q_j = (q⁺_j - q⁻_j)² (2 q_j - q⁺_j - q⁻_j) / (4 (q⁺_j - q_j)² (q_j - q⁻_j)²)

the weights are w_j = 1 + |∂H/∂q_j| while |∂H/∂q_j| grows (the joint moves toward its nearer
limit: q̇_j ∂H/∂q_j > 0) and w_j = 1 otherwise (at rest, or moving back to mid-range: free), and the
correction becomes min (U - U_nom)ᵀ W (U - U_nom), W = diag(w). The rows, their rates c_i and the
box are unchanged, so every guarantee of the QP (its rows hold within the box) is the same; only
which of the admissible inputs is taken changes. Joints without two finite limits keep w_j = 1, and
w_j is capped at ``W_MAX`` (a joint at its limit: ∂H/∂q = ∞), which leaves it practically frozen for
the correction while the solvers' data stay finite.

DAQP takes the weighted norm itself (H = W); every other solver of the controller's chain gets the
weighted QP in the scaled input V = W^{1/2} U (the closest V to W^{1/2} U_nom with A W^{-1/2} V ≤ b
and W^{1/2} lb ≤ V ≤ W^{1/2} ub) and keeps its unweighted form.
"""
from __future__ import annotations

import numpy as np
from numpy import count_nonzero

W_MAX = 1e6  # the largest weight (a joint at its limit); its square root 1e3 scales the solvers' data


class JointLimitWeights:
    """w(q, q̇) of the module docstring for position limits [lower, upper] (±inf or equal: no weight)."""

    def __init__(self, lower, upper):
        lo, hi = np.asarray(lower, float), np.asarray(upper, float)
        self.on = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)
        # joints without two limits: r² = 0 makes ∂H/∂q = 0 there (their placeholder limits ±1 keep it finite)
        self.lower, self.upper = np.where(self.on, lo, -1.0), np.where(self.on, hi, 1.0)
        self._r2 = np.where(self.on, (self.upper - self.lower) ** 2, 0.0)
        self._sum = self.upper + self.lower
        self.active = bool(self.on.any())

    def gradient(self, q) -> np.ndarray:
        """∂H/∂q (module docstring); about 1e300 at a limit, 0 where a joint has no two limits."""
        q = np.asarray(q, float)
        den = (self.upper - q) * (q - self.lower)
        return self._r2 * (2.0 * q - self._sum) / np.maximum(4.0 * den * den, 1e-300)

    def weights(self, q, dq) -> np.ndarray | None:
        """w for the state (q, q̇); None when every weight is 1 (no joint moves toward a limit)."""
        if not self.active:
            return None
        g = self.gradient(q)
        toward = dq * g > 0.0
        if not count_nonzero(toward):
            return None
        return 1.0 + toward * np.minimum(np.abs(g), W_MAX - 1.0)
