"""Everything smooth of :meth:`ConstraintEvaluator.evaluate` from (q, q̇) in one compiled call.

The approach of :mod:`invariance.measures.manipulability_kernel`: the robot's forward kinematics are CasADi SX
(:func:`invariance.measures.manipulability_kernel.symbolic_kinematics`, checked against Pinocchio when built), so the
point motion of :mod:`invariance.measures.point_motion` is evaluated in C instead of numpy:

* world screws S_j = (ω_j, v_j) (v_j at the world origin) and their time derivatives
  Ṡ_j = ∂S_j/∂q q̇ (CasADi forward AD of the symbolic kinematics);
* per point p = R_j p_loc + t_j, J_v,j = (v_j + ω_j × p) m_j (m the support mask),
  ṗ = J_v q̇, J̇_v,j = (v̇_j + ω̇_j × p + ω_j × ṗ) m_j, a0 = J̇_v q̇ (same formulas as
  :class:`~invariance.measures.point_motion.PointMotion`);
* per (point, weight) slot of a preparatory constraint, A = J_v W J_vᵀ and
  Ȧ = J̇_v W J_vᵀ + J_v W J̇_vᵀ + J_v Ẇ J_vᵀ, W = I or M⁻¹ (symmetrized from Pinocchio's upper
  triangle), Ẇ = -M⁻¹(C + Cᵀ)M⁻¹ (:mod:`invariance.measures.eigen_rates`);
* the eigen-pairs of each slot's A by cyclic Jacobi in the same graph
  (:mod:`invariance.codegen.symmetric_eigen`: numpy's layout and accuracy; u1 has the rotations' sign,
  which the ridge rule sign(0) := +1 uses as it used LAPACK's) and the major eigen-pair rates
  (A.3.22)-(A.3.24) along Ȧ with the degeneracy rule of
  :func:`invariance.measures.manipulability.eigen_decomposition` (|λi - λj| <= EIG_GAP_RTOL·max(|λ1|, 1e-300));
* every constraint's pair function (unchanged: :meth:`Constraint.pair_function`) on
  x = p - x_obj, ẋ = ṗ - ẋ_obj, a0 - ẍ_obj and the parameters, all pairs in one graph, x taken from
  the object's surface when the pair has a clearance radius r (:mod:`~invariance.constraints.clearance`:
  x ← x·max(‖x‖ - r, SURFACE_FLOOR)/‖x‖ where r > 0; r = 0 leaves x as it is, bit for bit);
  the pairs of a swept look-ahead copy (a set with ``swept``) get the relative kinematics to the
  nearest point of the object's path instead, (x_t, ẋ_t, G J_v, a_t) of
  :func:`~invariance.constraints.lookahead.tube_function` from the real object's state and τ (one
  more mapped call per entry).

The point motion, the manipulability slots, the eigen-rates and each constraint's pairs are CasADi
``map``s (:func:`invariance.codegen.mapped_kernel.map_points`: loops in the generated C), so the
code's size and its compile time do not grow with the number of points and pairs.

Per step: [q, q̇ (, M⁻¹, C)] are written into one input buffer; one call returns the rows
(y_i, A_i, b_i), the λ1-repeated flags of the rows and the point motion. (Until the eigen-pairs were
compiled, a first call returned the slots' A, numpy's eigh decomposed them and a second call read the
eigen-pairs from the buffer: 3 µs per slot in LAPACK and two calls, against well under 1 µs per slot
now.)
The object states, the points' local positions p_loc and the parameters live in the buffer too
(parameters and p_loc written only when they change: p_loc once for fixed control points, every
step for the moving points of whole-body mode, :mod:`invariance.control.whole_body_invariance`;
the same compiled code serves both). The call is a :class:`~invariance.codegen.compiler.CompiledFunction`
(gcc, disk cache).
"""
from __future__ import annotations

import casadi as ca
import numpy as np

