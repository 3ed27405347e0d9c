"""The hierarchical controller of section 4.4: layers, projection, blending, limits."""
import numpy as np
import pytest

from invariance.control.hierarchical import HierarchicalController, HierarchicalParams, joint_space_nominal
from invariance.measures.control_points import ControlPoint, ControlPointSet
from invariance.objects import ObjectState
from modules import assemble

Q0 = np.radians([0, -45, 0, 0, 0, 0])


@pytest.fixture(scope="module")
def indy():
    robot = assemble("indy7")
    return robot, robot.to_pinocchio()


def _points():
    return [ControlPoint(link=3, name="cp3"), ControlPoint(link=5, name="cp5")]


def _controller(indy, **kw):
    robot, model = indy
    params = HierarchicalParams(**{"lam_tar": 0.3, "v_danger": 2.0, "v_emergency": 5.0, "mu_threshold": 0.3,
                                   "k_r": 0.02, "k_p": 0.5, **kw})
    return HierarchicalController(model, _points(), params, nominal=joint_space_nominal(np.zeros(6), 2.0))


def _cp5(indy, q):
    robot, model = indy
    return ControlPointSet(model, _points()).kinematics(q).positions[1]


def test_safe_state_follows_the_nominal_task(indy):
    c = _controller(indy)
    far = _cp5(indy, Q0) + np.array([3.0, 0.0, 0.0])
    qdot, info = c.step(Q0, np.zeros(6), [ObjectState(far)], 0.0)
    assert info.omega1 == 0.0
    assert np.allclose(qdot, 2.0 * (0 - Q0))


def test_emergency_ignores_the_nominal_task_and_repulsion_is_the_gradient(indy):
    c = _controller(indy, potential=None)
    obj = _cp5(indy, Q0) + np.array([0.0, 0.15, 0.0])  # 0.15 m: V_r = 6.7 > 5
    qdot, info = c.step(Q0, np.zeros(6), [ObjectState(obj)], 0.0)
    assert info.omega1 == 1.0 and info.omega2 == 0.0
    # q̇_r = -k_r Σ ∂V_r/∂q, checked against finite differences of V_r(q) = Σ 1/‖x_i(q) - x_obj‖
    cps = ControlPointSet(indy[1], _points())

    def V(q):
        return np.sum(1.0 / np.linalg.norm(cps.kinematics(q).positions - obj, axis=1))

    h = 1e-6
    grad = np.array([(V(Q0 + h * e) - V(Q0 - h * e)) / (2 * h) for e in np.eye(6)])
    expected = -0.02 * grad
    scale = max(1.0, np.max(np.abs(expected) / indy[0].velocity_limits))
    assert np.allclose(qdot, expected / scale, rtol=1e-6, atol=1e-9)


def test_danger_blends_linearly_in_eta(indy):
    c = _controller(indy, potential=None)
    obj = _cp5(indy, Q0) + np.array([0.0, 1.0 / 3.5, 0.0])  # V_r(cp5) = 3.5: η = 0.5
    qdot, info = c.step(Q0, np.zeros(6), [ObjectState(obj)], 0.0)
    assert info.omega1 == pytest.approx(max(0.5, info.eta), abs=1e-9)
    assert 0.0 < info.omega1 < 1.0


def test_singular_direction_activates_the_preparatory_layer_and_projection_is_safe(indy):
    c = _controller(indy, potential="psd_distance")
    robot, model = indy
    cps = ControlPointSet(model, [_points()[1]])
    from invariance.measures.manipulability import manipulability

    u3 = manipulability(cps, Q0).U[0, :, -1]
    u3 = u3 if u3 @ [1, 0, 1] > 0 else -u3
    obj = _cp5(indy, Q0) + 0.2 * u3  # on the singular direction of cp5: μ = 0
    qdot, info = c.step(Q0, np.zeros(6), [ObjectState(obj)], 0.0)
    # μ is 0 up to rounding (√ of a rounded quadratic form: ~1e-9 with this machine's LAPACK and BLAS),
    # so ω2 = 1 - μ/μ_th (4.4.56) is 1 to the same accuracy, not necessarily bit-exactly
    assert info.mu[1] < 1e-6 and info.omega2 == pytest.approx(1.0, abs=1e-6 / 0.3)
    # the preparatory input does not increase the danger: the command has q̇_rᵀ q̇ >= 0
    rep = _controller(indy, potential=None)
    qdot_r, _ = rep.step(Q0, np.zeros(6), [ObjectState(obj)], 0.0)
    assert qdot @ qdot_r >= -1e-12
    assert np.linalg.norm(qdot) > 1e-3  # and it moves although the repulsion alone barely does
    assert np.linalg.norm(qdot) > 10 * np.linalg.norm(qdot_r)


def test_commands_respect_velocity_limits_and_are_finite(indy):
    robot, _ = indy
    c = _controller(indy, potential="psd_distance", k_r=10.0,
                    velocity_limits=tuple(robot.velocity_limits))
    rng = np.random.default_rng(0)
    for _ in range(30):
        q = robot.random_configuration(rng)
        obj = _cp5(indy, q) + rng.normal(size=3) * 0.1
        qdot, info = c.step(q, np.zeros(6), [ObjectState(obj)], 0.0)
        assert np.all(np.isfinite(qdot))
        assert np.all(np.abs(qdot) <= robot.velocity_limits * (1 + 1e-12))


def test_thresholds_must_be_ordered(indy):
    with pytest.raises(ValueError, match="v_emergency"):
        _controller(indy, v_danger=5.0, v_emergency=2.0)
