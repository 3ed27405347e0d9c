"""Whole-body distances (coal through Pinocchio, invariance.measures.whole_body) against PyBullet's
closest points on the same URDF geometry, on random configurations, for sphere, box and capsule objects.

PyBullet's URDF boxes and cylinders (and the box objects it creates) carry a 1 mm collision margin
that rounds their edges (sim/measurements.py): it over-estimates a distance attained at a cylinder
rim or a box edge by up to (√2-1) mm and at a box corner by up to (√3-1) mm per shape, and never
under-estimates. So the check is per region of the two witness points: face-face pairs agree to
FACE_TOL (PyBullet's own GJK accuracy on these sizes; coal is exact to 1e-15 against the analytic
distance, tests/invariance/test_whole_body.py); any pair lies within [-FACE_TOL, the sum of the two
shapes' margin bounds + FACE_PEN_TOL] (overlapping pairs: EPA on both sides, FACE_PEN_TOL on faces).
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pybullet as pb

from invariance.measures.whole_body import WholeBody
from invariance.objects import ObjectState
from modules import assemble, lie
from sim.objects import Box, Capsule, SimObject, Sphere, Static
from sim.robots import robot_world
from sim.world import World

from . import arm_urdf as A

MARGIN = 1e-3
EDGE = MARGIN * (np.sqrt(2) - 1)
CORNER = MARGIN * (np.sqrt(3) - 1)
FACE_TOL = 3e-5
FACE_PEN_TOL = 1e-4  # overlapping: EPA on both sides
ON = 1e-4  # a witness within this of an edge counts as on it (EPA places penetration witnesses to ~1e-5)


def _region(geometry, p: np.ndarray) -> float:
    """PyBullet's largest over-estimate at the point p (local frame) of a coal shape: 0 on a face."""
    kind = type(geometry).__name__
    if kind == "Cylinder":
        rim = abs(np.hypot(p[0], p[1]) - geometry.radius) < ON and abs(abs(p[2]) - geometry.halfLength) < ON
        return EDGE if rim else 0.0
    if kind == "Box":
        on = int(np.sum(np.abs(np.abs(p) - np.asarray(geometry.halfSide)) < ON))
        return {0: 0.0, 1: 0.0, 2: EDGE, 3: CORNER}[on]
    return 0.0  # sphere, capsule: no margin, no edges


def _inside_centre(geometry, c: np.ndarray) -> bool:
    """Whether a point (local frame) is inside a cylinder or box: coal's sphere-cylinder depth is not
    the true one there (documented in invariance.measures.whole_body)."""
    kind = type(geometry).__name__
    if kind == "Cylinder":
        return bool(np.hypot(c[0], c[1]) < geometry.radius and abs(c[2]) < geometry.halfLength)
    if kind == "Box":
        return bool(np.all(np.abs(c) < np.asarray(geometry.halfSide)))
    return False


OBJECTS = [SimObject("ball", Sphere(0.05), Static((3.0, 3.0, 3.0))),
           SimObject("brick", Box((0.04, 0.06, 0.03)), Static((3.0, -3.0, 3.0))),
           SimObject("arm", Capsule(0.04, 0.25, (1.0, 2.0, 0.5)), Static((-3.0, 3.0, 3.0)))]


def _compare(world: World, body: WholeBody, urdf_links: dict[int, list[int]], q_samples, rng, spread: float):
    """(error PyBullet - coal, allowed over-estimate, d) per (configuration, object, link)."""
    rows = []
    for q in q_samples:
        world.reset(q)
        data = body.model.createData()
        pin.forwardKinematics(body.model, data, q)
        states = []
        for o in OBJECTS:
            g = body._robot[int(rng.integers(len(body._robot)))]  # near the centre of a random primitive
            c = (data.oMi[g.parentJoint] * g.placement).translation + rng.normal(size=3) * spread
            pb.resetBasePositionAndOrientation(world.body_id(o.name), c.tolist(), list(o.orientation),
                                               physicsClientId=world.client)
            states.append(ObjectState(c, radius=o.radius, shape=o.shape))
        w = body.evaluate(q, states)
        gm, gd = body._gm, body._gd  # the geometry just evaluated: the primitives' and objects' placements
        for k, o in enumerate(OBJECTS):
            bid = world.body_id(o.name)
            M_obj = gd.oMg[body._G + k]
            for li, jid in enumerate(body.links):
                d_pb = min(min(p[8] for p in pb.getClosestPoints(world.robot, bid, 5.0, linkIndexA=ui,
                                                                  physicsClientId=world.client))
                           for ui in urdf_links[int(jid)])
                g = int(w.primitive[li, k])
                M = gd.oMg[g]
                geom_r = gm.geometryObjects[g].geometry
                if isinstance(o.shape, Sphere) and _inside_centre(geom_r, M.actInv(states[k].position)):
                    continue
                bound = _region(geom_r, M.actInv(w.robot_points[li, k])) + \
                    _region(gm.geometryObjects[body._G + k].geometry, M_obj.actInv(w.object_points[li, k]))
                rows.append((d_pb - w.distance[li, k], bound, w.distance[li, k], o.name))
    return rows


