"""Compiled twin of :func:`invariance.measures.target_direction.repulsive_direction` for
V_r = 1/‖x_rel‖ (4.4.41): ψ = -x/r³, ∂²V_r/∂x² = 3xxᵀ/r⁵ - I/r³, u_tar = ψ/‖ψ‖ (4.4.45),
∂u_tar/∂q_k = (I - u uᵀ)/‖ψ‖ ∂²V_r/∂x² J_v,k (4.4.46)-(4.4.47); UNDEFINED (u = (1, 0, 0),
∂u = 0) where ‖ψ‖ <= 1e-150 or ‖x_rel‖ <= R_FLOOR. Same formulas, tolerances and status rules as
the numpy reference (tests compare them); used only when really compiled (the interpreted CasADi
fallback would be slower than numpy).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from invariance.codegen.mapped_kernel import MappedKernel


class RepulsiveKernel(MappedKernel):
    """(positions (P, 3), obstacles (P, 3), J_v (P, 3, n)) -> u (P, 3), du (P, n, 3), undefined (P,)."""

    def __init__(self, P: int, n: int, r_floor: float):
        self.n = n
        super().__init__(repulsive_point_function(n, r_floor), P)

    def __call__(self, positions, obstacles, Jv):
        """(u_tar (P, 3), ∂u_tar/∂q (P, n, 3), undefined (P,)) of (4.4.45)-(4.4.47), one call."""
        obstacles = np.asarray(obstacles, dtype=float)
        if obstacles.ndim == 1:  # one obstacle for all points
            self._in[1].reshape(self.P, 3)[...] = obstacles
            obstacles = self._in[1]
        u, du, undef = self._run(positions, obstacles, Jv)
        P, n = self.P, self.n
        return u.reshape(P, 3), du.reshape(P, n, 3), undef != 0.0


def repulsive_point_function(n: int, r_floor: float) -> ca.Function:
    """One point's (position, x_obj, J_v row-major) -> (u_tar, ∂u_tar/∂q as (3, n) column-major, undefined)
    (:class:`RepulsiveKernel`, mapped over the points)."""
    pos, obj, Jv = ca.SX.sym("pos", 3), ca.SX.sym("obj", 3), ca.SX.sym("Jv", 3 * n)
    x = pos - obj
    rx = ca.sqrt(ca.dot(x, x))
    r = ca.fmax(rx, r_floor)
    r3 = r**3
    psi = -x / r3
    H = 3.0 * (x @ x.T) / r**5 - ca.DM.eye(3) / r3
    npsi = ca.sqrt(ca.dot(psi, psi))
    undef = ca.logic_or(npsi <= 1e-150, rx <= r_floor)
    npsi_s = ca.if_else(undef, 1.0, npsi)
    u = ca.if_else(undef, ca.DM([1.0, 0.0, 0.0]), psi / npsi_s)
    dpsi = H @ ca.reshape(Jv, n, 3).T  # row-major (3, n)
    du = ((ca.DM.eye(3) - u @ u.T) / npsi_s) @ dpsi  # (3, n)
    du = ca.if_else(undef, ca.DM.zeros(3, n), du)
    return ca.Function("repulsive", [pos, obj, Jv], [ca.densify(u), ca.densify(ca.vec(du)), undef])
