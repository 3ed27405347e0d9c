"""Whole-body mode of the invariance controller (invariance.control.whole_body_invariance): the moving
points' rows against the numpy reference path and against fixed points at the same place, the output
linearization ẏ = A U - b against finite differences (a frozen material point: exact; the witness
re-placed every step: exact for k/‖x‖ by the envelope theorem, the danger field's slide term measured),
fixed points unchanged by the local-position input, per-pair parameters, and the configuration errors."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from invariance.constraints.constraint_set import ConstraintSet
from invariance.constraints.danger_fields import inverse_position, kinetostatic_danger_field
from invariance.constraints.preparatory import PreparatoryConstraint
from invariance.control.invariance_config import constraint_set_from_config, controller_from_config
from invariance.control.whole_body_invariance import WitnessPlacement, body_pairs, body_points
from invariance.errors import ConfigurationError, ConstraintError, ControlPointError
from invariance.measures.control_points import ControlPoint
from invariance.measures.whole_body import WholeBody
from invariance.objects import ObjectState
from modules import assemble

Q0 = np.radians([0, -45, 0, 0, 0, 0])  # indy7_baselines: elbow stretched
TOL = 1e-12


@pytest.fixture(scope="module")
def indy():
    robot = assemble("indy7")
    model = robot.to_pinocchio()
    return robot, model, WholeBody.from_robot(robot, model, max_objects=2)


def _objects(model, body, q, rng, K=2, speed=0.3):
    """K spheres (radius 4 cm) 10-20 cm from random links' surfaces, moving."""
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    out = []
    for _ in range(K):
        while True:
            g = body._robot[int(rng.integers(len(body._robot)))]
            c = (data.oMi[g.parentJoint] * g.placement).translation + rng.normal(size=3) * 0.2
            d = body.evaluate(q, [ObjectState(c, radius=0.04)]).distance.min()
            if 0.08 < d < 0.25:
                break
        out.append(ObjectState(c, rng.normal(size=3) * speed, rng.normal(size=3), radius=0.04))
    return out


def _set(model, body, K=2, field=None):
    df = field or kinetostatic_danger_field(k1=0.15, k2=0.05, gamma=1.0, eps=1e-3)
    pairs = body_pairs(body, K)
    cs = ConstraintSet(model, body_points(body, K), n_objects=K)
    cs.add(df, pairs=pairs)
    if field is None:
        cs.add(PreparatoryConstraint(df, k=0.3, lam_tar=0.5, threshold=0.3), pairs=pairs)
    return cs


def _place(body, ev, q, objects, K=2):
    pl = WitnessPlacement(body, ev, K)
    pl.place(q, objects)
    return pl


def test_moving_points_kernel_equals_the_numpy_path(indy):
    """The compiled kernel with the local positions written per step equals the Pinocchio + numpy
    reference path (kernel=False), rows and point motion, at several configurations."""
    robot, model, body = indy
    cs = _set(model, body)
    fast, ref = cs.build(), cs.build(kernel=False)
    assert fast.path == "kernel" and ref.path == "pairs"
    rng = np.random.default_rng(4)
    for _ in range(4):
        q, dq = robot.random_configuration(rng), rng.normal(size=6)
        ob = _objects(model, body, q, rng)
        for ev in (fast, ref):
            _place(body, ev, q, ob)
        a, b = fast.evaluate(q, dq, ob), ref.evaluate(q, dq, ob)
        for f in ("y", "A", "b"):
            np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=1e-11, atol=1e-11, err_msg=f)
        np.testing.assert_allclose(a.motion.positions, b.motion.positions, atol=TOL)
        np.testing.assert_allclose(a.motion.Jv, b.motion.Jv, atol=TOL)
        # the points are at the witness points, each row against its own object
        w = body.evaluate(q, ob)
        np.testing.assert_allclose(a.motion.positions.reshape(len(body), 2, 3), w.robot_points, atol=1e-12)
        for r in a.rows:
            assert r.point % 2 == r.object


