"""Switching invariance controller (5.2.11)-(5.2.16) and the dangerous-initial-state correction
(5.3.29) in kinematic simulations (q̈ = U held over dt, exact integration), plus degenerate cases
on synthetic constraint values. Distances are analytic point-sphere distances."""
import numpy as np
import pinocchio as pin
import pytest

from invariance.constraints.constraint_set import ConstraintSet, ConstraintValues
from invariance.constraints.danger_fields import kinetostatic_danger_field
from invariance.constraints.joint_limits import joint_position_limits
from invariance.constraints.preparatory import PreparatoryConstraint
from invariance.control.invariance_control import InvarianceController, InvarianceSettings, Mode
from invariance.control.nominal import PDNominal
from invariance.control.qp import SolveStatus
from invariance.measures.control_points import ControlPoint
from invariance.objects import ObjectState

from .ic_helpers import robot_model, zoh_step

SAFE = {  # bent postures: the object approaches along a direction the arm can move in
    "planar2": (np.array([0.3, 1.2]), np.array([1.0, 0.3, 0.0])),
    "indy7": (np.array([0.0, -0.5, 1.2, 0.0, 0.8, 0.0]), np.array([1.0, 0.2, -0.3])),
}
DANGEROUS = {  # stretched postures, object approaching along the singular direction (Fig. 1.2)
    "planar2": (np.zeros(2), np.array([1.0, 0.0, 0.0])),
    "indy7": (np.zeros(6), np.array([0.0, 0.0, 1.0])),
}


def field():
    return kinetostatic_danger_field(k1=0.05, k2=0.05, gamma=1.0, eps=1e-3, threshold=1.0)


def simulate(robot, ctl, q0, x0, v, steps, dt=1e-3, points=("tool",), radius=0.0):
    """Returns max y per row, min true distance (point-sphere), modes seen, all flags."""
    q, dq = q0.copy(), np.zeros(len(q0))
    ymax, dmin, modes, flags = None, np.inf, {}, set()
    x0, v = np.atleast_2d(x0), np.atleast_2d(v)
    for k in range(steps):
        t = k * dt
        xo = x0 + v * t
        u, info = ctl.step(q, dq, ObjectState.many(xo, v), t)
        assert np.all(np.isfinite(u)) and info.total_time > 0
        ymax = info.y if ymax is None else np.maximum(ymax, info.y)
        modes[info.mode] = modes.get(info.mode, 0) + 1
        flags |= set(info.flags)
        for f in points:
            p = robot.frame_pose(q, f)[:3, 3]
            dmin = min(dmin, np.min(np.linalg.norm(xo - p, axis=1)) - radius)
        q, dq = zoh_step(q, dq, u, dt)
    return ymax, dmin, modes, flags


def safe_setup(name):
    robot, model = robot_model(name)
    q0, d = SAFE[name]
    d = d / np.linalg.norm(d)
    ev = ConstraintSet(model, [ControlPoint(frame="tool", name="tool")], 1).add(field()).build()
    return robot, ev, q0, robot.tool_pose(q0)[:3, 3] + 0.8 * d, -0.5 * d


@pytest.mark.parametrize("name,solver", [("planar2", "analytic"), ("planar2", "clarabel"), ("indy7", "osqp")])
def test_forward_invariance_from_safe_initial_state(name, solver):
    robot, ev, q0, x0, v = safe_setup(name)
    ctl = InvarianceController(ev, PDNominal(q0, 4.0, 4.0), InvarianceSettings(solver=solver))
    ymax, dmin, modes, flags = simulate(robot, ctl, q0, x0, v, 2200)
    assert modes.get(Mode.CORRECTIVE, 0) > 300  # the constraint is really active, for long
    # y ≤ 0 up to the one-step overshoot of the sampled switching (≈ ẏ(U_nom)·dt, measured 3.6e-3)
    assert ymax[0] < 5e-3
    assert not flags


