"""Whole-body mode of the invariance controller (chapter 5): the danger field, its output
linearization and the preparatory constraint evaluated at each link's closest point to each object.

**Points.** For a :class:`~invariance.measures.whole_body.WholeBody` with links l = 0..L-1 and K
object slots, the constraint set has P = L·K *moving* control points, point i = l·K + k on link l
(parent joint j_l, support of j_l), paired with object k only (:func:`body_pairs`, through
``ConstraintSet.add(pairs=)``): a danger-field row, and its preparatory row, per (link, object).
Each step (:class:`WitnessPlacement`), before the constraints are evaluated, the link-local
position of point (l, k) is set to the link-frame coordinates of coal's witness point p_lk
(:meth:`WholeBody.evaluate`: the point of link l's geometry nearest to object k), written into the
compiled kernel's input buffer (:meth:`ConstraintEvaluator.set_local_positions`; the same code as
the fixed points, which never rewrite it). Fixed control points stay available: without ``body``
the controller is the one of the experiment's control points, unchanged.

**Rows.** At that instant the point is treated as a material point of link l: x = p_lk - x_obj,k
(the object's centre, as for a fixed control point), ẋ = J_v(p_lk) q̇ - ẋ_obj, and the rows are those
of a fixed point at p_lk, (5.3.17)-(5.3.19) for the danger field (5.4.31) and (5.3.24)/(5.3.27)-(5.3.28)
for the preparatory constraint (5.3.23), with J_v, J̇_v of the material point (the Jacobian of the
witness point, :mod:`invariance.measures.whole_body`).

*What this neglects, and why it is exact to first order at a unique witness.* The witness p_lk(q)
slides over the link's surface as the arm moves: ṗ_lk = J_v(p_lk) q̇ + ṗ_s with ṗ_s tangent to the
surface. For a sphere object with centre c (outside the link) p_lk is also the point of the link
nearest to c, so the distance r_lk(q) = ‖p_lk - c‖ = min_{a ∈ A_l(q)} ‖a - c‖ is a minimum over the
rigidly moving set A_l(q); where the minimiser is unique, Danskin's (envelope) theorem gives
∂r/∂q = nᵀJ_v(p_lk): the slide does not enter (n ⟂ ṗ_s). So h = k/‖x‖ (Table 5.1), and the static
term k1/‖x‖ of (5.4.31), have exact rows. The terms of ḣ neglected for the velocity-dependent parts
are those of the slide,

    ∂h/∂x ṗ_s  +  ∂h/∂ẋ (ω_l × ṗ_s)        (ω_l: the link's angular velocity; J_v(p) q̇ = v_l + ω_l × p),

of which only the component of ∂h/∂x along ẋ survives (∂h/∂x = f_d x/‖x‖ + f_c ẋ for h = f(‖x‖, ‖ẋ‖, xᵀẋ)):
for (5.4.31) k2 (-ẋᵀṗ_s/‖x‖³) + ∂h/∂ẋ (ω_l × ṗ_s). They are of the order of the slide speed ‖ṗ_s‖
(zero for a point of a flat face translating, growing with the link's curvature and the relative
tangential motion); likewise the preparatory row takes λ1, u1 of the material point (their change
with the witness position, ∂λ1/∂p ṗ_s, is left out) and u_tar = ψ/‖ψ‖ at x. The sampled rule of
:mod:`invariance.control.invariance_control` re-evaluates y from the measured state every step, so
the error does not accumulate; tests/invariance/test_whole_body_invariance.py measures it against
finite differences. Where the witness set is not a point (parallel faces) or the nearest primitive
changes, p_lk jumps: y is continuous (a minimum of continuous functions), its rate is that of one
side.

**Object size.** With the controller's ``object_size: true`` x runs from the object's
surface (:mod:`invariance.constraints.clearance`): the pair (l, k) gets the
clearance radius r_lk = ‖p_lk - x_obj,k‖ - d_lk (:meth:`WitnessPlacement.clearance`, d_lk coal's
gap), so ‖x‖ = d_lk, the gap between the link and the object's surface, for every shape: a sphere's
radius (grown by a tracker's margin when sensed), the extent of a capsule or box toward p_lk. The
danger field's k1 is then a gap in metres between surfaces (k1/‖x‖ ≤ 1 keeps d_lk ≥ k1). Without
(the default) x runs from the object's position to p_lk, as the thesis's x for a point object.

**λ_tar** of the preparatory constraint: one value per link (per point (l, k), the link's value),
e.g. factor · sup λ1 over the link's geometry (:func:`~invariance.measures.whole_body.body_lambda_supremum`,
resolved by the experiment runner).

No objects at a step: the points keep their last positions (the rows then see the far-away
objects of :func:`~invariance.constraints.constraint_set.object_arrays`, inactive).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import numpy as np

from invariance.constraints.lookahead import SweptShape, segment_point
from invariance.errors import ConfigurationError
from invariance.measures.control_points import ControlPoint
from invariance.objects import ObjectState

if TYPE_CHECKING:  # coal is imported only for whole-body controllers
    from invariance.constraints.constraint_set import ConstraintEvaluator
    from invariance.measures.whole_body import WholeBody, Witnesses


def body_points(body: WholeBody, n_objects: int) -> list[ControlPoint]:
    """The P = L·K moving control points of ``body`` (module docstring): point l·K + k on link l, named
    ``link{j}`` (one object) or ``link{j}_o{k}``, at the origin of frame ``link{j}`` until the first step."""
    K = max(1, int(n_objects))
    return [ControlPoint(link=int(j), name=name if K == 1 else f"{name}_o{k}")
            for j, name in zip(body.links, body.names) for k in range(K)]


def body_pairs(body: WholeBody, n_objects: int, objects=None) -> np.ndarray:
    """(point, object) index pairs (M, 2): point l·K + k with object k, for the objects ``objects``
    (indices; None or "all": every object), links in order."""
    K = max(1, int(n_objects))
    ks = range(K) if objects is None or (isinstance(objects, str) and objects == "all") else \
        [int(k) for k in np.atleast_1d(objects)]
    return np.array([(l * K + k, k) for l in range(len(body.links)) for k in ks], dtype=int).reshape(-1, 2)


def per_link(values, body: WholeBody, n_objects: int) -> np.ndarray:
    """A per-link array (L,) repeated for the points l·K + k (P,) (e.g. λ_tar)."""
    return np.repeat(np.asarray(values, float).reshape(len(body.links)), max(1, int(n_objects)))


class WitnessPlacement:
    """Moves the points of a whole-body constraint set to the witness points every step (module docstring)."""

    def __init__(self, body: WholeBody, evaluator: ConstraintEvaluator, n_objects: int):
        self.body, self.ev = body, evaluator
        self.K = max(1, int(n_objects))
        L = len(body.links)
        P = len(evaluator.cset.points)
        if P != L * self.K:
            raise ConfigurationError(f"whole-body invariance: the constraint set has {P} points, "
                                     f"the body {L} links x {self.K} objects")
        parents = evaluator.motion.cps.parent_joint
        if not np.array_equal(parents, np.repeat(body.links, self.K)):  # local positions are in these frames
            raise ConfigurationError(f"whole-body invariance: the points' parent joints {parents.tolist()} are not "
                                     f"the body's links {body.links.tolist()} (body_points)")
        self.local = np.array(evaluator.motion.cps.local_positions)  # (P, 3), the last placement
        self._clearance = np.zeros((P, self.K))  # (P, K), filled by clearance() from the last witnesses
        self.witnesses: Witnesses | None = None  # of the last step with objects
        self._objects: list[ObjectState] = []  # and its objects

    def place(self, q: np.ndarray, objects: Sequence[ObjectState] | None) -> None:
        """Witness points of the present objects (at most K) -> the points' local positions."""
        if not objects:
            return
        objs = list(objects[:self.K])
        w = self.body.evaluate(q, objs)
        self.witnesses = w
        Kp = len(objs)
        L = len(self.body.links)
        local = self.local.reshape(L, self.K, 3)
        links = np.repeat(np.arange(L), Kp)
        local[:, :Kp] = self.body.local(links, w.robot_points.reshape(L * Kp, 3)).reshape(L, Kp, 3)
        self.ev.set_local_positions(self.local)
        self._objects = objs

    def clearance(self) -> np.ndarray:
        """(P, K) the pairs' clearance radii of the last placement (:mod:`invariance.constraints.clearance`):
        r_lk = ‖p_lk - x_obj,k‖ - d_lk, so that x from the object's surface has the length of coal's gap
        d_lk (computed only when asked: controllers with ``object_size: false`` never do)."""
        w = self.witnesses
        if w is None:
            return self._clearance
        objs = self._objects
        L, Kp = len(self.body.links), len(objs)
        centres = np.broadcast_to(np.array([o.position for o in objs])[None], w.robot_points.shape).copy()
        for k, o in enumerate(objs):  # a swept copy's rows run from its path's nearest point (lookahead.tube_function)
            if isinstance(o.shape, SweptShape):
                d = np.asarray(o.shape.axis) * o.shape.length
                centres[:, k] = segment_point(w.robot_points[:, k], o.position - 0.5 * d, d)
        r = np.linalg.norm(w.robot_points - centres, axis=2) - w.distance  # (L, Kp)
        own = self._clearance.reshape(L, self.K, self.K)  # point l·K + k, object k: the diagonal
        own[:, np.arange(Kp), np.arange(Kp)] = np.maximum(r, 0.0)
        return self._clearance
