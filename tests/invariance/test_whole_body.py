"""Whole-body coverage (invariance.measures.whole_body): distances against the analytic
sphere-cylinder distance, witness Jacobians against Pinocchio and ∂d/∂q against finite differences
(the envelope theorem), object slots, the moving control points of a ControlPointSet, the λ search
over a link, and the whole-body modes of the distance filters and the hierarchical controller."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from invariance.control.baselines import DistanceCBF, DistanceCBFParams, VelocityDamper, VelocityDamperParams
from invariance.control.hierarchical import HierarchicalController, HierarchicalParams
from invariance.errors import ConfigurationError
from invariance.measures.body_geometry import extreme_points, robot_geometry, rotation_z_to, shape_key
from invariance.measures.control_points import ControlPoint, ControlPointSet
from invariance.measures.manipulability import manipulability
from invariance.measures.whole_body import WholeBody, body_lambda_supremum
from invariance.objects import ObjectState
from modules import assemble, lie

Q_SING = np.radians([0, -45, 0, 0, 0, 0])  # indy7_baselines: elbow stretched


class Caps:
    """A capsule shape as the simulator's (duck-typed: radius, length, axis)."""

    def __init__(self, radius, length, axis=(0.0, 0.0, 1.0)):
        self.radius, self.length, self.axis = radius, length, axis


class Brick:
    """A box shape as the simulator's (half_extents)."""

    def __init__(self, half):
        self.half_extents = half


@pytest.fixture(scope="module")
def indy():
    robot = assemble("indy7", base_pose=lie.pose((0.1, 0.0, 0.2), (0.0, 0.1, 0.3)))
    model = robot.to_pinocchio()
    return robot, model, WholeBody.from_robot(robot, model, max_objects=2)


def _near(model, body, q, rng, spread=0.12):
    """A point near the centre of a random primitive of the body at q."""
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    g = body._robot[int(rng.integers(len(body._robot)))]
    return (data.oMi[g.parentJoint] * g.placement).translation + rng.normal(size=3) * spread


def _sdf_cylinder(c, R, h):
    """Signed distance of a point (local frame) to a solid cylinder of radius R, half length h."""
    rho = np.hypot(c[0], c[1])
    dr, dz = rho - R, abs(c[2]) - h
    if dr <= 0 and dz <= 0:
        return max(dr, dz)
    return float(np.hypot(max(dr, 0.0), max(dz, 0.0)))


def test_sphere_distances_are_the_analytic_ones(indy):
    """Sphere objects against the cylinders of the Indy7, per link: coal's distance is the exact one
    (to 1e-12) wherever the sphere's centre is outside the link, overlapping or not."""
    robot, model, body = indy
    geom = robot_geometry(robot, model)
    gdata, data = pin.GeometryData(geom), model.createData()
    rng = np.random.default_rng(0)
    n_pen = n = 0
    for _ in range(200):
        q = rng.uniform(robot.lower_limits, robot.upper_limits)
        c, r = _near(model, body, q, rng), float(rng.uniform(0.02, 0.1))
        w = body.evaluate(q, [ObjectState(c, radius=r)])
        pin.updateGeometryPlacements(model, data, geom, gdata, q)
        for li, j in enumerate(body.links):
            sd = [_sdf_cylinder(gdata.oMg[i].actInv(c), g.geometry.radius, g.geometry.halfLength)
                  for i, g in enumerate(geom.geometryObjects) if g.parentJoint == j]
            if min(sd) < 0:
                continue  # the centre inside the link: coal's sphere-cylinder depth ignores the caps there
            exact = min(sd) - r
            assert w.distance[li, 0] == pytest.approx(exact, abs=1e-12)
            n += 1
            n_pen += exact < 0
    assert n > 1000 and n_pen > 20