def test_overshoot_is_first_order_in_the_time_step():
    """The only check of the first-order overshoot; 7500 steps of the planar arm, about 1-2.5 s."""
    robot, ev, q0, x0, v = safe_setup("planar2")
    res = []
    for dt, steps in ((1e-3, 2500), (5e-4, 5000)):
        ctl = InvarianceController(ev, PDNominal(q0, 4.0, 4.0), InvarianceSettings(solver="analytic", dt=None))
        res.append(simulate(robot, ctl, q0, x0, v, steps, dt=dt)[0][0])
    assert res[0] > 0 and 0.4 < res[1] / res[0] < 0.6, res  # (5.2.13)/(5.2.15) as printed (dt=None)
    # the sampled rule (dt given) removes the first-order overshoot: what is left is O(dt²)
    ctl = InvarianceController(ev, PDNominal(q0, 4.0, 4.0), InvarianceSettings(solver="analytic", dt=1e-3))
    assert simulate(robot, ctl, q0, x0, v, 2500, dt=1e-3)[0][0] < 1e-5


@pytest.mark.parametrize("name", ["planar2", pytest.param("indy7", marks=pytest.mark.slow)])
def test_dangerous_initial_state_needs_the_preparatory_constraint(name):
    robot, model = robot_model(name)
    q0, d = DANGEROUS[name]
    df = field()
    prep = PreparatoryConstraint(df, k=0.0, lam_tar=1.0, threshold=0.3)
    ev = ConstraintSet(model, [ControlPoint(frame="tool", name="tool")], 1).add(df).add(prep).build()
    x0, v = robot.tool_pose(q0)[:3, 3] + 0.8 * d, -0.5 * d
    runs = {}
    for use, socp in ((False, "analytic"), (True, "analytic"), (True, "clarabel")):
        s = InvarianceSettings(solver="osqp", use_preparatory=use, socp_radius=20.0, socp_solver=socp,
                               accel_lower=-40.0, accel_upper=40.0)
        runs[(use, socp)] = simulate(robot, InvarianceController(ev, PDNominal(q0, 4.0, 4.0), s), q0, x0, v, 2600)
    margin = 0.1
    _, d_rep, modes_rep, _ = runs[(False, "analytic")]
    # A_r ≈ 0 (authority ~1e-11): repulsive-only cannot avoid, the object passes through the tool point
    # (within 1.2 mm: since the sampled rule, the row's rate -y/T on that tiny authority moves the arm
    # a little, 0.25 rad of joint path in indy7_invariance_dangerous, instead of not at all)
    assert d_rep < 0.01
    assert Mode.DANGEROUS_INITIAL not in modes_rep
    for key in ((True, "analytic"), (True, "clarabel")):
        _, dmin, modes, _ = runs[key]
        assert dmin > margin, (key, dmin)
        # recovery (h_p back to its threshold) turns the arm before the object arrives; whether a
        # corrective phase follows depends on the approach, so it is not asserted
        assert modes.get(Mode.DANGEROUS_INITIAL, 0) > 0
    assert abs(runs[(True, "analytic")][1] - runs[(True, "clarabel")][1]) < 1e-6


@pytest.mark.parametrize("solver", ["osqp", "analytic"])
def test_several_points_and_objects(solver):
    robot, model = robot_model("indy7")
    q0 = SAFE["indy7"][0]
    pts = [ControlPoint(frame="tool", name="tool"), ControlPoint(frame="link5", name="l5"),
           ControlPoint(frame="link4", name="l4")]
    ev = ConstraintSet(model, pts, 2).add(field()).build()
    p_tool, p_l4 = robot.frame_pose(q0, "tool")[:3, 3], robot.frame_pose(q0, "link4")[:3, 3]
    d1, d2 = np.array([1.0, 0.2, -0.3]), np.array([0.0, -1.0, 0.2])
    d1, d2 = d1 / np.linalg.norm(d1), d2 / np.linalg.norm(d2)
    x0 = np.array([p_tool + 0.8 * d1, p_l4 + 0.8 * d2])
    v = np.array([-0.5 * d1, -0.4 * d2])
    ctl = InvarianceController(ev, PDNominal(q0, 4.0, 4.0), InvarianceSettings(solver=solver))
    ymax, dmin, modes, flags = simulate(robot, ctl, q0, x0, v, 2500, points=("tool", "link5", "link4"))
    assert ev.m == 6 and modes.get(Mode.CORRECTIVE, 0) > 100
    assert ymax.max() < 5e-3, ymax
    assert not (flags - {"analytic_violates_bounds", "analytic_negative_multiplier"})  # then OSQP


