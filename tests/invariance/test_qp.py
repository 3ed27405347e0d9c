"""QP (5.2.15)-(5.2.16) and SOCP (5.3.29)-(5.3.30) solvers: agreement, KKT, bounds, statuses."""
import numpy as np
import pytest

from invariance.control.qp import (
    ClarabelCorrection,
    DaqpCorrection,
    OsqpCorrection,
    QpsolversCorrection,
    SolveStatus,
    analytic_correction,
    relaxed_correction,
    socp_analytic,
    socp_clarabel,
)
from invariance.errors import SolverError

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")


def kkt_ok(u, u_nom, A, b, lb, ub, tol=1e-6):
    """Feasibility and optimality of min ½‖u - u_nom‖² s.t. Au ≤ b, lb ≤ u ≤ ub via NNLS on active rows."""
    from scipy.optimize import nnls

    if np.max(A @ u - b, initial=0) > tol or np.any(u < lb - tol) or np.any(u > ub + tol):
        return False
    rows = [a for a, bi in zip(A, b) if abs(a @ u - bi) <= 1e-5]
    n = len(u)
    rows += [np.eye(n)[i] for i in range(n) if abs(u[i] - ub[i]) <= 1e-5]
    rows += [-np.eye(n)[i] for i in range(n) if abs(u[i] - lb[i]) <= 1e-5]
    g = u_nom - u  # stationarity: u - u_nom + Σ μ_i a_i = 0, μ ≥ 0
    if not rows:
        return np.linalg.norm(g) <= tol
    mu, res = nnls(np.array(rows).T, g)
    return res <= 1e-5 * (1 + np.linalg.norm(g))


@pytest.mark.parametrize("seed", range(5))
def test_solvers_agree_and_satisfy_kkt(seed):
    rng = np.random.default_rng(seed)
    n, m = 6, 3
    A, b, u_nom = rng.normal(size=(m, n)), rng.normal(size=m), rng.normal(size=n) * 3
    lb, ub = -np.full(n, 4.0), np.full(n, 4.0)
    sols = {}
    for s in (OsqpCorrection(n, 10, lb, ub), DaqpCorrection(n, lb, ub), ClarabelCorrection(n, lb, ub),
              QpsolversCorrection(n, "clarabel", lb, ub)):
        r = s.solve(u_nom, A, b)
        assert r.ok, (s.name, r.status)
        assert r.solve_time > 0
        assert kkt_ok(r.u, u_nom, A, b, lb, ub), s.name
        sols[s.name] = r.u
    ref = sols["clarabel"]
    for k, u in sols.items():
        np.testing.assert_allclose(u, ref, atol=1e-6, err_msg=k)


def test_osqp_persistent_object_warm_starts_over_changing_active_sets():
    rng = np.random.default_rng(1)
    n = 6
    osqp_s, cl = OsqpCorrection(n, 8), ClarabelCorrection(n)
    for k in range(30):
        m = rng.integers(1, 8)
        A, b, u_nom = rng.normal(size=(m, n)), rng.normal(size=m), rng.normal(size=n)
        r1, r2 = osqp_s.solve(u_nom, A, b), cl.solve(u_nom, A, b)
        if m <= n:
            assert r1.ok and r2.ok
            np.testing.assert_allclose(r1.u, r2.u, atol=1e-6)


