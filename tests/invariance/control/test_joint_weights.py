"""The joint-limit weights of the correction (invariance.control.joint_weights): ∂H/∂q against finite
differences of H, the weighted least-norm rule, and the controller's weighted QP against an
independent solve of min (U - U_nom)ᵀ W (U - U_nom) for every solver of the chain."""
import numpy as np
import pytest

from invariance.control.joint_box import JointLimits
from invariance.control.joint_weights import W_MAX, JointLimitWeights

LO, HI = np.array([-3.0, -1.0, 0.5, -np.inf]), np.array([3.0, 2.0, 2.5, np.inf])


def _H(q):
    on = np.isfinite(LO) & np.isfinite(HI)
    lo, hi, q = LO[on], HI[on], q[on]
    return float(np.sum((hi - lo) ** 2 / (4 * (hi - q) * (q - lo))))


def test_gradient_is_the_derivative_of_the_criterion():
    w = JointLimitWeights(LO, HI)
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = np.r_[rng.uniform(LO[:3] + 0.05, HI[:3] - 0.05), rng.normal()]
        g = w.gradient(q)
        fd = np.array([(_H(q + e) - _H(q - e)) / 2e-6 for e in 1e-6 * np.eye(4)])
        np.testing.assert_allclose(g, fd, rtol=1e-5, atol=1e-6)
    assert w.gradient(np.array([0.0, 0.5, 1.5, 7.0]))[[0, 1, 2, 3]] == pytest.approx([0.0, 0.0, 0.0, 0.0])


def test_only_a_joint_moving_toward_its_limit_is_weighted():
    w = JointLimitWeights(LO, HI)
    q = np.array([2.5, -0.8, 1.5, 0.0])  # joint 0 near its upper limit, joint 1 near its lower one
    assert w.weights(q, np.zeros(4)) is None  # at rest: free
    assert w.weights(q, np.array([-1.0, 1.0, 0.0, 5.0])) is None  # both moving back to mid-range
    ww = w.weights(q, np.array([1.0, -1.0, 0.3, 5.0]))
    g = w.gradient(q)
    np.testing.assert_allclose(ww, [1 + abs(g[0]), 1 + abs(g[1]), 1 + abs(g[2]), 1.0])
    assert ww[0] > 4 and ww[1] > 4  # near a limit the weights are large
    # at a limit: capped
    ww = w.weights(np.array([3.0, 0.0, 1.5, 0.0]), np.array([1.0, 0.0, 0.0, 0.0]))
    assert ww[0] == W_MAX and np.all(ww[1:] == 1.0)
    assert JointLimitWeights(np.full(3, -np.inf), np.full(3, np.inf)).weights(np.zeros(3), np.ones(3)) is None


def _controller(solver, n_rows=1):
    from invariance.constraints.constraint_set import ConstraintSet
    from invariance.constraints.danger_fields import kinetostatic_danger_field
    from invariance.control.invariance_control import InvarianceController, InvarianceSettings
    from invariance.measures.control_points import ControlPoint

    from ..ic_helpers import robot_model

    robot, model = robot_model("indy7")
    pts = [ControlPoint(frame="tool", name="tool"), ControlPoint(link=4, name="l4")][:n_rows]
    ev = ConstraintSet(model, pts, 1).add(
        kinetostatic_danger_field(k1=0.15, k2=0.05, gamma=1.0, eps=1e-3, threshold=1.0)).build()
    limits = JointLimits(robot.lower_limits, robot.upper_limits, robot.velocity_limits)
    s = InvarianceSettings(accel_lower=-40.0, accel_upper=40.0, solver=solver, use_preparatory=False)
    return model, ev, limits, s, InvarianceController


@pytest.mark.parametrize("solver", ["daqp", "osqp", "analytic", "clarabel"])
def test_corrective_input_is_the_weighted_qps_solution(solver):
    """With this step's weights W the chain (DAQP with H = W; the others, the analytic (5.2.16) and the
    relaxed fallback in V = W^{1/2} U) returns the minimizer of (U - U_nom)ᵀ W (U - U_nom) within the
    rows and the box (an independent Clarabel solve with P = W); without them the unweighted one,
    which differs (so the solvers hold the unscaled box again after a weighted solve)."""
    import clarabel
    from scipy import sparse

    from invariance.control.qp import ClarabelCorrection

    model, ev, limits, s, Ctl = _controller(solver)
    n = model.nv
    ctl = Ctl(ev, lambda q_, dq_, t: np.zeros(n), s, limits=limits)
    rng = np.random.default_rng(11)
    differ = relaxed = 0
    for trial in range(40):
        k = 1 + trial % 3
        A, b, u_nom = rng.normal(size=(k, n)), rng.normal(size=k) * 5, rng.normal(size=n) * 10
        if trial % 10 == 9:
            b = b - 400.0  # rows the box cannot meet: the relaxed fallback
        d = np.sqrt(rng.uniform(1.0, 30.0, n))
        u_w = None
        for dd in (d, None):
            ctl._w = None if dd is None else dd ** 2
            flags = []
            r = ctl._correct(u_nom, A, b, flags)
            w = np.ones(n) if dd is None else dd ** 2
            if "infeasible_relaxed" in flags:  # min ½‖U-U_nom‖²_W + ½ 1e6 ‖s‖², A U - s ≤ b, s ≥ 0, box
                P = sparse.csc_matrix(np.diag(np.r_[w, np.full(k, 1e6)]))
                G = sparse.csc_matrix(np.block([[A, -np.eye(k)], [np.zeros((k, n)), -np.eye(k)],
                                                [np.eye(n), np.zeros((n, k))], [-np.eye(n), np.zeros((n, k))]]))
                h = np.r_[b, np.zeros(k), ctl.ub, -ctl.lb]
                st = clarabel.DefaultSettings()
                st.verbose = False
                sol = clarabel.DefaultSolver(P, np.r_[-w * u_nom, np.zeros(k)], G, h,
                                             [clarabel.NonnegativeConeT(2 * k + 2 * n)], st).solve()
                ref = np.array(sol.x[:n])
                tol = 1e-3
                relaxed += 1
            else:
                dr = np.ones(n) if dd is None else dd
                rr = ClarabelCorrection(n, dr * ctl.lb, dr * ctl.ub).solve(dr * u_nom, A / dr, b)
                assert rr.ok
                ref = rr.u / dr
                tol = 1e-4 if solver == "osqp" else 1e-6
            assert r.u is not None
            np.testing.assert_allclose(r.u, ref, atol=tol * (1 + np.abs(ref).max()))
            if dd is None:
                assert u_w is not None
                differ += bool(np.linalg.norm(r.u - u_w) > 1e-3)
            else:
                u_w = r.u
    assert differ >= 20 and relaxed >= 4


def test_weights_keep_a_fleeing_arm_off_its_limits():
    """The failure class of the random safe starts (README): start 107 of seed 7, where the unweighted
    correction flees with joints 2, 4 and 5 into their limits and loses the repulsive row (excess 86);
    with the weights it stays within 1e-3 of the threshold. The trajectory-optimization oracle
    (tools/escape_oracle.py) finds an escape for this start within the same bounds and limits."""
    from ...tool_modules import load_tool

    Harness = load_tool("invariance_starts").Harness
    on = Harness(lookahead=[]).run(7, 107)  # the weights alone (the look-ahead rows: test_lookahead.py)
    off = Harness(settings={"joint_limit_weights": False}, lookahead=[]).run(7, 107)
    assert off.excess_r > 1.0
    assert on.excess_r <= 1e-3
