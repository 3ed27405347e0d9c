"""The smooth part of a control step in one compiled call: q (, M⁻¹) -> A, ∂A of all control points.

:class:`ManipulabilityKernel` builds, for one :class:`~invariance.measures.control_points.ControlPointSet`,
one weight W and one selection Φ, a CasADi SX function of z = [q, M⁻¹ (n², dynamic only)] that
evaluates, in the same conventions as the numpy reference (:meth:`ControlPointSet.kinematics`,
:func:`~invariance.measures.mass_derivatives.mass_matrix_derivatives`,
:func:`~invariance.measures.manipulability.manipulability_matrix`):

* forward kinematics of every joint, oM_j = oM_parent · M_j^placement · exp6(S_j q_j), with the
  joint motion subspace S_j and placements read from the Pinocchio model (checked against
  Pinocchio's forwardKinematics when the kernel is built; on mismatch the kernel is refused);
* world screws S_j = (ω_j, v_j), point positions, point Jacobians J'_j = (ω_j, v_j + ω_j × p_c)
  and their derivatives by the ad formula (A.2.10) (module docstring of :mod:`invariance.measures.control_points`);
* for W = M⁻¹: ∂M/∂q_k by the closed form of :mod:`invariance.measures.mass_derivatives` (world inertias,
  composite inertias C_ijk, ad_{S_k} S_i), ∂W/∂q_k = -M⁻¹ ∂M/∂q_k M⁻¹ (A.2.14) with M⁻¹ from
  Pinocchio's computeMinverse (upper triangle, symmetrized here); J ∂W Jᵀ = -(JW) ∂M (JW)ᵀ;
* A = Φ J W Jᵀ Φᵀ (4.1.12) and ∂A/∂q_k = Φ(∂J W Jᵀ + J ∂W Jᵀ + J W ∂Jᵀ)Φᵀ (4.3.40).

:class:`EigenKernel` takes numpy's eigh of A (so the eigenvector signs are the solver's, as the
ridge rules of the measures require) and returns B = Uᵀ∂AU, ∂λ and ∂U (A.3.22)-(A.3.24).

Both are compiled with :mod:`invariance.codegen.compiler` (C code generation + gcc, cached on disk by the
hash of the generated source). Without a working compiler CompiledFunction logs a warning and
falls back to the interpreted CasADi function, which is no faster than numpy, so
:meth:`ControlPointSet.kernel` then returns None and the numpy reference path is used.
Measured (Indy7, 1 point): ~6 µs (W = I), ~10 µs (W = M⁻¹, with computeMinverse) per call.
"""
from __future__ import annotations

import logging

import casadi as ca
import numpy as np

from invariance.codegen.compiler import CompiledFunction, split
from invariance.codegen.mapped_kernel import map_points
from invariance.codegen.symbolic_kinematics import _c_flat, _skew, check_symbolic_fk, symbolic_kinematics

log = logging.getLogger(__name__)


