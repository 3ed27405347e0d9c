"""The joint limits' box (invariance.control.joint_box) against a brute-force viability oracle and in a
closed loop; the solvers' set_bounds against fresh solvers; and the invariance controller keeping a joint
limit it is pushed into."""
import numpy as np
import pytest

from invariance.control.joint_box import JointLimitBox, JointLimits
from invariance.control.qp import ClarabelCorrection, ClarabelSocp, DaqpCorrection, OsqpCorrection
from invariance.errors import SolverError

T = 1e-3


def _viable(q, dq, a, lo, hi, vmax, brake_up, brake_lo):
    """The oracle, for an array of inputs a: after the exact step, is |q̇'| ≤ v̄ and can the joint still
    brake to rest within [lo, hi]?"""
    q1, v1 = q + T * dq + 0.5 * T * T * a, dq + T * a
    return ((np.abs(v1) <= vmax * (1 + 1e-12)) & (q1 + np.maximum(v1, 0.0) ** 2 / (2 * brake_up) <= hi + 1e-12)
            & (q1 - np.minimum(v1, 0.0) ** 2 / (2 * brake_lo) >= lo - 1e-12))


def test_box_is_the_viable_set_of_a_brute_force_oracle():
    rng = np.random.default_rng(3)
    lb, ub = np.array([-40.0, -30.0]), np.array([40.0, 50.0])
    box = JointLimitBox(lb, ub, [-1.0, -2.0], [1.0, 0.5], [4.0, 6.0], T)
    grid = np.linspace(-50.0, 50.0, 20001)
    checked = 0
    for _ in range(300):
        q = rng.uniform([-1.0, -2.0], [1.0, 0.5])
        dq = rng.uniform(-1.0, 1.0, 2) * [4.0, 6.0]
        lo_k, hi_k = box.bounds(q, dq)
        assert np.all(lo_k <= hi_k) and np.all(lo_k >= lb) and np.all(hi_k <= ub)
        for j in range(2):
            ok = _viable(q[j], dq[j], grid, box.lower[j], box.upper[j], box.vmax[j], -lb[j], ub[j]) & (
                grid >= lb[j]) & (grid <= ub[j])
            if not ok.any():
                continue  # not viable whatever the input: the box only has to stay non-empty
            checked += 1
            assert lo_k[j] == pytest.approx(grid[ok].min(), abs=0.01)
            assert hi_k[j] == pytest.approx(grid[ok].max(), abs=0.01)
    assert checked > 400


def test_far_from_the_limits_the_box_is_the_fixed_one():
    box = JointLimitBox(np.full(3, -40.0), np.full(3, 40.0), -np.pi, np.pi, 3.0, T)
    lo, hi = box.bounds(np.zeros(3), np.array([0.5, -1.0, 0.0]))
    assert np.array_equal(lo, np.full(3, -40.0)) and np.array_equal(hi, np.full(3, 40.0))


def test_pushed_into_its_limits_a_joint_stops_before_them():
    """Full acceleration toward the limits every step, clipped to the box, the exact step: the limits hold."""
    lb, ub = np.full(2, -40.0), np.full(2, 40.0)
    box = JointLimitBox(lb, ub, [-1.0, -1.0], [1.0, 1.0], [5.0, 5.0], T)
    q, dq = np.array([0.0, 0.5]), np.zeros(2)
    worst = -np.inf
    for _ in range(3000):
        lo, hi = box.bounds(q, dq)
        a = np.clip(np.array([40.0, -40.0]), lo, hi)
        q, dq = q + T * dq + 0.5 * T * T * a, dq + T * a
        worst = max(worst, q[0] - 1.0, -1.0 - q[1], float(np.abs(dq).max()) - 5.0)
    assert worst <= 1e-9
    assert q[0] > 1.0 - 1e-3 and q[1] < -1.0 + 1e-3  # and it gets there (no needless margin)


def test_joints_without_a_finite_box_or_limits_are_left_alone():
    box = JointLimitBox([-np.inf, -40.0], [np.inf, 40.0], [-np.inf, -1.0], [np.inf, 1.0], [np.inf, np.inf], T)
    lo, hi = box.bounds(np.array([5.0, 0.999]), np.array([100.0, 3.0]))
    assert lo[0] == -np.inf and hi[0] == np.inf
    assert hi[1] == -40.0  # must brake at once


@pytest.mark.parametrize("bad", [dict(dt=0.0), dict(lower=[1.0], upper=[0.0]), dict(velocity=[0.0])])
def test_box_refuses_bad_limits(bad):
    args = dict(lb=[-1.0], ub=[1.0], lower=[-1.0], upper=[1.0], velocity=[1.0], dt=T) | bad
    with pytest.raises(SolverError):
        JointLimitBox(**args)