def test_daqp_over_changing_row_counts_bounds_and_weights_equals_clarabel():
    """DaqpCorrection keeps nothing between solves but its bound vectors (per row count): any
    sequence of row counts, a moved box (set_bounds) and weights give Clarabel's solution of
    min ½(U - U_nom)ᵀW(U - U_nom) s.t. A U ≤ b, lb ≤ U ≤ ub, feasible to DAQP's 1e-9."""
    from qpsolvers import solve_qp

    rng = np.random.default_rng(4)
    n = 7
    d = DaqpCorrection(n, -5.0, 5.0)
    w = rng.uniform(0.5, 3.0, n)
    dw = DaqpCorrection(n, -5.0, 5.0, weights=w)
    for k in range(40):
        m = int(rng.integers(1, 10))
        A, b, u_nom = rng.normal(size=(m, n)), rng.normal(size=m), rng.normal(size=n) * 4
        if k == 20:  # the joint limits' box moves (JointLimitBox)
            lb, ub = -rng.uniform(1, 5, n), rng.uniform(1, 5, n)
            d.set_bounds(lb, ub)
            dw.set_bounds(lb, ub)
        lb, ub = d.lb, d.ub
        for s, W in ((d, np.ones(n)), (dw, w)):
            r = s.solve(u_nom, A, b)
            ref = solve_qp(np.diag(W), -W * u_nom, A, b, lb=lb, ub=ub, solver="clarabel", tol_gap_abs=1e-11,
                           tol_gap_rel=1e-11, tol_feas=1e-11)
            if ref is None:
                assert r.status == SolveStatus.INFEASIBLE, (k, r.label)
                continue
            assert r.ok and r.iterations >= 0, (k, r.label)
            assert np.max(A @ r.u - b) <= 1e-9 and np.all(r.u >= lb - 1e-9) and np.all(r.u <= ub + 1e-9)
            np.testing.assert_allclose(r.u, ref, atol=1e-6, err_msg=str(k))
    with pytest.raises(SolverError, match="weights"):
        DaqpCorrection(3, weights=[1.0, 0.0, 1.0])


def test_daqp_without_bounds_and_its_iteration_limit():
    """Infinite bounds are DAQP's ±1e30 (never active); an iteration limit too small gives MAX_ITER
    (a solver fault: the controller's chain goes on to OSQP), not a wrong input."""
    rng = np.random.default_rng(5)
    n, m = 6, 5
    A, b, u_nom = rng.normal(size=(m, n)), rng.normal(size=m) - 3.0, rng.normal(size=n) * 5
    r = DaqpCorrection(n).solve(u_nom, A, b)
    assert r.ok
    np.testing.assert_allclose(r.u, ClarabelCorrection(n).solve(u_nom, A, b).u, atol=1e-6)
    assert kkt_ok(r.u, u_nom, A, b, np.full(n, -np.inf), np.full(n, np.inf))
    assert r.iterations >= 2  # several rows active at the solution: more than one pivot
    short = DaqpCorrection(n, iter_limit=1).solve(u_nom, A, b)
    assert short.u is None and short.status == SolveStatus.MAX_ITER


def test_analytic_equals_qp_for_one_active_row_and_for_nonnegative_multipliers():
    rng = np.random.default_rng(2)
    n = 6
    for _ in range(10):
        a, u_nom = rng.normal(size=(1, n)), rng.normal(size=n)
        b = a @ u_nom - 0.5  # the nominal input violates: ẏ(U_nom) = 0.5 > 0, as in (5.2.13)
        ra, rq = analytic_correction(u_nom, a, b), ClarabelCorrection(n).solve(u_nom, a, b)
        np.testing.assert_allclose(ra.u, rq.u, atol=1e-7)
        np.testing.assert_allclose(a @ ra.u, b, atol=1e-12)  # ẏ = 0 on the boundary
    # two rows, orthogonal, both violated: multipliers are positive, analytic = QP
    A = np.eye(n)[:2]
    u_nom = np.r_[1.0, 2.0, np.zeros(n - 2)]
    b = np.zeros(2)
    np.testing.assert_allclose(analytic_correction(u_nom, A, b).u, ClarabelCorrection(n).solve(u_nom, A, b).u,
                               atol=1e-7)


def test_analytic_not_applicable_cases_give_status():
    n = 3
    r = analytic_correction(np.zeros(n), np.ones((4, n)), np.zeros(4))
    assert r.u is None and r.label == "not_applicable:more_rows_than_joints"
    r = analytic_correction(np.zeros(n), np.array([[1.0, 0, 0], [2.0, 0, 0]]), np.zeros(2))
    assert r.u is None and r.label == "not_applicable:rank_deficient"


