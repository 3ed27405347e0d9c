"""Solver faults of the invariance controller (the chain of invariance.control.invariance_control):
OSQP and Clarabel are made to raise or to stop at their iteration limit, and the controller must
take the next solver of the chain, say why in its flags, and keep the ball away in a simulation."""
from types import SimpleNamespace

import clarabel
import numpy as np
import pytest

from invariance.control.invariance_control import InvarianceController, InvarianceSettings, Mode
from invariance.control.nominal import PDNominal
from invariance.control.qp import SolveStatus

from ..test_invariance_control import FakeEvaluator, controller, safe_setup, simulate


class BrokenOsqp:
    """Stands in for the OSQP extension object of an OsqpCorrection: updates go to the real one,
    ``solve`` raises (``"raise"``) or reports OSQP's "maximum iterations reached" (``"max_iter"``)."""

    def __init__(self, real, how):
        self._real, self.how = real, how
        self.calls = 0

    def update_data_vec(self, **kw):
        self._real.update_data_vec(**kw)

    def update_data_mat(self, **kw):
        self._real.update_data_mat(**kw)

    def solve(self):
        self.calls += 1
        if self.how == "raise":
            raise RuntimeError("injected OSQP failure")
        self._real.solve()

    @property
    def info(self):
        return SimpleNamespace(status_val=7, iter=4000)  # OSQP_MAX_ITER_REACHED

    @property
    def solution(self):
        return self._real.solution


def break_osqp(ctl, how):
    osqp_c = ctl._osqp
    assert osqp_c._raw is not None or osqp_c.solver is not None
    real = osqp_c._raw if osqp_c._raw is not None else osqp_c.solver._solver
    osqp_c._raw = BrokenOsqp(real, how)
    return osqp_c._raw


class _Status:
    def __init__(self, name):
        self.name = name

    def __str__(self):
        return f"SolverStatus.{self.name}"


def break_clarabel(monkeypatch, how):
    """Every Clarabel solver built from now on raises in solve() or stops at MaxIterations."""
    calls = []

    class BrokenSolver:
        def __init__(self, P, q, A, b, cones, settings):
            self.n = len(q)

        def is_data_update_allowed(self):
            return False

        def solve(self):
            calls.append(1)
            if how == "raise":
                raise RuntimeError("injected Clarabel failure")
            return SimpleNamespace(x=[0.0] * self.n, status=_Status("MaxIterations"), iterations=200)

    monkeypatch.setattr(clarabel, "DefaultSolver", BrokenSolver)
    return calls


def _label(solver, how):
    return f"{solver}_error:RuntimeError" if how == "raise" else f"{solver}_max_iter"


# ---------------------------------------------------------------- one step, synthetic rows
ONE_ROW = ([0.1], [[1.0, 0.5]], [-1.0])  # active (ẏ(U_nom) ≥ 0), one row: every solver agrees
U_NOM = [1.0, 2.0]


def _expected_one_row():
    a, b = np.array([1.0, 0.5]), -1.0
    u = np.array(U_NOM)
    return u + a * (b - a @ u) / (a @ a)


@pytest.mark.parametrize("how", ["raise", "max_iter"])
def test_osqp_fault_falls_back_to_clarabel(how):
    ctl = controller(FakeEvaluator(*ONE_ROW), U_NOM, solver="osqp")
    broken = break_osqp(ctl, how)
    u, info = ctl.step(np.zeros(2), np.zeros(2))
    assert broken.calls == 1
    assert info.mode == Mode.CORRECTIVE and info.solver == "clarabel" and info.status == SolveStatus.SOLVED
    assert _label("osqp", how) in info.flags
    np.testing.assert_allclose(u, _expected_one_row(), atol=1e-6)