@pytest.mark.parametrize("restoring", [False, True])
def test_joint_position_limits_are_invariant(restoring):
    """Joint limits as h = q - q_max + T q̇ ≤ 0. The sampled switch lets y overshoot by about
    ẏ(U_nom)·dt at the first crossing (3.2e-3 here); (5.2.15) with ẏ ≤ 0 then holds it there, and
    the sampled rule ẏ ≤ -y/dt (``dt`` given) does not let it overshoot."""
    robot, model = robot_model("planar2")
    hi = np.array([0.5, 0.8])
    jl = joint_position_limits(-hi, hi, T=0.1)
    ev = ConstraintSet(model, [ControlPoint(frame="tool")], 1).add(jl).build()
    target = np.array([1.5, -2.0])  # outside the limits
    ctl = InvarianceController(ev, PDNominal(target, 20.0, 3.0),
                               InvarianceSettings(solver="osqp", dt=1e-3 if restoring else None))
    q, dq, qmax, qmin = np.zeros(2), np.zeros(2), -np.inf, np.inf
    for k in range(2000):
        u, info = ctl.step(q, dq, None, k * 1e-3)
        q, dq = zoh_step(q, dq, u, 1e-3)
        qmax, qmin = np.maximum(qmax, q), np.minimum(qmin, q)
    assert qmax[0] < hi[0] + 5e-3 and qmin[1] > -hi[1] - 5e-3
    assert q[0] > hi[0] - 0.02 and q[1] < -hi[1] + 0.02  # pressed against the limits
    if restoring:
        assert qmax[0] < hi[0] + 1e-5 and abs(q[0] - hi[0]) < 1e-5 and abs(q[1] + hi[1]) < 1e-5
    else:
        assert q[0] - hi[0] > 1e-3  # the overshoot is held, not removed (thesis behaviour)


def test_torque_input_with_forward_dynamics():
    """U = τ (5.1.9) on the planar arm, simulated with ABA. (On the Indy7-like arm the corrective
    torque closest to τ_nom in the Euclidean norm gives the light wrist joints accelerations of
    ~1e3-1e4 rad/s², and the sampled loop at 1 kHz then overshoots by ~0.1: the thesis uses U = q̈.)"""
    robot, model = robot_model("planar2")
    data = model.createData()
    q0, d = SAFE["planar2"]
    d = d / np.linalg.norm(d)
    ev = ConstraintSet(model, [ControlPoint(frame="tool")], 1).add(field()).build()
    nom = PDNominal(q0, 4.0, 4.0, input="torque", model=model)
    ctl = InvarianceController(ev, nom, InvarianceSettings(solver="osqp", input="torque"))
    q, dq, dt = q0.copy(), np.zeros(2), 1e-3
    x0, v = robot.tool_pose(q0)[:3, 3] + 0.8 * d, -0.5 * d
    ymax, active = -np.inf, 0
    for k in range(2500):
        tau, info = ctl.step(q, dq, ObjectState.many(x0 + v * k * dt, v), k * dt)
        ymax, active = max(ymax, info.y[0]), active + (info.mode == Mode.CORRECTIVE)
        ddq = pin.aba(model, data, q, dq, tau)
        q, dq = zoh_step(q, dq, ddq, dt)
    assert active > 300 and ymax < 5e-3


# ---------------------------------------------------------------- degenerate cases, synthetic values
class FakeEvaluator:
    def __init__(self, y, A, b, kind=None, partner=None, raises=False):
        self.y, self.A, self.b = np.asarray(y, float), np.asarray(A, float), np.asarray(b, float)
        self.m, self.n = self.A.shape
        self.kind = np.zeros(self.m, int) if kind is None else np.asarray(kind)
        self.partner = -np.ones(self.m, int) if partner is None else np.asarray(partner)
        self.raises = raises

    def evaluate(self, q, dq, objects=None, input="acceleration"):
        if self.raises:
            raise RuntimeError("sensor dropout")
        return ConstraintValues(self.y.copy(), self.A.copy(), self.b.copy(), self.kind, self.partner, (),
                                np.zeros(self.m, bool))


