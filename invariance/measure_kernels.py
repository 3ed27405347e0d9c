"""Compiled versions of the per-step measure computations and of the hierarchical step arithmetic.

Both are CasADi SX functions of one control point, called once per point from one MX graph and
compiled with :mod:`invariance.compiled` (C code + gcc, disk cache keyed by the source hash).
They reproduce the numpy reference formulas and status rules exactly (same tolerances):

* :class:`RepulsiveKernel` -- :func:`invariance.directions.repulsive_direction` for
  V_r = 1/‖x_rel‖ (4.4.41): ψ = -x/r³, ∂²V_r/∂x² = 3xxᵀ/r⁵ - I/r³, u_tar = ψ/‖ψ‖ (4.4.45),
  ∂u_tar/∂q_k = (I - u uᵀ)/‖ψ‖ ∂²V_r/∂x² J_v,k (4.4.46)-(4.4.47); UNDEFINED (u = (1, 0, 0),
  ∂u = 0) where ‖ψ‖ <= 1e-150 or ‖x_rel‖ <= R_FLOOR.
* :class:`PSDKernel` -- :func:`invariance.psd_distance.psd_distance`: l² = θ² + k log²(λ_tar/λ1)
  (4.3.38) with θ = atan2(‖u_tar - c u1‖, |c|), c = u_tarᵀu1, and its gradient (4.3.39,
  corrected denominator), θ/sin θ -> 1 at θ = 0; ridge rule sign(0) := +1 (NONSMOOTH), UNDEFINED
  (gradient 0) for λ1 <= VALUE_FLOOR, λ1 = λ2 or an undefined target.

* :class:`StepKernel` -- the combination of section 4.4.2 in :mod:`invariance.hierarchical`
  (its own docstring lists the equations).

The measure kernels are shared per shape (P, n, m) in this process (their buffers too: not for
concurrent threads); all are used only when really compiled (the interpreted CasADi fallback
would be slower than numpy, so then the numpy code runs).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from .compiled import CompiledFunction
from .measure import RIDGE_ATOL, VALUE_FLOOR, Status

_CACHE: dict = {}


def _mapped(one: ca.Function, P: int) -> tuple[ca.Function, list[int], list[int]]:
    """Stack P calls of ``one`` into z -> out; inputs packed input by input (all points of input 0,
    then of input 1, ...), outputs likewise. Returns the function and the input/output sizes."""
    n_in = [one.nnz_in(i) for i in range(one.n_in())]
    n_out = [one.nnz_out(i) for i in range(one.n_out())]
    z = ca.MX.sym("z", P * sum(n_in))
    offs = np.concatenate([[0], np.cumsum([P * s for s in n_in])])
    calls = [one(*[z[offs[i] + p * s:offs[i] + (p + 1) * s] for i, s in enumerate(n_in)]) for p in range(P)]
    outs = [ca.vertcat(*[c[i] for c in calls]) for i in range(len(n_out))]
    return ca.Function(one.name() + "_map", [z], [ca.vertcat(*outs)]), n_in, n_out


class _Kernel:
    def __init__(self, one: ca.Function, P: int):
        f, self.n_in, self.n_out = _mapped(one, P)
        self.P = P
        self.compiled = CompiledFunction(f)
        self.ok = self.compiled.mode == "compiled"
        buf = self.compiled.input_buffer
        o, self._in = 0, []
        for s in self.n_in:
            self._in.append(buf[o:o + P * s])
            o += P * s

    def _run(self, *args) -> list[np.ndarray]:
        for view, a in zip(self._in, args):
            if isinstance(a, np.ndarray) and a.ndim > 1:
                view.reshape(a.shape)[...] = a  # one strided copy, no temporary
            else:
                view[...] = a  # (P,) or a scalar broadcast to all points
        out = self.compiled.call_buffer().copy()
        res, o = [], 0
        for s in self.n_out:
            res.append(out[o:o + self.P * s])
            o += self.P * s
        return res

    @classmethod
    def get(cls, *shape):
        key = (cls.__name__, *shape)
        if key not in _CACHE:
            _CACHE[key] = cls(*shape)
        return _CACHE[key]


class RepulsiveKernel(_Kernel):
    """(positions (P, 3), obstacles (P, 3), J_v (P, 3, n)) -> u (P, 3), du (P, n, 3), undefined (P,)."""

    def __init__(self, P: int, n: int, r_floor: float):
        self.n = n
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
        one = ca.Function("repulsive", [pos, obj, Jv], [ca.densify(u), ca.densify(ca.vec(du)), undef])
        super().__init__(one, P)

    def __call__(self, positions, obstacles, Jv):
        obstacles = np.asarray(obstacles, dtype=float)
        if obstacles.ndim == 1:  # one obstacle for all points
            self._in[1].reshape(self.P, 3)[...] = obstacles
            obstacles = self._in[1]
        u, du, undef = self._run(positions, obstacles, Jv)
        P, n = self.P, self.n
        return u.reshape(P, 3), du.reshape(P, n, 3), undef != 0.0


class PSDKernel(_Kernel):
    """(λ1, ∂λ1, u1, ∂u1, λ1 = λ2 flag, u_tar, ∂u_tar, target status, λ_tar, k) -> l², ∇l², status."""

    def __init__(self, P: int, n: int, m: int):
        self.n = n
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
        one = ca.Function("psd", [lam1, dlam1, u1, du1, rep, u, du, tstat, lam_tar, k],
                          [value, ca.densify(grad), status])
        super().__init__(one, P)

    def __call__(self, lam1, dlam1, u1, du1, repeated, u, du, tstatus, lam_tar, k):
        P = self.P
        value, grad, status = self._run(lam1, dlam1, u1, du1, repeated, u, du, tstatus, lam_tar, k)
        return value, grad.reshape(P, self.n), status.astype(np.int8)


class StepKernel:
    """The arithmetic of one hierarchical step (:mod:`invariance.hierarchical`) after the measures.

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
        syms = {k: ca.SX.sym(k, s) for k, s in sizes.items()}
        qdot_r, qdot_p = ca.SX.zeros(n), ca.SX.zeros(n)
        V_r, mu, eta, zeta = [], [], [], []
        for p in range(P):
            x_rel = syms["pos"][3 * p:3 * p + 3] - syms["obj"][3 * p:3 * p + 3]
            dist = ca.fmax(ca.sqrt(ca.dot(x_rel, x_rel)), 1e-12)
            psi = -x_rel / dist**3
            Jv = ca.reshape(syms["Jv"][3 * n * p:3 * n * (p + 1)], n, 3).T
            qdot_r += (psi.T @ Jv).T
            u = syms["u"][3 * p:3 * p + 3]
            A = ca.reshape(syms["A"][9 * p:9 * p + 9], 3, 3).T
            V_r.append(1.0 / dist)
            mu.append(ca.sqrt(ca.fmax(ca.dot(u, A @ u), 0.0)))
            qdot_p += syms["gp"][n * p:n * (p + 1)]
            eta.append((V_r[-1] - syms["vd"][p]) / (syms["ve"][p] - syms["vd"][p]))
            zeta.append(1.0 - mu[-1] / syms["muth"][p])
        k_r, k_p = syms["k"][0], syms["k"][1]
        qdot_r, qdot_p = -k_r * qdot_r, -k_p * qdot_p
        eta = ca.mmax(ca.vertcat(*eta))
        omega1 = ca.fmin(ca.fmax(eta, 0.0), 1.0)
        omega2 = ca.fmin(ca.fmax(ca.mmax(ca.vertcat(*zeta)), 0.0), 1.0) if preparatory else ca.SX(0.0)
        rr = ca.dot(qdot_r, qdot_r)
        projected = ca.logic_and(ca.dot(qdot_p, qdot_r) < 0.0, rr > 0.0)
        qdot_pp = ca.if_else(projected, qdot_p - qdot_r * ca.dot(qdot_r, qdot_p) / ca.if_else(projected, rr, 1.0), qdot_p)
        qdot_a = (1.0 - omega2) * qdot_r + omega2 * qdot_pp
        z = ca.vertcat(*syms.values())
        out = ca.vertcat(ca.vertcat(*V_r), ca.vertcat(*mu), qdot_a, eta, omega1, omega2, projected)
        self.compiled = CompiledFunction(ca.Function("hier_step", [z], [ca.densify(out)]))
        self.ok = self.compiled.mode == "compiled"
        buf, o, self._in = self.compiled.input_buffer, 0, {}
        for k, s in sizes.items():
            self._in[k] = buf[o:o + s]
            o += s

    def set_params(self, v_danger, v_emergency, mu_threshold, k_r, k_p):
        self._in["vd"][:] = v_danger
        self._in["ve"][:] = v_emergency
        self._in["muth"][:] = mu_threshold
        self._in["k"][:] = (k_r, k_p)

    def __call__(self, positions, x_obj, Jv, u, A, grad_p):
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