from invariance.codegen.compiler import CompiledFunction, segments
from invariance.codegen.mapped_kernel import map_points
from invariance.codegen.symbolic_kinematics import check_symbolic_fk, symbolic_kinematics
from invariance.codegen.symmetric_eigen import eigen3_function
from invariance.constraints.clearance import SURFACE_FLOOR
from invariance.constraints.design import JointConstraint
from invariance.constraints.lookahead import segment, tube_function
from invariance.constraints.preparatory import PreparatoryConstraint
from invariance.measures.result import EIG_GAP_RTOL


def _robot_function(model) -> ca.Function:
    """[q, q̇] -> frames 12(n+1) (R column-major, t; joint 0 = identity), ω, v, ω̇, v̇ (3n each)."""
    n = model.nv
    q, dq = ca.SX.sym("q", n), ca.SX.sym("dq", n)
    Rs, ps, w_cols, v_cols = symbolic_kinematics(model, q)
    check_symbolic_fk(model, Rs, ps, q)
    frames = ca.vertcat(*[ca.vertcat(ca.vec(R), p) for R, p in zip(Rs, ps)])
    w, v = ca.vertcat(*w_cols), ca.vertcat(*v_cols)
    wd, vd = ca.jtimes(w, q, dq), ca.jtimes(v, q, dq)
    return ca.Function("robot_motion", [q, dq], [ca.densify(o) for o in (frames, w, v, wd, vd)])


def _point_function(n: int) -> ca.Function:
    """(frame 12, p_loc 3, support n, ω, v, ω̇, v̇ (3n), q̇) -> p, ṗ, J_v (3 x n), J̇_v (3 x n), J̇_v q̇, R,
    J_vᵀ, J̇_vᵀ, Rᵀ (the transposes: their column-major entries are the C order of J_v, J̇_v, R)."""
    frame, loc, sup = ca.SX.sym("frame", 12), ca.SX.sym("local", 3), ca.SX.sym("support", n)
    w, v, wd, vd = (ca.SX.sym(s, 3 * n) for s in ("w", "v", "wd", "vd"))
    dq = ca.SX.sym("dq", n)
    R, t = ca.reshape(frame[:9], 3, 3), frame[9:]
    p = R @ loc + t
    Jv = ca.horzcat(*[(v[3 * c:3 * c + 3] + ca.cross(w[3 * c:3 * c + 3], p)) * sup[c] for c in range(n)])
    pd = Jv @ dq
    Jdv = ca.horzcat(*[(vd[3 * c:3 * c + 3] + ca.cross(wd[3 * c:3 * c + 3], p) + ca.cross(w[3 * c:3 * c + 3], pd))
                       * sup[c] for c in range(n)])
    outs = [p, pd, Jv, Jdv, Jdv @ dq, R, Jv.T, Jdv.T, R.T]  # the last three: column-major of the transposes = C order
    return ca.Function("point_motion", [frame, loc, sup, w, v, wd, vd, dq], [ca.densify(o) for o in outs])


def _manip_function(n: int, dynamic: bool) -> ca.Function:
    """(J_v, J̇_v (3 x n)[, M⁻¹, C row-major]) -> A, Ȧ (3 x 3)."""
    Jv, Jdv = ca.SX.sym("Jv", 3, n), ca.SX.sym("Jdv", 3, n)
    args = [Jv, Jdv]
    if dynamic:
        Mi, C = ca.SX.sym("Minv", n * n), ca.SX.sym("C", n * n)
        args += [Mi, C]
        W = ca.reshape(Mi, n, n).T
        W = ca.triu(W) + ca.triu(W, False).T
        Cm = ca.reshape(C, n, n).T
        Wd = -W @ (Cm + Cm.T) @ W
        JW = Jv @ W
        A = JW @ Jv.T
        T = Jdv @ JW.T
        Ad = T + T.T + Jv @ Wd @ Jv.T
    else:
        A = Jv @ Jv.T
        T = Jdv @ Jv.T
        Ad = T + T.T
    return ca.Function(f"manip_{'dyn' if dynamic else 'kin'}", args, [ca.densify(A), ca.densify(Ad)])