@pytest.mark.parametrize("shape", ["sphere", "capsule", "box"])
def test_distance_gradient_is_the_witness_jacobian(indy, shape):
    """∂d/∂q by central differences (ε = 1e-6) equals nᵀJ_v at the link's witness point: the
    envelope theorem (module docstring), for all links and several objects at once."""
    robot, model, body = indy
    rng = np.random.default_rng(1)
    errs = []
    for _ in range(25):
        q = rng.uniform(robot.lower_limits, robot.upper_limits)
        if shape == "sphere":
            objs = [ObjectState(_near(model, body, q, rng, 0.2), radius=0.05) for _ in range(2)]
        elif shape == "capsule":
            objs = [ObjectState(_near(model, body, q, rng, 0.2), shape=Caps(0.04, 0.3, rng.normal(size=3)))
                    for _ in range(2)]
        else:
            objs = [ObjectState(_near(model, body, q, rng, 0.2), shape=Brick((0.05, 0.03, 0.08))) for _ in range(2)]
        w = body.evaluate(q, objs)
        rows, d, prim = w.rows.copy(), w.distance.copy(), w.primitive.copy()
        eps = 1e-6
        fd = np.empty_like(rows)
        same = np.ones(d.shape, bool)
        for k in range(model.nv):
            e = np.zeros(model.nv)
            e[k] = eps
            wp, wm = body.evaluate(q + e, objs), body.evaluate(q - e, objs)
            same &= (wp.primitive == prim) & (wm.primitive == prim)
            fd[..., k] = (wp.distance - wm.distance) / (2 * eps)
        ok = same & (d > 1e-3)  # the same primitive on both sides (no kink), apart
        errs.append(np.abs(fd - rows)[ok].ravel())
    e = np.concatenate(errs)
    assert e.size > 300
    tol = 1e-7 if shape == "sphere" else 1e-5  # analytic sphere pairs; GJK (to a duality gap of 1e-12) else
    assert np.quantile(e, 0.99) < tol and e.max() < 10 * tol


