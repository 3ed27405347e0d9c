"""QP and SOCP layer of the invariance controller.

* Corrective input (5.2.15): min ‖U - U_nom‖² s.t. A_I U ≤ b_I (ẏ_I ≤ 0), lb ≤ U ≤ ub.
  - :func:`analytic_correction` (5.2.16), U = U_nom + A_Iᵀ(A_I A_Iᵀ)⁻¹(b_I - A_I U_nom) (the
    thesis prints A_I(A_I A_Iᵀ)⁻¹, whose dimensions do not match; it is the transpose). It puts
    every active row on ẏ_i = 0, which is the QP solution when one row is active or all
    multipliers come out non-negative, and always a feasible input of (5.2.15) without bounds.
    It applies only when A_I has full row rank (fewer active rows than joints).
  - :class:`OsqpCorrection`: one OSQP object set up once for at most ``m_max`` rows; each step
    only ``update`` (q, Ax, l, u) and a warm-started ``solve`` (unused rows are [-inf, inf] with
    zero coefficients, so the sparsity pattern never changes).
  - :class:`DaqpCorrection`: DAQP (a dual active-set solver for small dense QPs, the one pink
    uses): the exact solution of (5.2.15) in one call (an active set, not ADMM iterations; nothing kept
    between steps), 9-10 µs of CPU per solve on the corrective QPs of closed-loop runs against OSQP's 19-44 µs
    of update + solve (benchmarks/bench_qp_solvers.py).
  - :class:`ClarabelCorrection`: Clarabel (interior point, no warm start), one solver per number
    of rows built once and then only given new data (``DefaultSolver.update``).
  - :class:`QpsolversCorrection`: any solver through qpsolvers' ``solve_qp`` (slow: it rebuilds
    the solver; kept as the uniform front for choosing and cross-checking solvers).
  - :func:`relaxed_correction`: when the rows conflict (with each other or with the bounds), the
    closest input that minimizes the violation: min ‖U - U_nom‖² + w‖s‖², A_I U - s ≤ b_I, s ≥ 0,
    lb ≤ U ≤ ub (always feasible), by Clarabel.
* Dangerous initial state (5.3.29)-(5.3.30): min A_p U s.t. UᵀU ≤ r² (DESIGN.md correction):
  :func:`socp_analytic` U = -r A_pᵀ/‖A_p‖, and :func:`socp_clarabel` / :class:`ClarabelSocp`
  (second-order cone, with optional acceleration bounds and linear rows G U ≤ h; the class keeps
  its solvers and updates their data).

Every solver returns a :class:`QPResult` with a :class:`SolveStatus` (and a detail string) and its
wall time; none raises in the control loop (errors become statuses).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from enum import Enum
from typing import Any, Callable

import numpy as np
import scipy.sparse as sp
from numpy import count_nonzero

from invariance.errors import SolverError
from invariance.finite import all_finite


class SolveStatus(str, Enum):
    """Outcome of a QP/SOCP solve (a str, so it compares equal to its value)."""

    SOLVED = "solved"
    INACCURATE = "solved_inaccurate"  # the solver's own "almost": accepted only if it verifies
    RELAXED = "relaxed"  # rows in conflict: the least-violation input of relaxed_correction
    INFEASIBLE = "infeasible"
    MAX_ITER = "max_iter"
    NOT_APPLICABLE = "not_applicable"  # the analytic formula does not apply (detail says why)
    DEGENERATE = "degenerate"  # e.g. A_p = 0 in (5.3.30): U = 0 (detail says why)
    UNCONTROLLABLE = "uncontrollable"  # every active row has A_i ≈ 0
    ERROR = "error"  # the solver raised (detail: the exception type)
    OTHER = "other"  # any other solver status (detail: the solver's name for it)


@dataclass
class QPResult:
    """What a solver returned: U (None if none), its :class:`SolveStatus`, solver name, wall time, iterations."""

    u: np.ndarray | None
    status: SolveStatus
    solver: str
    solve_time: float
    iterations: int = 0
    detail: str = ""

    @property
    def ok(self) -> bool:
        """True when the status is SOLVED and U is finite (one sum decides; NaN and ±inf propagate)."""
        u = self.u
        return self.status == SolveStatus.SOLVED and u is not None and (
            all_finite(u))

    @property
    def label(self) -> str:
        """``status`` or ``status:detail`` (for flags and recordings)."""
        return f"{self.status.value}:{self.detail}" if self.detail else self.status.value


def _bounds(n, lb, ub):
    if (type(lb) is np.ndarray and type(ub) is np.ndarray and lb.shape == ub.shape == (n,)
            and lb.dtype == ub.dtype == float):
        lb, ub = lb.copy(), ub.copy()  # the per-step box (arrays already): no broadcast
    else:
        lb = np.full(n, -np.inf) if lb is None else np.broadcast_to(np.asarray(lb, float), (n,)).copy()
        ub = np.full(n, np.inf) if ub is None else np.broadcast_to(np.asarray(ub, float), (n,)).copy()
    if count_nonzero(lb > ub):
        bad = np.flatnonzero(lb > ub)
        raise SolverError(f"acceleration bounds: lower > upper at {bad.tolist()} (lower={lb[bad].tolist()}, "
                          f"upper={ub[bad].tolist()})")
    return lb, ub


_SVALS: Callable[..., Any] | None
_SOLVE1: Callable[..., Any] | None
try:  # numpy's gufuncs without the Python wrappers (the same LAPACK calls, ~5 µs less each)
    from numpy.linalg import _umath_linalg as _ul

    _SVALS, _SOLVE1 = _ul.svd, _ul.solve1
except (ImportError, AttributeError):  # pragma: no cover - other numpy layouts
    _SVALS = _SOLVE1 = None


def _singular_values(G):
    if _SVALS is not None:
        s = _SVALS(G, signature="d->d")
        if np.isfinite(s).all():
            return s
    return np.linalg.svd(G, compute_uv=False)


def _solve(G, r):
    if _SOLVE1 is not None:
        x = _SOLVE1(G, r, signature="dd->d")
        if np.isfinite(x).all():
            return x
    return np.linalg.solve(G, r)


def analytic_correction(u_nom, A, b, rcond: float = 1e-10) -> QPResult:
    """(5.2.16); status NOT_APPLICABLE (detail says why) when A_I is empty, has more rows than columns or is
    rank deficient (then A_I A_Iᵀ is singular)."""
    t0 = time.perf_counter()
    m, n = A.shape
    if m == 0:
        return QPResult(np.array(u_nom, float), SolveStatus.SOLVED, "analytic", time.perf_counter() - t0)
    if m > n:
        return QPResult(None, SolveStatus.NOT_APPLICABLE, "analytic", time.perf_counter() - t0,
                        detail="more_rows_than_joints")
    if m == 1:  # G = a aᵀ is a scalar: its singular value is |G|, the solve a division
        a = A[0]
        g = float(a @ a)
        if abs(g) <= rcond * max(abs(g), 1e-300):
            return QPResult(None, SolveStatus.NOT_APPLICABLE, "analytic", time.perf_counter() - t0,
                            detail="rank_deficient")
        u = u_nom + a * ((b[0] - a @ u_nom) / g)
        return QPResult(u, SolveStatus.SOLVED, "analytic", time.perf_counter() - t0)
    G = A @ A.T
    s = _singular_values(G)
    if s[-1] <= rcond * max(s[0], 1e-300):
        return QPResult(None, SolveStatus.NOT_APPLICABLE, "analytic", time.perf_counter() - t0, detail="rank_deficient")
    u = u_nom + A.T @ _solve(G, b - A @ u_nom)
    return QPResult(u, SolveStatus.SOLVED, "analytic", time.perf_counter() - t0)


class OsqpCorrection:
    """Persistent OSQP object for (5.2.15) with up to ``m_max`` rows and box bounds.

    Polishing is off by default: OSQP 1.x prints "Polishing not needed - no active set detected"
    to stdout on every solve without an active set, whatever ``verbose`` says (osqp/osqp issue
    #785), which would flood a 1 kHz loop. Instead eps = 1e-8 (as accurate as polishing at 1e-6 on
    the tests' random problems, at the same cost).

    ``weights`` (n,), positive: the objective is ½(U - U_nom)ᵀ diag(w) (U - U_nom) instead (default
    w = 1; e.g. the slack weights of :mod:`invariance.control.baselines.distance_filter`).

    OSQP's termination check stays at its default interval (every 25 iterations): on the problems
    of closed-loop runs (benchmarks/bench_osqp_settings.py) checking every 10, 5 or 1 iterations
    saves 3-13, 4-20 or 8-28 % of the iterations but no CPU time (10, 5: the same within the noise;
    1: up to 2.4x slower, each check is a residual evaluation); only a problem repeated unchanged
    (warm-started at its solution, as in bench_step.py) stops sooner."""

    name = "osqp"

    def __init__(self, n: int, m_max: int, lb=None, ub=None, eps: float = 1e-8, max_iter: int = 4000,
                 polish: bool = False, weights=None):
        import osqp

        self.n, self.m_max = n, max(int(m_max), 1)
        self._w = None if weights is None else np.broadcast_to(np.asarray(weights, float), (n,)).copy()
        if self._w is not None and not np.all(np.isfinite(self._w) & (self._w > 0)):
            raise SolverError(f"OSQP weights must be positive and finite, got {self._w.tolist()}")
        self.lb, self.ub = _bounds(n, lb, ub)
        m = self.m_max
        # CSC of [A_block (m x n, dense pattern); I_n]: column j = rows 0..m-1, then m + j
        indices = np.concatenate([np.r_[np.arange(m), m + j] for j in range(n)])
        indptr = np.arange(n + 1) * (m + 1)
        self._Ax = np.zeros((n, m + 1))
        self._Ax[:, m] = 1.0
        self._Ax[:, :m] = 1.0  # non-zero placeholders for the setup, replaced by update()
        Acsc = sp.csc_matrix((self._Ax.ravel().copy(), indices, indptr), shape=(m + n, n))
        self._l = np.r_[np.full(m, -np.inf), self.lb]
        self._u = np.r_[np.full(m, np.inf), self.ub]
        self._osqp = osqp
        self.solver = osqp.OSQP()
        P = sp.eye(n, format="csc") if self._w is None else sp.diags(self._w, format="csc")
        self.solver.setup(P, np.zeros(n), Acsc, self._l.copy(), self._u.copy(),
                          verbose=False, eps_abs=eps, eps_rel=eps, max_iter=max_iter, polishing=polish,
                          warm_starting=True)
        self._Ax[:, :m] = 0.0
        self._inf = float(self.solver.constant("OSQP_INFTY"))
        self._u = np.minimum(self._u, self._inf)
        self._l = np.maximum(self._l, -self._inf)
        self._m_prev = m  # rows 0..m_prev-1 may hold coefficients of the last call
        raw = getattr(self.solver, "_solver", None)
        self._raw = raw if all(hasattr(raw, k) for k in ("update_data_vec", "update_data_mat", "solve")) else None
        self._l_new = False  # set_bounds was called: pass l with every update

    def set_bounds(self, lb, ub) -> None:
        """New box lb ≤ U ≤ ub for the next solves (e.g. :class:`~invariance.control.joint_box.JointLimitBox`)."""
        self.lb, self.ub = _bounds(self.n, lb, ub)
        m = self.m_max
        self._l[m:] = np.maximum(self.lb, -self._inf)
        self._u[m:] = np.minimum(self.ub, self._inf)
        self._l_new = True

    def solve(self, u_nom, A, b) -> QPResult:
        """(5.2.15) for these rows: min ‖U - U_nom‖² s.t. A U ≤ b, lb ≤ U ≤ ub (warm-started OSQP)."""
        t0 = time.perf_counter()
        m = A.shape[0]
        if m > self.m_max:
            return QPResult(None, SolveStatus.ERROR, self.name, time.perf_counter() - t0,
                            detail=f"too_many_rows({m}>{self.m_max})")
        Ax, uu, prev = self._Ax, self._u, self._m_prev
        if prev > m:  # rows used last time and not now: back to 0 coefficients, [-inf, inf]
            Ax[:, m:prev] = 0.0
            uu[m:prev] = self._inf
        Ax[:, :m] = A.T
        np.minimum(b, self._inf, out=uu[:m])  # as OSQP's update clips to OSQP_INFTY
        self._m_prev = m
        # once the box has moved, l is passed with every update (OSQP checks a u given alone against
        # its own copy of l, which it refused in closed loop although l ≤ u held)
        ll = self._l if self._l_new else None
        try:
            q = -np.asarray(u_nom, float) if self._w is None else -self._w * np.asarray(u_nom, float)
            if self._raw is not None:  # the extension calls behind OSQP.update/solve, minus the bookkeeping
                raw = self._raw
                if raw.update_data_vec(q=q, l=ll, u=uu):  # OSQP's exit flag: it refused the data
                    self._m_prev = self.m_max
                    return QPResult(None, SolveStatus.ERROR, self.name, time.perf_counter() - t0,
                                    detail="update_refused")
                raw.update_data_mat(P_x=None, P_i=None, A_x=Ax.ravel(), A_i=None)
                raw.solve()
                info = raw.info
                sv, it = int(info.status_val), int(info.iter)
                x = raw.solution.x
            else:
                if ll is not None:
                    self.solver.update(q=q, Ax=Ax.ravel(), l=ll, u=uu)
                else:
                    self.solver.update(q=q, Ax=Ax.ravel(), u=uu)
                res = self.solver.solve(raise_error=False)
                sv, it, x = int(res.info.status_val), int(res.info.iter), res.x
        except Exception as exc:  # noqa: BLE001
            self._m_prev = self.m_max
            return QPResult(None, SolveStatus.ERROR, self.name, time.perf_counter() - t0, detail=type(exc).__name__)
        st = _OSQP_STATUS.get(sv, SolveStatus.OTHER)
        x = None if x is None or not np.isfinite(x).all() else np.array(x)
        if st == SolveStatus.INACCURATE and x is not None:
            viol = max(np.max(A @ x - b, initial=0.0), np.max(self.lb - x, initial=0.0),
                       np.max(x - self.ub, initial=0.0))
            if viol <= 1e-6:
                st = SolveStatus.SOLVED
        return QPResult(x, st, self.name, time.perf_counter() - t0, it,
                        detail=f"osqp_status_{sv}" if st == SolveStatus.OTHER else "")


class DaqpCorrection:
    """(5.2.15) by DAQP (dual active set, dense): min ½‖U - U_nom‖²_W s.t. A U ≤ b, lb ≤ U ≤ ub.

    Nothing is kept between steps: for n ≈ 6-12 joints and a few rows one ``daqp.solve`` (the box
    as DAQP's simple bounds, the rows as its general constraints) is cheaper than updating a
    persistent workspace, and its solution is the active-set one (exact to rounding, not to an
    ADMM tolerance). ``primal_tol`` is the constraint violation DAQP accepts (1e-9: OSQP's eps of
    :class:`OsqpCorrection` is 1e-8). Exit flags: 1 → SOLVED, -1 → INFEASIBLE, -4 → MAX_ITER, any
    other → OTHER (detail ``daqp_exitflag_<k>``, e.g. -2 cycling)."""

    name = "daqp"

    def __init__(self, n: int, lb=None, ub=None, primal_tol: float = 1e-9, iter_limit: int = 1000, weights=None):
        import daqp

        self._daqp = daqp
        self.n = n
        self.primal_tol, self.iter_limit = float(primal_tol), int(iter_limit)
        w = np.ones(n) if weights is None else np.broadcast_to(np.asarray(weights, float), (n,)).copy()
        if not np.all(np.isfinite(w) & (w > 0)):
            raise SolverError(f"DAQP weights must be positive and finite, got {w.tolist()}")
        self._w = None if weights is None else w
        self._H = np.diag(w)
        self._Hw = np.zeros((n, n))  # the per-solve weights' H (solve(w=))
        self._sized = -1  # the row count the bound vectors [box; rows] are built for (-1: none yet)
        self.set_bounds(lb, ub)

    def set_bounds(self, lb, ub) -> None:
        """New box lb ≤ U ≤ ub for the next solves."""
        self.lb, self.ub = _bounds(self.n, lb, ub)
        self._bu0 = np.minimum(self.ub, _DAQP_INF)
        self._bl0 = np.maximum(self.lb, -_DAQP_INF)
        if self._sized >= 0:  # the box part of the bound vectors, in place (their row part is per solve)
            self._bu[:self.n], self._bl[:self.n] = self._bu0, self._bl0

    def solve(self, u_nom, A, b, w=None) -> QPResult:
        """(5.2.15) for these rows: min ‖U - U_nom‖² s.t. A U ≤ b, lb ≤ U ≤ ub (DAQP); with ``w`` (n
        positive weights) min (U - U_nom)ᵀ diag(w) (U - U_nom) instead of the constructor's weights."""
        t0 = time.perf_counter()
        m = len(A)
        n = self.n
        if m != self._sized:  # [box; rows]: the box part is fixed until set_bounds
            self._bu = np.r_[self._bu0, np.zeros(m)]
            self._bl = np.r_[self._bl0, np.full(m, -_DAQP_INF)]
            self._sense = np.zeros(n + m, dtype=np.intc)
            self._sized = m
        u_nom, A = np.asarray(u_nom, float), np.asarray(A, float)
        # DAQP takes a NaN row as never violated (every comparison false): non-finite data is refused
        # here (b may be +inf: no row; one sum decides the common case)
        sb = sum(b.tolist()) if type(b) is np.ndarray else float(np.sum(b))
        if not all_finite(A, u_nom) or (sb != sb and np.isnan(b).any()):
            return QPResult(None, SolveStatus.ERROR, self.name, time.perf_counter() - t0, detail="nonfinite_data")
        np.minimum(b, _DAQP_INF, out=self._bu[n:])
        H = self._H
        if w is not None:  # this solve's weights (the joint-limit weights: invariance.control.joint_weights)
            H = self._Hw
            H.flat[::n + 1] = w
            f = -w * u_nom
        else:
            f = -u_nom if self._w is None else -self._w * u_nom
        if not A.flags.c_contiguous:  # DAQP reads A row-major
            A = np.ascontiguousarray(A)
        try:
            x, _, flag, info = self._daqp.solve(H, f, A, self._bu, self._bl,
                                                self._sense, primal_tol=self.primal_tol,
                                                iter_limit=self.iter_limit)
        except Exception as exc:  # noqa: BLE001
            return QPResult(None, SolveStatus.ERROR, self.name, time.perf_counter() - t0, detail=type(exc).__name__)
        st = _DAQP_STATUS.get(flag, SolveStatus.OTHER)
        if st != SolveStatus.SOLVED:
            x = None
        elif not all_finite(x):
            x, st = None, SolveStatus.OTHER
        return QPResult(x, st, self.name, time.perf_counter() - t0, info["iterations"],
                        detail=f"daqp_exitflag_{flag}" if st == SolveStatus.OTHER else "")


_DAQP_INF = 1e30  # DAQP's infinity (DAQP_INF)
_DAQP_STATUS = {1: SolveStatus.SOLVED, -1: SolveStatus.INFEASIBLE, -4: SolveStatus.MAX_ITER}


_OSQP_STATUS = {1: SolveStatus.SOLVED, 2: SolveStatus.INACCURATE, 3: SolveStatus.INFEASIBLE, 4: SolveStatus.INFEASIBLE,
                7: SolveStatus.MAX_ITER}


def _clarabel_solve(P, q, Aineq, bineq, cones_extra=None, tol=1e-9):
    import clarabel

    st = clarabel.DefaultSettings()
    st.verbose = False
    st.tol_gap_abs = st.tol_gap_rel = st.tol_feas = tol
    blocks, rhs, cones = [], [], []
    if Aineq is not None and Aineq.shape[0] > 0:
        blocks.append(Aineq)
        rhs.append(bineq)
        cones.append(clarabel.NonnegativeConeT(Aineq.shape[0]))
    for Ab, bb, cone in cones_extra or []:
        blocks.append(Ab)
        rhs.append(bb)
        cones.append(cone)
    A = sp.csc_matrix(np.vstack(blocks)) if blocks else sp.csc_matrix((0, len(q)))
    b = np.concatenate(rhs) if rhs else np.zeros(0)
    solver = clarabel.DefaultSolver(sp.csc_matrix(np.triu(P)), np.asarray(q, float), A, b, cones, st)
    sol = solver.solve()
    x = np.array(sol.x)
    return (x if np.all(np.isfinite(x)) else None), _clarabel_status(sol), int(sol.iterations)


def _box_rows(n, lb, ub):
    rows, rhs = [], []
    fu, fl = np.isfinite(ub), np.isfinite(lb)
    if fu.any():
        rows.append(np.eye(n)[fu])
        rhs.append(ub[fu])
    if fl.any():
        rows.append(-np.eye(n)[fl])
        rhs.append(-lb[fl])
    return rows, rhs


def _clarabel_status(sol) -> SolveStatus:
    name = str(sol.status).split(".")[-1]
    if name == "Solved":
        return SolveStatus.SOLVED
    if name == "AlmostSolved":
        return SolveStatus.INACCURATE
    if "PrimalInfeasible" in name:
        return SolveStatus.INFEASIBLE
    if name == "MaxIterations":
        return SolveStatus.MAX_ITER
    return SolveStatus.OTHER


class _ClarabelFamily:
    """Clarabel problems min ½UᵀPU + qᵀU s.t. G U ≤ h (k dense rows), lb ≤ U ≤ ub (finite
    entries), optionally ‖U‖ ≤ r ((r, U) ∈ SOC(n + 1)), with P, the bounds and r fixed.

    One solver per row count k, built on first use from CSC arrays written directly (no dense
    to sparse conversion; the G block keeps its full pattern, zeros included, so a problem of
    the same k only needs ``update(q=, A=, b=)``: Clarabel's data updates, no rebuild). The
    solution is the same as a fresh build: an interior-point method does not warm start. If
    Clarabel refuses a data update (presolve removed rows, e.g. a bound of ±1e20), it is rebuilt."""

    MAX_SOLVERS = 64

    def __init__(self, n: int, P_diag, lb, ub, radius: float | None = None, tol: float = 1e-9):
        import clarabel

        self._cl = clarabel
        self.n = n
        self.P = sp.csc_matrix((np.asarray(P_diag, float), np.arange(n), np.arange(n + 1)), shape=(n, n)) \
            if P_diag is not None else sp.csc_matrix((n, n))
        self.fu, self.fl = np.isfinite(ub), np.isfinite(lb)
        self.nu, self.nl = int(self.fu.sum()), int(self.fl.sum())
        self.radius = radius
        self.box_rhs = np.r_[ub[self.fu], -lb[self.fl]]
        st = clarabel.DefaultSettings()
        st.verbose = False
        st.tol_gap_abs = st.tol_gap_rel = st.tol_feas = tol
        self.settings = st
        self._solvers: dict[int, list] = {}

    def set_bounds(self, lb, ub) -> None:
        """New values of the box (the same finite entries: the structure is kept); every kept solver's
        right-hand side follows at its next update."""
        fu, fl = np.isfinite(ub), np.isfinite(lb)
        if not (np.array_equal(fu, self.fu) and np.array_equal(fl, self.fl)):
            raise SolverError("set_bounds: the finite entries of the bounds must stay the same")
        self.box_rhs = np.r_[ub[fu], -lb[fl]]
        nbox = self.nu + self.nl
        for k, entry in self._solvers.items():
            entry[6][k:k + nbox] = self.box_rhs

    def _structure(self, k: int):
        n, fu, fl, nu = self.n, self.fu, self.fl, self.nu
        soc = self.radius is not None
        nbox = nu + self.nl
        ru = np.cumsum(fu) - 1 + k
        rl = np.cumsum(fl) - 1 + k + nu
        indices: list[int] = []
        gpos: list[int] = []
        values, indptr = [], [0]
        for j in range(n):
            gpos.extend(range(len(indices), len(indices) + k))
            indices.extend(range(k))
            values.extend([0.0] * k)
            if fu[j]:
                indices.append(int(ru[j]))
                values.append(1.0)
            if fl[j]:
                indices.append(int(rl[j]))
                values.append(-1.0)
            if soc:
                indices.append(k + nbox + 1 + j)
                values.append(-1.0)
            indptr.append(len(indices))
        rows = k + nbox + (n + 1 if soc else 0)
        b = np.r_[np.zeros(k), self.box_rhs, [self.radius] if soc else [], np.zeros(n if soc else 0)]
        cones = []
        if k + nbox:
            cones.append(self._cl.NonnegativeConeT(k + nbox))
        if soc:
            cones.append(self._cl.SecondOrderConeT(n + 1))
        return (np.array(indices, dtype=np.int64), np.array(indptr, dtype=np.int64), rows,
                np.array(values), np.array(gpos, dtype=np.int64), b, cones)

    def solve(self, q, G, h):
        """(x or None, status, iterations) for G (k, n), h (k,)."""
        k = 0 if G is None else G.shape[0]
        entry = self._solvers.get(k)
        if entry is None:
            if len(self._solvers) >= self.MAX_SOLVERS:
                self._solvers.clear()
            entry = [None, *self._structure(k)]
            self._solvers[k] = entry
        solver, indices, indptr, rows, values, gpos, b, cones = entry
        if k:
            values[gpos] = G.T.ravel()
            b[:k] = h
        q = np.asarray(q, float)
        if solver is not None and solver.is_data_update_allowed():
            solver.update(q=q, A=values, b=b)
        else:
            A = sp.csc_matrix((values.copy(), indices, indptr), shape=(rows, self.n))
            solver = self._cl.DefaultSolver(self.P, q, A, b.copy(), cones, self.settings)
            entry[0] = solver
        sol = solver.solve()
        x = np.array(sol.x)
        return (x if np.isfinite(x).all() else None), _clarabel_status(sol), int(sol.iterations)


class _FamilyBounds:
    """set_bounds for the solvers that keep a :class:`_ClarabelFamily` (``n``, ``lb``, ``ub``, ``_family``)."""

    n: int
    lb: np.ndarray
    ub: np.ndarray
    _family: _ClarabelFamily | None

    def set_bounds(self, lb, ub) -> None:
        """New box lb ≤ U ≤ ub for the next solves (the same finite entries)."""
        self.lb, self.ub = _bounds(self.n, lb, ub)
        if self._family is not None:
            self._family.set_bounds(self.lb, self.ub)


class ClarabelCorrection(_FamilyBounds):
    """(5.2.15) by Clarabel: one solver per number of rows, built once, then data updates."""

    name = "clarabel"

    def __init__(self, n: int, lb=None, ub=None, tol: float = 1e-9):
        self.n = n
        self.lb, self.ub = _bounds(n, lb, ub)
        self.tol = tol
        self._family: _ClarabelFamily | None = None

    def solve(self, u_nom, A, b) -> QPResult:
        """(5.2.15) for these rows: min ‖U - U_nom‖² s.t. A U ≤ b, lb ≤ U ≤ ub (Clarabel)."""
        t0 = time.perf_counter()
        try:
            if self._family is None:
                self._family = _ClarabelFamily(self.n, np.ones(self.n), self.lb, self.ub, tol=self.tol)
            x, st, it = self._family.solve(-np.asarray(u_nom, float), np.asarray(A, float), np.asarray(b, float))
        except Exception as exc:  # noqa: BLE001
            self._family = None
            return QPResult(None, SolveStatus.ERROR, self.name, time.perf_counter() - t0, detail=type(exc).__name__)
        return QPResult(x, st, self.name, time.perf_counter() - t0, it)


class QpsolversCorrection:
    """(5.2.15) through ``qpsolvers.solve_qp`` with any installed solver (rebuilds it per call)."""

    def __init__(self, n: int, solver: str, lb=None, ub=None):
        import qpsolvers

        if solver not in qpsolvers.available_solvers:
            raise SolverError(f"QP solver {solver!r} not available; installed: {qpsolvers.available_solvers}")
        self.n, self.solver = n, solver
        self.name = f"qpsolvers:{solver}"
        self.lb, self.ub = _bounds(n, lb, ub)

    def set_bounds(self, lb, ub) -> None:
        """New box lb ≤ U ≤ ub for the next solves."""
        self.lb, self.ub = _bounds(self.n, lb, ub)

    def solve(self, u_nom, A, b) -> QPResult:
        """(5.2.15) for these rows: min ‖U - U_nom‖² s.t. A U ≤ b, lb ≤ U ≤ ub (qpsolvers)."""
        import qpsolvers

        t0 = time.perf_counter()
        lb = np.where(np.isfinite(self.lb), self.lb, -1e20)
        ub = np.where(np.isfinite(self.ub), self.ub, 1e20)
        try:
            x = qpsolvers.solve_qp(np.eye(self.n), -np.asarray(u_nom, float), A, b, lb=lb, ub=ub,
                                   solver=self.solver)
        except Exception as exc:  # noqa: BLE001
            return QPResult(None, SolveStatus.ERROR, self.name, time.perf_counter() - t0, detail=type(exc).__name__)
        if x is None:
            return QPResult(None, SolveStatus.INFEASIBLE, self.name, time.perf_counter() - t0)
        return QPResult(np.asarray(x), SolveStatus.SOLVED, self.name, time.perf_counter() - t0)


def relaxed_correction(u_nom, A, b, lb=None, ub=None, weight: float = 1e6) -> QPResult:
    """min ‖U - U_nom‖² + w‖s‖², A U - s ≤ b, s ≥ 0, lb ≤ U ≤ ub (always feasible)."""
    t0 = time.perf_counter()
    m, n = A.shape
    lb, ub = _bounds(n, lb, ub)
    P = np.diag(np.r_[np.ones(n), np.full(m, weight)])
    q = np.r_[-np.asarray(u_nom, float), np.zeros(m)]
    rows, rhs = _box_rows(n, lb, ub)
    G = [np.hstack([A, -np.eye(m)]), np.hstack([np.zeros((m, n)), -np.eye(m)])]
    G += [np.hstack([r, np.zeros((r.shape[0], m))]) for r in rows]
    h = np.concatenate([b, np.zeros(m)] + rhs)
    try:
        x, st, it = _clarabel_solve(P, q, np.vstack(G), h)
    except Exception as exc:  # noqa: BLE001
        return QPResult(None, SolveStatus.ERROR, "clarabel_relaxed", time.perf_counter() - t0,
                        detail=type(exc).__name__)
    return QPResult(None if x is None else x[:n], st, "clarabel_relaxed", time.perf_counter() - t0, it)


def socp_analytic(A_p, r: float, tol: float = 1e-12) -> QPResult:
    """(5.3.30) corrected: U = -r A_pᵀ/‖A_p‖; status DEGENERATE, detail ``A_p=0`` (U = 0), if A_p ≈ 0."""
    t0 = time.perf_counter()
    a = np.asarray(A_p, float).ravel()
    na = np.linalg.norm(a)
    if not np.isfinite(na):
        return QPResult(np.zeros_like(a), SolveStatus.DEGENERATE, "socp_analytic", time.perf_counter() - t0,
                        detail="nonfinite")
    if na <= tol:
        return QPResult(np.zeros_like(a), SolveStatus.DEGENERATE, "socp_analytic", time.perf_counter() - t0,
                        detail="A_p=0")
    return QPResult(-r * a / na, SolveStatus.SOLVED, "socp_analytic", time.perf_counter() - t0)


class ClarabelSocp(_FamilyBounds):
    """min A_p U s.t. ‖U‖ ≤ r (5.3.29), lb ≤ U ≤ ub and optionally G U ≤ h, by Clarabel; the
    solvers are kept per number of rows of G and updated (see :class:`_ClarabelFamily`).

    The cone row block is b - A U = (r, U) ∈ SOC(n + 1)."""

    name = "socp_clarabel"

    def __init__(self, n: int, r: float, lb=None, ub=None, tol: float = 1e-9):
        self.n, self.r = n, float(r)
        self.lb, self.ub = _bounds(n, lb, ub)
        self.tol = tol
        self._family: _ClarabelFamily | None = None

    def solve(self, A_p, G=None, h=None) -> QPResult:
        """(5.3.29): min A_p U s.t. ‖U‖ ≤ r, lb ≤ U ≤ ub and, if given, G U ≤ h (Clarabel)."""
        t0 = time.perf_counter()
        a = np.asarray(A_p, float).ravel()
        try:
            if len(a) != self.n:
                # stays a builtin: caught just below and reported as the status "error:ValueError"
                raise ValueError(f"A_p has {len(a)} entries, the SOCP {self.n}")
            if self._family is None:
                self._family = _ClarabelFamily(self.n, None, self.lb, self.ub, radius=self.r, tol=self.tol)
            if G is not None and len(G):
                G, h = np.atleast_2d(np.asarray(G, float)), np.atleast_1d(np.asarray(h, float))
            else:
                G = h = None
            x, st, it = self._family.solve(a, G, h)
        except Exception as exc:  # noqa: BLE001
            self._family = None
            return QPResult(None, SolveStatus.ERROR, self.name, time.perf_counter() - t0, detail=type(exc).__name__)
        return QPResult(x, st, self.name, time.perf_counter() - t0, it)


def socp_clarabel(A_p, r: float, lb=None, ub=None, G=None, h=None) -> QPResult:
    """min A_p U s.t. ‖U‖ ≤ r (5.3.29), optionally lb ≤ U ≤ ub and G U ≤ h, by Clarabel (built
    for this call; the controller keeps a :class:`ClarabelSocp`)."""
    t0 = time.perf_counter()
    a = np.asarray(A_p, float).ravel()
    res = ClarabelSocp(len(a), r, lb, ub).solve(a, G, h)
    res.solve_time = time.perf_counter() - t0
    return res