def _check(rows):
    err = np.array([r[0] for r in rows])
    bound = np.array([r[1] for r in rows])
    d = np.array([r[2] for r in rows])
    face = bound == 0
    assert (face & (d > 0)).sum() > 50 and (~face).sum() > 50  # both regions are sampled
    assert np.abs(err[face & (d > 0)]).max() < FACE_TOL
    assert np.abs(err[face & (d <= 0)]).max(initial=0.0) < FACE_PEN_TOL
    assert err.min() > -FACE_PEN_TOL  # PyBullet never under-estimates (to its accuracy)
    assert np.all(err <= bound + FACE_PEN_TOL)
    for name in ("ball", "brick", "arm"):  # every object shape, outside and overlapping
        dk = np.array([r[2] for r in rows if r[3] == name])
        assert (dk > 0).sum() > 20 and (dk < 0).sum() > 3, name


def _urdf_links(robot, world) -> dict[int, list[int]]:
    out: dict[int, list[int]] = {}
    for link in robot.links:
        if link.attach >= 0 and link.collisions:
            out.setdefault(link.attach + 1, []).append(world.link_index(link.name))
    return out


def test_modman6_distances_match_pybullet(tmp_path):
    """A modular robot (cylinders, several links lumped per joint) on a tilted base, 60 random configurations."""
    robot = assemble("modman6", base_pose=lie.pose((0.1, -0.2, 0.3), (0.1, 0.2, 0.3)))
    model = robot.to_pinocchio()
    body = WholeBody.from_robot(robot, model, max_objects=3)
    rng = np.random.default_rng(1)
    with robot_world(robot, tmp_path / "modman6.urdf") as world:
        for o in OBJECTS:
            world.add_object(o)
        qs = rng.uniform(robot.lower_limits, robot.upper_limits, size=(60, robot.dof))
        _check(_compare(world, body, _urdf_links(robot, world), qs, rng, spread=0.12))


def test_urdf_geometry_route_matches_pybullet(arm_path):
    """The test arm's URDF through pinocchio.buildGeomFromUrdf (box, cylinder, sphere links): the
    WholeBody of any GeometryModel, against PyBullet on the same file."""
    model = pin.buildModelFromUrdf(str(arm_path))
    geom = pin.buildGeomFromUrdf(model, str(arm_path), pin.GeometryType.COLLISION)
    body = WholeBody(model, geom, max_objects=3)
    assert len(body.links) == 3  # the base box hangs on the universe: left out
    rng = np.random.default_rng(2)
    with World(arm_path) as world:
        for o in OBJECTS:
            world.add_object(o)
        links = {int(model.getJointId(j[0])): [world.link_index(j[3])] for j in A.JOINTS}
        qs = rng.uniform(A.LOWER, A.UPPER, size=(80, 3))
        _check(_compare(world, body, links, qs, rng, spread=0.15))


def test_robot_geometry_is_the_urdf_geometry(tmp_path):
    """robot_geometry (from the modules' primitives) places every primitive where Pinocchio's URDF
    reader puts the exported URDF's <collision> elements (same shapes, same world poses)."""
    from invariance.measures.body_geometry import robot_geometry

    for name in ("indy7", "modman6"):
        robot = assemble(name)
        path = tmp_path / f"{name}.urdf"
        robot.to_urdf(path)
        m_urdf = pin.buildModelFromUrdf(str(path))
        g_urdf = pin.buildGeomFromUrdf(m_urdf, str(path), pin.GeometryType.COLLISION)
        model = robot.to_pinocchio()
        g_ours = robot_geometry(robot, model)
        assert g_ours.ngeoms == g_urdf.ngeoms
        order = [m_urdf.getJointId(n) for n in robot.joint_names]
        rng = np.random.default_rng(0)
        for _ in range(5):
            q = rng.uniform(robot.lower_limits, robot.upper_limits)
            q_urdf = np.zeros(m_urdf.nq)
            for i, jid in enumerate(order):
                q_urdf[m_urdf.joints[jid].idx_q] = q[i]
            d1, d2 = model.createData(), m_urdf.createData()
            gd1, gd2 = pin.GeometryData(g_ours), pin.GeometryData(g_urdf)
            pin.updateGeometryPlacements(model, d1, g_ours, gd1, q)
            pin.updateGeometryPlacements(m_urdf, d2, g_urdf, gd2, q_urdf)
            ours = sorted((type(g.geometry).__name__, tuple(np.round(gd1.oMg[i].translation, 9)))
                          for i, g in enumerate(g_ours.geometryObjects))
            theirs = sorted((type(g.geometry).__name__, tuple(np.round(gd2.oMg[i].translation, 9)))
                            for i, g in enumerate(g_urdf.geometryObjects))
            assert ours == theirs, name


def test_indy7_distances_match_pybullet_many(tmp_path):
    """The same check as the modman6 one on the Indy7, 300 configurations."""
    robot = assemble("indy7", base_pose=lie.pose((0.0, 0.1, 0.2), (0.0, 0.3, -0.2)))
    model = robot.to_pinocchio()
    body = WholeBody.from_robot(robot, model, max_objects=3)
    rng = np.random.default_rng(3)
    with robot_world(robot, tmp_path / "indy7.urdf") as world:
        for o in OBJECTS:
            world.add_object(o)
        qs = rng.uniform(robot.lower_limits, robot.upper_limits, size=(300, robot.dof))
        _check(_compare(world, body, _urdf_links(robot, world), qs, rng, spread=0.12))
