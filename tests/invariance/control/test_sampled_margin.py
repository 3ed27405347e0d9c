"""The sampled-data margin (a row's measured second-order residual, invariance_control module docstring
3.) and the preparatory rows' giving way in an infeasible QP (5.): closed loops of synthetic rows
whose exact held-input step is known."""
import numpy as np

from invariance.constraints.constraint_set import ConstraintValues
from invariance.control.invariance_control import InvarianceController, InvarianceSettings, Mode
from invariance.control.qp import SolveStatus


class Rows:
    """Rows y, A, b set by the test before each step (the controller's evaluator)."""

    def __init__(self, y, A, b, kind=None, partner=None):
        self.y, self.A, self.b = np.asarray(y, float), np.asarray(A, float), np.asarray(b, float)
        self.m, self.n = self.A.shape
        self.kind = np.zeros(self.m, int) if kind is None else np.asarray(kind)
        self.partner = -np.ones(self.m, int) if partner is None else np.asarray(partner)

    def evaluate(self, q, dq, objects=None, input="acceleration"):
        return ConstraintValues(self.y.copy(), self.A.copy(), self.b.copy(), self.kind, self.partner, (),
                                np.zeros(self.m, bool))


def _drift_loop(T, a, steps, margin=True):
    """ẏ = U - b(t), b(t) = -a t (the row drifts out with ÿ = a under a held input): the exact step is
    y⁺ = y + T(U - b) + ½ a T². The largest y over the loop, once the row is reached."""
    rows = Rows([-0.02], [[1.0, 0.0]], [0.0])
    ctl = InvarianceController(rows, lambda q, dq, t: np.zeros(2), InvarianceSettings(
        dt=T, accel_lower=-50.0, accel_upper=50.0, use_preparatory=False))
    y, worst = -0.02, -np.inf
    for k in range(steps):
        t = k * T
        rows.y[:], rows.b[:] = y, -a * t
        if not margin:
            ctl._pred = None  # the rule without the margin (y itself)
        u, info = ctl.step(np.zeros(2), np.zeros(2))
        assert info.mode in (Mode.NOMINAL, Mode.CORRECTIVE) and info.status == SolveStatus.SOLVED
        y = y + T * (u[0] + a * t) + 0.5 * a * T * T
        worst = max(worst, y)
    return worst


def test_margin_holds_a_row_that_drifts_with_constant_curvature():
    """Without the margin, the sampled rule c = -y/T leaves ½aT² above the threshold every step (1e-3
    here); with it, the measured residual is taken off the next step, and y stays at the threshold to
    rounding. The input stays within its bounds (|U| ≤ 50 while a t ≤ 40)."""
    T, a = 1e-3, 2000.0
    assert abs(_drift_loop(T, a, 20, margin=False) - 0.5 * a * T * T) < 1e-9
    assert _drift_loop(T, a, 20) <= 1e-12


def test_margin_is_zero_when_the_row_follows_its_prediction():
    """A row that moves exactly as y + T ẏ(U) predicted gets ε = 0: the same inputs as without the
    margin (linear motion, ÿ = 0)."""
    T = 1e-3
    for margin in (True, False):
        rows = Rows([-0.01], [[1.0, 0.0]], [-5.0])  # ẏ = U + 5: drifting out at 5/s
        ctl = InvarianceController(rows, lambda q, dq, t: np.zeros(2), InvarianceSettings(
            dt=T, accel_lower=-50.0, accel_upper=50.0, use_preparatory=False))
        y, us = -0.01, []
        for _ in range(30):
            rows.y[:] = y
            if not margin:
                ctl._pred = None
            u, _ = ctl.step(np.zeros(2), np.zeros(2))
            us.append(u.copy())
            y = y + T * (u[0] + 5.0)
        if margin:
            with_margin = np.array(us)
        else:
            np.testing.assert_allclose(with_margin, np.array(us), atol=1e-9)
    assert y <= 1e-12


def test_preparatory_rows_give_way_when_the_qp_is_infeasible():
    """A repulsive row (U_0 ≤ -1) and its considered preparatory row (U_0 ≥ 1) exclude each other:
    the relaxed QP would split the violation (U_0 = 0, the repulsive row broken by 1); instead the QP
    without the preparatory row is solved and used (flag prep_rows_yielded), U_0 = -1."""
    rows = Rows([0.0, -0.5], [[1.0, 0.0], [-1.0, 0.0]], [-1.0, -1.0], kind=[0, 1], partner=[-1, 0])
    ctl = InvarianceController(rows, lambda q, dq, t: np.array([1.0, 0.0]), InvarianceSettings(
        dt=None, accel_lower=-5.0, accel_upper=5.0))
    u, info = ctl.step(np.zeros(2), np.zeros(2))
    assert "prep_rows_yielded" in info.flags and info.status == SolveStatus.SOLVED, info.flags
    assert info.mode == Mode.CORRECTIVE and sorted(info.active.tolist()) == [0, 1]
    np.testing.assert_allclose(u, [-1.0, 0.0], atol=1e-7)
    # two repulsive rows exclude each other (U_0 ≤ -1 and U_0 ≥ 1): without the preparatory row the QP
    # is still infeasible, so nothing gives way and the relaxed QP's input stays (no flag)
    rows2 = Rows([0.0, 0.0, -0.5], [[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]], [-1.0, -1.0, -1.0], kind=[0, 0, 1],
                 partner=[-1, -1, 0])
    ctl2 = InvarianceController(rows2, lambda q, dq, t: np.array([1.0, 0.0]), InvarianceSettings(
        dt=None, accel_lower=-5.0, accel_upper=5.0))
    u2, info2 = ctl2.step(np.zeros(2), np.zeros(2))
    assert info2.status == SolveStatus.RELAXED and "prep_rows_yielded" not in info2.flags, info2.flags
    assert "infeasible_relaxed" in info2.flags