def _major_axis_function(rtol: float = EIG_GAP_RTOL) -> ca.Function:
    """(eigenvalues ascending (3), eigenvectors (3 x 3 row-major, columns), Ȧ (3 x 3))
    -> λ1, u1, λ̇1, u̇1, repeated (λ1 = λ2), as major_axis_rates / eigen_decomposition."""
    lam_in, U_in, Ad = ca.SX.sym("lam", 3), ca.SX.sym("U", 9), ca.SX.sym("Adot", 3, 3)
    Ua = ca.reshape(U_in, 3, 3).T  # row-major input: columns are the eigenvectors
    lam = [lam_in[2], lam_in[1], lam_in[0]]  # descending
    u = [Ua[:, 2], Ua[:, 1], Ua[:, 0]]
    scale = ca.fmax(ca.fabs(lam[0]), 1e-300)
    Au1 = Ad @ u[0]
    dlam1 = ca.dot(u[0], Au1)
    du1 = ca.SX.zeros(3)
    deg01 = None
    for j in (1, 2):
        gap = lam[0] - lam[j]
        d = ca.fabs(gap) <= rtol * scale
        if j == 1:
            deg01 = d
        F = ca.if_else(d, 0.0, 1.0 / ca.if_else(d, 1.0, gap))
        du1 = du1 + u[j] * (F * ca.dot(u[j], Au1))
    assert deg01 is not None  # set at j == 1
    return ca.Function("major_axis", [lam_in, U_in, Ad], [lam[0], u[0], dlam1, du1, deg01])


