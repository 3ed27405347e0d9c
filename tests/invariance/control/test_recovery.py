"""Recovery from a dangerous state and the sampled-data rule of the invariance controller
(issue 13, items 2-3): the SOCP keeps the repulsive rows, h_p does not rise, modes do not chatter,
and random safe starts stay in the set (tools/invariance_starts.py)."""
from __future__ import annotations

import numpy as np
import pytest

from invariance.constraints.constraint_set import ConstraintValues
from invariance.control.invariance_control import InvarianceController, InvarianceSettings, Mode

from ...tool_modules import load_tool
from .decide_oracle import ReferenceDecision

DT = 1e-3


def _tool():
    return load_tool("invariance_starts")


class Rows:
    """y, A, b of a repulsive row (0) and its preparatory row (1), changed by the test."""

    def __init__(self, y, A, b):
        self.y, self.A, self.b = np.asarray(y, float), np.asarray(A, float), np.asarray(b, float)
        self.m, self.n = self.A.shape
        self.kind, self.partner = np.array([0, 1]), np.array([-1, 0])

    def evaluate(self, q, dq, objects=None, input="acceleration"):
        return ConstraintValues(self.y.copy(), self.A.copy(), self.b.copy(), self.kind, self.partner, (),
                                np.zeros(self.m, bool))


def _ctl(ev, u_nom, cls=InvarianceController, **kw):
    s = InvarianceSettings(solver="osqp", socp_radius=5.0, accel_lower=-10.0, accel_upper=10.0, dt=DT, **kw)
    return cls(ev, lambda q, dq, t: np.asarray(u_nom, float), s)


def _conflict():
    # the repulsive row is on its boundary and the nominal input pushes it out; lowering h_p fastest
    # (U along -A_p = (-1, -1)) would push it out too: A_r U = -U_0 ≤ b_r
    return Rows([0.0, 0.5], [[-1.0, 0.0], [1.0, 1.0]], [0.0, 0.0])


def test_socp_keeps_the_repulsive_row():
    ev = _conflict()
    u, info = _ctl(ev, [-1.0, 0.0]).step(np.zeros(2), np.zeros(2))
    assert info.mode == Mode.DANGEROUS_INITIAL and info.prep_row == 1
    yd = ev.A @ u - ev.b
    assert yd[0] <= 1e-6  # the repulsive row holds: A_r U ≤ b_r (ẏ_r ≤ -y_r/dt = 0)
    assert yd[1] < -1.0  # h_p decreases, at the SOCP's rate
    # as printed ((5.3.29) without the repulsive rows) the steepest descent would violate it
    u0 = -5.0 * ev.A[1] / np.linalg.norm(ev.A[1])
    assert (ev.A @ u0 - ev.b)[0] > 1.0


def test_h_p_does_not_rise_in_recovery():
    ev = _conflict()
    ctl = _ctl(ev, [-3.0, 4.0])  # the nominal input raises h_p (A_p U_nom = 1 > 0)
    for yp in (0.5, 0.3, 0.1, 0.04, 0.01):
        ev.y[1] = yp
        u, info = ctl.step(np.zeros(2), np.zeros(2))
        yd = ev.A @ u - ev.b
        assert info.mode == Mode.DANGEROUS_INITIAL
        assert yd[1] <= 1e-6 and yd[0] <= 1e-6, (yp, yd)


def test_recovery_hysteresis():
    """Enter at y_p > prep_violation_tol, leave at y_p ≤ 0; between, the label keeps its state."""
    ev = _conflict()
    ctl = _ctl(ev, [-1.0, 0.0], prep_violation_tol=0.05)
    modes = []
    for yp in (0.03, 0.06, 0.03, 0.01, -0.001, 0.03, 0.04, 0.03, 0.06):
        ev.y[1] = yp
        modes.append(ctl.step(np.zeros(2), np.zeros(2))[1].mode)
    D, C = Mode.DANGEROUS_INITIAL, Mode.CORRECTIVE
    assert modes == [C, D, D, D, C, C, C, C, D]