def test_infeasible_qp_gives_status_and_relaxed_input():
    n = 4
    A = np.array([[1.0, 0, 0, 0], [-1.0, 0, 0, 0]])
    b = np.array([-1.0, -1.0])  # u0 ≤ -1 and u0 ≥ 1: conflicting
    u_nom = np.ones(n)
    for s in (OsqpCorrection(n, 4), DaqpCorrection(n), ClarabelCorrection(n)):
        r = s.solve(u_nom, A, b)
        assert not r.ok and r.status == SolveStatus.INFEASIBLE, s.name
    rr = relaxed_correction(u_nom, A, b)
    assert rr.u is not None and np.all(np.isfinite(rr.u))
    np.testing.assert_allclose(rr.u, [0.0, 1.0, 1.0, 1.0], atol=1e-5)  # violation split evenly
    # bounds conflicting with a row
    r = OsqpCorrection(n, 2, lb=-1, ub=1).solve(u_nom, np.array([[1.0, 0, 0, 0]]), np.array([-2.0]))
    assert not r.ok
    assert np.all(np.isfinite(relaxed_correction(u_nom, np.array([[1.0, 0, 0, 0]]), np.array([-2.0]), -1, 1).u))


def test_nonfinite_data_gives_status_not_exception():
    r = OsqpCorrection(3, 2).solve(np.zeros(3), np.array([[np.nan, 0, 0]]), np.array([0.0]))
    assert not r.ok
    r = ClarabelCorrection(3).solve(np.zeros(3), np.array([[np.inf, 0, 0]]), np.array([0.0]))
    assert not r.ok
    for bad in (np.nan, np.inf):
        r = DaqpCorrection(3).solve(np.zeros(3), np.array([[bad, 0, 0]]), np.array([0.0]))
        assert not r.ok and r.u is None, (bad, r.label)
    r = socp_analytic(np.array([np.nan, 1.0]), 1.0)
    assert r.status == SolveStatus.DEGENERATE and np.all(np.isfinite(r.u))


@pytest.mark.parametrize("seed", range(10))
def test_socp_clarabel_equals_analytic(seed):
    rng = np.random.default_rng(seed)
    n = 6 if seed % 2 else 2
    a, r = rng.normal(size=n), rng.uniform(0.5, 20)
    ua, uc = socp_analytic(a, r), socp_clarabel(a, r)
    assert ua.ok and uc.ok
    np.testing.assert_allclose(uc.u, ua.u, atol=1e-7 * r)
    assert abs(np.linalg.norm(ua.u) - r) < 1e-12 * r
    np.testing.assert_allclose(a @ ua.u, -r * np.linalg.norm(a), rtol=1e-12)


def test_socp_with_bounds_is_feasible_and_no_worse_than_clipped_analytic():
    rng = np.random.default_rng(3)
    n, r = 6, 5.0
    for _ in range(10):
        a = rng.normal(size=n)
        lb, ub = -np.full(n, 1.5), np.full(n, 1.5)
        res = socp_clarabel(a, r, lb, ub)
        assert res.ok
        u = res.u
        assert np.all(u >= lb - 1e-7) and np.all(u <= ub + 1e-7) and u @ u <= r**2 + 1e-6
        clipped = np.clip(socp_analytic(a, r).u, lb, ub)
        assert a @ u <= a @ clipped + 1e-7
        # when the ball is inside the box the bounds change nothing (interior-point accuracy with
        # the extra inactive rows is ~sqrt(tol) ≈ 1e-6 relative to r, measured 5e-7)
        np.testing.assert_allclose(socp_clarabel(a, 1.0, -np.full(n, 2.0), np.full(n, 2.0)).u,
                                   socp_analytic(a, 1.0).u, atol=2e-6)


def test_socp_zero_objective_is_degenerate():
    r = socp_analytic(np.zeros(4), 2.0)
    assert r.label == "degenerate:A_p=0" and np.all(r.u == 0)
