"""Whole-body distances: every link's collision geometry against every object, with the closest
point of each link as a moving control point and the Jacobian of that point.

Geometry: a :class:`pinocchio.GeometryModel` of the robot (:func:`~invariance.measures.body_geometry.robot_geometry`
from the modules' collision primitives, or any model, e.g. from ``pinocchio.buildGeomFromUrdf``) plus
one coal shape per object (:func:`~invariance.measures.body_geometry.object_shape`: sphere, capsule,
box). Only geometry on moving joints counts: the base cannot move away from anything. A **body link**
l is the rigid body moved by one Pinocchio joint j_l (all the primitives on that joint: a module's
links lumped into the joint that moves them); it is named ``link{j_l}`` as the 1-based link indices of
:class:`~invariance.measures.control_points.ControlPoint`.

Per step (:meth:`WholeBody.evaluate`): one ``computeJointJacobians`` pass (link poses and world
screws), ``updateGeometryPlacements``, the objects' poses written into the geometry data, and one
``pinocchio.computeDistances`` call for all (primitive, object) pairs (coal: analytic for
sphere/capsule pairs, GJK/EPA otherwise, GJK stopped at an absolute duality gap of 1e-12: its
distances are then smooth enough in q for finite differences at ε = 1e-6, where coal's default
relative rule leaves ~1e-9 of noise). For link l and object k, with
A_l(q) the link's geometry (the union of its primitives) and B_k the object's,

    d_lk(q) = min_{a ∈ A_l(q), b ∈ B_k} ‖a - b‖        (signed: minus the penetration depth when they overlap)

is the minimum over the link's primitives; the witness points p_lk ∈ A_l (on the link) and
o_lk ∈ B_k (on the object) attain it, and n_lk = (p_lk - o_lk)/d_lk is the unit normal from the object
to the link, minus coal's normal (o = p + d·normal_coal, for either sign of d). Accuracy
(tests/invariance/test_whole_body.py, tests/sim/test_whole_body_oracle.py): sphere objects against
cylinders are coal's analytic distance, exact to 1e-15, overlapping or not, as long as the sphere's
centre is outside the link; with the centre inside a cylinder coal's depth ignores the caps (too
deep; the sign, and so contact, is right) and on its axis coal gives no normal (then n points from
the object's centre to the primitive's). Against PyBullet on the same URDF geometry: faces agree to
3e-5 m (PyBullet's GJK; median 3e-12), edges within PyBullet's 1 mm collision margin.

The moving control point is p_lk: a point of link l at this step, whose Jacobian (rows (ω, v),
world-aligned axes at the point, as :mod:`invariance.measures.control_points`) is

    J_lk = [ω_j ; v_j + ω_j × p_lk]  for the joints j supporting link l, 0 for the others,

from Pinocchio's world screws (v_j, ω_j) (``data.J``). **Derivative of the distance.** A(q) moves
rigidly: A_l(q) = T_l(q) A_l⁰. At a configuration where the witness pair is unique (a strictly convex
shape on either side, e.g. a sphere or capsule object, or a curved part of a cylinder), d is
differentiable and by the envelope theorem (Danskin) the motion of the witness over the surface
does not enter to first order: only the velocity of the material point at p_lk does,

    ∂d_lk/∂q = n_lkᵀ J_v(p_lk),        ḋ_lk = n_lkᵀ (J_v(p_lk) q̇ - ẋ_o),

with ẋ_o the object's (translational) velocity. This is exact for convex shapes at a unique
witness; where the witness set is not a point (parallel faces of a box and a cylinder) d is only
directionally differentiable and nᵀJ_v is one of its one-sided derivatives. Where the nearest
primitive of a link changes, d_lk (a minimum of smooth distances) has a kink; ḋ is that of the
primitive attaining the minimum (exact on either side).

Cost: the Python work per step is the link poses, the objects' poses (one assignment per object),
the one ``computeDistances`` call, one read of ``min_distance`` per (primitive, object) pair, and the
witness points of the nearest primitive per (link, object); the Jacobians of all witness points are
one broadcast numpy expression.
"""
from __future__ import annotations

from functools import cached_property
from typing import Sequence

import coal
import numpy as np
import pinocchio as pin

from invariance.errors import ConfigurationError
from invariance.measures.body_geometry import extreme_points, object_shape, robot_geometry, rotation_z_to, shape_key
from invariance.objects import ObjectState