def controller(ev, u_nom, **kw):
    """Synthetic rows with the rule as printed (dt=None: ẏ ≤ 0 on the active rows) unless dt is given."""
    kw.setdefault("dt", None)
    return InvarianceController(ev, lambda q, dq, t: np.asarray(u_nom, float), InvarianceSettings(**kw))


def test_zero_rows_are_reported_and_input_stays_finite():
    ev = FakeEvaluator([0.1], [[0.0, 0.0]], [-1.0])  # active (ẏ = 1 ≥ 0) but A_I = 0
    u, info = controller(ev, [1.0, 2.0]).step(np.zeros(2), np.zeros(2))
    assert info.mode == Mode.CORRECTIVE and info.status == SolveStatus.UNCONTROLLABLE and "zero_rows" in info.flags
    np.testing.assert_allclose(u, [1.0, 2.0])


def test_more_active_rows_than_joints():
    A = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [1.0, -1.0]])
    ev = FakeEvaluator(np.zeros(4), A, np.zeros(4))
    for solver in ("analytic", "osqp", "clarabel"):
        u, info = controller(ev, [1.0, 0.5], solver=solver).step(np.zeros(2), np.zeros(2))
        assert "more_active_than_dof" in info.flags and info.status == SolveStatus.SOLVED
        assert np.all(A @ u <= 1e-6) and np.linalg.norm(u) < 1e-5


def test_conflicting_constraints_give_relaxed_input():
    ev = FakeEvaluator([0.0, 0.0], [[1.0, 0.0], [-1.0, 0.0]], [-1.0, -1.0])
    for solver in ("analytic", "osqp", "clarabel"):
        ctl = controller(ev, [1.0, 0.0], solver=solver, accel_lower=-5, accel_upper=5)
        u, info = ctl.step(np.zeros(2), np.zeros(2))
        assert "infeasible_relaxed" in info.flags and np.all(np.isfinite(u)), (solver, info)
        assert abs(u[0]) < 1e-4


def test_nonfinite_rows_and_failing_evaluation():
    ev = FakeEvaluator([0.5, np.nan], [[1.0, 0.0], [0.0, 1.0]], [0.0, 0.0])
    u, info = controller(ev, [1.0, 1.0]).step(np.zeros(2), np.zeros(2))
    assert "nonfinite_rows" in info.flags and np.all(np.isfinite(u)) and u[0] <= 1e-6
    u, info = controller(FakeEvaluator([0.0], [[1.0, 0.0]], [0.0], raises=True), [1.0, 1.0], brake_gain=2.0,
                         accel_lower=-1, accel_upper=1).step(np.zeros(2), np.array([3.0, -0.2]))
    assert info.mode == Mode.FALLBACK and "fallback_brake" in info.flags
    np.testing.assert_allclose(u, [-1.0, 0.4])


def test_worst_case_preparatory_row_drives_the_socp():
    # rows: rep0, rep1 (both active), prep0 (partner 0, y = 0.2), prep1 (partner 1, y = 0.9)
    A = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [0.0, 2.0]])
    ev = FakeEvaluator([0.1, 0.1, 0.2, 0.9], A, [-1.0, -1.0, 0.0, 0.0], kind=[0, 0, 1, 1], partner=[-1, -1, 0, 1])
    for socp in ("analytic", "clarabel"):
        u, info = controller(ev, [0.0, 0.0], socp_radius=3.0, socp_solver=socp).step(np.zeros(2), np.zeros(2))
        assert info.mode == Mode.DANGEROUS_INITIAL and info.prep_row == 3
        # every violated preparatory row gets half its SOCP rate ẏ*_p = -r‖A_p‖: U_0 ≤ -1.5, 2 U_1 ≤ -3
        np.testing.assert_allclose(u, [-1.5, -1.5], atol=1e-6)  # half the rate: c_p = ẏ*_p/2
    # preparatory rows are ignored while their repulsive rows are inactive (section 5.3.3)
    ev.y[:2] = -0.5
    u, info = controller(ev, [0.0, 0.0]).step(np.zeros(2), np.zeros(2))
    assert info.mode == Mode.NOMINAL
