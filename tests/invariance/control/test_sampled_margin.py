"""The sampled-data margin (a row's measured second-order residual, invariance_control module docstring
3.): closed loops of synthetic rows whose exact held-input step is known."""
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
        dt=T, accel_lower=-50.0, accel_upper=50.0, use_preparatory=False, sampled_margin=True))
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
            dt=T, accel_lower=-50.0, accel_upper=50.0, use_preparatory=False, sampled_margin=True))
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


def test_margin_is_off_by_default():
    """The default settings keep no prediction: the drift loop of the first test leaves ½aT² as before."""
    rows = Rows([-0.02], [[1.0, 0.0]], [0.0])
    ctl = InvarianceController(rows, lambda q, dq, t: np.zeros(2), InvarianceSettings(
        dt=1e-3, accel_lower=-50.0, accel_upper=50.0, use_preparatory=False))
    ctl.step(np.zeros(2), np.zeros(2))
    assert ctl._pred is None and not InvarianceSettings().sampled_margin