def test_moving_point_rows_equal_a_fixed_point_there(indy):
    """A moving point placed at p gives the rows of a fixed control point built at p (same link)."""
    robot, model, body = indy
    rng = np.random.default_rng(7)
    q, dq = robot.random_configuration(rng), rng.normal(size=6)
    ob = _objects(model, body, q, rng, K=1)
    cs = _set(model, body, K=1)
    ev = cs.build()
    pl = _place(body, ev, q, ob, K=1)
    pts = []
    for p, loc in zip(cs.points, pl.local):  # the same place as an offset in the frame "link{j}"
        fr = model.frames[model.getFrameId(f"link{p.link}")] if model.existFrame(f"link{p.link}") else None
        assert fr is None or fr.parentJoint == p.link
        off = loc if fr is None else fr.placement.rotation.T @ (loc - fr.placement.translation)
        pts.append(ControlPoint(link=p.link, offset=tuple(off), name=p.name))
    fixed = ConstraintSet(model, pts, 1)
    df, prep = cs.entries[0].constraint, cs.entries[1].constraint
    fixed.add(df, pairs=body_pairs(body, 1)).add(prep, pairs=body_pairs(body, 1))
    a, b = ev.evaluate(q, dq, ob), fixed.build().evaluate(q, dq, ob)
    for f in ("y", "A", "b"):
        np.testing.assert_allclose(getattr(a, f), getattr(b, f), rtol=1e-12, atol=1e-12, err_msg=f)


def _trajectory(q0, dq0, ddq, objects, t):
    q = q0 + dq0 * t + 0.5 * ddq * t * t
    dq = dq0 + ddq * t
    ob = [ObjectState(o.position + o.velocity * t, o.velocity, np.zeros(3), radius=o.radius) for o in objects]
    return q, dq, ob


def _fd_rates(ev, body, q0, dq0, ddq, ob, replace: bool, eps=1e-6):
    """(A U - b at t = 0, the central difference of y along the trajectory), U = q̈ constant; the points
    frozen at t = 0 (``replace`` False) or moved to the witness points at every time (True)."""
    pl = WitnessPlacement(body, ev, len(ob))
    pl.place(q0, ob)
    v0 = ev.evaluate(q0, dq0, ob)
    ys = []
    for t in (-eps, eps):
        q, dq, o = _trajectory(q0, dq0, ddq, ob, t)
        if replace:
            pl.place(q, o)
        ys.append(ev.evaluate(q, dq, o).y)
    return v0.ydot(ddq), (ys[1] - ys[0]) / (2 * eps), v0


def test_frozen_material_point_linearization_matches_finite_differences(indy):
    """With the points held at the witness positions of t = 0 (material points of the links), d/dt y
    along q(t) = q0 + q̇0 t + ½ q̈ t² (objects at constant velocity) equals A q̈ - b (5.1.10): the
    danger field (5.3.17)-(5.3.19) and the preparatory row (5.3.24), to 1e-5 relative."""
    robot, model, body = indy
    ev = _set(model, body).build()
    rng = np.random.default_rng(11)
    for _ in range(3):
        q0 = robot.random_configuration(rng)
        dq0, ddq = rng.normal(size=6), rng.normal(size=6) * 3
        ob = [ObjectState(o.position, o.velocity, np.zeros(3), radius=0.04)
              for o in _objects(model, body, q0, rng)]
        lin, fd, v0 = _fd_rates(ev, body, q0, dq0, ddq, ob, replace=False)
        ok = ~v0.prep_repeated
        scale = np.maximum(1.0, np.abs(fd))
        assert np.all(np.abs(lin - fd)[ok] / scale[ok] < 1e-5), np.abs(lin - fd).max()