def test_sampled_rule_holds_a_row_within_dt_squared():
    """A single row y with ẏ = U - b on a double integrator: the rule ẏ ≤ -y/dt keeps y ≤ O(dt²)."""
    class One:
        m, n = 1, 1
        kind, partner = np.array([0]), np.array([-1])

        def __init__(self):
            self.y = -0.05

        def evaluate(self, q, dq, objects=None, input="acceleration"):
            return ConstraintValues(np.array([self.y]), np.array([[1.0]]), np.array([0.0]), self.kind,
                                    self.partner, (), np.zeros(1, bool))

    ev = One()
    ctl = InvarianceController(ev, lambda q, dq, t: np.array([3.0]), InvarianceSettings(solver="osqp", dt=DT))
    ymax = -np.inf
    for k in range(300):
        u, _ = ctl.step(np.zeros(1), np.zeros(1), None, k * DT)
        ev.y += DT * float(u[0])  # y is the integral of ẏ = U
        ymax = max(ymax, ev.y)
    assert -1e-9 < ymax < 1e-9  # with dt = None (as printed) the overshoot is ẏ(U_nom)·dt = 3e-3
    ctl = InvarianceController(ev, lambda q, dq, t: np.array([3.0]), InvarianceSettings(solver="osqp", dt=None))
    ev.y, ymax = -0.05, -np.inf
    for k in range(300):
        u, _ = ctl.step(np.zeros(1), np.zeros(1), None, k * DT)
        ev.y += DT * float(u[0])
        ymax = max(ymax, ev.y)
    assert ymax > 1e-3


def test_sampled_rule_respects_the_bounds():
    """Outside the set, -y/dt is capped by the fastest decrease the bounds allow (feasible)."""
    ev = Rows([0.5, -1.0], [[2.0, 0.0], [0.0, 0.0]], [1.0, 0.0])
    u, info = _ctl(ev, [0.0, 0.0]).step(np.zeros(2), np.zeros(2))
    assert info.status.value == "solved" and info.mode == Mode.CORRECTIVE
    np.testing.assert_allclose(u[0], -10.0, atol=1e-5)


def test_random_safe_starts_fast():
    tool = _tool()
    res = tool.run_starts(1, seed=0, duration=0.8, joint_limits=False)
    s = tool.summary(res)
    assert s["left"] == 0 and s["max_excess_r"] < 1e-3, s


@pytest.mark.slow
def test_random_safe_starts_100():
    tool = _tool()
    # the controller's rule itself, without the robot's joint limits (the tool's --no-joint-limits) and
    # without the look-ahead rows (the thesis's rows; with them 2 of these 100 leave, both bound-limited:
    # README): with the joint limits 10 of these 100 starts leave, every one bound-limited (README, issue
    # 13's open failure classes)
    res = tool.run_starts(100, seed=0, joint_limits=False, lookahead=[])
    s = tool.summary(res)
    # start 69 (0.81 m/s from 0.40 m) is bound-limited: once out, no |q̈| ≤ 40 rad/s² holds the row
    # (rate_capped_by_bounds); every other start stays within 1e-3 of its threshold
    assert s["left"] == s["left_bound_limited"] <= 1, s
    assert max(r.excess_r for r in res if not r.bound_limited) < 1e-3, s
    assert s["switches_max"] <= 200, s


def _approaching():
    # the object will reach the repulsive row in 0.05 s (y_r = -0.05, ẏ_r = 1 whatever U: A_r = 0, no
    # authority, the singular direction); h_p is violated (y_p = 0.5) and U lowers it (A_p = (1, 1))
    return Rows([-0.05, 0.5], [[0.0, 0.0], [1.0, 1.0]], [-1.0, 0.0])


def test_prep_horizon_auto_is_the_quarter_turn_time():
    """H = √(π / a_min): ½ a_min H² = π/2 (0.28 s at 40 rad/s²); 0 without finite bounds or for U = τ."""
    ev = _approaching()
    assert _ctl(ev, [0.0, 0.0]).prep_horizon == pytest.approx(np.sqrt(np.pi / 10.0))
    s = InvarianceSettings(accel_lower=[-40.0, -80.0], accel_upper=[60.0, 40.0], dt=DT)
    assert InvarianceController(ev, lambda q, dq, t: np.zeros(2), s).prep_horizon == pytest.approx(0.2802495)
    assert InvarianceController(ev, lambda q, dq, t: np.zeros(2), InvarianceSettings(dt=DT)).prep_horizon == 0.0
    s = InvarianceSettings(accel_lower=-40.0, accel_upper=40.0, input="torque", dt=DT)
    assert InvarianceController(ev, lambda q, dq, t: np.zeros(2), s).prep_horizon == 0.0
    assert _ctl(ev, [0.0, 0.0], prep_horizon=0.1).prep_horizon == 0.1
    s = InvarianceSettings(accel_lower=0.0, accel_upper=40.0, dt=DT)  # a joint that cannot brake: no takeover
    assert InvarianceController(ev, lambda q, dq, t: np.zeros(2), s).prep_horizon == 0.0


