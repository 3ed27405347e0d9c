"""The invariance controller's decision (``_decide``, with its early exits, and the compiled decision
of invariance.control.decision_kernel, which hands the states it does not decide to ``_decide``)
against the plain numpy oracle (decide_oracle.ReferenceDecision: the reference decision it replaced,
one array operation per step): two controllers stepped in lockstep on the same states give
bit-identical inputs (the compiled decision: within 1e-9, see assert_same_input) and the same info
fields, in the nominal (no row active), corrective,
dangerous-initial-state and bounded cases; and the one-row multiplier check of the analytic solution
agrees with the least-squares one."""
import numpy as np
import pytest

from invariance.constraints.constraint_set import ConstraintSet
from invariance.constraints.danger_fields import kinetostatic_danger_field
from invariance.constraints.preparatory import PreparatoryConstraint
from invariance.control.invariance_control import InvarianceController, InvarianceSettings, Mode
from invariance.control.nominal import PDNominal
from invariance.measures.control_points import ControlPoint
from invariance.objects import ObjectState

from ..ic_helpers import robot_model, zoh_step
from .decide_oracle import ReferenceDecision

FIELDS = ("mode", "solver", "status", "flags", "prep_row", "detail")


def _evaluator(name, prep, points=1):
    _, model = robot_model(name)
    df = kinetostatic_danger_field(k1=0.05, k2=0.05, gamma=1.0, eps=1e-3, threshold=1.0)
    pts = [ControlPoint(frame="tool", offset=(0.0, 0.0, -0.02 * i), name=f"p{i}") for i in range(points)]
    cs = ConstraintSet(model, pts, 1).add(df)
    if prep:
        cs.add(PreparatoryConstraint(df, k=0.0, lam_tar=1.0, threshold=0.3))
    return cs.build()


def assert_same_input(u, u_ref, exact, where, tol=1e-9):
    """Bit-identical (the numpy decision), or within ``tol`` of the larger entry (the compiled decision:
    its sums, A U_nom and A mid ∓ |A| half, run in C's order, not BLAS's, so the QP's data differ by a
    few ulp, and an iterative solver's answer (OSQP's, Clarabel's) by up to ~1e-11 of |U|)."""
    if exact:
        assert np.array_equal(u, u_ref), (where, u, u_ref)
    else:
        scale = max(1.0, float(np.abs(u_ref).max(initial=0.0)))
        assert np.abs(u - u_ref).max(initial=0.0) <= tol * scale, (where, u - u_ref)


def counting(ctrl):
    """Counts the compiled decision's codes (decision_kernel: DELEGATE -1, NOMINAL 0, QP 1, ...) of ``ctrl``."""
    from collections import Counter

    codes: Counter = Counter()
    dk = ctrl._dk
    assert dk is not None, "no compiled decision"
    decide = dk.decide

    def wrapped(*args):
        code = decide(*args)
        codes[code] += 1
        return code

    dk.decide = wrapped
    return codes


def _lockstep(name, q0, x0, v, steps, settings, prep=True, points=1, compiled=False):
    """Steps a fast (``compiled``: the compiled decision) and a reference controller on the same
    states; returns the modes seen and the compiled decision's codes (None if not compiled)."""
    robot, _ = robot_model(name)
    ev = _evaluator(name, prep, points)
    nominal = PDNominal(q0, 4.0, 4.0)
    fast = InvarianceController(ev, nominal, InvarianceSettings(**settings, compiled_decision=compiled))
    codes = counting(fast) if compiled else None
    ref = ReferenceDecision(ev, nominal, InvarianceSettings(**settings))
    q, dq = q0.copy(), np.zeros(len(q0))
    modes = set()
    for k in range(steps):
        t = k * 1e-3
        obj = ObjectState.many(np.atleast_2d(x0 + v * t), np.atleast_2d(v))
        u, a = fast.step(q, dq, obj, t)
        u_ref, b = ref.step(q, dq, obj, t)
        assert_same_input(u, u_ref, not compiled, k)
        for f in FIELDS:
            assert getattr(a, f) == getattr(b, f), (k, f, getattr(a, f), getattr(b, f))
        assert np.array_equal(a.active, b.active) and a.active.dtype == b.active.dtype, k
        assert np.array_equal(a.y, b.y) and np.array_equal(a.u_nom, b.u_nom), k
        assert np.array_equal(fast._recovering, ref._recovering), k
        modes.add(a.mode)
        q, dq = zoh_step(q, dq, u, 1e-3)
    return modes, codes