def test_witness_linearization_is_exact_for_the_distance_field(indy):
    """Moving the points to the witness points at every time: for h = k/‖x‖ (Table 5.1) the rows are
    exact to first order (envelope theorem: ‖p_lk - c‖ = min over the link, its slide does not enter),
    so A q̈ - b matches the finite difference of y through the re-placed witnesses."""
    robot, model, body = indy
    ev = _set(model, body, field=inverse_position(k=0.15)).build()
    rng = np.random.default_rng(5)
    worst = 0.0
    for _ in range(4):
        q0 = robot.random_configuration(rng)
        dq0, ddq = rng.normal(size=6), rng.normal(size=6) * 3
        ob = [ObjectState(o.position, o.velocity, np.zeros(3), radius=0.04) for o in _objects(model, body, q0, rng)]
        lin, fd, _ = _fd_rates(ev, body, q0, dq0, ddq, ob, replace=True)
        worst = max(worst, float(np.max(np.abs(lin - fd) / np.maximum(1.0, np.abs(fd)))))
    assert worst < 1e-5, worst


def test_witness_slide_term_of_the_danger_field(indy):
    """The velocity-dependent danger field (5.4.31) through the re-placed witnesses: the rows are those
    of the material point, so d/dt y - (A q̈ - b) is exactly the neglected slide term of the module
    docstring of whole_body_invariance, ∂h/∂x ṗ_s + ∂h/∂ẋ (ω_l × ṗ_s), ṗ_s = ṗ_witness - J_v q̇ (the
    witness's slide over the surface, here by finite differences). Measured: the slide term is up to
    a third of |ẏ| on a row at these (fast, random) velocities; the identity holds to 1e-4 relative."""
    robot, model, body = indy
    df = kinetostatic_danger_field(k1=0.15, k2=0.05, gamma=1.0, eps=1e-3)
    ev = _set(model, body, field=df).build()
    grad = df.value_function()
    rng = np.random.default_rng(5)
    eps, K = 1e-6, 2
    for _ in range(4):
        q0 = robot.random_configuration(rng)
        dq0, ddq = rng.normal(size=6), rng.normal(size=6) * 3
        ob = [ObjectState(o.position, o.velocity, np.zeros(3), radius=0.04) for o in _objects(model, body, q0, rng)]
        lin, fd, v0 = _fd_rates(ev, body, q0, dq0, ddq, ob, replace=True, eps=eps)
        w = body.evaluate(q0, ob)
        P = [body.evaluate(*_trajectory(q0, dq0, ddq, ob, t)[::2]).robot_points for t in (-eps, eps)]
        slide = (P[1] - P[0]) / (2 * eps) - np.einsum("lkin,n->lki", w.jacobians[:, :, 3:], dq0)  # ṗ_s
        omega = np.einsum("lkin,n->lki", w.jacobians[:, :, :3], dq0)  # the link's ω
        term = np.empty(len(lin))
        for i, r in enumerate(v0.rows):
            l, k = divmod(r.point, K)
            x = v0.motion.positions[r.point] - ob[k].position
            xd = v0.motion.velocities[r.point] - ob[k].velocity
            _, hx, hxd, *_ = (np.asarray(g).ravel() for g in grad(x, xd, df.defaults))
            term[i] = hx @ slide[l, k] + hxd @ np.cross(omega[l, k], slide[l, k])
        scale = max(1.0, float(np.abs(fd).max()))
        assert np.abs(fd - lin - term).max() < 1e-4 * scale, np.abs(fd - lin - term).max()
        assert np.abs(term).max() > 1e-3 * scale  # the slide is there: the identity is not 0 = 0