@pytest.mark.parametrize("how", ["raise", "max_iter"])
def test_clarabel_fault_falls_back_to_osqp(monkeypatch, how):
    calls = break_clarabel(monkeypatch, how)
    ctl = controller(FakeEvaluator(*ONE_ROW), U_NOM, solver="clarabel")
    u, info = ctl.step(np.zeros(2), np.zeros(2))
    assert calls and info.solver == "osqp" and info.status == SolveStatus.SOLVED
    assert _label("clarabel", how) in info.flags
    np.testing.assert_allclose(u, _expected_one_row(), atol=1e-6)


@pytest.mark.parametrize("how", ["raise", "max_iter"])
def test_both_qp_solvers_fail_then_the_analytic_solution(monkeypatch, how):
    break_clarabel(monkeypatch, how)
    ctl = controller(FakeEvaluator(*ONE_ROW), U_NOM, solver="osqp")
    break_osqp(ctl, how)
    u, info = ctl.step(np.zeros(2), np.zeros(2))
    assert info.solver == "analytic" and info.status == SolveStatus.SOLVED
    qp_flags = [f for f in info.flags if f.startswith(("osqp", "clarabel"))]
    assert qp_flags == [_label("osqp", how), _label("clarabel", how)]
    np.testing.assert_allclose(u, _expected_one_row(), atol=1e-12)


def test_analytic_outside_the_bounds_is_not_taken(monkeypatch):
    break_clarabel(monkeypatch, "raise")
    ctl = controller(FakeEvaluator(*ONE_ROW), U_NOM, solver="osqp", accel_lower=-0.5, accel_upper=0.5, brake_gain=2.0)
    break_osqp(ctl, "raise")
    dq = np.array([1.0, -0.1])
    u, info = ctl.step(np.zeros(2), dq)
    # analytic violates the bounds, the relaxed QP needs Clarabel too: the brake, and every reason
    assert {"osqp_error:RuntimeError", "clarabel_error:RuntimeError", "analytic_violates_bounds",
            "relaxed_error:RuntimeError", "fallback_brake"} <= set(info.flags)
    assert info.mode == Mode.FALLBACK
    np.testing.assert_allclose(u, [-0.5, 0.2])


def test_relaxed_solution_of_conflicting_rows_is_relaxed_never_solved():
    ev = FakeEvaluator([0.0, 0.0], [[1.0, 0.0], [-1.0, 0.0]], [-1.0, -1.0])  # ẏ_1 ≤ 0 and ẏ_2 ≤ 0 conflict
    for solver in ("osqp", "clarabel", "analytic"):
        ctl = controller(ev, [1.0, 0.0], solver=solver, accel_lower=-5, accel_upper=5)
        if solver == "osqp":
            break_osqp(ctl, "raise")
        u, info = ctl.step(np.zeros(2), np.zeros(2))
        assert info.status == SolveStatus.RELAXED and info.solver == "clarabel_relaxed", (solver, info)
        assert "infeasible_relaxed" in info.flags and np.isfinite(u).all() and abs(u[0]) < 1e-4
        # an infeasible answer skips the other QP solver: it is the rows, not the solver
        qp_flags = [f for f in info.flags if f.startswith(("osqp", "clarabel"))]
        expected = {"osqp": ["osqp_error:RuntimeError", "clarabel_infeasible"], "clarabel": ["clarabel_infeasible"],
                    "analytic": ["osqp_infeasible"]}[solver]
        assert qp_flags == expected, (solver, info.flags)
        assert "analytic_rank_deficient" in info.flags


def test_relaxed_qp_stopped_at_its_iteration_limit_is_not_used(monkeypatch):
    break_clarabel(monkeypatch, "max_iter")  # the relaxed QP runs on Clarabel
    ev = FakeEvaluator([0.0, 0.0], [[1.0, 0.0], [-1.0, 0.0]], [-1.0, -1.0])
    ctl = controller(ev, [1.0, 0.0], solver="osqp", accel_lower=-5, accel_upper=5, brake_gain=1.0)
    u, info = ctl.step(np.zeros(2), np.array([2.0, -3.0]))
    assert info.mode == Mode.FALLBACK and "relaxed_max_iter" in info.flags and "infeasible_relaxed" not in info.flags
    np.testing.assert_allclose(u, [-2.0, 3.0])


