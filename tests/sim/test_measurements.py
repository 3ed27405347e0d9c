"""Measured distances against analytic distances, contact, control points."""
from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest

from sim.measurements import ControlPoint, Measurer
from sim.objects import Box, SimObject, Sphere, Static

from . import arm_urdf as A

BASE_POS = (0.1, -0.2, 0.3)
BASE_RPY = (0.1, 0.2, 0.3)
CENTRES = {"base_link": (0, 0, 0.05), "link1": (0, 0, 0.2), "link2": (0.15, 0, 0), "link3": (0.1, 0, 0)}
MARGIN = 1e-3  # Bullet's URDF collision margin: the convex primitives' edges are rounded by it
EDGE_BOUND = MARGIN * (np.sqrt(2) - 1)  # 4.14e-4
CORNER_BOUND = MARGIN * (np.sqrt(3) - 1)  # 7.32e-4


def _base():
    T = np.eye(4)
    T[:3, 3] = BASE_POS
    T[:3, :3] = np.array(pb.getMatrixFromQuaternion(pb.getQuaternionFromEuler(BASE_RPY))).reshape(3, 3)
    return T


def region(link: str, frames, c) -> str:
    """Where the closest point of a link's shape to c lies: interior, face, edge or corner."""
    T = frames[link]
    x = T[:3, :3].T @ (c - T[:3, 3]) - CENTRES[link]
    if link == "link3":
        return "sphere"
    if link == "link1":
        outside = int(np.hypot(x[0], x[1]) > A.CYL_RADIUS) + int(abs(x[2]) > A.CYL_LENGTH / 2)
        return ["inside", "face", "edge"][outside]
    half = A.BASE_HALF if link == "base_link" else A.BOX_HALF
    return ["inside", "face", "edge", "corner"][int(np.sum(np.abs(x) > half))]


def test_sphere_object_distance_equals_analytic_per_link_and_region(make_world):
    """Per robot link (sphere, box, cylinder), PyBullet's distance vs the analytic one.

    Measured bounds (3000 random poses, see sim/measurements.py): spheres exact (~4e-16); faces of
    boxes/cylinders < 1e-5 (penetrating: < 5e-5); edges over-estimated by <= (√2-1) mm, box
    corners by <= (√3-1) mm; never under-estimated.
    """
    r = 0.05
    w = make_world(base_position=BASE_POS, base_orientation=pb.getQuaternionFromEuler(BASE_RPY))
    w.add_object(SimObject("ball", Sphere(r), Static((1.0, 1.0, 1.0))))
    body, base = w.body_id("ball"), _base()
    rng = np.random.default_rng(0)
    errors: dict[str, list[float]] = {}
    for _ in range(800):
        q = rng.uniform(A.LOWER, A.UPPER)
        w.reset(q)
        link = str(rng.choice(list(CENTRES)))
        F = A.link_frames(q, base)
        c = (F[link] @ np.array([*CENTRES[link], 1.0]))[:3] + rng.normal(size=3) * 0.15
        pb.resetBasePositionAndOrientation(body, c.tolist(), [0, 0, 0, 1], physicsClientId=w.client)
        exact = A.sphere_distances(q, c, r, base)[link]
        pts = pb.getClosestPoints(w.robot, body, 3.0, linkIndexA=w.link_index(link), physicsClientId=w.client)
        key = region(link, F, c) + ("_pen" if exact < 0 else "")
        errors.setdefault(key, []).append(min(p[8] for p in pts) - exact)
    e = {k: np.array(v) for k, v in errors.items()}
    assert {"sphere", "face", "edge", "corner", "inside_pen", "face_pen"} <= set(e)
    assert min(v.min() for v in e.values()) > -1e-12  # never under-estimates
    assert np.abs(np.concatenate([e["sphere"], e.get("sphere_pen", [])])).max() < 1e-12
    assert e["face"].max() < 1e-5
    assert e["face_pen"].max() < 5e-5
    assert e["inside_pen"].max() < 1e-5
    assert np.concatenate([e["edge"], e.get("edge_pen", [])]).max() <= EDGE_BOUND + 1e-6
    assert np.concatenate([e["corner"], e.get("corner_pen", [])]).max() <= CORNER_BOUND + 1e-6