class ManipulabilityKernel:
    """All smooth per-step quantities of a point set in one compiled call (module docstring).

    A robot part (forward kinematics, world screws, W, ∂M) and a point part (position, J, ∂J,
    ΦJ, ∂(ΦJ), A, ∂A of one point) are separate CasADi functions called from one MX graph, and
    each point's parent joint (one-hot), offset and support mask are inputs written once at
    construction; the point part is mapped over the points (CasADi ``map``, a loop in C): the
    generated C code depends on the robot, W, Φ and the number of points (one loop bound) only,
    so its size and compile time do not grow with P and point sets of the same size share it.

    ``evaluate(q, Minv=None)`` returns a dict of arrays (fresh copies, safe to keep):
    positions (P, 3), jacobians (P, 6, n), djacobians (P, n, 6, n), Js (P, m, n),
    dJs (P, n, m, n), A (P, m, m), dA (P, n, m, m) and, for W = M⁻¹, W (n, n) and dW (n, n, n).
    """

    def __init__(self, cps, weight: str, Phi: np.ndarray, compile: bool = True):
        model, n, P = cps.model, cps.n, len(cps)
        m = Phi.shape[0]
        self.weight, self.n, self.P, self.m = weight, n, P, m
        dynamic = weight == "dynamic"
        robot = self._robot_function(model, cps, dynamic)
        point = self._point_function(n, cps.ancestor, Phi, dynamic)
        nr = n + (n * n if dynamic else 0)  # q, M⁻¹ (row-major, upper triangle used)
        npp = (n + 1) + 3 + n  # one-hot parent joint (id 0..n), local offset, support mask
        z = ca.MX.sym("z", nr + P * npp)
        r = robot(z[:nr])
        frames, w, v = ca.reshape(r[0], 12, n + 1), r[1], r[2]
        pp = ca.reshape(z[nr:], npp, P)  # column p: point p's one-hot parent joint, offset, support
        sel = ca.mtimes(frames, pp[:n + 1, :])  # (12, P) parent frames, exact selection: one-hot weights
        args = [sel, pp[n + 1:n + 4, :], pp[n + 4:, :], w, v]
        per_point = map_points(point, P, args + [r[3], r[4]] if dynamic else args)  # a loop over the points in C
        names = ["positions", "jacobians", "djacobians", "Js", "dJs", "A", "dA"]
        shapes = [(P, 3), (P, 6, n), (P, n, 6, n), (P, m, n), (P, n, m, n), (P, m, m), (P, n, m, m)]
        flat = [ca.vec(o) for o in per_point]
        if dynamic:
            W = ca.reshape(r[3], n, n)  # symmetric: row- and column-major agree
            dM = [ca.reshape(r[4][k * n * n:(k + 1) * n * n], n, n) for k in range(n)]
            names += ["W", "dW"]
            shapes += [(n, n), (n, n, n)]
            flat += [r[3], ca.vertcat(*[ca.vec(-ca.mtimes([W, dMk, W]).T) for dMk in dM])]  # (A.2.14)
        self._layout, o = [], 0
        for name, shape in zip(names, shapes):
            size = int(np.prod(shape))
            self._layout.append((name, o, o + size, shape))
            o += size
        self.function = ca.Function(f"manip_{weight}", [z], [ca.vertcat(*flat)])
        self.compiled = CompiledFunction(self.function, compile=compile)
        self._buf = self.compiled.input_buffer
        self._nr = nr
        for p in range(P):  # the constant point parameters, written once
            o = nr + p * npp
            self._buf[o:o + n + 1] = np.eye(n + 1)[int(cps.parent_joint[p])]
            self._buf[o + n + 1:o + n + 4] = cps.local_positions[p]
            self._buf[o + n + 4:o + npp] = cps.support[p]

    def set_offsets(self, local: np.ndarray) -> None:
        """Write new point offsets (P, 3), in the frames of the points' parent joints, into the input buffer."""
        n, nr, npp = self.n, self._nr, self.n + 1 + 3 + self.n
        self._buf[nr:nr + self.P * npp].reshape(self.P, npp)[:, n + 1:n + 4] = local

    def _robot_function(self, model, cps, dynamic: bool) -> ca.Function:
        """[q(, M⁻¹)] -> frames (R column-major, p; joint 0 = zeros) 12(n+1), ω (3n), v (3n)[, W (n²), ∂M (n³)]."""
        n = model.nv
        q = ca.SX.sym("q", n)
        Rs, ps, w_cols, v_cols = symbolic_kinematics(model, q)
        check_symbolic_fk(model, Rs, ps, q)
        frames = ca.vertcat(ca.DM.zeros(12), *[ca.vertcat(ca.vec(R), p) for R, p in zip(Rs[1:], ps[1:])])
        outs = [frames, ca.vertcat(*w_cols), ca.vertcat(*v_cols)]
        z = q
        if dynamic:
            Minv = ca.SX.sym("Minv", n * n)
            z = ca.vertcat(q, Minv)
            Mi = ca.reshape(Minv, n, n).T  # row-major input
            Mi = ca.triu(Mi) + ca.triu(Mi, False).T  # symmetrize Pinocchio's upper triangle
            outs += [_c_flat([Mi]), _c_flat(self._dM(model, cps, Rs, ps, w_cols, v_cols))]
        return ca.Function("robot", [z], [ca.densify(o) for o in outs])

    @staticmethod
    def _point_function(n: int, anc: np.ndarray, Phi: np.ndarray, dynamic: bool) -> ca.Function:
        """One point: parent frame, local offset, support mask, screws[, W, ∂M] -> its outputs."""
        frame, loc, sup = ca.SX.sym("frame", 12), ca.SX.sym("local", 3), ca.SX.sym("support", n)
        w, v = ca.SX.sym("w", 3 * n), ca.SX.sym("v", 3 * n)
        args = [frame, loc, sup, w, v]
        R, p = ca.reshape(frame[:9], 3, 3), frame[9:]
        pos = R @ loc + p
        ws = [w[3 * c:3 * c + 3] for c in range(n)]
        vps = [v[3 * c:3 * c + 3] - ca.cross(pos, ws[c]) for c in range(n)]  # v'_c = v_c + ω_c × p
        J = ca.horzcat(*[ca.vertcat(ws[c], vps[c]) * sup[c] for c in range(n)])  # (6, n)
        dJ = []
        for k in range(n):
            cols = []
            for c in range(n):
                mask = sup[c] * sup[k]
                if anc[k, c]:  # k strict ancestor of c (A.2.10)
                    cols.append(ca.vertcat(ca.cross(ws[k], ws[c]), ca.cross(ws[k], vps[c])) * mask)
                else:  # the point moves along v'_k
                    cols.append(ca.vertcat(ca.DM.zeros(3), ca.cross(ws[c], vps[k]) * mask))
            dJ.append(ca.horzcat(*cols))
        Phi_dm = ca.DM(Phi)
        Js = Phi_dm @ J
        dJs = [Phi_dm @ d for d in dJ]
        JW = Js
        if dynamic:
            Wi, dMi = ca.SX.sym("W", n * n), ca.SX.sym("dM", n * n * n)
            args += [Wi, dMi]
            JW = Js @ ca.reshape(Wi, n, n)  # W symmetric
            dM = [ca.reshape(dMi[k * n * n:(k + 1) * n * n], n, n) for k in range(n)]
        A = JW @ Js.T
        dA = []
        for k in range(n):
            T = dJs[k] @ JW.T
            dAk = T + T.T
            if dynamic:  # J ∂W Jᵀ = -(J W) ∂M (J W)ᵀ (A.2.14)
                dAk = dAk - JW @ dM[k] @ JW.T
            dA.append(dAk)
        outs = [_c_flat([pos.T]), _c_flat([J]), _c_flat(dJ), _c_flat([Js]), _c_flat(dJs), _c_flat([A]), _c_flat(dA)]
        return ca.Function("point", args, [ca.densify(o) for o in outs])

    @staticmethod
    def _dM(model, cps, Rs, ps, w_cols, v_cols):
        """[∂M/∂q_k] (n x n SX each), the closed form of :mod:`invariance.measures.mass_derivatives`:
        ∂M_ij/∂q_k = -(1 - a_ki) (ad_{S_k} S_i)ᵀ C_ijk S_j - (1 - a_kj) S_iᵀ C_ijk (ad_{S_k} S_j)."""
        st = cps._mass_cache()
        n = model.nv
        Gw = [None] * n
        for j, c in zip(st.joint_ids, st.cols):
            R, p = Rs[j], ps[j]
            X = ca.SX.zeros(6, 6)  # Ad_{T⁻¹} in (ω, v)
            X[:3, :3] = R.T
            X[3:, 3:] = R.T
            X[3:, :3] = -R.T @ _skew(p)
            Gw[c] = X.T @ ca.DM(st.G_local[c]) @ X
        Ic = [sum((Gw[b] for b in range(n) if st.anc_or_self[l, b]), ca.SX.zeros(6, 6)) for l in range(n)]
        S = [ca.vertcat(w_cols[c], v_cols[c]) for c in range(n)]
        deep, valid, N = st.deepest, st.valid[..., 0, 0], st.not_strict
        E = [[ca.vertcat(ca.cross(w_cols[k], w_cols[i]),
                         ca.cross(w_cols[k], v_cols[i]) + ca.cross(v_cols[k], w_cols[i]))
              for i in range(n)] for k in range(n)]  # ad_{S_k} S_i
        CS = {}

        def cs(d, j):
            if (d, j) not in CS:
                CS[d, j] = Ic[d] @ S[j]
            return CS[d, j]

        dM = []
        for k in range(n):
            D = ca.SX.zeros(n, n)
            for i in range(n):
                for j in range(i, n):
                    if not valid[i, j, k]:
                        continue
                    d = int(deep[i, j, k])
                    val = 0
                    if N[k, i]:
                        val = val - ca.dot(E[k][i], cs(d, j))
                    if N[k, j]:
                        val = val - ca.dot(E[k][j], cs(d, i))
                    D[i, j] = val
                    D[j, i] = val
            dM.append(D)
        return dM

    def evaluate(self, q: np.ndarray, Minv: np.ndarray | None = None) -> dict:
        """The kernel's outputs at q (and M⁻¹ for W = M⁻¹) by name, reshaped (module docstring)."""
        n = self.n
        self._buf[:n] = q
        if Minv is not None:
            self._buf[n:self._nr] = Minv.ravel()
        out = self.compiled.call_buffer().copy()
        return {name: out[a:b].reshape(shape) for name, a, b, shape in self._layout}


