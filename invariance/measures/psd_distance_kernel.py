"""Compiled twin of :func:`invariance.measures.psd_distance.psd_distance`: l² = θ² + k log²(λ_tar/λ1)
(4.3.38) with θ = atan2(‖u_tar - c u1‖, |c|), c = u_tarᵀu1, and its gradient (4.3.39, corrected
denominator), θ/sin θ -> 1 at θ = 0; ridge rule sign(0) := +1 (NONSMOOTH), UNDEFINED (gradient 0)
for λ1 <= VALUE_FLOOR, λ1 = λ2 or an undefined target. Same tolerances and status rules as the
numpy reference (tests compare them); used only when really compiled.
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from invariance.codegen.mapped_kernel import MappedKernel
from invariance.measures.result import RIDGE_ATOL, VALUE_FLOOR, Status


class PSDKernel(MappedKernel):
    """(λ1, ∂λ1, u1, ∂u1, λ1 = λ2 flag, u_tar, ∂u_tar, target status, λ_tar, k) -> l², ∇l², status."""

    def __init__(self, P: int, n: int, m: int):
        self.n = n
        super().__init__(psd_point_function(n, m), P)

    def __call__(self, lam1, dlam1, u1, du1, repeated, u, du, tstatus, lam_tar, k):
        """(value (P,), gradient (P, n), status (P,)) of the PSD distance (4.3.38)-(4.3.39), one call."""
        P = self.P
        value, grad, status = self._run(lam1, dlam1, u1, du1, repeated, u, du, tstatus, lam_tar, k)
        return value, grad.reshape(P, self.n), status.astype(np.int8)


def psd_point_function(n: int, m: int) -> ca.Function:
    """One point's (λ1, ∂λ1, u1, ∂u1, λ1 = λ2, u_tar, ∂u_tar, target status, λ_tar, k) -> (l², ∇l², status)
    (:class:`PSDKernel`, mapped over the points)."""
    lam1, dlam1, u1, du1 = ca.SX.sym("lam1"), ca.SX.sym("dlam1", n), ca.SX.sym("u1", m), ca.SX.sym("du1", n * m)
    rep, u, du, tstat = ca.SX.sym("rep"), ca.SX.sym("u", m), ca.SX.sym("du", n * m), ca.SX.sym("tstat")
    lam_tar, k = ca.SX.sym("lam_tar"), ca.SX.sym("k")
    du1m, dum = ca.reshape(du1, m, n).T, ca.reshape(du, m, n).T  # (n, m), row-major input
    c = ca.dot(u, u1)
    dc = dum @ u1 + du1m @ u
    zero = lam1 <= VALUE_FLOOR
    repeated = ca.logic_and(rep != 0, ca.logic_not(zero))
    d = u - c * u1
    sin_t = ca.sqrt(ca.dot(d, d))
    ac = ca.fabs(c)
    theta = ca.atan2(sin_t, ac)
    ridge = ac <= RIDGE_ATOL
    sgn = ca.if_else(ridge, 1.0, ca.sign(c))
    lam1s = ca.fmax(lam1, VALUE_FLOOR)
    L = ca.log(lam_tar / lam1s)
    value = theta**2 + k * L**2
    h = ca.if_else(theta == 0, 1.0, theta / ca.sin(ca.if_else(theta == 0, 1.0, theta)))  # θ/sin θ
    grad = -2.0 * (h * sgn) * dc - 2.0 * k * (L / lam1s) * dlam1
    status = ca.if_else(ridge, float(Status.NONSMOOTH), float(Status.OK))
    status = ca.if_else(ca.logic_or(zero, repeated), float(Status.UNDEFINED), status)
    status = ca.fmax(status, tstat)
    grad = ca.if_else(status == float(Status.UNDEFINED), ca.DM.zeros(n), grad)
    return ca.Function("psd", [lam1, dlam1, u1, du1, rep, u, du, tstat, lam_tar, k],
                       [value, ca.densify(grad), status])