@pytest.mark.parametrize("bad", [-0.1, float("nan"), float("inf"), "soon", True])
def test_prep_horizon_refuses_bad_values(bad):
    from invariance.errors import SolverError

    with pytest.raises(SolverError, match="prep_horizon"):
        _ctl(_approaching(), [0.0, 0.0], prep_horizon=bad)


@pytest.mark.parametrize("cls", [InvarianceController, ReferenceDecision])
def test_preparatory_takeover_starts_before_the_repulsive_row_is_entered(cls):
    """Issue 13: waiting for the repulsive row to enter I (one step ahead) starts the recovery too late
    for a fast object along a singular direction (approach scenarios 103, 132, 230). With the horizon
    the preparatory row is restored while the object is still 0.05 s away; prep_horizon 0 is the
    thesis's rule: nominal until the repulsive row is in I."""
    ev = _approaching()
    ctl = _ctl(ev, [0.0, 0.0], cls)  # auto: H = 0.56 s at 10 rad/s²
    u, info = ctl.step(np.zeros(2), np.zeros(2))
    assert info.mode == Mode.DANGEROUS_INITIAL and info.prep_row == 1
    assert (ev.A @ u - ev.b)[1] < -1.0  # h_p falls
    ctl = _ctl(ev, [0.0, 0.0], cls, prep_horizon=0.0)
    u, info = ctl.step(np.zeros(2), np.zeros(2))
    assert info.mode == Mode.NOMINAL and np.all(u == 0.0)
    # beyond the horizon (the object 1 s away at this rate): nominal as well
    ev.y[0] = -1.0
    ctl = _ctl(ev, [0.0, 0.0], cls)
    assert ctl.step(np.zeros(2), np.zeros(2))[1].mode == Mode.NOMINAL


@pytest.mark.parametrize("cls", [InvarianceController, ReferenceDecision])
def test_preparatory_takeover_latch(cls):
    """In at y_r + H ẏ_r ≥ 0, kept while y_p > 0 and y_r + 2H ẏ_r ≥ 0: the recovery's motion lowering
    ẏ_r does not switch the row off and on (H = 0.56 s here)."""
    ev = _approaching()
    ctl = _ctl(ev, [0.0, 0.0], cls)
    assert ctl.step(np.zeros(2), np.zeros(2))[1].mode == Mode.DANGEROUS_INITIAL  # ẏ_r = 1: in
    ev.b[0] = -0.06  # ẏ_r = 0.06: y_r + H ẏ_r = -0.016 < 0 (would not enter), y_r + 2H ẏ_r = +0.017 ≥ 0 (stays)
    assert ctl.step(np.zeros(2), np.zeros(2))[1].mode == Mode.DANGEROUS_INITIAL
    fresh = _ctl(ev, [0.0, 0.0], cls)
    assert fresh.step(np.zeros(2), np.zeros(2))[1].mode == Mode.NOMINAL
    ev.y[1] = -0.01  # h_p restored: the latch opens
    ctl.step(np.zeros(2), np.zeros(2))
    ev.y[1] = 0.5
    assert ctl.step(np.zeros(2), np.zeros(2))[1].mode == Mode.NOMINAL
    ev.b[0] = -1.0  # in again; then beyond even 2H (y_r + 2H ẏ_r = -0.016): out although y_p > 0
    assert ctl.step(np.zeros(2), np.zeros(2))[1].mode == Mode.DANGEROUS_INITIAL
    ev.b[0] = -0.03
    assert ctl.step(np.zeros(2), np.zeros(2))[1].mode == Mode.NOMINAL