def test_fixed_points_unchanged_by_the_local_input(indy):
    """Fixed control points: rewriting their own local positions changes nothing (bit for bit); moving
    one is the same as building the set with that offset."""
    robot, model, _ = indy
    pts = [ControlPoint(frame="tool", name="tool"), ControlPoint(link=3, offset=(0.05, 0.0, 0.1), name="cp3")]
    df = kinetostatic_danger_field(k1=0.15, k2=0.05)
    cs = ConstraintSet(model, pts, 1).add(df).add(PreparatoryConstraint(df, lam_tar=2.0))
    ev = cs.build()
    rng = np.random.default_rng(2)
    q, dq = robot.random_configuration(rng), rng.normal(size=6)
    ob = [ObjectState(np.array([0.3, 0.2, 0.6]), rng.normal(size=3), rng.normal(size=3))]
    a = ev.evaluate(q, dq, ob)
    ya, Aa, ba = a.y.copy(), a.A.copy(), a.b.copy()
    ev.set_local_positions(ev.motion.cps.local_positions.copy())
    b = ev.evaluate(q, dq, ob)
    assert np.array_equal(ya, b.y) and np.array_equal(Aa, b.A) and np.array_equal(ba, b.b)
    moved = ev.motion.cps.local_positions.copy()
    moved[1] += (0.0, 0.02, -0.03)
    ev.set_local_positions(moved)
    pts2 = [pts[0], ControlPoint(link=3, offset=(0.05, 0.02, 0.07), name="cp3")]
    ref = ConstraintSet(model, pts2, 1).add(df).add(PreparatoryConstraint(df, lam_tar=2.0)).build()
    c, d = ev.evaluate(q, dq, ob), ref.evaluate(q, dq, ob)
    np.testing.assert_allclose(c.A, d.A, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(c.b, d.b, rtol=1e-13, atol=1e-14)
    with pytest.raises(ControlPointError, match="set_local_positions"):
        ev.set_local_positions(np.zeros((3, 3)))


def test_pairs_and_per_pair_parameters(indy):
    """add(pairs=) makes exactly those rows; set_param with one value per pair keeps the others."""
    _, model, body = indy
    cs = _set(model, body)
    L = len(body)
    assert [(r.point, r.object) for r in cs.build().rows][:2 * L] == [tuple(p) for p in body_pairs(body, 2)]
    prep = cs.entries[1]
    lam = np.linspace(0.1, 1.0, len(prep.points))
    cs.set_param(prep.constraint.name, lam_tar=lam)
    i = prep.constraint.param_names.index("lam_tar") + prep.constraint.repulsive.n_params
    np.testing.assert_array_equal(prep.params[:, i], lam)
    cs.set_param(prep.constraint.name, k=0.7)  # another parameter: lam_tar per pair kept
    np.testing.assert_array_equal(prep.params[:, i], lam)
    with pytest.raises(ConstraintError, match="3 values for"):
        cs.set_param(prep.constraint.name, lam_tar=[1.0, 2.0, 3.0])
    with pytest.raises(ConstraintError, match="pairs= or points="):
        cs.add(inverse_position(name="x"), points=[0], pairs=[(0, 0)])


def _cfg(**prep):
    return {"n_objects": 1, "points": [{"frame": "tool"}], "constraints": [
        {"type": "danger_field", "k1": 0.15, "k2": 0.05, "preparatory": {"k": 0.0, "threshold": 0.3, **prep}}],
        "controller": {"accel_lower": -40.0, "accel_upper": 40.0}, "nominal": {"q_ref": Q0, "kp": 4.0, "kd": 4.0}}


def test_config_whole_body(indy):
    """controller_from_config(body=): the L moving points per object slot (one object and its look-ahead
    copy, the default), λ_tar per link, the errors."""
    _, model, _ = indy
    body = WholeBody.from_robot(assemble("indy7"), model, max_objects=1)
    L = len(body)
    ctl = controller_from_config(model, _cfg(lam_tar=list(np.arange(1.0, L + 1))), body=body)
    assert len(ctl.ev.cset.points) == 2 * L and ctl.ev.m == 4 * L  # slots: the object and its copy
    prep = ctl.ev.cset.entries[1]
    np.testing.assert_array_equal(prep.params[:, prep.constraint.repulsive.n_params + 1],
                                  np.repeat(np.arange(1.0, L + 1), 2))
    u, info = ctl.step(Q0, np.zeros(6), [ObjectState(np.array([0.4, 0.0, 0.8]), radius=0.05)])
    assert np.isfinite(u).all() and info.y.shape == (4 * L,)
    one = controller_from_config(model, {**_cfg(), "lookahead": []}, body=body)
    assert len(one.ev.cset.points) == L and one.ev.m == 2 * L
    with pytest.raises(ConfigurationError, match="3 values for %d links" % L):
        constraint_set_from_config(model, _cfg(lam_tar=[1.0, 2.0, 3.0]), body=body)
    with pytest.raises(ConfigurationError, match="2 values for 1 control points"):
        constraint_set_from_config(model, _cfg(lam_tar=[1.0, 2.0]))
    bad = _cfg()
    bad["constraints"][0]["points"] = [0]
    with pytest.raises(ConfigurationError, match="points .* with whole_body"):
        constraint_set_from_config(model, bad, body=body)


def test_placement_with_missing_objects(indy):
    """No objects: the points stay; one of two objects: only that object's points move (the other
    object's rows then see it far away); a set of another size is refused."""
    robot, model, body = indy
    ev = _set(model, body).build()
    pl = WitnessPlacement(body, ev, 2)
    rng = np.random.default_rng(8)
    q = robot.random_configuration(rng)
    ob = _objects(model, body, q, rng)
    before = pl.local.copy()
    pl.place(q, [])
    assert np.array_equal(pl.local, before)
    pl.place(q, ob[:1])
    moved = pl.local.reshape(len(body), 2, 3)
    witness = body.evaluate(q, ob[:1]).robot_points[:, 0]
    np.testing.assert_allclose(moved[:, 0], body.local(np.arange(len(body)), witness))
    np.testing.assert_array_equal(moved[:, 1], before.reshape(len(body), 2, 3)[:, 1])
    np.testing.assert_array_equal(ev.motion.cps.local_positions, pl.local)
    with pytest.raises(ConfigurationError, match="12 points, the body 6 links x 3 objects"):
        WitnessPlacement(body, ev, 3)


@pytest.mark.parametrize("object_size", [False, True])
def test_swept_copies_on_the_whole_body(indy, object_size):
    """``swept: true`` (invariance.constraints.lookahead): the copy's slot is the capsule the ball sweeps
    up to τ, its witness on each link is the link's point nearest to that capsule (coal), and the copy's
    rows there are the path's (the segment point nearest to the witness): with ``object_size`` the copy
    rows' x has the length of coal's gap to the capsule."""
    _, model, _ = indy
    body = WholeBody.from_robot(assemble("indy7"), model, max_objects=2)
    L, tau = len(body), 0.5
    cfg = {**_cfg(), "lookahead": [tau], "swept": True}
    cfg["controller"] = {**cfg.get("controller", {}), "object_size": object_size}
    ctl = controller_from_config(model, cfg, body=body)
    ball = ObjectState(np.array([0.6, 0.3, 0.7]), np.array([-1.0, -0.5, 0.0]), radius=0.05)
    u, info = ctl.step(Q0, np.zeros(6), [ball])
    assert np.isfinite(u).all() and np.isfinite(info.y).all()
    d = ball.velocity * tau
    caps = ObjectState(ball.position + 0.5 * d, shape=type("C", (), {"radius": 0.05, "length": float(np.linalg.norm(d)),
                                                                     "axis": tuple(d / np.linalg.norm(d))})())
    ref = WholeBody.from_robot(assemble("indy7"), model, max_objects=1).evaluate(Q0, [caps])
    w = ctl._placement.witnesses
    np.testing.assert_allclose(w.distance[:, 1], ref.distance[:, 0], atol=1e-9)
    pos = ctl.ev.motion.evaluate(Q0, np.zeros(6)).positions.reshape(L, 2, 3)[:, 1]  # the copy's points
    np.testing.assert_allclose(pos, w.robot_points[:, 1], atol=1e-12)
    if object_size:  # x from the path's nearest point less the capsule's radius: coal's gap
        r = ctl._placement.clearance().reshape(L, 2, 2)[:, 1, 1]
        apart = w.distance[:, 1] > 0
        assert apart.any()
        np.testing.assert_allclose(r[apart], 0.05, atol=1e-9)