def _swept(tube, x, xd, J, a, pos, pdot, a0, XO, VO, AO, O_e, Kr, taus):
    """The pairs of swept copies (slots >= Kr) of one entry with the relative kinematics of
    :func:`~invariance.constraints.lookahead.tube_function` (from the real object's state and τ), the
    others as given; columns in pair order."""
    ci = [i for i, o in enumerate(O_e) if o >= Kr]
    ri = [i for i, o in enumerate(O_e) if o < Kr]
    k = [O_e[i] % Kr for i in ci]
    tau = ca.repmat(ca.DM([taus[O_e[i] // Kr - 1] for i in ci]).T, 3, 1)
    d, dd = segment(VO[:, k], AO[:, k], tau)
    outs = map_points(tube, len(ci), [pos[:, ci] - XO[:, k], pdot[:, ci] - VO[:, k], d, dd, J[:, ci],
                                      a0[:, ci] - AO[:, k]])
    order = np.argsort(np.r_[ri, ci]).tolist()  # the columns [real | copies] back in pair order
    return tuple(ca.horzcat(m[:, ri], o)[:, order] if ri else o[:, order] for m, o in zip((x, xd, J, a), outs))


class ConstraintKernel:
    """The compiled call of :class:`~invariance.constraints.constraint_set.ConstraintEvaluator` (module doc).

    Buffer layout (one float64 vector): q, q̇, [M⁻¹, C (n² each, row-major) if a dynamic-weight
    preparatory constraint exists], object positions, velocities, accelerations (K, 3 each), the points'
    local positions p_loc (P, 3) in their parent joint frames (:attr:`local`), the clearance radii r
    (P, K) per (point, object) (:attr:`ro`), parameters of every
    entry (N_e, n_params) in entry order. Output: rows (m, n + 2),
    λ1-repeated flag per row (m), then per point p (P, 3), ṗ (P, 3), J_v (P, 3, n), J̇_v (P, 3, n),
    J̇_v q̇ (P, 3), R (P, 3, 3) (C order)."""

    def __init__(self, cset, layout, m: int, compile: bool = True):
        model = cset.model
        n, P, K = cset.n, len(cset.points), max(cset.n_objects, 1)
        self.n, self.P, self.K, self.m = n, P, K, m
        from invariance.measures.control_points import ControlPointSet

        cps = ControlPointSet(model, cset.points, compiled=False)
        robot = _robot_function(model)
        point = _point_function(n)
        # manipulability slots: (point, weight) of every preparatory constraint
        slots: list[tuple[int, str]] = []
        for e, *_ in layout:
            c = e.constraint
            if isinstance(c, PreparatoryConstraint):
                for p in e.points:
                    if (int(p), c.weight) not in slots:
                        slots.append((int(p), c.weight))
        self.slots = slots
        S = len(slots)
        self.S = S
        dynamic = any(w == "dynamic" for _, w in slots)
        self.dynamic = dynamic
        sizes: list[tuple[object, int]] = [("q", n), ("dq", n)]
        if dynamic:
            sizes += [("Minv", n * n), ("C", n * n)]
        self.n_prefix = sum(s for _, s in sizes)
        sizes += [("xo", 3 * K), ("vo", 3 * K), ("ao", 3 * K), ("local", 3 * P), ("ro", P * K)]
        npars = []
        for k, (e, _, _, N) in enumerate(layout):  # the parameters of every entry, (N_e, n_params) each
            c = e.constraint
            npar = c.n_params_total if isinstance(c, PreparatoryConstraint) else c.n_params
            sizes.append((("params", k), N * npar))
            npars.append((N, npar))
        seg = segments(sizes)
        self.param_offsets = [(seg[("params", k)][0], N, npar) for k, (N, npar) in enumerate(npars)]
        n_in = sum(s for _, s in sizes)
        z = ca.MX.sym("z", n_in)
        self.segments = seg

        def part(name):
            a, b = seg[name]
            return z[a:b]

        q, dq = part("q"), part("dq")
        frames, w, v, wd, vd = robot(q, dq)
        # every point in one mapped call (a loop in C: the code does not grow with P)
        sel = ca.reshape(frames, 12, n + 1)[:, [int(j) for j in cps.parent_joint]]  # (12, P) parent frames
        # the points' link-local positions are an input (segment "local"): written once for fixed points,
        # every step for the moving points of a whole-body set (ConstraintEvaluator.set_local_positions)
        pm = map_points(point, P, [sel, ca.reshape(part("local"), 3, P), ca.DM(cps.support.T), w, v, wd, vd, dq])
        pos, pdot, Jv_all, Jdv_all, a0_all = pm[:5]  # (3, P), (3, P), (3n, P), (3n, P), (3, P)
        extra = [part("Minv"), part("C")] if dynamic else []
        # manipulability slots, one mapped call per weight, columns in slot order
        A_cols: list = [None] * S
        Ad_cols: list = [None] * S
        for wt in ("kinematic", "dynamic"):
            group = [i for i, (_, w_) in enumerate(slots) if w_ == wt]
            if not group:
                continue
            pts = [slots[i][0] for i in group]
            A_w, Ad_w = map_points(_manip_function(n, wt == "dynamic"), len(group),
                                   [Jv_all[:, pts], Jdv_all[:, pts]] + (extra if wt == "dynamic" else []))
            for k, i in enumerate(group):
                A_cols[i], Ad_cols[i] = A_w[:, k], Ad_w[:, k]
        if S:  # the slots' eigen-pairs (Jacobi, in this call) and their rates: λ1, u1, λ̇1, u̇1, repeated, each (·, S)
            lam_s, U_s = map_points(eigen3_function(), S, [ca.horzcat(*A_cols)])
            rates = map_points(_major_axis_function(), S, [lam_s, U_s, ca.horzcat(*Ad_cols)])
        slot_index = {sl: i for i, sl in enumerate(slots)}
        xo_a, vo_a, ao_a = seg["xo"][0], seg["vo"][0], seg["ao"][0]
        XO = ca.reshape(z[xo_a:xo_a + 3 * K], 3, K)
        VO = ca.reshape(z[vo_a:vo_a + 3 * K], 3, K)
        AO = ca.reshape(z[ao_a:ao_a + 3 * K], 3, K)
        ro_a = seg["ro"][0]
        taus, Kr = tuple(cset.lookahead), max(int(cset.n_real), 1)
        tube = tube_function(n) if taus and getattr(cset, "swept", False) else None
        rows_out: list[ca.DM | ca.MX] = []
        rep_out: list[ca.DM | ca.MX] = []
        for (e, _, _, N), (op, _, npar) in zip(layout, self.param_offsets):
            c = e.constraint
            f = c.pair_function(n)
            if isinstance(c, JointConstraint):
                for k in range(N):
                    rows_out.append(f(ca.vertcat(q, dq, z[op + k * npar:op + (k + 1) * npar])))
                    rep_out.append(ca.DM.zeros(c.n_out))
                continue
            P_e, O_e = [int(p) for p in e.points], [int(o) for o in e.objects]
            x_c = pos[:, P_e] - XO[:, O_e]  # from the object's position
            xd_e, J_e, a_e = pdot[:, P_e] - VO[:, O_e], Jv_all[:, P_e], a0_all[:, P_e] - AO[:, O_e]
            if tube is not None and any(o >= Kr for o in O_e):  # swept copies: to the segment's nearest point
                x_c, xd_e, J_e, a_e = _swept(tube, x_c, xd_e, J_e, a_e, pos[:, P_e], pdot[:, P_e],
                                             a0_all[:, P_e], XO, VO, AO, O_e, Kr, taus)
            r_e = z[[ro_a + p * K + o for p, o in zip(P_e, O_e)]].T  # (1, N) the pairs' clearance radii
            d_c = ca.sqrt(ca.sum1(x_c * x_c))
            scale = ca.if_else(r_e > 0, ca.fmax(d_c - r_e, SURFACE_FLOOR) / d_c, 1.0)  # r = 0: x itself
            x = x_c * ca.repmat(scale, 3, 1)  # from the object's surface
            zz = [x, xd_e, J_e, a_e,
                  ca.reshape(z[op:op + N * npar], npar, N)]  # the entry's parameters (N, npar) row-major
            if isinstance(c, PreparatoryConstraint):
                si = [slot_index[(p, c.weight)] for p in P_e]
                lam1, u1, dlam1, du1, rep = (r[:, si] for r in rates)
                zz += [lam1, u1, dlam1, du1]
                rep_out.append(ca.vec(rep))
            else:
                rep_out.append(ca.DM.zeros(N))
            rows_out.append(ca.vec(map_points(f, N, [ca.vertcat(*zz)])[0]))  # pair-major, as one call per pair
        motion = [ca.vec(pm[j]) for j in (0, 1, 6, 7, 4, 8)]  # p, ṗ, J_v, J̇_v, J̇_v q̇, R in C order
        F = ca.Function("constraint_kernel", [z], [ca.densify(ca.vertcat(*rows_out, *rep_out, *motion))])
        self.function = F
        self.compiled = CompiledFunction(F, compile=compile)
        self.buffer = self.compiled.input_buffer
        views = self.compiled.input_views(sizes)
        self.q, self.dq = views["q"], views["dq"]
        if dynamic:
            self.Minv = views["Minv"].reshape(n, n)
            self.C = views["C"].reshape(n, n)
        self.xo = views["xo"].reshape(K, 3)
        self.vo = views["vo"].reshape(K, 3)
        self.ao = views["ao"].reshape(K, 3)
        self.local = views["local"].reshape(P, 3)  # p_loc of every point, parent joint frame
        self.local[...] = cps.local_positions
        self.ro = views["ro"].reshape(P, K)  # clearance radius r per (point, object), 0: from the position
        self.params = [views[("params", k)].reshape(N, npar) for k, (N, npar) in enumerate(npars)]
        mn = m * (n + 2)
        self.out_rows = (0, mn)
        self.out_rep = (mn, mn + m)
        o = mn + m
        self.out_motion = []
        for shape in ((P, 3), (P, 3), (P, 3, n), (P, 3, n), (P, 3), (P, 3, 3)):
            size = int(np.prod(shape))
            self.out_motion.append((o, o + size, shape))
            o += size