GJK_TOLERANCE = 1e-12  # coal's GJK stopping rule for the pairs without an analytic distance: absolute duality gap
NORMAL_FLOOR = 1e-12  # [m] |d| or ‖p - o‖ below this: the normal is not (p - o)/d (_fallback_normal)


class Witnesses:
    """The closest points of every body link to every object at one configuration (module docstring).

    ``links`` (L,) Pinocchio joint ids, ``names`` (L,) ``link{j}``; per (link, object), arrays
    (L, K, ...): ``distance`` d (signed, m), ``normal`` n (unit, from the object to the link),
    ``robot_points`` p and ``object_points`` o (world), ``primitive`` the index of the geometry
    object attaining d. Derived on first use: :attr:`jacobians` (L, K, 6, n) at p, rows (ω, v),
    world-aligned, and :attr:`rows` nᵀJ_v (L, K, n)."""

    def __init__(self, links, names, distance, normal, robot_points, object_points, primitive, screws, support):
        self.links, self.names = links, names
        self.distance, self.normal = distance, normal
        self.robot_points, self.object_points, self.primitive = robot_points, object_points, primitive
        self._screws, self._support = screws, support  # Pinocchio's data.J (6, n) (v, ω); (L, n) masks

    def nearest(self) -> np.ndarray:
        """(L,) the index of the nearest object of every link (0 without objects)."""
        if self.distance.shape[1] == 0:
            return np.zeros(len(self.links), int)
        return np.argmin(self.distance, axis=1)

    @cached_property
    def jacobians(self) -> np.ndarray:
        """J (L, K, 6, n) at the witness points p: (ω_j, v_j + ω_j × p) on the supporting joints."""
        v, w = self._screws[:3], self._screws[3:]
        p = self.robot_points[..., None]  # (L, K, 3, 1)
        sup = self._support[:, None, None, :]  # (L, 1, 1, n)
        L, K = self.distance.shape
        J = np.empty((L, K, 6, v.shape[1]))
        J[:, :, :3] = w * sup
        wxp = np.stack([w[1] * p[..., 2, :] - w[2] * p[..., 1, :], w[2] * p[..., 0, :] - w[0] * p[..., 2, :],
                        w[0] * p[..., 1, :] - w[1] * p[..., 0, :]], axis=2)  # ω_j × p, (L, K, 3, n)
        J[:, :, 3:] = (v + wxp) * sup
        return J

    @cached_property
    def rows(self) -> np.ndarray:
        """nᵀJ_v (L, K, n) = ∂d/∂q of every pair: n·v_j + (p × n)·ω_j on the supporting joints."""
        v, w = self._screws[:3], self._screws[3:]
        p, n = self.robot_points, self.normal
        pxn = p[..., [1, 2, 0]] * n[..., [2, 0, 1]] - p[..., [2, 0, 1]] * n[..., [1, 2, 0]]
        return (self.normal @ v + pxn @ w) * self._support[:, None, :]


