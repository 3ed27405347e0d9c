"""The compiled manipulability path (invariance.measures.manipulability_kernel) equals the numpy reference path
(ControlPointSet(compiled=False): Pinocchio FK/Jacobians + broadcast numpy) to ~1e-12."""
import numpy as np
import pytest

from invariance.measures.control_points import ControlPointSet
from invariance.measures.manipulability import TRANSLATIONAL, manipulability
from invariance.measures.manipulability_kernel import ManipulabilityKernel
from invariance.measures.psd_distance import psd_distance
from invariance.measures.target_direction import repulsive_direction

from .conftest import PLANAR_PHI, points_for

TOL = 1e-12


def _rel(a, b):
    return np.abs(a - b).max() / max(1.0, np.abs(b).max())


@pytest.mark.parametrize("robot", ["planar2", "indy7", "modman6", "tree7"])
@pytest.mark.parametrize("weight", ["kinematic", "dynamic"])
def test_compiled_state_equals_reference(robot, weight, request):
    model = request.getfixturevalue(robot)
    fast, ref = ControlPointSet(model, points_for(model)), ControlPointSet(model, points_for(model), compiled=False)
    sels = [PLANAR_PHI, "translational"] if robot == "planar2" else ["translational", "full"]
    rng = np.random.default_rng(3)
    for sel in sels:
        for _ in range(5):
            q = rng.uniform(-np.pi, np.pi, model.nv)
            a = manipulability(fast, q, weight=weight, selection=sel)
            b = manipulability(ref, q, weight=weight, selection=sel)
            assert fast.kernel(weight, a.selection) is not None
            for f in ("positions", "jacobians", "djacobians"):
                assert _rel(getattr(a.kin, f), getattr(b.kin, f)) < TOL, f
            for f in ("Js", "dJs", "W", "A", "dA", "lam", "dlam"):
                assert _rel(getattr(a, f), getattr(b, f)) < TOL, f
            if weight == "dynamic":
                assert _rel(a.dW, b.dW) < TOL
            ok = ~b.degenerate.any(axis=(1, 2))  # eigenvectors: unique up to sign when λ distinct
            assert (a.degenerate == b.degenerate).all()
            assert _rel(np.abs(a.U[ok]), np.abs(b.U[ok])) < 1e-10
            if isinstance(sel, str) and sel == "translational":
                x = rng.normal(size=3)
                ra = psd_distance(a, repulsive_direction(a, x), lam_tar=2.0)
                rb = psd_distance(b, repulsive_direction(b, x), lam_tar=2.0)
                assert (ra.status == rb.status).all()
                assert _rel(ra.value[ok], rb.value[ok]) < TOL and _rel(ra.gradient[ok], rb.gradient[ok]) < 1e-10


def test_interpreted_fallback_matches_compiled(indy7):
    cps = ControlPointSet(indy7, points_for(indy7))
    q = np.random.default_rng(1).uniform(-2, 2, indy7.nv)
    Minv = np.linalg.inv(np.eye(indy7.nv) + 0.1)
    k_c = ManipulabilityKernel(cps, "dynamic", TRANSLATIONAL)
    k_i = ManipulabilityKernel(cps, "dynamic", TRANSLATIONAL, compile=False)
    assert k_c.compiled.mode == "compiled" and k_i.compiled.mode == "interpreted"
    a, b = k_c.evaluate(q, Minv), k_i.evaluate(q, Minv)
    for key in a:
        assert _rel(a[key], b[key]) < 1e-14, key


@pytest.mark.parametrize("weight", ["kinematic", "dynamic"])
def test_compiled_measures_keep_the_rules(indy7, weight):
    """Ridge (u_tar ⟂ u1), u_tar = ±u1, zero Jacobian, obstacle at the point: same status,
    value and gradient from the compiled PSD / repulsive kernels as from numpy."""
    from invariance.measures.control_points import ControlPoint
    from invariance.measures.target_direction import constant_direction

    pts = [ControlPoint(frame="tool"), ControlPoint(link=1), ControlPoint(link=3, offset=(0.1, 0.0, 0.0))]
    fast, ref = ControlPointSet(indy7, pts), ControlPointSet(indy7, pts, compiled=False)
    rng = np.random.default_rng(9)
    for _ in range(4):
        q = rng.uniform(-np.pi, np.pi, indy7.nv)
        a, b = manipulability(fast, q, weight=weight), manipulability(ref, q, weight=weight)
        assert a.compiled and not b.compiled
        ok = b.lam[:, 0] > 1e-20  # link1's origin is on joint 1's axis: J = 0 up to rounding
        for ua, ub in [(a.U[:, :, 0], b.U[:, :, 0]), (-a.U[:, :, 0], -b.U[:, :, 0]), (a.U[:, :, 1], b.U[:, :, 1]),
                       (rng.normal(size=(3, 3)),) * 2]:
            ra = psd_distance(a, constant_direction(a, ua), lam_tar=1.5, k=0.3)
            rb = psd_distance(b, constant_direction(b, ub), lam_tar=1.5, k=0.3)
            assert (ra.status[ok] == rb.status[ok]).all()
            assert np.all(np.isfinite(ra.value)) and np.all(np.isfinite(ra.gradient))
            assert _rel(ra.value[ok], rb.value[ok]) < 1e-10 and _rel(ra.gradient[ok], rb.gradient[ok]) < 1e-9
        for xa, xb in [(a.kin.positions, b.kin.positions), (a.kin.positions + 1e-3,) * 2]:
            ta, tb = repulsive_direction(a, xa), repulsive_direction(b, xb)
            assert (ta.status == tb.status).all()
            assert _rel(ta.u, tb.u) < 1e-12 and _rel(ta.du, tb.du) < 1e-10