@pytest.mark.parametrize("settings", [
    {"solver": "osqp", "socp_radius": 20.0, "accel_lower": -40.0, "accel_upper": 40.0},
    {"solver": "analytic", "socp_radius": 20.0, "socp_solver": "clarabel"},
    {"solver": "osqp", "use_preparatory": False, "accel_lower": -40.0, "accel_upper": 40.0},
    {"solver": "analytic", "dt": None},
])
@pytest.mark.parametrize("compiled", [False, True])
def test_fast_decision_equals_reference_dangerous_start(settings, compiled):
    """The stretched planar arm, object along the singular direction: nominal, then recovery (the
    preparatory row's hysteresis) and corrective steps, each bit-identical to the reference."""
    robot, _ = robot_model("planar2")
    q0, d = np.zeros(2), np.array([1.0, 0.0, 0.0])
    x0 = robot.tool_pose(q0)[:3, 3] + 0.8 * d
    modes, codes = _lockstep("planar2", q0, x0, -0.5 * d, 1200, settings, compiled=compiled)
    other = Mode.DANGEROUS_INITIAL if settings.get("use_preparatory", True) else Mode.CORRECTIVE
    assert {Mode.NOMINAL, other} <= modes, modes
    if compiled:  # the compiled decision decided the nominal steps; the recovery (SOCP) went to _decide
        assert codes[0] > 0, codes
        assert (codes[-1] > 0) == (other == Mode.DANGEROUS_INITIAL), codes


@pytest.mark.parametrize("solver", ["osqp", "analytic", "daqp"])
@pytest.mark.parametrize("compiled", [False, True])
def test_fast_decision_equals_reference_safe_start(solver, compiled):
    """A bent Indy7, two points, the object approaching from a direction the arm can move in
    (nominal, then corrective with one and two active rows)."""
    robot, _ = robot_model("indy7")
    q0, d = np.array([0.0, -0.5, 1.2, 0.0, 0.8, 0.0]), np.array([1.0, 0.2, -0.3])
    d = d / np.linalg.norm(d)
    x0 = robot.tool_pose(q0)[:3, 3] + 0.5 * d
    modes, codes = _lockstep("indy7", q0, x0, -0.5 * d, 700, {"solver": solver, "accel_lower": -50.0,
                                                        "accel_upper": 50.0}, prep=True, points=2,
                      compiled=compiled)
    assert {Mode.NOMINAL, Mode.CORRECTIVE} <= modes, modes
    if compiled:  # the nominal and corrective steps decided compiled (those with h_p > 0 by _decide: the SOCP)
        assert codes[0] > 0 and codes[1] > 0, codes


def test_no_active_row_returns_the_clipped_nominal_like_the_reference():
    """The early return (no row active, none in recovery): the same U = clip(U_nom), the flag
    ``nominal_clipped`` and the same info as the full path, for an object far away."""
    _, model = robot_model("indy7")
    ev = _evaluator("indy7", True, 3)
    rng = np.random.default_rng(4)
    for bound, compiled in ((None, False), (0.5, False), (None, True), (0.5, True)):
        s = InvarianceSettings(accel_lower=None if bound is None else -bound,
                               accel_upper=None if bound is None else bound, compiled_decision=compiled)
        fast = InvarianceController(ev, lambda q, dq, t: -20.0 * dq, s)
        assert (fast._dk is not None) == compiled
        ref = ReferenceDecision(ev, lambda q, dq, t: -20.0 * dq, s)
        for _ in range(20):
            q, dq = rng.uniform(-2, 2, 6), rng.uniform(-1, 1, 6)
            obj = ObjectState.many(np.array([[5.0, 5.0, 5.0]]), np.zeros((1, 3)))
            (u, a), (u_ref, b) = fast.step(q, dq, obj), ref.step(q, dq, obj)
            assert a.mode == Mode.NOMINAL and np.array_equal(u, u_ref)  # the same clip, no sums
            assert [getattr(a, f) for f in FIELDS] == [getattr(b, f) for f in FIELDS]
            assert a.active.size == 0 and a.active.dtype == b.active.dtype
            if bound is not None:
                assert ("nominal_clipped" in a.flags) == bool(np.any(np.abs(20.0 * dq) > bound))


def test_one_row_multiplier_equals_least_squares():
    """μ = -aᵀ(U - U_nom)/aᵀa of the one-row analytic solution has the sign of lstsq's μ
    (the check that decides whether (5.2.16) is the QP's solution)."""
    from invariance.control.qp import analytic_correction

    rng = np.random.default_rng(7)
    for _ in range(2000):
        n = int(rng.integers(2, 8))
        a, u_nom = rng.normal(size=(1, n)) * 10.0 ** rng.uniform(-3, 3), rng.normal(size=n)
        b = a @ u_nom + rng.normal(size=1) * 10.0 ** rng.uniform(-12, 1)
        r = analytic_correction(u_nom, a, b)
        mu_ls = -np.linalg.lstsq(a.T, r.u - u_nom, rcond=None)[0]
        m1 = -float(a[0] @ (r.u - u_nom)) / float(a[0] @ a[0])
        assert abs(m1 - mu_ls[0]) <= 1e-12 * (1.0 + abs(mu_ls[0]))
        assert (m1 >= -1e-9 * (1.0 + abs(m1))) == bool(mu_ls[0] >= -1e-9 * (1.0 + abs(mu_ls[0])))
