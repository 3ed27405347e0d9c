"""The compiled decision (invariance.control.decision_kernel) against the numpy oracle
(decide_oracle.ReferenceDecision), in lockstep on closed loops that visit its branches: several
points and objects, the preparatory takeover and recovery, the sampled-data margin, without the
preparatory rows, (5.2.13) as printed (no dt), the joint limits' box, whole-body mode. Every step
the same: U (within 1e-9 of |U|: C's sums, not BLAS's), mode, solver, status, flags, active rows, the
latches. And where it is not used:
U = τ, the "pairs" evaluation, no compiler."""
from collections import Counter

import numpy as np
import pytest

from invariance.constraints.constraint_set import ConstraintEvaluator, ConstraintSet
from invariance.constraints.danger_fields import kinetostatic_danger_field
from invariance.constraints.preparatory import PreparatoryConstraint
from invariance.control import decision_kernel
from invariance.control.invariance_control import InvarianceController, InvarianceSettings, Mode
from invariance.control.joint_box import JointLimits
from invariance.errors import CompileError
from invariance.measures.control_points import ControlPoint
from invariance.objects import ObjectState

from ..ic_helpers import robot_model, zoh_step
from .decide_oracle import ReferenceDecision
from .test_decide_fast import FIELDS, assert_same_input, counting

Q0 = np.array([0.0, -0.5, 1.2, 0.0, 0.8, 0.0])


def _set(model, K=2, prep=True):
    df = kinetostatic_danger_field(k1=0.1, k2=0.05, gamma=1.0, eps=1e-3, threshold=1.0)
    pts = [ControlPoint(frame="tool"), ControlPoint(link=5, offset=(0.0, 0.05, 0.0)), ControlPoint(link=3)]
    cs = ConstraintSet(model, pts, K).add(df)
    if prep:
        cs.add(PreparatoryConstraint(df, k=0.3, lam_tar=1.0, threshold=0.3))
    return cs


def _objects(robot, model, q, rng, K):
    """K objects 0.3-0.6 m from a random point of the arm, approaching it at 0.3-1 m/s."""
    import pinocchio as pin

    data = model.createData()
    pin.forwardKinematics(model, data, q)
    out = []
    for _ in range(K):
        target = data.oMi[int(rng.integers(2, model.njoints))].translation
        d = rng.normal(size=3)
        d /= np.linalg.norm(d)
        out.append((target + rng.uniform(0.3, 0.6) * d, -rng.uniform(0.3, 1.0) * d))
    return out


def _nominal(rng):
    """A PD law to a reference that moves smoothly (the arm sweeps through states)."""
    a, w = rng.normal(size=(2, 6)) * 0.6, rng.uniform(0.5, 3.0, size=6)

    def nominal(q, dq, t):
        return 25.0 * (Q0 + a[0] * np.sin(w * t) + a[1] * (1 - np.cos(w * t)) - q) - 10.0 * dq
    return nominal


def _lockstep(ctrl, ref, robot, model, rng, K, steps=600, tol=1e-9):
    q, dq = Q0 + rng.normal(size=6) * 0.2, np.zeros(6)
    start = _objects(robot, model, q, rng, K)
    flags: Counter = Counter()
    modes = set()
    for k in range(steps):
        t = k * 1e-3
        obj = [ObjectState(x + v * t, v, radius=0.04) for x, v in start]
        u, a = ctrl.step(q, dq, obj, t)
        u_ref, b = ref.step(q, dq, obj, t)
        assert_same_input(u, u_ref, False, k, tol)
        for f in FIELDS:
            assert getattr(a, f) == getattr(b, f), (k, f, getattr(a, f), getattr(b, f))
        assert np.array_equal(a.active, b.active) and a.active.dtype == b.active.dtype, k
        assert np.array_equal(ctrl._recovering, ref._recovering), k
        assert np.array_equal(ctrl._takeover, ref._takeover), k
        flags.update(a.flags)
        modes.add(a.mode)
        q, dq = zoh_step(q, dq, u, 1e-3)
    return flags, modes


SETTINGS = {
    "daqp": {"solver": "daqp", "accel_lower": -40.0, "accel_upper": 40.0},
    "daqp-margin": {"solver": "daqp", "accel_lower": -40.0, "accel_upper": 40.0, "sampled_margin": True},
    "osqp-margin": {"solver": "osqp", "accel_lower": -40.0, "accel_upper": 40.0, "sampled_margin": True},
    "no-preparatory": {"solver": "daqp", "accel_lower": -40.0, "accel_upper": 40.0, "use_preparatory": False},
    "no-takeover": {"solver": "daqp", "accel_lower": -40.0, "accel_upper": 40.0, "prep_horizon": 0.0},
    "as-printed": {"solver": "analytic", "dt": None},
    "unbounded": {"solver": "clarabel"},
}


