"""Compiled step arithmetic of the hierarchical controller (section 4.4.2, :mod:`invariance.control.hierarchical`):
V_r, ψᵀJ_v, μ, η, ω1, ω2, the projection and q̇_a of all control points in one call (one per-point
function mapped over the points, then the sums and maxima; the class
docstring lists the equations). The numpy path of the controller is the reference it is tested
against.
"""
from __future__ import annotations

import casadi as ca

from invariance.codegen.compiler import CompiledFunction, split
from invariance.codegen.mapped_kernel import map_points
from invariance.codegen.symmetric_eigen import jacobi_eigen3


class StepKernel:
    """The arithmetic of one hierarchical step (:mod:`invariance.control.hierarchical`) after the measures.

    Inputs (all points): positions, nearest objects x_obj, J_v, u_tar, A (translational), the
    preparatory gradients ∂V_p/∂q (zeros for repulsive-only), V_danger, V_emergency, μ_threshold,
    k_r, k_p. Outputs: V_r = 1/max(‖x_rel‖, 1e-12) (4.4.41), μ = sqrt(max(u_tarᵀAu_tar, 0))
    (4.4.44), q̇_r = -k_r Σ ψᵀJ_v (4.4.43), (4.4.52), q̇_p = -k_p Σ ∂V_p/∂q (4.4.53), η (4.4.51),
    ω1 = clip(η, 0, 1) (4.4.50), ω2 = clip(max 1 - μ/μ_th, 0, 1) (4.4.56)-(4.4.57) or 0, the
    projection flag and q̇_a = (1 - ω2) q̇_r + ω2 P q̇_p (4.4.54)-(4.4.55).
    """

    def __init__(self, P: int, n: int, preparatory: bool):
        self.P, self.n = P, n
        sizes = {"pos": 3 * P, "obj": 3 * P, "Jv": 3 * n * P, "u": 3 * P, "A": 9 * P, "gp": n * P,
                 "vd": P, "ve": P, "muth": P, "k": 2}
        one = step_point_function(n)  # one point's terms, mapped over the points (a loop in C)
        z = ca.MX.sym("z", sum(sizes.values()))
        seg = split(z, sizes.items())
        per = map_points(one, P, [ca.reshape(seg[k], s // P, P) for k, s in sizes.items() if k != "k"])
        V_r, mu, dVr, gp, etas, zeta = per
        out = _combine(V_r, mu, dVr, gp, etas, zeta, seg["k"][0], seg["k"][1], preparatory)
        self.compiled = CompiledFunction(ca.Function("hier_step", [z], [ca.densify(out)]))
        self.ok = self.compiled.mode == "compiled"
        self._in = self.compiled.input_views(sizes.items())

    def set_params(self, v_danger, v_emergency, mu_threshold, k_r, k_p):
        """Write the per-point v_danger, v_emergency, μ_threshold and the gains k_r, k_p into the input buffer."""
        self._in["vd"][:] = v_danger
        self._in["ve"][:] = v_emergency
        self._in["muth"][:] = mu_threshold
        self._in["k"][:] = (k_r, k_p)

    def __call__(self, positions, x_obj, Jv, u, A, grad_p):
        """One compiled call: (V_r, μ, q̇_a, η, ω1, ω2, projected) from the points' kinematics and ∂V_p/∂q."""
        P, n, inp = self.P, self.n, self._in
        inp["pos"].reshape(P, 3)[...] = positions
        inp["obj"].reshape(P, 3)[...] = x_obj
        inp["Jv"].reshape(P, 3, n)[...] = Jv
        inp["u"].reshape(P, 3)[...] = u
        inp["A"].reshape(P, 3, 3)[...] = A
        if grad_p is not None:
            inp["gp"].reshape(P, n)[...] = grad_p
        out = self.compiled.call_buffer().copy()
        V_r, mu = out[:P], out[P:2 * P]
        qdot_a = out[2 * P:2 * P + n]
        eta, omega1, omega2, projected = out[2 * P + n:]
        return V_r, mu, qdot_a, float(eta), float(omega1), float(omega2), bool(projected)


def step_point_function(n: int) -> ca.Function:
    """One point's (x_c, x_obj, J_v row-major, u_tar, A row-major, ∂V_p/∂q, V_danger, V_emergency, μ_th) ->
    (V_r, μ, ψᵀJ_v, ∂V_p/∂q, (V_r - V_d)/(V_e - V_d), 1 - μ/μ_th) (:class:`StepKernel`, mapped over the points)."""
    x, o_, Jv_, u_, A_, gp_ = (ca.SX.sym(k, s) for k, s in
                               (("pos", 3), ("obj", 3), ("Jv", 3 * n), ("u", 3), ("A", 9), ("gp", n)))
    vd, ve, muth = ca.SX.sym("vd"), ca.SX.sym("ve"), ca.SX.sym("muth")
    x_rel = x - o_
    dist = ca.fmax(ca.sqrt(ca.dot(x_rel, x_rel)), 1e-12)
    psi = -x_rel / dist**3
    Jv = ca.reshape(Jv_, n, 3).T
    A = ca.reshape(A_, 3, 3).T
    V_r1 = 1.0 / dist
    mu1 = ca.sqrt(ca.fmax(ca.dot(u_, A @ u_), 0.0))
    return ca.Function("hier_point", [x, o_, Jv_, u_, A_, gp_, vd, ve, muth],
                       [V_r1, mu1, (psi.T @ Jv).T, gp_, (V_r1 - vd) / (ve - vd), 1.0 - mu1 / muth])


def _combine(V_r, mu, dVr, gp, etas, zeta, k_r, k_p, preparatory: bool):
    """The sums and maxima over the points of the mapped step terms: [V_r, μ, q̇_a, η, ω1, ω2, projected]."""
    qdot_r, qdot_p = -k_r * ca.sum2(dVr), -k_p * ca.sum2(gp)
    eta = ca.mmax(etas)
    omega1 = ca.fmin(ca.fmax(eta, 0.0), 1.0)
    omega2 = ca.fmin(ca.fmax(ca.mmax(zeta), 0.0), 1.0) if preparatory else ca.MX(0.0)
    rr = ca.dot(qdot_r, qdot_r)
    projected = ca.logic_and(ca.dot(qdot_p, qdot_r) < 0.0, rr > 0.0)
    qdot_pp = ca.if_else(projected, qdot_p - qdot_r * ca.dot(qdot_r, qdot_p) / ca.if_else(projected, rr, 1.0),
                         qdot_p)
    qdot_a = (1.0 - omega2) * qdot_r + omega2 * qdot_pp
    return ca.vertcat(ca.vec(V_r), ca.vec(mu), qdot_a, eta, omega1, omega2, projected)


class FusedStepKernel:
    """Everything of one hierarchical step after the manipulability kernel in one compiled call: the
    eigen-pairs of A (cyclic Jacobi, :mod:`invariance.codegen.symmetric_eigen`), the eigen-derivatives
    (A.3.22)-(A.3.24), the repulsive target direction (4.4.45)-(4.4.47), the PSD distance (4.3.38)-(4.3.39)
    (``preparatory``) and the step arithmetic of :class:`StepKernel`, the per-point functions of
    :class:`~invariance.measures.manipulability_kernel.EigenKernel`,
    :class:`~invariance.measures.target_direction_kernel.RepulsiveKernel`,
    :class:`~invariance.measures.psd_distance_kernel.PSDKernel` and :class:`StepKernel` composed into one
    per-point function and mapped over the points (the same operations as the four calls; the tests
    compare them).

    Inputs (all points): ∂A (P, n, 3, 3), positions, x_obj, J_v, A; parameters V_danger, V_emergency,
    μ_threshold, λ_tar (per point), k_r, k_p, k (set once). Outputs: V_r, μ, V_p (0 without the
    preparatory potential), λ1, q̇_a, η, ω1, ω2, projected. (Until the eigen-pairs were compiled, λ
    and U came from numpy's eigh between the two calls: 3 µs per point in LAPACK.)"""

    def __init__(self, P: int, n: int, preparatory: bool, rtol: float, r_floor: float):
        from invariance.measures.manipulability_kernel import eigen_point_function
        from invariance.measures.psd_distance_kernel import psd_point_function
        from invariance.measures.result import Status
        from invariance.measures.target_direction_kernel import repulsive_point_function

        self.P, self.n, self.preparatory = P, n, preparatory
        m = 3
        sym = ca.SX.sym
        dA, pos, obj, Jv, A = (sym(k, s) for k, s in (("dA", n * m * m), ("pos", 3), ("obj", 3), ("Jv", 3 * n),
                                                      ("A", 9)))
        lam_a, U_a = jacobi_eigen3(ca.reshape(A, 3, 3))  # ascending, eigenvectors as columns
        lam = lam_a[::-1]  # descending, as numpy's eigh reversed
        U = ca.vec(U_a[:, ::-1].T)  # row-major, the columns in that order
        vd, ve, muth, lam_tar, kk = (sym(k) for k in ("vd", "ve", "muth", "lam_tar", "k"))
        u, du, undef = repulsive_point_function(n, r_floor)(pos, obj, Jv)
        if preparatory:
            B, dU, deg = eigen_point_function(n, m, rtol)(lam, U, dA)
            dlam1 = ca.vertcat(*[B[k * m * m] for k in range(n)])
            du1 = ca.vertcat(*[dU[k * m * m + i * m] for k in range(n) for i in range(m)])
            u1 = ca.vertcat(*[U[i * m] for i in range(m)])
            tstat = undef * float(Status.UNDEFINED)
            V_p, gp, _ = psd_point_function(n, m)(lam[0], dlam1, u1, du1, deg[1], u, du, tstat, lam_tar, kk)
        else:
            V_p, gp = ca.SX(0.0), ca.SX.zeros(n)
        outs = step_point_function(n)(pos, obj, Jv, u, A, gp, vd, ve, muth)
        one = ca.Function("hier_fused_point", [dA, pos, obj, Jv, A, vd, ve, muth, lam_tar, kk],
                          [ca.densify(o) for o in (*outs, V_p, lam[0])])
        sizes = {"dA": n * m * m * P, "pos": 3 * P, "obj": 3 * P, "Jv": 3 * n * P,
                 "A": 9 * P, "vd": P, "ve": P, "muth": P, "lam_tar": P, "k": 3}
        z = ca.MX.sym("z", sum(sizes.values()))
        seg = split(z, sizes.items())
        k3 = seg["k"]
        args = [ca.reshape(seg[key], s // P, P) for key, s in sizes.items() if key != "k"]
        V_r, mu, dVr, gp_, etas, zeta, Vp, lam1 = map_points(one, P, [*args, k3[2]])
        out = _combine(V_r, mu, dVr, gp_, etas, zeta, k3[0], k3[1], preparatory)
        out = ca.vertcat(out, ca.vec(Vp), ca.vec(lam1))
        self.compiled = CompiledFunction(ca.Function("hier_fused", [z], [ca.densify(out)]))
        self.ok = self.compiled.mode == "compiled"
        self._in = self.compiled.input_views(sizes.items())

    def set_params(self, v_danger, v_emergency, mu_threshold, lam_tar, k_r, k_p, k):
        """Write the per-point V_danger, V_emergency, μ_threshold, λ_tar and the gains k_r, k_p, k."""
        inp = self._in
        inp["vd"][:], inp["ve"][:], inp["muth"][:], inp["lam_tar"][:] = v_danger, v_emergency, mu_threshold, lam_tar
        inp["k"][:] = (k_r, k_p, k)

    def __call__(self, dA, positions, x_obj, Jv, A):
        """One compiled call: (V_r, μ, V_p, λ1, q̇_a, η, ω1, ω2, projected); x_obj (3,) or (P, 3)."""
        P, n, inp = self.P, self.n, self._in
        if self.preparatory:
            inp["dA"].reshape(P, n, 3, 3)[...] = dA
        inp["pos"].reshape(P, 3)[...] = positions
        inp["obj"].reshape(P, 3)[...] = x_obj
        inp["Jv"].reshape(P, 3, n)[...] = Jv
        inp["A"].reshape(P, 3, 3)[...] = A
        out = self.compiled.call_buffer().copy()
        V_r, mu = out[:P], out[P:2 * P]
        qdot_a = out[2 * P:2 * P + n]
        eta, omega1, omega2, projected = out[2 * P + n:2 * P + n + 4].tolist()
        o = 2 * P + n + 4
        return V_r, mu, out[o:o + P], out[o + P:o + 2 * P], qdot_a, eta, omega1, omega2, projected != 0.0