def test_witness_jacobian_is_pinocchios_at_the_point(indy):
    """J of every witness point = Pinocchio's LOCAL_WORLD_ALIGNED frame Jacobian of a frame placed
    there (rows reordered to (ω, v)), and rows = nᵀJ_v."""
    robot, model, body = indy
    rng = np.random.default_rng(2)
    q = rng.uniform(robot.lower_limits, robot.upper_limits)
    objs = [ObjectState(_near(model, body, q, rng), radius=0.05), ObjectState(_near(model, body, q, rng), radius=0.1)]
    w = body.evaluate(q, objs)
    np.testing.assert_allclose(w.rows, np.einsum("lki,lkij->lkj", w.normal, w.jacobians[:, :, 3:]), atol=1e-15)
    m2 = model.copy()
    data = m2.createData()
    pin.forwardKinematics(m2, data, q)
    ids = {}
    for li, j in enumerate(body.links):
        for k in range(2):
            loc = data.oMi[int(j)].actInv(w.robot_points[li, k])
            ids[li, k] = m2.addFrame(pin.Frame(f"w{li}{k}", int(j), pin.SE3(np.eye(3), loc), pin.FrameType.OP_FRAME))
    data = m2.createData()
    for (li, k), fid in ids.items():
        J = pin.computeFrameJacobian(m2, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(w.jacobians[li, k], np.vstack([J[3:], J[:3]]), atol=1e-14)
        np.testing.assert_allclose(data.oMf[fid].translation, w.robot_points[li, k], atol=1e-14)
    # the normal points from the object to the link, and o = p - d n
    np.testing.assert_allclose(w.object_points, w.robot_points - w.distance[..., None] * w.normal, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(w.normal, axis=-1), 1.0, atol=1e-14)


def test_a_sphere_centred_in_a_link_has_a_normal(indy):
    """A ball centred on the axis of link 2's cylinder: overlapping (d < 0), coal gives one point for
    both witnesses and no normal; n is then a finite unit vector from the ball's centre to the cylinder's."""
    robot, model, body = indy
    q = np.radians([10, -30, 60, 20, 40, -10])
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    g = next(i for i, gg in enumerate(body._robot) if gg.parentJoint == 2)
    M = data.oMi[2] * body._robot[g].placement
    c = M.translation + 0.01 * M.rotation[:, 2]  # on the cylinder's axis, 1 cm from its centre
    w = body.evaluate(q, [ObjectState(c, radius=0.05)])
    assert w.distance[1, 0] < -0.05
    np.testing.assert_allclose(w.robot_points[1, 0], w.object_points[1, 0], atol=1e-12)  # coal: one point
    np.testing.assert_allclose(w.normal[1, 0], -M.rotation[:, 2], atol=1e-12)  # towards the cylinder's centre


def test_object_slots_follow_count_and_shape(indy):
    """Fewer, more or differently shaped objects than the slots: the same distances as a fresh body."""
    robot, model, body = indy
    rng = np.random.default_rng(3)
    q = rng.uniform(robot.lower_limits, robot.upper_limits)
    a = ObjectState(_near(model, body, q, rng), radius=0.05)
    b = ObjectState(_near(model, body, q, rng), shape=Brick((0.05, 0.05, 0.05)))
    c = ObjectState(_near(model, body, q, rng), shape=Caps(0.03, 0.2, (1.0, 0.0, 0.0)))
    wb = WholeBody.from_robot(robot, model, max_objects=1)
    for objs in ([a], [a, b, c], [c], [], [b, a], [a, b, c, a]):
        w = wb.evaluate(q, objs)
        assert w.distance.shape == (6, len(objs))
        for k, o in enumerate(objs):
            ref = WholeBody.from_robot(robot, model).evaluate(q, [o])
            np.testing.assert_allclose(w.distance[:, k], ref.distance[:, 0], atol=1e-12)
            np.testing.assert_allclose(w.robot_points[:, k], ref.robot_points[:, 0], atol=1e-12)


def test_a_sphere_that_grows_and_shrinks_is_resized_in_place(indy):
    """A tracker's margin changes the radius every step: the slot's sphere is resized, not rebuilt, and the
    distances and witness points are bit-identical to a fresh body's."""
    robot, model, _ = indy
    rng = np.random.default_rng(8)
    body = WholeBody.from_robot(robot, model, max_objects=2)
    builds = []
    build = body._build
    body._build = lambda keys: (builds.append(keys), build(keys))
    for k in range(40):
        q = rng.uniform(robot.lower_limits, robot.upper_limits)
        objs = [ObjectState(_near(model, body, q, rng), radius=0.03 + 0.02 * np.sin(0.3 * k)),
                ObjectState(_near(model, body, q, rng), radius=0.05 + 0.01 * k)]
        w = body.evaluate(q, objs)
        ref = WholeBody.from_robot(robot, model, max_objects=2).evaluate(q, objs)
        assert np.array_equal(w.distance, ref.distance) and np.array_equal(w.robot_points, ref.robot_points)
        assert np.array_equal(w.object_points, ref.object_points) and np.array_equal(w.normal, ref.normal)
    assert builds == []


def test_shapes_of_objects():
    """shape_key: box (half extents), capsule (unit axis), sphere (shape or state radius); the capsule's
    rotation takes z to its axis."""
    assert shape_key(ObjectState(np.zeros(3), radius=0.2)) == ("sphere", 0.2)
    assert shape_key(ObjectState(np.zeros(3), shape=Brick((1, 2, 3)))) == ("box", (1.0, 2.0, 3.0))
    key = shape_key(ObjectState(np.zeros(3), shape=Caps(0.1, 0.5, (0.0, 3.0, 4.0))))
    assert key[:3] == ("capsule", 0.1, 0.5) and key[3] == pytest.approx((0.0, 0.6, 0.8))
    for axis in ((0, 0, 1), (0, 0, -1), (1, 2, 3), (1e-14, 0, 1)):
        a = np.asarray(axis, float) / np.linalg.norm(axis)
        R = rotation_z_to(a)
        np.testing.assert_allclose(R @ [0, 0, 1], a, atol=1e-12)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
    import coal

    assert len(extreme_points(coal.Box(1, 2, 3))) == 8
    np.testing.assert_allclose(np.abs(extreme_points(coal.Box(1, 2, 3))), np.tile([0.5, 1, 1.5], (8, 1)))
    cyl = extreme_points(coal.Cylinder(0.1, 0.4))
    np.testing.assert_allclose(np.hypot(cyl[:, 0], cyl[:, 1]), 0.1)
    np.testing.assert_allclose(np.abs(cyl[:, 2]), 0.2)


def test_moving_points_of_a_control_point_set(indy):
    """set_local_positions moves the points: positions, Jacobians and the compiled manipulability
    kernel follow (no rebuild), equal to a set built at those offsets."""
    robot, model, body = indy
    q = np.radians([10, -30, 60, 20, 40, -10])
    cps = ControlPointSet(model, [ControlPoint(link=int(j)) for j in body.links])
    manipulability(cps, q, weight="dynamic")  # builds the compiled kernel at the old offsets
    rng = np.random.default_rng(4)
    local = rng.normal(size=(len(body.links), 3)) * 0.1
    cps.set_local_positions(local)
    ref = ControlPointSet(model, [ControlPoint(link=int(j)) for j in body.links])
    ref.local_positions = local.copy()
    ref.compiled = False
    for weight in ("kinematic", "dynamic"):
        a, b = manipulability(cps, q, weight=weight), manipulability(ref, q, weight=weight)
        np.testing.assert_allclose(a.kin.positions, b.kin.positions, atol=1e-13)
        np.testing.assert_allclose(a.kin.djacobians, b.kin.djacobians, atol=1e-12)
        np.testing.assert_allclose(a.A, b.A, atol=1e-12)
        np.testing.assert_allclose(a.dA, b.dA, atol=1e-11)
    with pytest.raises(Exception, match="set_local_positions"):
        cps.set_local_positions(np.zeros((2, 3)))


def test_lambda_over_a_link_is_at_its_extreme_points(indy):
    """sup λ1 over a link ≥ sup λ1 at its frame origin and at random points inside its primitives
    (λ1 is convex in the point); positive for link 1, whose frame origin lies on the first axis."""
    robot, model, body = indy
    lo, hi = robot.lower_limits, robot.upper_limits
    lam = body_lambda_supremum(body, lo, hi, samples=200)
    from invariance.measures.lambda_search import lambda_supremum

    frames = lambda_supremum(ControlPointSet(model, [ControlPoint(link=int(j)) for j in body.links]), lo, hi,
                             samples=200)
    assert frames[0] == pytest.approx(0.0, abs=1e-12) and lam[0] > 0.004  # r = 0.075 m around axis 1: λ1 = r²
    assert np.all(lam >= frames - 1e-12)
    link, local = body.extreme_points()
    rng = np.random.default_rng(5)
    inner = [local[link == i][rng.integers((link == i).sum(), size=4)].mean(axis=0) for i in range(len(lam))]
    cps = ControlPointSet(model, [ControlPoint(link=int(j)) for j in body.links])
    cps.set_local_positions(np.array(inner))  # convex combinations: inside the hull
    assert np.all(lambda_supremum(cps, lo, hi, samples=200, use_cache=False) <= lam * (1 + 1e-6))


# ---------------------------------------------------------------------------- controllers
def _ball_at_link6(model, q, gap=0.03, r=0.05):
    """A ball just outside link 6 (gap from its surface), far from the link-5 frame point."""
    robot = assemble("indy7")
    body = WholeBody.from_robot(robot, model)
    data = model.createData()
    pin.forwardKinematics(model, data, q)
    axis = data.oMi[6].rotation[:, 2]
    c = data.oMi[6].translation + axis * (0.06 + r + gap)  # beyond the end cap of link 6 (z ∈ [0, 0.06])
    w = body.evaluate(q, [ObjectState(c, radius=r)])
    return c, w


@pytest.mark.parametrize("kind", ["velocity_damper", "distance_cbf"])
def test_filters_protect_the_links_the_points_miss(kind):
    """A ball 10 cm from link 6 coming at it at 0.5 m/s: the fixed points (cp2, cp3, cp5) let it come
    (their rows, if any, do not see link 6), the whole-body row of link 6 holds ḋ ≥ β(d) there."""
    robot = assemble("indy7")
    model = robot.to_pinocchio()
    q = np.radians([0, -30, 90, 0, 60, 0])
    c, w = _ball_at_link6(model, q, gap=0.1)
    assert w.distance[5, 0] == pytest.approx(0.1, abs=1e-9) and np.argmin(w.distance[:, 0]) == 5
    v_obj = 0.5 * w.normal[5, 0]  # straight at link 6's witness point (n points from the ball to the link)
    ball = ObjectState(c, v_obj, radius=0.05)
    cls, par = {"velocity_damper": (VelocityDamper, VelocityDamperParams),
                "distance_cbf": (DistanceCBF, DistanceCBFParams)}[kind]
    params = par(velocity_limits=robot.velocity_limits)
    points = [ControlPoint(link=2, name="cp2"), ControlPoint(link=3, name="cp3"), ControlPoint(link=5, name="cp5")]
    fixed = cls(model, points, params)
    whole = cls(model, points, params, body=WholeBody.from_robot(robot, model))
    qd_f, info_f = fixed.step(q, np.zeros(6), [ball])
    qd_w, info_w = whole.step(q, np.zeros(6), [ball])
    assert whole.names == ["link1", "link2", "link3", "link4", "link5", "link6"]
    assert info_w.n_rows >= 1 and (5, 0) in info_w.rows
    d6 = info_w.cp_distance[5]
    beta = whole.bound(np.array([[d6]]))[1][0, 0]
    n6, J6 = w.normal[5, 0], w.jacobians[5, 0, 3:]
    ddot = n6 @ (J6 @ qd_w - v_obj)
    assert ddot >= beta - 1e-6  # the row holds (no slack needed: link 6 can move away)
    assert info_w.slack_max < 1e-6
    ddot_fixed = n6 @ (J6 @ qd_f - v_obj)
    assert ddot_fixed < beta - 0.1  # the fixed points let the ball come at link 6 at its full speed
    np.testing.assert_allclose(info_w.cp_pos[5], w.robot_points[5, 0], atol=1e-12)


def test_filter_without_objects_is_the_nominal():
    robot = assemble("indy7")
    model = robot.to_pinocchio()
    f = VelocityDamper(model, [], VelocityDamperParams(velocity_limits=robot.velocity_limits),
                       nominal=lambda q, dq, t: np.full(6, 0.1), body=WholeBody.from_robot(robot, model))
    qd, info = f.step(Q_SING, np.zeros(6), [])
    np.testing.assert_array_equal(qd, np.full(6, 0.1))
    assert info.n_rows == 0 and np.isinf(info.cp_distance).all() and info.cp_pos.shape == (6, 3)


@pytest.mark.parametrize("potential", [None, "psd_distance"])
def test_hierarchical_repulsion_at_the_witness_points(potential):
    """Whole-body hierarchical step: V_r = 1/d per link, the repulsive term -k_r Σ ∂V_r/∂q with
    ∂V_r/∂q = -nᵀJ_v/d² (exact by the envelope theorem), the compiled and numpy paths equal."""
    robot = assemble("indy7")
    model = robot.to_pinocchio()
    q = np.radians([0, -30, 90, 0, 60, 0])
    c, w = _ball_at_link6(model, q, gap=0.1)
    ball = ObjectState(c, radius=0.05)
    params = HierarchicalParams(potential=potential, k_r=0.02, v_danger=2.5, v_emergency=60.0, lam_tar=1.0,
                                mu_threshold=0.2)
    ctl = HierarchicalController(model, [], params, body=WholeBody.from_robot(robot, model))
    qd, info = ctl.step(q, np.zeros(6), [ball])
    np.testing.assert_allclose(info.V_r, 1.0 / w.distance[:, 0], rtol=1e-12)
    grad = -(w.rows[:, 0] / w.distance[:, :1] ** 2)  # ∂V_r/∂q per link (L, n)
    state = manipulability(ctl.cps, q)
    np.testing.assert_allclose(state.kin.positions, w.robot_points[:, 0], atol=1e-13)
    ref = HierarchicalController(model, [], params, body=WholeBody.from_robot(robot, model))
    ref.cps.compiled = False
    ref._kernel = False
    qd_ref, info_ref = ref.step(q, np.zeros(6), [ball])
    np.testing.assert_allclose(qd, qd_ref, atol=1e-10)
    np.testing.assert_allclose(info.V_r, info_ref.V_r, rtol=1e-12)
    if potential is None:
        qdot_r = -params.k_r * grad.sum(axis=0)
        eta = max((1.0 / w.distance[:, 0] - 2.5) / (60.0 - 2.5))
        assert info.omega1 == pytest.approx(min(max(eta, 0.0), 1.0))
        np.testing.assert_allclose(qd, info.omega1 * qdot_r, atol=1e-12)  # no nominal task: q̇_t = 0


def test_hierarchical_contact_moves_the_link_out_along_its_normal():
    """A ball overlapping link 6: the emergency response, ψ = -V_emerg² n at link 6, which moves
    the witness point out along n (the normal is known in penetration, no history needed)."""
    robot = assemble("indy7")
    model = robot.to_pinocchio()
    q = np.radians([0, -30, 90, 0, 60, 0])
    c, w = _ball_at_link6(model, q, gap=-0.01)
    assert w.distance[5, 0] < 0
    ctl = HierarchicalController(model, [], HierarchicalParams(potential=None, k_r=0.02, v_danger=2.5,
                                                               v_emergency=6.0),
                                 body=WholeBody.from_robot(robot, model))
    qd, info = ctl.step(q, np.zeros(6), [ObjectState(c, radius=0.05)])
    assert info.fault == 2 and "object_at_point" in info.flags
    assert w.normal[5, 0] @ (w.jacobians[5, 0, 3:] @ qd) > 0


def test_per_point_values_must_fit_the_links():
    robot = assemble("indy7")
    model = robot.to_pinocchio()
    with pytest.raises(ConfigurationError, match="v_danger: 3 values for 6 control points"):
        HierarchicalController(model, [], HierarchicalParams(v_danger=[1.0, 2.0, 3.0], v_emergency=9.0),
                               body=WholeBody.from_robot(robot, model))


def test_a_capsule_that_turns_and_stretches_is_resized_in_place(indy):
    """A swept look-ahead copy (invariance.constraints.lookahead.swept_copy) changes its capsule's length
    and axis every step: resized and turned in place, with no rebuild: the distances equal a fresh
    body's to 1e-12 where apart (1e-6 in penetration), and each witness point on the robot is at that
    distance from the capsule (GJK
    starts from the last step's guess, so where the nearest points are not unique, nearly parallel
    stretches, the witness may be another point of the same distance)."""
    robot, model, _ = indy
    rng = np.random.default_rng(9)
    body = WholeBody.from_robot(robot, model, max_objects=2)
    builds = []
    build = body._build
    q = rng.uniform(robot.lower_limits, robot.upper_limits)
    first = [ObjectState(_near(model, body, q, rng), shape=Caps(0.04, 0.2)), ObjectState(_near(model, body, q, rng))]
    body.evaluate(q, first)
    body._build = lambda keys: (builds.append(keys), build(keys))
    for k in range(30):
        q = rng.uniform(robot.lower_limits, robot.upper_limits)
        axis = rng.normal(size=3)
        axis = tuple(axis / np.linalg.norm(axis))
        objs = [ObjectState(_near(model, body, q, rng), shape=Caps(0.04, 0.05 + 0.02 * k, axis)),
                ObjectState(_near(model, body, q, rng), radius=0.03)]
        w = body.evaluate(q, objs)
        ref = WholeBody.from_robot(robot, model, max_objects=2).evaluate(q, objs)
        apart = ref.distance > 0  # penetration depths (EPA, warm-started) to 1e-6
        np.testing.assert_allclose(w.distance[apart], ref.distance[apart], atol=1e-12)
        np.testing.assert_allclose(w.distance, ref.distance, atol=1e-6)
        d = objs[0].shape.length * np.asarray(axis)
        a = objs[0].position - 0.5 * d
        p = w.robot_points[:, 0]
        s = np.clip((p - a) @ d / (d @ d), 0, 1)
        out = w.distance[:, 0] > 0  # apart (a penetration's witnesses are not the nearest points)
        np.testing.assert_allclose((np.linalg.norm(p - a - s[:, None] * d, axis=1) - 0.04)[out], w.distance[out, 0],
                                   atol=1e-9)
    assert builds == []