class EigenKernel:
    """Eigen-derivatives (A.3.22)-(A.3.24) of P symmetric m x m matrices in one compiled call.

    Input: the eigh results lam (P, m) descending, U (P, m, m), and dA (P, n, m, m). Output, as
    :func:`~invariance.measures.manipulability.eigen_decomposition`: B = Uᵀ ∂A U, dlam = diag B,
    dU = U (F ∘ B) with F_ji = 1/(λi - λj), left 0 where |λi - λj| <= EIG_GAP_RTOL·max(|λ1|, 1e-300)
    (degenerate pairs), and the degenerate mask.
    """

    def __init__(self, P: int, n: int, m: int, rtol: float, compile: bool = True):
        self.P, self.n, self.m = P, n, m
        one = eigen_point_function(n, m, rtol)
        nl, nu, na = P * m, P * m * m, P * n * m * m
        sizes = [("lam", nl), ("U", nu), ("dA", na)]
        z = ca.MX.sym("z", nl + nu + na)
        seg = split(z, sizes)
        outs = map_points(one, P, [ca.reshape(seg["lam"], m, P), ca.reshape(seg["U"], m * m, P),
                                   ca.reshape(seg["dA"], n * m * m, P)])
        flat = [ca.vec(o) for o in outs]
        self.function = ca.Function("eig_kernel", [z], [ca.vertcat(*flat)])
        self.compiled = CompiledFunction(self.function, compile=compile)
        self._in = self.compiled.input_views(sizes)
        self._nb = P * n * m * m

    def evaluate(self, lam: np.ndarray, U: np.ndarray, dA: np.ndarray):
        """B (P, n, m, m), dlam (P, n, m), dU (P, n, m, m), degenerate (P, m, m) bool."""
        P, n, m = self.P, self.n, self.m
        inp = self._in
        inp["lam"].reshape(lam.shape)[...] = lam
        inp["U"].reshape(U.shape)[...] = U
        inp["dA"][:] = dA.ravel()
        out = self.compiled.call_buffer().copy()
        nb = self._nb
        B = out[:nb].reshape(P, n, m, m)
        dU = out[nb:2 * nb].reshape(P, n, m, m)
        deg = out[2 * nb:].reshape(P, m, m) != 0.0
        return B, np.diagonal(B, axis1=-2, axis2=-1), dU, deg