class WholeBody:
    """The distances and witness points of a robot's links to objects (module docstring), evaluated
    in one coal call per step. ``geometry``: the robot's :class:`pinocchio.GeometryModel` for
    ``model`` (geometry on joint 0 is left out); ``max_objects``: the object slots prepared (more
    objects at a step add slots, rebuilding the geometry data once). One instance per thread."""

    def __init__(self, model: pin.Model, geometry: pin.GeometryModel, max_objects: int = 1):
        if model.nq != model.nv or model.njoints - 1 != model.nv:
            raise ConfigurationError(f"WholeBody needs 1-dof joints only (nq={model.nq}, nv={model.nv}, "
                                     f"joints={model.njoints - 1})")
        self.model = model
        self.data = model.createData()
        self.n = model.nv
        self._robot = [pin.GeometryObject(g) for g in geometry.geometryObjects if g.parentJoint > 0]
        self.primitives = tuple(g.name for g in self._robot)  # Witnesses.primitive indexes these
        if not self._robot:
            raise ConfigurationError(f"WholeBody: the geometry of {model.name!r} has no collision shape on a "
                                     "moving joint")
        parents = np.array([g.parentJoint for g in self._robot], int)
        self.links = np.unique(parents)  # Pinocchio joint ids, sorted
        self.names = tuple(f"link{int(j)}" for j in self.links)
        self._link_of = np.searchsorted(self.links, parents)  # (G,) body link of each primitive
        self._member = self._link_of[None, :] == np.arange(len(self.links))[:, None]  # (L, G)
        sup = np.zeros((len(self.links), self.n))
        for i, j in enumerate(self.links):
            for s in model.supports[int(j)][1:]:
                sup[i, model.joints[s].idx_v] = 1.0
        self.support = sup  # (L, n): joint column moves link l
        self._slots: list[tuple] = []  # shape key per object slot
        self._build([("sphere", 0.0)] * max(1, int(max_objects)))

    @classmethod
    def from_robot(cls, robot, model: pin.Model | None = None, max_objects: int = 1) -> "WholeBody":
        """The whole body of an assembled :class:`modules.assembly.Robot` (its collision primitives)."""
        model = robot.to_pinocchio() if model is None else model
        return cls(model, robot_geometry(robot, model), max_objects)

    def __len__(self) -> int:
        return len(self.links)

    def local(self, links: np.ndarray, points: np.ndarray) -> np.ndarray:
        """Points (M, 3) of body links ``links`` (M,) (indices into :attr:`links`) in the frames of their
        Pinocchio joints, at the configuration of the last :meth:`evaluate`."""
        oMi, joints = self.data.oMi, self.links
        return np.array([oMi[int(joints[i])].actInv(p) for i, p in zip(links, points)]).reshape(-1, 3)  # Rᵀ(p - t)

    def extreme_points(self) -> tuple[np.ndarray, np.ndarray]:
        """(body link index (M,), point (M, 3) in the frame of the link's Pinocchio joint) of the extreme
        points of every primitive (:func:`~invariance.measures.body_geometry.extreme_points`): where a
        function convex in the point, such as λ1 (:func:`body_lambda_supremum`), is largest on each link."""
        links, pts = [], []
        for g, link in zip(self._robot, self._link_of):
            M = g.placement
            local = extreme_points(g.geometry) @ np.asarray(M.rotation).T + np.asarray(M.translation)
            links.append(np.full(len(local), link))
            pts.append(local)
        return np.concatenate(links), np.vstack(pts)

    # ------------------------------------------------------------------ geometry data
    def _build(self, keys: list[tuple]) -> None:
        """(Re)build the geometry model and data: the robot's primitives, then one slot per object."""
        gm = pin.GeometryModel()
        for g in self._robot:
            gm.addGeometryObject(pin.GeometryObject(g))
        G = len(self._robot)
        for k, key in enumerate(keys):
            geom, R = object_shape(key)  # on the universe, rotated: oMg's rotation after updateGeometryPlacements
            gm.addGeometryObject(pin.GeometryObject(f"object{k}", 0, pin.SE3(R, np.zeros(3)), geom))
        for k in range(len(keys)):  # pairs object-major: pair k·G + g is (primitive g, object k)
            for g in range(G):
                gm.addCollisionPair(pin.CollisionPair(g, G + k))
        gd = pin.GeometryData(gm)
        for req in gd.distanceRequests:
            req.gjk_convergence_criterion = coal.GJKConvergenceCriterion.DualityGap
            req.gjk_convergence_criterion_type = coal.GJKConvergenceCriterionType.Absolute
            req.gjk_tolerance = GJK_TOLERANCE
        self._gm, self._gd = gm, gd
        res = [gd.distanceResults[i] for i in range(len(gm.collisionPairs))]
        self._dist = res
        self._p1 = [r.getNearestPoint1 for r in res]
        self._p2 = [r.getNearestPoint2 for r in res]
        self._slots = list(keys)
        self._active = len(keys)
        self._G = G

    def _resize(self, keys: list[tuple]) -> None:
        """Set the sizes of the object slots whose sphere or capsule changed, in place, and a capsule's
        axis (the same distances as :meth:`_build` gives, without rebuilding the geometry model and
        data every step)."""
        objs = self._gm.geometryObjects
        for k, key in enumerate(keys):
            if key != self._slots[k]:
                obj = objs[self._G + k]
                geom = obj.geometry
                geom.radius = key[1]
                if key[0] == "capsule":
                    geom.halfLength = 0.5 * key[2]
                    obj.placement = pin.SE3(rotation_z_to(np.asarray(key[3], float)), np.zeros(3))
                geom.computeLocalAABB()
                self._slots[k] = key

    def _prepare(self, objects: Sequence[ObjectState]) -> None:
        """Slots for the objects (rebuilt if a shape changed or more objects came), only their pairs active."""
        keys = [shape_key(o) for o in objects]
        K = len(objects)
        if K > len(self._slots) or keys != self._slots[:K]:
            if K <= len(self._slots) and all(a[0] == b[0] in ("sphere", "capsule") or a == b
                                             for a, b in zip(keys, self._slots)):
                self._resize(keys)  # a tracker's margin grows a sphere, a swept copy's capsule follows its object
            else:
                self._build(keys + self._slots[K:])
        if K != self._active:  # only the pairs of the present objects are computed
            gd, G = self._gd, self._G
            for k in range(len(self._slots)):
                for g in range(G):
                    (gd.activateCollisionPair if k < K else gd.deactivateCollisionPair)(k * G + g)
            self._active = K

    def _fallback_normal(self, result, primitive: int, x_obj: np.ndarray) -> np.ndarray:
        """n where (p - o)/d is undefined: minus coal's normal if it has one, else the unit vector from the
        object's position to the primitive's centre, else z."""
        n = -np.asarray(result.normal, float)
        if np.linalg.norm(n) > 0.5:
            return n
        n = np.asarray(self._gd.oMg[primitive].translation) - x_obj
        r = float(np.linalg.norm(n))
        return n / r if r > NORMAL_FLOOR else np.array([0.0, 0.0, 1.0])

    # ------------------------------------------------------------------ one step
    def evaluate(self, q: np.ndarray, objects: Sequence[ObjectState]) -> Witnesses:
        """The :class:`Witnesses` of every (link, object) pair at q (module docstring)."""
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, np.asarray(q, float))
        L, K = len(self.links), len(objects)
        if K == 0:
            e3 = np.zeros((L, 0, 3))
            return Witnesses(self.links, self.names, np.zeros((L, 0)), e3, e3, e3, np.zeros((L, 0), int),
                             data.J, self.support)
        self._prepare(objects)
        gm, gd, G = self._gm, self._gd, self._G
        pin.updateGeometryPlacements(model, data, gm, gd)
        oMg = gd.oMg
        for k, o in enumerate(objects):
            oMg[G + k].translation = o.position
        pin.computeDistances(gm, gd)
        res = self._dist
        D = np.fromiter([res[i].min_distance for i in range(K * G)], float, K * G).reshape(K, G)
        best = np.argmin(np.where(self._member[None], D[:, None, :], np.inf), axis=2).T  # (L, K) primitive
        d = D[np.arange(K)[None, :], best]  # (L, K)
        pairs = (best + np.arange(K)[None, :] * G).ravel()
        p1, p2 = self._p1, self._p2
        P = np.array([p1[i]() for i in pairs]).reshape(L, K, 3)
        O = np.array([p2[i]() for i in pairs]).reshape(L, K, 3)
        diff = P - O
        small = (np.abs(d) <= NORMAL_FLOOR) | (np.linalg.norm(diff, axis=-1) <= NORMAL_FLOOR)
        nrm = diff / np.where(small, 1.0, d)[..., None]
        if small.any():  # touching, or coal gave one point for both (a sphere's centre on a cylinder's axis)
            for i, (l, k) in zip(pairs[small.ravel()], np.argwhere(small)):
                nrm[l, k] = self._fallback_normal(res[i], int(best[l, k]), objects[k].position)
        nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
        return Witnesses(self.links, self.names, d, nrm, P, O, best, data.J.copy(), self.support)


def body_lambda_supremum(body: WholeBody, lower, upper, weight: str = "kinematic", samples: int = 2000) -> np.ndarray:
    """sup_q λ1 (L,) over each body link's points: the λ search
    (:func:`~invariance.measures.lambda_search.lambda_supremum`, cached) at every extreme point of the
    link's primitives (:meth:`WholeBody.extreme_points`), the largest per link. λ1 of a point of a
    link is convex in the point's offset (A = J_v W J_vᵀ with J_v affine in it, λ1 = max_u uᵀAu), so
    sup over the link = sup over these points (up to the rim sampling of round shapes): the λ_tar
    of the moving control points of a whole-body controller."""
    from invariance.measures.control_points import ControlPoint, ControlPointSet
    from invariance.measures.lambda_search import lambda_supremum

    link, local = body.extreme_points()
    cps = ControlPointSet(body.model, [ControlPoint(link=int(body.links[i])) for i in link])
    cps.set_local_positions(local)
    lam = lambda_supremum(cps, lower, upper, weight=weight, samples=samples)
    out = np.zeros(len(body.links))
    np.maximum.at(out, link, lam)
    return out