@pytest.mark.parametrize("name", list(SETTINGS))
def test_closed_loops_equal_the_oracle(name):
    """Eight closed loops of 0.6 s each (3 points, 2 objects): every step bit-identical to the oracle;
    the compiled decision decided the nominal and the corrective steps itself."""
    robot, model = robot_model("indy7")
    ev = _set(model).build()
    # tight limits around the start (the sweep reaches them): the joint limits' box binds
    limits = JointLimits(Q0 - 0.5, Q0 + 0.5, np.full(6, 1.5)) if name == "daqp" else None
    codes: Counter = Counter()
    flags: Counter = Counter()
    modes: set = set()
    for seed in range(8):
        rng = np.random.default_rng(seed)
        nominal = _nominal(rng)
        s = InvarianceSettings(**SETTINGS[name])
        ctrl = InvarianceController(ev, nominal, s, limits=limits)
        c = counting(ctrl)
        ref = ReferenceDecision(ev, nominal, InvarianceSettings(**SETTINGS[name]), limits=limits)
        # OSQP with the margin: each controller's ŷ⁺ holds its own U, and OSQP warm-starts from its own
        # last iterate, so the two differ by up to OSQP's accuracy (eps 1e-8 of the residuals), not ulps
        f, m = _lockstep(ctrl, ref, robot, model, rng, K=2, tol=1e-6 if name == "osqp-margin" else 1e-9)
        codes.update(c)
        flags.update(f)
        modes |= m
    assert codes[decision_kernel.NOMINAL] > 0 and codes[decision_kernel.QP] > 0, codes
    assert {Mode.NOMINAL, Mode.CORRECTIVE} <= modes, modes
    if name == "daqp":
        assert flags["joint_limits_bind"] > 0, flags
    if name == "no-preparatory":  # no SOCP: every step decided compiled, the re-check's added rows too
        assert codes[decision_kernel.DELEGATE] == 0 and flags["rows_added"] > 0 and flags["nominal_clipped"] > 0, \
            (codes, flags)


def test_whole_body_equals_the_oracle():
    """Whole-body mode (each link's witness point per object): bit-identical to the oracle."""
    from invariance.control.whole_body_invariance import body_pairs, body_points
    from invariance.measures.whole_body import WholeBody
    from modules import assemble

    robot = assemble("indy7")
    model = robot.to_pinocchio()
    body = WholeBody.from_robot(robot, model, max_objects=2)
    df = kinetostatic_danger_field(k1=0.15, k2=0.05, gamma=1.0, eps=1e-3)
    pairs = body_pairs(body, 2)
    cs = ConstraintSet(model, body_points(body, 2), n_objects=2)
    cs.add(df, pairs=pairs).add(PreparatoryConstraint(df, k=0.3, lam_tar=0.5, threshold=0.3), pairs=pairs)
    ev = cs.build()
    codes: Counter = Counter()
    for seed in range(3):
        rng = np.random.default_rng(100 + seed)
        nominal = _nominal(rng)
        s = {"solver": "daqp", "accel_lower": -40.0, "accel_upper": 40.0}
        ctrl = InvarianceController(ev, nominal, InvarianceSettings(**s), body=body)
        c = counting(ctrl)
        ref = ReferenceDecision(ev, nominal, InvarianceSettings(**s), body=body)
        _lockstep(ctrl, ref, robot, model, rng, K=2, steps=400)
        codes.update(c)
    assert codes[decision_kernel.NOMINAL] > 0 and codes[decision_kernel.QP] > 0, codes


def test_the_numpy_decision_where_the_compiled_one_does_not_apply(monkeypatch):
    """U = τ, an evaluation without the compiled kernel ("pairs"), compiled_decision False and a
    failing compiler: the controller decides in numpy (``_dk`` None) and still steps."""
    robot, model = robot_model("indy7")
    cs = _set(model, K=1)
    ev = cs.build()
    obj = [ObjectState(robot.tool_pose(Q0)[:3, 3] + np.array([0.1, 0.0, 0.0]), np.array([-0.5, 0.0, 0.0]))]
    nominal = lambda q, dq, t: -4.0 * dq  # noqa: E731
    assert InvarianceController(ev, nominal)._dk is not None
    cases = [InvarianceController(ev, nominal, InvarianceSettings(input="torque")),
             InvarianceController(ConstraintEvaluator(cs, kernel=False), nominal),
             InvarianceController(ev, nominal, InvarianceSettings(compiled_decision=False))]

    def no_compiler():
        raise CompileError("no C compiler found (set CC or install gcc)")
    monkeypatch.setattr(decision_kernel, "_load", no_compiler)
    cases.append(InvarianceController(ev, nominal))
    for ctrl in cases:
        assert ctrl._dk is None
        u, info = ctrl.step(Q0, np.zeros(6), obj)
        assert np.isfinite(u).all() and info.mode in (Mode.NOMINAL, Mode.CORRECTIVE, Mode.DANGEROUS_INITIAL)