def eigen_point_function(n: int, m: int, rtol: float) -> ca.Function:
    """One point's eigen-derivatives: (λ descending (m,), U row-major (m²,), ∂A (n m²,)) ->
    (B = Uᵀ∂AU, ∂U = U (F ∘ B), degenerate mask), each row-major (:class:`EigenKernel`, mapped over the points)."""
    lam, U, dA = ca.SX.sym("lam", m), ca.SX.sym("U", m * m), ca.SX.sym("dA", n * m * m)
    Um = ca.reshape(U, m, m).T  # row-major
    scale = ca.fmax(ca.fabs(lam[0]), 1e-300)
    deg = ca.SX.zeros(m, m)
    F = ca.SX.zeros(m, m)
    for j in range(m):
        for i in range(m):
            if i != j:
                gap = lam[i] - lam[j]
                d = ca.fabs(gap) <= rtol * scale
                deg[j, i] = d
                F[j, i] = ca.if_else(d, 0.0, 1.0 / ca.if_else(d, 1.0, gap))
    Bs, dUs = [], []
    for k in range(n):
        dAk = ca.reshape(dA[k * m * m:(k + 1) * m * m], m, m).T
        Bk = Um.T @ dAk @ Um
        Bs.append(Bk)
        dUs.append(Um @ (F * Bk))
    return ca.Function("eig_derivatives", [lam, U, dA], [ca.densify(_c_flat(Bs)), ca.densify(_c_flat(dUs)),
                                                         ca.densify(_c_flat([deg]))])
