"""Collision geometry as coal shapes: a robot's links (a Pinocchio ``GeometryModel``) and the objects.

The robot: :func:`robot_geometry` builds a :class:`pinocchio.GeometryModel` directly from the
collision primitives of an assembled :class:`modules.assembly.Robot` (``Robot.links[i].collisions``,
:class:`modules.module.Collision`: a cylinder along its local z, a box or a sphere, posed in the
module frame), one ``GeometryObject`` per primitive, attached to the Pinocchio joint that moves its
link. A link's module frame is ``link.offset`` in the frame {a} of the joint a it is attached to,
and Pinocchio's joint frame is {a}·Trans(p_a), p_a the point of the axis closest to the origin of
{a} (:mod:`modules.pinocchio_model`), so a primitive posed at C in the module frame sits at

    placement = Trans(-p_a) · offset · C         in Pinocchio joint a + 1,
    placement = base_pose · offset · C           on the universe (links fixed to the base).

These are the same primitives, at the same poses, as the URDF export's ``<collision>`` elements
(:mod:`modules.urdf`), which PyBullet measures (:mod:`sim.measurements`). Building them here
rather than with ``pinocchio.buildGeomFromUrdf`` keeps the geometry in the model the controllers
use (``Robot.to_pinocchio`` has no URDF link frames to attach URDF geometry to, and no file is
written or parsed per controller); a user with a URDF robot can build the ``GeometryModel`` with
``buildGeomFromUrdf`` and pass it to :class:`~invariance.measures.whole_body.WholeBody` instead.

The objects: :func:`shape_key` and :func:`object_shape` give the coal shape and its world rotation
for an :class:`~invariance.objects.ObjectState` from its ``shape`` (duck-typed: this layer does not import
the simulator): ``half_extents`` (3,) - an axis-aligned box; ``radius`` and ``length`` - a capsule
(a forearm: the points within ``radius`` of a segment of ``length`` along the unit ``axis``, default
z, centred on the position); ``radius`` alone - a sphere; no shape - a sphere of the state's
``radius`` (0: a point).
"""
from __future__ import annotations

from typing import Any

import coal
import numpy as np
import pinocchio as pin

from invariance.errors import ConfigurationError
from modules.lie import rotation_exp, translation
from modules.pinocchio_model import axis_point


def _se3(T: np.ndarray) -> pin.SE3:
    return pin.SE3(np.ascontiguousarray(T[:3, :3]), np.ascontiguousarray(T[:3, 3]))


def primitive(c) -> coal.ShapeBase:
    """The coal shape of one :class:`modules.module.Collision` (cylinder along z, box, sphere)."""
    if c.shape == "cylinder":
        return coal.Cylinder(float(c.radius), float(c.length))
    if c.shape == "sphere":
        return coal.Sphere(float(c.radius))
    if c.shape == "box":
        return coal.Box(*(float(v) for v in c.size))
    raise ConfigurationError(f"collision shape {c.shape!r}: expected cylinder, box or sphere")


def robot_geometry(robot, model: pin.Model | None = None) -> pin.GeometryModel:
    """A :class:`pinocchio.GeometryModel` of every collision primitive of ``robot`` (module docstring),
    for ``model`` = ``robot.to_pinocchio()`` (the default) or a model with the same joints.

    Geometry objects are named ``<link name>/<k>`` (the k-th primitive of the link); those of links
    fixed to the base hang on the universe (joint 0)."""
    if model is None:
        model = robot.to_pinocchio()
    tree = robot.tree
    if model.njoints - 1 != tree.dof:
        raise ConfigurationError(f"robot_geometry: the model has {model.njoints - 1} joints, the robot "
                                 f"{robot.name!r} {tree.dof}")
    geom = pin.GeometryModel()
    for link in robot.links:
        a = int(link.attach)
        for k, c in enumerate(link.collisions):
            if a < 0:
                parent, T = 0, tree.base_pose @ link.offset @ c.pose
            else:
                parent, T = a + 1, translation(-axis_point(tree.screws[a])) @ link.offset @ c.pose
            geom.addGeometryObject(pin.GeometryObject(f"{link.name}/{k}", parent, _se3(T), primitive(c)))
    return geom


_Z = np.array([0.0, 0.0, 1.0])


def rotation_z_to(axis: np.ndarray) -> np.ndarray:
    """A rotation taking z to the unit vector ``axis`` (about z × axis, by the angle between them)."""
    v = np.cross(_Z, axis)
    s, c = float(np.linalg.norm(v)), float(_Z @ axis)
    if s < 1e-12:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    return rotation_exp(v / s, float(np.arctan2(s, c)))


def shape_key(obj) -> tuple[Any, ...]:
    """What fixes the geometry of an :class:`~invariance.objects.ObjectState` (module docstring):
    ("box", half extents), ("capsule", radius, length, unit axis) or ("sphere", radius)."""
    shape = obj.shape
    if shape is not None and hasattr(shape, "half_extents"):
        return ("box", tuple(float(v) for v in shape.half_extents))
    if shape is not None and hasattr(shape, "radius") and getattr(shape, "length", None) is not None:
        axis = np.asarray(getattr(shape, "axis", _Z), float)
        return ("capsule", float(shape.radius), float(shape.length), tuple(axis / np.linalg.norm(axis)))
    return ("sphere", float(shape.radius) if shape is not None and hasattr(shape, "radius") else float(obj.radius))


def object_shape(key: tuple[Any, ...]) -> tuple[coal.ShapeBase, np.ndarray]:
    """(coal shape, world rotation (3, 3)) of a :func:`shape_key` (a capsule along its axis)."""
    if key[0] == "box":
        return coal.Box(*(2.0 * v for v in key[1])), np.eye(3)
    if key[0] == "capsule":
        return coal.Capsule(key[1], key[2]), rotation_z_to(np.asarray(key[3], float))
    return coal.Sphere(key[1]), np.eye(3)


def extreme_points(geometry, rim: int = 8) -> np.ndarray:
    """Points (M, 3) of a coal shape, in its own frame, whose convex hull approximates the shape's:
    a box's 8 corners; a cylinder's two rims (``rim`` points each); a capsule's two end spheres'
    rims and poles; a sphere's 6 poles. A function convex in the point (λ1 of a point of a link, a
    supremum of convex quadratics in its offset) takes its maximum over the shape at these points
    (exactly for a box, to the rim sampling otherwise)."""
    kind = type(geometry).__name__
    a = 2.0 * np.pi * np.arange(rim) / rim
    ring = np.stack([np.cos(a), np.sin(a), np.zeros(rim)], axis=1)
    poles = np.vstack([np.eye(3), -np.eye(3)])
    if kind == "Box":
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
        return signs * np.asarray(geometry.halfSide, float)
    if kind == "Cylinder":
        r, h = float(geometry.radius), float(geometry.halfLength)
        return np.vstack([r * ring + [0.0, 0.0, h], r * ring - [0.0, 0.0, h]])
    if kind == "Capsule":
        r, h = float(geometry.radius), float(geometry.halfLength)
        return np.vstack([r * ring + [0.0, 0.0, h], r * ring - [0.0, 0.0, h], [[0.0, 0.0, h + r], [0.0, 0.0, -h - r]]])
    if kind == "Sphere":
        return float(geometry.radius) * poles
    raise ConfigurationError(f"extreme_points: no rule for a coal {kind}")
