"""Object size in the constraint rows (invariance.constraints.clearance): x from the
objects' surfaces, x_s = x·max(‖x‖ - r, floor)/‖x‖. The compiled kernel against the numpy path, r = 0
bit for bit the rows without it, ‖x_s‖ = the gap (a sphere's, and coal's for every shape in whole-body
mode), the output linearization against finite differences, and the errors."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from invariance.constraints.clearance import SURFACE_FLOOR, object_radii
from invariance.constraints.constraint_set import ConstraintSet
from invariance.constraints.danger_fields import inverse_position, kinetostatic_danger_field
from invariance.constraints.preparatory import PreparatoryConstraint
from invariance.control.whole_body_invariance import WitnessPlacement, body_pairs, body_points
from invariance.errors import ConfigurationError, InputShapeError
from invariance.measures.control_points import ControlPoint
from invariance.measures.whole_body import WholeBody
from invariance.objects import ObjectState
from modules import assemble
from sim.objects import Box, Capsule


@pytest.fixture(scope="module")
def indy():
    robot = assemble("indy7")
    model = robot.to_pinocchio()
    return robot, model, WholeBody.from_robot(robot, model, max_objects=2)


def _fixed_set(model, field=None):
    df = field or kinetostatic_danger_field(k1=0.15, k2=0.05, gamma=1.0, eps=1e-3)
    pts = [ControlPoint(link=3, name="cp3"), ControlPoint(link=5, offset=(0.0, 0.05, 0.1), name="cp5"),
           ControlPoint(link=6, offset=(0.0, 0.0, 0.1), name="tool")]
    cs = ConstraintSet(model, pts, 2).add(df)
    if field is None:
        cs.add(PreparatoryConstraint(df, k=0.3, lam_tar=0.5, threshold=0.3))
    return cs


def _balls(model, q, rng, radii=(0.05, 0.08)):
    """Two moving spheres near the tool, each at least 3 cm from the three points."""
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    ev = _fixed_set(model, inverse_position()).build(kernel=False)
    tool = data.oMi[6].translation
    while True:
        ob = [ObjectState(tool + rng.normal(size=3) * 0.15 + [0.0, 0.0, 0.3], rng.normal(size=3) * 0.5,
                          rng.normal(size=3), radius=r) for r in radii]
        p = ev.evaluate(q, np.zeros(6), ob).motion.positions
        gaps = np.linalg.norm(p[:, None] - np.array([o.position for o in ob])[None], axis=2) - np.array(radii)
        if gaps.min() > 0.03:
            return ob


def test_object_radii_are_the_spheres_radii():
    objs = [ObjectState(np.zeros(3), radius=0.05), ObjectState(np.ones(3), radius=0.2, shape=Box((0.1, 0.1, 0.1))),
            ObjectState(np.ones(3), radius=0.03, shape=Capsule(0.03, 0.3))]
    np.testing.assert_array_equal(object_radii(objs, 4), [0.05, 0.0, 0.0, 0.0])
    np.testing.assert_array_equal(object_radii(None, 2), [0.0, 0.0])


def test_kernel_equals_the_numpy_path_and_zero_radius_changes_nothing(indy):
    """Per object (K,) and per (point, object) radii: kernel = numpy path (rows of the danger field and
    the preparatory constraint); r = 0 gives the rows without clearance bit for bit."""
    robot, model, _ = indy
    fast, ref = _fixed_set(model).build(), _fixed_set(model).build(kernel=False)
    rng = np.random.default_rng(3)
    for _ in range(3):
        q, dq = robot.random_configuration(rng), rng.normal(size=6)
        ob = _balls(model, q, rng)
        per_pair = rng.uniform(0.0, 0.1, (3, 2))
        for ro in (object_radii(ob, 2), per_pair):
            a, b = fast.evaluate(q, dq, ob, clearance=ro), ref.evaluate(q, dq, ob, clearance=ro)
            for f in ("y", "A", "b"):
                np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=1e-11, atol=1e-11, err_msg=f)
        for ev in (fast, ref):
            plain = ev.evaluate(q, dq, ob)
            zero = ev.evaluate(q, dq, ob, clearance=np.zeros(2))
            for f in ("y", "A", "b"):
                np.testing.assert_array_equal(getattr(plain, f), getattr(zero, f), err_msg=f)
        # dropping the clearance after using it restores the rows (the kernel's buffer is reset)
        before = fast.evaluate(q, dq, ob).y
        fast.evaluate(q, dq, ob, clearance=per_pair)
        np.testing.assert_array_equal(fast.evaluate(q, dq, ob).y, before)


def test_the_distance_is_taken_from_the_surface(indy):
    """For h = k/‖x‖: y + threshold = k/(‖p - c‖ - r), and at and through contact it stays finite
    at k/floor."""
    robot, model, _ = indy
    k = 0.15
    ev = _fixed_set(model, inverse_position(k=k)).build()
    rng = np.random.default_rng(8)
    q, dq = robot.random_configuration(rng), rng.normal(size=6)
    ob = _balls(model, q, rng)
    v = ev.evaluate(q, dq, ob, clearance=object_radii(ob, 2))
    for i, r in enumerate(v.rows):
        d = np.linalg.norm(v.motion.positions[r.point] - ob[r.object].position)
        assert v.y[i] + 1.0 == pytest.approx(k / (d - ob[r.object].radius), rel=1e-12)
    engulf = np.full(2, 10.0)  # every point inside both objects
    np.testing.assert_allclose(ev.evaluate(q, dq, ob, clearance=engulf).y + 1.0, k / SURFACE_FLOOR, rtol=1e-9)


def _fd(ev, q0, dq0, ddq, ob, ro, eps=1e-6):
    lin = ev.evaluate(q0, dq0, ob, clearance=ro).ydot(ddq)
    ys = []
    for t in (-eps, eps):
        q, dq = q0 + dq0 * t + 0.5 * ddq * t * t, dq0 + ddq * t
        o = [ObjectState(x.position + x.velocity * t, x.velocity, radius=x.radius) for x in ob]
        ys.append(ev.evaluate(q, dq, o, clearance=ro).y)
    return lin, (ys[1] - ys[0]) / (2 * eps)


def test_the_distance_rows_are_exact_and_the_danger_field_neglects_only_the_slide(indy):
    """d/dt y along q(t) (objects at constant velocity) against A q̈ - b with the spheres' radii: exact
    for h = k/‖x‖ (the surface point's slide is tangential); for (5.4.31) the difference is the
    velocity term's slide, -∂h/∂(xᵀẋ)·r‖ẋ_t‖²/‖x‖ (module docstring), here checked to 1e-4."""
    robot, model, _ = indy
    rng = np.random.default_rng(12)
    for field, tol in ((inverse_position(k=0.15), 1e-6), (kinetostatic_danger_field(k1=0.15, k2=0.05), None)):
        ev = _fixed_set(model, field).build()
        for _ in range(3):
            q0 = robot.random_configuration(rng)
            dq0, ddq = rng.normal(size=6), rng.normal(size=6) * 3
            ob = [ObjectState(o.position, o.velocity, radius=o.radius) for o in _balls(model, q0, rng)]
            ro = object_radii(ob, 2)
            lin, fd = _fd(ev, q0, dq0, ddq, ob, ro)
            scale = np.maximum(1.0, np.abs(fd))
            if tol is not None:
                assert np.max(np.abs(lin - fd) / scale) < tol
                continue
            v = ev.evaluate(q0, dq0, ob, clearance=ro)
            k2 = field.defaults[field.param_names.index("k2")]
            terms = []
            for i, r in enumerate(v.rows):  # h = k1/d + k2 (γ d s - xᵀẋ)/d³: ∂h/∂(xᵀẋ) = -k2/d³
                x = v.motion.positions[r.point] - ob[r.object].position
                xd = v.motion.velocities[r.point] - ob[r.object].velocity
                dc, rr = np.linalg.norm(x), ro[r.object]
                n = x / dc
                xs = x * (dc - rr) / dc
                xd_t = xd - n * (n @ xd)
                slide = -rr * (xd_t @ xd_t) / dc  # d/dt of x_sᵀẋ beyond the rows' ẋ_sᵀẋ = ẋᵀẋ·(...)
                term = -k2 / np.linalg.norm(xs) ** 3 * slide
                assert abs(fd[i] - lin[i] - term) < 1e-4 * scale[i], (i, fd[i] - lin[i], term)
                terms.append(abs(term) / scale[i])
            assert max(terms) > 1e-3  # the slide is there: the identity is not 0 = 0


def test_whole_body_pairs_see_coals_gap_for_every_shape(indy):
    """Whole-body mode: the placement's clearance r_lk = ‖p_lk - c_k‖ - d_lk makes ‖x‖ the gap d_lk of
    coal, for a sphere and a box: h = k/‖x‖ gives y + threshold = k/d_lk."""
    robot, model, body = indy
    k = 0.15
    cs = ConstraintSet(model, body_points(body, 2), n_objects=2).add(inverse_position(k=k), pairs=body_pairs(body, 2))
    ev = cs.build()
    pl = WitnessPlacement(body, ev, 2)
    rng = np.random.default_rng(2)
    q = robot.random_configuration(rng)
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    c = data.oMi[6].translation + [0.0, 0.0, 0.35]
    ob = [ObjectState(c, radius=0.06), ObjectState(c + [0.3, 0.0, 0.0], radius=0.1, shape=Box((0.1, 0.05, 0.08)))]
    pl.place(q, ob)
    v = ev.evaluate(q, np.zeros(6), ob, clearance=pl.clearance())
    w = pl.witnesses
    for i, r in enumerate(v.rows):
        l, kk = divmod(r.point, 2)
        assert v.y[i] + 1.0 == pytest.approx(k / w.distance[l, kk], rel=1e-9)


def test_bad_clearance_is_refused(indy):
    _, model, _ = indy
    ev = _fixed_set(model).build()
    q = np.zeros(6)
    ob = [ObjectState(np.ones(3)), ObjectState(-np.ones(3))]
    with pytest.raises(InputShapeError, match="clearance"):
        ev.evaluate(q, q, ob, clearance=np.zeros(3))
    with pytest.raises(ConfigurationError, match="clearance radii"):
        ev.evaluate(q, q, ob, clearance=[0.1, -0.1])
    with pytest.raises(ConfigurationError, match="clearance radii"):
        ev.evaluate(q, q, ob, clearance=[0.1, np.nan])


def test_the_controller_setting_object_size(indy):
    """InvarianceSettings.object_size: False (the default) gives the rows of x to the ball's centre; True
    those from its surface, with fixed points (the sphere's radius) and on the whole body (coal's gap)."""
    from invariance.control.invariance_config import controller_from_config

    robot, model, _ = indy
    q0 = np.radians([0, -45, 0, 0, 0, 0])
    ball = [ObjectState(np.array([0.4, 0.0, 0.8]), radius=0.05)]
    body = WholeBody.from_robot(robot, model, max_objects=1)
    for b in (None, body):
        ys = {}
        for size in (None, False, True):
            ctl_cfg = {"accel_lower": -40.0, "accel_upper": 40.0} | ({} if size is None else {"object_size": size})
            cfg = {"n_objects": 1, "points": [{"frame": "tool"}], "lookahead": [],  # the ball's own rows only
                   "constraints": [{"type": "danger_field", "k1": 0.15, "k2": 0.05}],
                   "controller": ctl_cfg, "nominal": {"q_ref": q0, "kp": 4.0, "kd": 4.0}}
            ctl = controller_from_config(model, cfg, body=b)
            ys[size] = ctl.step(q0, np.zeros(6), ball)[1].y
            ev = ctl.ev
        np.testing.assert_array_equal(ys[None], ys[False])
        expect = ev.evaluate(q0, np.zeros(6), ball, clearance=(_body_clearance(body, ev, q0, ball) if b else [0.05])).y
        np.testing.assert_array_equal(ys[True], expect)
        assert (ys[True] > ys[False]).all()  # nearer the surface than the centre: more danger


def _body_clearance(body, ev, q, objects):
    pl = WitnessPlacement(body, ev, 1)
    pl.place(q, objects)
    return pl.clearance()