def test_set_bounds_gives_the_fresh_solvers_solution():
    rng = np.random.default_rng(7)
    n = 4
    osqp_ = OsqpCorrection(n, 3, -np.ones(n) * 10, np.ones(n) * 10)
    cl = ClarabelCorrection(n, -np.ones(n) * 10, np.ones(n) * 10)
    soc = ClarabelSocp(n, 5.0, -np.ones(n) * 10, np.ones(n) * 10)
    dq = DaqpCorrection(n, -np.ones(n) * 10, np.ones(n) * 10)
    for _ in range(30):
        lo = -rng.uniform(0.5, 10.0, n)
        hi = rng.uniform(0.5, 10.0, n)
        A, b, u_nom = rng.normal(size=(2, n)), rng.normal(size=2), rng.normal(size=n) * 8
        r0 = dq.solve(u_nom, A, b)  # sized before the new box (its bound vectors are then updated in place)
        assert r0.u is None or np.all((r0.u >= dq.lb - 1e-9) & (r0.u <= dq.ub + 1e-9))
        for s in (osqp_, cl, soc, dq):
            s.set_bounds(lo, hi)
        r1, r2, r3 = osqp_.solve(u_nom, A, b), cl.solve(u_nom, A, b), dq.solve(u_nom, A, b)
        ref = ClarabelCorrection(n, lo, hi).solve(u_nom, A, b)
        assert r1.ok and r2.ok and r3.ok and ref.ok
        np.testing.assert_allclose(r1.u, ref.u, atol=1e-5)
        np.testing.assert_allclose(r2.u, ref.u, atol=1e-7)
        np.testing.assert_allclose(r3.u, ref.u, atol=1e-7)
        s1, s2 = soc.solve(A[0]), ClarabelSocp(n, 5.0, lo, hi).solve(A[0])
        np.testing.assert_allclose(s1.u, s2.u, atol=1e-7)


def test_invariance_controller_keeps_a_joint_limit_it_is_pushed_into():
    """A nominal input that drives every joint into its upper limit; with the robot's limits the
    controller's input keeps them (the exact step), without them it passes them."""
    from invariance.constraints.constraint_set import ConstraintSet
    from invariance.constraints.danger_fields import kinetostatic_danger_field
    from invariance.control.invariance_control import InvarianceController, InvarianceSettings
    from invariance.measures.control_points import ControlPoint

    from ..ic_helpers import robot_model

    robot, model = robot_model("indy7")
    n = model.nv
    ev = ConstraintSet(model, [ControlPoint(frame="tool", name="tool")], 1).add(
        kinetostatic_danger_field(k1=0.05, k2=0.05, gamma=1.0, eps=1e-3, threshold=1.0)).build()
    upper = np.full(n, 0.6)
    limits = JointLimits(np.full(n, -3.0), upper, np.full(n, 3.0))
    from invariance.objects import ObjectState

    far = ObjectState.many(np.array([[10.0, 10.0, 10.0]]), np.zeros((1, 3)))  # no row acts: only the box
    out = {}
    for use in (True, False):
        s = InvarianceSettings(accel_lower=-40.0, accel_upper=40.0, joint_limits=use)
        ctl = InvarianceController(ev, lambda q, dq, t: np.full(n, 40.0), s, limits=limits)
        q, dq, worst = np.zeros(n), np.zeros(n), -np.inf
        for k in range(800):
            u, info = ctl.step(q, dq, far, k * T)
            q, dq = q + T * dq + 0.5 * T * T * u, dq + T * u
            worst = max(worst, float((q - upper).max()), float((np.abs(dq) - 3.0).max()))
        out[use] = (worst, info.flags)
    assert out[True][0] <= 1e-9 and "joint_limits_bind" in out[True][1]
    assert out[False][0] > 0.1


def test_the_quick_test_never_misses_a_binding_box():
    rng = np.random.default_rng(5)
    lb, ub = np.array([-40.0, -20.0, -40.0]), np.array([40.0, 30.0, 40.0])
    box = JointLimitBox(lb, ub, [-1.0, -2.0, -np.inf], [1.0, 0.5, np.inf], [4.0, 6.0, 2.0], T)
    free = 0
    for _ in range(5000):
        q = rng.uniform([-1.0, -2.0, -9.0], [1.0, 0.5, 9.0])
        dq = rng.uniform(-1.0, 1.0, 3) * [4.0, 6.0, 2.0]
        if not box.binds(q, dq):
            free += 1
            lo, hi = box.bounds(q, dq)
            assert np.array_equal(lo, lb) and np.array_equal(hi, ub), (q, dq)
    assert free > 500