@pytest.mark.parametrize("potential", [None, "psd_distance", "modified_reflected_mass"])
@pytest.mark.parametrize("weight", ["kinematic", "dynamic"])
def test_compiled_hierarchical_step_equals_numpy(indy7, potential, weight):
    from invariance.control.hierarchical import HierarchicalController, HierarchicalParams
    from invariance.objects import ObjectState

    params = HierarchicalParams(potential=potential, weight=weight, v_danger=1.0, v_emergency=4.0,
                                velocity_limits=[2.0] * indy7.nv)
    fast = HierarchicalController(indy7, points_for(indy7), params)
    ref = HierarchicalController(indy7, points_for(indy7), params)
    ref.cps.compiled = False
    rng = np.random.default_rng(4)
    for i in range(6):
        q = rng.uniform(-np.pi, np.pi, indy7.nv)
        objs = ([ObjectState(0.5 * rng.normal(size=3))] if i % 2
                else [ObjectState(0.5 * rng.normal(size=3)), ObjectState(rng.normal(size=3))])
        qa, ia = fast.step(q, 0 * q, objs, 0.0)
        qb, ib = ref.step(q, 0 * q, objs, 0.0)
        assert (fast._fused or fast._kernel) and ref._kernel is None and not ref._fused
        assert _rel(qa, qb) < 1e-10 and ia.projected == ib.projected
        for key in ("V_r", "mu", "V_p", "eta", "omega1", "omega2"):
            assert _rel(np.asarray(getattr(ia, key)), np.asarray(getattr(ib, key))) < 1e-10, key


@pytest.mark.parametrize("potential", [None, "psd_distance"])
@pytest.mark.parametrize("weight", ["kinematic", "dynamic"])
def test_fused_hierarchical_step_equals_the_separate_calls(indy7, potential, weight):
    """The one-call step (FusedStepKernel: eigen-derivatives, repulsive direction, PSD distance and the
    step arithmetic) = the four compiled calls it replaces (use_reference), to rounding, for one and
    two objects, per-point λ_tar and an object at a control point (the emergency response)."""
    from invariance.control.hierarchical import HierarchicalController, HierarchicalParams
    from invariance.objects import ObjectState

    pts = points_for(indy7)
    params = HierarchicalParams(potential=potential, weight=weight, v_danger=1.0, v_emergency=4.0, k=0.7,
                                lam_tar=np.linspace(0.5, 2.0, len(pts)), velocity_limits=[2.0] * indy7.nv)
    fast = HierarchicalController(indy7, pts, params)
    ref = HierarchicalController(indy7, pts, params)
    ref.use_reference = True
    rng = np.random.default_rng(9)
    for i in range(8):
        q = rng.uniform(-np.pi, np.pi, indy7.nv)
        objs = ([ObjectState(0.5 * rng.normal(size=3))] if i % 2
                else [ObjectState(0.5 * rng.normal(size=3)), ObjectState(rng.normal(size=3))])
        if i == 6:  # an object at the first control point
            objs = [ObjectState(fast.cps.kinematics(q).positions[0])]
        qa, ia = fast.step(q, 0 * q, objs, 0.0)
        qb, ib = ref.step(q, 0 * q, objs, 0.0)
        assert fast._fused and not ref._fused and ref._kernel
        assert ia.fault == ib.fault and ia.flags == ib.flags and ia.projected == ib.projected
        assert _rel(qa, qb) < 1e-13 and (ia.fault == 2) == (i == 6)
        for key in ("V_r", "mu", "V_p", "lambda1", "cp_pos", "eta", "omega1", "omega2", "V_r_max", "mu_worst"):
            assert _rel(np.asarray(getattr(ia, key)), np.asarray(getattr(ib, key))) < 1e-13, key