def test_measurer_reports_the_closest_pair_over_all_links(make_world):
    w = make_world()
    q = np.array([0.4, -0.3, 0.8])
    w.reset(q)
    F = A.link_frames(q)
    near_sphere = (F["link3"] @ np.array([0.1, 0.0, 0.12, 1.0]))[:3]  # 0.12 above link3's sphere centre
    w.add_object(SimObject("ball", Sphere(0.03), Static(near_sphere)))
    w.add_object(SimObject("far", Sphere(0.03), Static((5.0, 5.0, 5.0))))
    m = Measurer(w, {"tip": ("tool", (0.0, 0.0, 0.0)), "elbow": "link2",
                     "mid": ControlPoint("link2", (0.15, 0.0, 0.0))}, max_distance=1.0)
    w.place_objects()
    out = m.measure()
    exact = A.sphere_distances(q, near_sphere, 0.03)
    d = out.distances["ball"]
    assert d.link == "link3"
    assert d.distance == pytest.approx(min(exact.values()), abs=1e-12)
    assert d.distance == pytest.approx(0.12 - 0.04 - 0.03, abs=1e-12)
    centre3 = (F["link3"] @ np.array([0.1, 0.0, 0.0, 1.0]))[:3]
    u = (near_sphere - centre3) / 0.12
    np.testing.assert_allclose(d.on_robot, centre3 + 0.04 * u, atol=1e-12)
    np.testing.assert_allclose(d.on_object, near_sphere - 0.03 * u, atol=1e-12)
    assert not d.contact
    far = out.distances["far"]
    assert far.distance == np.inf and far.link is None and np.isnan(far.on_robot).all()
    assert out.min_distance == d.distance and not out.contact
    np.testing.assert_allclose(out.points["tip"], F["tool"][:3, 3], atol=1e-12)
    np.testing.assert_allclose(out.points["elbow"], F["link2"][:3, 3], atol=1e-12)
    np.testing.assert_allclose(out.points["mid"], (F["link2"] @ [0.15, 0, 0, 1])[:3], atol=1e-12)
    np.testing.assert_array_equal(out.q, q)


def test_box_object_distance_and_contact(make_world):
    """A box object facing link3's sphere: face distance exact; overlap gives contact."""
    w = make_world()
    q = np.array([0.0, -0.5, 0.5])
    w.reset(q)
    centre3 = A.link_frames(q)["link3"] @ np.array([0.1, 0.0, 0.0, 1.0])
    half = np.array([0.05, 0.1, 0.1])
    obj = SimObject("box", Box(tuple(half)), Static(centre3[:3] + (0.2, 0.0, 0.0)))
    w.add_object(obj)
    m = Measurer(w)
    for gap in (0.2, 0.1, 0.091, 0.089, 0.06):
        pb.resetBasePositionAndOrientation(w.body_id("box"), (centre3[:3] + (gap, 0, 0)).tolist(), [0, 0, 0, 1],
                                           physicsClientId=w.client)
        d = m.distance("box")
        expected = gap - half[0] - A.SPHERE_RADIUS  # 0.11, 0.01, 0.001, -0.001, -0.03
        assert d.distance == pytest.approx(expected, abs=1e-9)
        assert d.contact == (expected <= 0)
        assert d.link == "link3"


@pytest.mark.parametrize("object_collisions", [False, True])
def test_objects_push_the_robot_only_if_asked(make_world, object_collisions):
    w = make_world(mode="dynamic", q0=[0.0, -0.5, 0.5], object_collisions=object_collisions)
    centre3 = A.link_frames(w.q)["link3"] @ np.array([0.1, 0.0, 0.0, 1.0])
    w.add_object(SimObject("ball", Sphere(0.05), Static(centre3[:3] + (0.0, 0.0, 0.06))))  # 3 cm deep
    m = Measurer(w)
    q0 = w.q
    for _ in range(200):
        w.place_objects()
        w.step(np.zeros(3))
    moved = np.abs(w.q - q0).max()
    if object_collisions:
        assert moved > 1e-2  # the control case: contact forces push link3 away
    else:
        assert moved < 1e-3  # motors hold; no contact impulse
        d = m.distance("ball")
        assert d.contact and d.distance == pytest.approx(-0.03, abs=1e-3)