@pytest.mark.parametrize("how", ["raise", "max_iter"])
def test_socp_clarabel_fault_falls_back_to_the_analytic_socp(monkeypatch, how):
    break_clarabel(monkeypatch, how)
    # rows: rep0, rep1 (both active), prep0 (partner 0, y = 0.2), prep1 (partner 1, y = 0.9)
    A = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [0.0, 2.0]])
    ev = FakeEvaluator([0.1, 0.1, 0.2, 0.9], A, [-1.0, -1.0, 0.0, 0.0], kind=[0, 0, 1, 1], partner=[-1, -1, 0, 1])
    for keep in (False, True):
        u, info = controller(ev, [0.0, 0.0], socp_radius=3.0, socp_solver="clarabel",
                             socp_keep_repulsive=keep).step(np.zeros(2), np.zeros(2))
        # the SOCP only gives the preparatory rows' rate ẏ*_p (here the analytic one: A_p U = -r‖A_p‖);
        # the input is the QP's (the default DAQP: Clarabel is broken), U_0 ≤ -1.5 and 2 U_1 ≤ -3
        assert info.mode == Mode.DANGEROUS_INITIAL and info.solver == "daqp" and info.prep_row == 3
        assert f"socp_clarabel_{'error:RuntimeError' if how == 'raise' else 'max_iter'}" in info.flags
        np.testing.assert_allclose(u, [-1.5, -1.5], atol=1e-6)  # half the rate: c_p = ẏ*_p/2


def test_every_failure_keeps_the_command_finite(monkeypatch):
    break_clarabel(monkeypatch, "raise")
    rng = np.random.default_rng(3)
    for _ in range(20):
        m = int(rng.integers(1, 5))
        A, u_nom = rng.normal(size=(m, 3)), rng.normal(size=3)
        ev = FakeEvaluator(np.abs(rng.normal(size=m)), A, A @ u_nom - np.abs(rng.normal(size=m)))  # all active
        ctl = controller(ev, u_nom, solver="osqp", accel_lower=-1.0, accel_upper=1.0)
        break_osqp(ctl, "max_iter")
        u, info = ctl.step(np.zeros(3), rng.normal(size=3))
        assert np.isfinite(u).all() and np.all(np.abs(u) <= 1.0 + 1e-9)
        assert "osqp_max_iter" in info.flags and "clarabel_error:RuntimeError" in info.flags


# ---------------------------------------------------------------- a short simulation, the primary solver always failing
def _run(solver, monkeypatch=None, how=None, steps=1600):
    robot, ev, q0, x0, v = safe_setup("indy7")
    if monkeypatch is not None and solver == "clarabel":
        break_clarabel(monkeypatch, how)
    ctl = InvarianceController(ev, PDNominal(q0, 4.0, 4.0), InvarianceSettings(solver=solver))
    if monkeypatch is not None and solver == "osqp":
        break_osqp(ctl, how)
    ymax, dmin, modes, flags = simulate(robot, ctl, q0, x0, v, steps)
    return ymax, dmin, modes, flags


@pytest.fixture(scope="module")
def working():
    return _run("osqp")


@pytest.mark.parametrize("solver,how", [("osqp", "raise"), ("osqp", "max_iter"), ("clarabel", "raise"),
                                        ("clarabel", "max_iter")])
def test_ball_stays_away_when_the_primary_solver_always_fails(monkeypatch, working, solver, how):
    ymax, dmin, modes, flags = _run(solver, monkeypatch, how)
    assert modes.get(Mode.CORRECTIVE, 0) > 300 and Mode.FALLBACK not in modes
    assert _label(solver, how) in flags
    assert ymax[0] < 5e-3  # still forward invariant (the one-step overshoot of the sampled loop)
    assert dmin > 0.1 and abs(dmin - working[1]) < 1e-4, (dmin, working[1])
