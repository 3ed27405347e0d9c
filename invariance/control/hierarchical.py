"""Hierarchical repulsive + preparatory collision avoidance at the velocity level (section 4.4).

One call per control step, all n_c control points at once:

* repulsive potential V_r^i = 1/‖x_rel^i‖ (4.4.41), x_rel = x_c - x_obj (for several objects the
  nearest one per point, the worst case of 4.4.2); ∂V_r/∂q = ψᵀ R_sc J_v (4.4.43), ψ = ∂V_r/∂x;
* target direction u_tar = ψ/‖ψ‖ with its q-derivative (4.4.45)-(4.4.47);
* preparatory potential V_p^i: any of Table 4.1 (:mod:`invariance.measures.potentials`), or none
  (repulsive-only avoidance);
* q̇_r = -k_r Σ ∂V_r^i/∂q (4.4.52), q̇_p = -k_p Σ ∂V_p^i/∂q (4.4.53);
* first layer ω1 from η = max_i (V_r^i - V_danger)/(V_emerg - V_danger) clipped to [0, 1]
  (4.4.50)-(4.4.51, the last case read as η ≥ 1);
* second layer ω2 = clip(ζ, 0, 1), ζ = max_i 1 - μ^i/μ_threshold (4.4.56)-(4.4.57, corrected),
  μ^i = sqrt(u_tarᵀ A u_tar) the directional manipulability (4.4.44);
* projection P = I - q̇_r q̇_rᵀ/(q̇_rᵀq̇_r) when q̇_pᵀq̇_r < 0, else I (4.4.54, an outer product);
* q̇_a = (1 - ω2) q̇_r + ω2 P q̇_p (4.4.55);
* q̇ = (1 - ω1) q̇_t + ω1 q̇_a (4.4.48, joint-space nominal task) or
  q̇ = (1 - ω1) q̇_t + ω1 (I - J⁺J) q̇_a (4.4.49, Cartesian nominal task with task relaxation).
The result is scaled down uniformly if it exceeds the joint velocity limits.

Whole-body mode (``body=`` a :class:`~invariance.measures.whole_body.WholeBody`, experiment key
``whole_body: true``): one moving control point per link l instead of the given points, placed every
step at the link's witness point p_l of its nearest object (signed surface distance d_l, normal n_l
from the object to the link), with the object's point taken as x_obj^l = p_l - max(d_l, 0) n_l. So
x_rel^l = d_l n_l, and every term above is evaluated there unchanged:

    V_r^l = 1/‖x_rel^l‖ = 1/d_l,   ∂V_r^l/∂q = ψᵀ J_v(p_l) = -n_lᵀJ_v(p_l)/d_l²,   u_tar^l = n_l,

exact for V_r by the envelope theorem (∂d/∂q = nᵀJ_v(p), :mod:`invariance.measures.whole_body`);
the manipulability A, the preparatory potential and μ are those of the material point at p_l
(:meth:`~invariance.measures.control_points.ControlPointSet.set_local_positions`), and ∂u_tar/∂q
(4.4.46)-(4.4.47) is that of a point object at the object's witness point (the curvature of the two
surfaces at the witnesses is not modelled: exact for point objects, an over-estimate of the turning
of u_tar for a sphere of radius r, by (d + r)/d). The thresholds v_danger, v_emergency then bound
1/(surface distance); λ_tar and a relative μ_threshold are resolved over each link's geometry
(:func:`~invariance.measures.whole_body.body_lambda_supremum`). In contact (d_l ≤ CONTACT_DISTANCE)
the emergency response below acts along d^l = n_l, which coal gives also in penetration.

Input contract (:mod:`invariance.control.protocol`): q, q̇ of any shape but (n,) raise
:class:`~invariance.errors.InputShapeError`. Safe commands, recorded in the ``fault`` column
(:class:`~invariance.control.protocol.Fault`) and ``HierarchicalInfo.flags``:

* a non-finite measurement (NaN/inf in q, q̇ or an object's position, velocity or acceleration):
  hold, q̇ = 0 (fault 1, flags ``nonfinite_input``, ``nonfinite_q`` / ``nonfinite_dq`` /
  ``nonfinite_object``);
* an object at a control point, ‖x_rel^i‖ ≤ CONTACT_DISTANCE = 1e-9 m (V_r^i ≥ 1e9, where the
  repulsive direction is lost): the emergency response (fault 2, flag ``object_at_point``),
  ω1 = 1, ω2 = 0 and, for each such point, the repulsive gradient of an object at the emergency
  distance 1/V_emerg along the point's last finite direction d^i = x_rel^i/‖x_rel^i‖ (from the last
  step without contact; none: d = (-1, 0, 0), the direction the UNDEFINED rule u_tar = (1, 0, 0) of
  :func:`~invariance.measures.target_direction.repulsive_direction` implies):

      ψ^i = -V_emerg² d^i,   q̇ = -k_r Σ_i ψ^iᵀ J_v^i   (scaled to the velocity limits),

  the other points keeping their ψ of (4.4.43); no nominal task, no preparatory term (its target
  direction is undefined there) and no task relaxation (4.4.49): safety before the task. This moves
  the point away to first order (J_v q̇ · d > 0) unless d is a singular direction of the point
  (then q̇ → 0: hold);
* finite inputs that still give a non-finite command (e.g. a user's nominal task): hold, q̇ = 0
  (fault 3, flag ``nonfinite_output``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Sequence

import numpy as np

from invariance.control.hierarchical_kernel import FusedStepKernel, StepKernel
from invariance.control.protocol import (
    CONTACT_DISTANCE,
    Command,
    Fault,
    Nominal,
    Signal,
    check_joint_state,
    nonfinite_inputs,
)
from invariance.errors import ConfigurationError
from invariance.finite import all_finite
from invariance.measures.control_points import ControlPoint, ControlPointSet
from invariance.measures.manipulability import compiled_matrices, manipulability
from invariance.measures.potentials import potential as get_potential
from invariance.measures.target_direction import _norm, repulsive_direction
from invariance.objects import ObjectState

if TYPE_CHECKING:  # coal is imported only where a WholeBody is built
    from invariance.measures.whole_body import WholeBody


@dataclass(frozen=True)
class HierarchicalParams:
    """Gains and thresholds of section 4.4.2 (scalars or one value per control point)."""

    potential: str | None = "psd_distance"  # a Table 4.1 name, or None for repulsive-only
    weight: str = "kinematic"  # W = I or "dynamic" (W = M⁻¹)
    k_r: float = 1.0
    k_p: float = 1.0
    v_danger: float | Sequence[float] = 5.0  # V_r thresholds [1/m]
    v_emergency: float | Sequence[float] = 10.0
    mu_threshold: float | Sequence[float] = 0.5
    lam_tar: float | Sequence[float] = 1.0
    k: float = 1.0  # PSD distance weight of the eigenvalue term
    alpha: float = 1.0  # modified reflected mass g(x) = α(x - λ3)^γ + β
    beta: float = 0.0
    gamma: float = 0.5
    velocity_limits: Sequence[float] | None = None
    potential_params: dict = field(default_factory=dict)


@dataclass(frozen=True)
class HierarchicalInfo:
    """One step of :class:`HierarchicalController` (a :class:`~invariance.control.protocol.StepInfo`).

    Per control point (P,): V_r, μ (directional manipulability), V_p, λ1, positions cp_pos (P, 3);
    scalars: η, ω1, ω2, whether q̇_p was projected, and V_r, μ at the worst point. With no object
    only ω1 = ω2 = 0 and V_r_max = 0 are set. ``fault``: a :class:`~invariance.control.protocol.Fault`
    code (0 normal, 1 non-finite input: hold, 2 object at a control point: emergency response,
    3 non-finite command: hold; the ``fault`` column), ``flags`` the reasons."""

    omega1: float
    omega2: float
    V_r_max: float
    V_r: np.ndarray | None = None
    mu: np.ndarray | None = None
    V_p: np.ndarray | None = None
    lambda1: np.ndarray | None = None
    eta: float | None = None
    projected: bool | None = None
    mu_worst: float | None = None
    cp_pos: np.ndarray | None = None
    fault: int = 0
    flags: tuple = ()

    def record(self) -> dict[str, Signal]:
        """The step's columns: per-point V_r, μ, V_p, λ1, cp_pos and the scalars (only ω1, ω2, V_r_max
        without objects)."""
        if self.V_r is None:
            return {"omega1": self.omega1, "omega2": self.omega2, "V_r_max": self.V_r_max, "fault": float(self.fault)}
        # the optional fields are all set whenever V_r is (see the class docstring); mypy cannot see that
        return {"V_r": self.V_r, "mu": self.mu, "V_p": self.V_p, "lambda1": self.lambda1,  # type: ignore[dict-item]
                "eta": self.eta, "omega1": self.omega1, "omega2": self.omega2,  # type: ignore[dict-item]
                "projected": self.projected, "V_r_max": self.V_r_max,  # type: ignore[dict-item]
                "mu_worst": self.mu_worst, "cp_pos": self.cp_pos,  # type: ignore[dict-item]
                "fault": float(self.fault)}


class HierarchicalController:
    """Section 4.4 as a :class:`~invariance.control.protocol.Controller`: ``step(q, dq, objects, t)
    -> (q̇, HierarchicalInfo)``, joint velocities; ``nominal(q, dq, t)`` is the task q̇_t.

    Safe commands (module docstring): a non-finite measurement or command gives q̇ = 0 (hold); an
    object at control point i gives q̇ = -k_r Σ ψᵀJ_v with ψ^i = -V_emerg² d^i (ω1 = 1), d^i the
    last finite unit direction from the object to the point."""

    command = Command.VELOCITY

    def __init__(self, model, points: Sequence[ControlPoint], params: HierarchicalParams,
                 nominal: Nominal | None = None, cartesian_frame: str | None = None,
                 body: WholeBody | None = None):
        if params.v_emergency is not None and np.any(np.asarray(params.v_emergency) <= np.asarray(params.v_danger)):
            raise ConfigurationError(f"v_emergency must exceed v_danger (4.4.51); "
                                     f"got v_emergency={params.v_emergency!r}, v_danger={params.v_danger!r}")
        self.body = body  # whole-body mode: one moving control point per link (module docstring)
        if body is not None:
            points = [ControlPoint(link=int(j), name=name) for j, name in zip(body.links, body.names)]
        self.cps = ControlPointSet(model, points)
        self.params = params
        self.nominal = nominal
        self.names = [p.name or f"cp{i}" for i, p in enumerate(points)]
        self._potential = get_potential(params.potential) if params.potential else None
        self._cartesian_fid = model.getFrameId(cartesian_frame) if cartesian_frame else None
        P = len(points)
        per_point = {"v_danger": params.v_danger, "v_emergency": params.v_emergency,
                     "mu_threshold": params.mu_threshold, "lam_tar": params.lam_tar}
        for key, value in per_point.items():
            if np.ndim(value) > 0 and np.size(value) not in (1, P):
                raise ConfigurationError(f"{key}: {np.size(value)} values for {P} control points "
                                         f"({', '.join(self.names)}); give one value or one per point")
        self._v_d = np.broadcast_to(np.asarray(params.v_danger, float), (P,))
        self._v_e = np.broadcast_to(np.asarray(params.v_emergency, float), (P,))
        self._mu_th = np.broadcast_to(np.asarray(params.mu_threshold, float), (P,))
        self._vel = None if params.velocity_limits is None else np.asarray(params.velocity_limits, float)
        self._kernel = None  # StepKernel, built on the first compiled step (False: unavailable)
        self._fused = None  # FusedStepKernel (False: not applicable or unavailable)
        self.use_reference = False  # True: the separate measure calls (the reference of the fused step)
        self._v_contact = 1.0 / CONTACT_DISTANCE  # V_r at or above this: an object at the point
        self._last_rel = None  # x_rel (P, 3) of the last step without contact

    def step(self, q: np.ndarray, dq: np.ndarray, objects: Sequence[ObjectState] = (),
             t: float = 0.0) -> tuple[np.ndarray, HierarchicalInfo]:
        """One step: (q̇, :class:`HierarchicalInfo`). q, dq must have shape (n,)
        (:class:`~invariance.errors.InputShapeError` otherwise); non-finite measurements and an
        object at a control point give the safe commands of the module docstring."""
        p = self.params
        q, dq = check_joint_state(q, dq, self.cps.n, "HierarchicalController.step")
        n = q.size
        bad = nonfinite_inputs(q, dq, objects)
        if bad:
            return np.zeros(n), HierarchicalInfo(0.0, 0.0, np.nan, fault=Fault.NONFINITE_INPUT,
                                                 flags=("nonfinite_input", *bad))
        normals = None
        obj = np.array([o.position for o in objects], dtype=float).reshape(-1, 3)
        fused = self._fused_kernel()
        if fused is not None and obj.size:
            o = compiled_matrices(self.cps, q, p.weight)
            if o is not None:
                pos = o["positions"]
                x_obj = obj[0] if len(obj) == 1 else obj[np.argmin(_norm(pos[:, None, :] - obj[None, :, :]), axis=1)]
                jac = o["jacobians"]
                V_r, mu, V_p, lam1, qdot_a, eta, omega1, omega2, projected = fused(
                    o["dA"], pos, x_obj, jac[:, 3:], o["A"])
                if self._potential is None:
                    V_p = np.zeros(len(mu))
                return self._finish(q, dq, t, pos, jac, lam1, x_obj, None, V_r, mu, V_p, qdot_a, eta, omega1,
                                    omega2, projected)
        if self.body is None:
            state = manipulability(self.cps, q, weight=p.weight)  # once per step, shared by all terms
            pos = state.kin.positions  # (P, 3)
        if obj.size == 0:
            qdot_t = self.nominal(q, dq, t) if self.nominal else np.zeros(n)
            qdot_t = self._limit(np.asarray(qdot_t, float))
            if qdot_t.shape != (n,) or not all_finite(qdot_t):
                return np.zeros(n), HierarchicalInfo(0.0, 0.0, 0.0, fault=Fault.NONFINITE_OUTPUT,
                                                     flags=("nonfinite_output",))
            return qdot_t, HierarchicalInfo(0.0, 0.0, 0.0)
        if self.body is not None:
            state, x_obj, normals = self._witness_points(q, objects)
            pos = state.kin.positions
        elif len(obj) == 1:
            x_obj = obj[0]  # (3,), broadcast against the points
        else:
            x = pos[:, None, :] - obj[None, :, :]  # (P, O, 3)
            x_obj = obj[np.argmin(_norm(x), axis=1)]
        target = repulsive_direction(state, x_obj)
        res = None
        if self._potential is not None:
            res = self._potential(state, target, lam_tar=p.lam_tar, k=p.k, alpha=p.alpha, beta=p.beta,
                                  gamma=p.gamma, **p.potential_params)
        kern = self._step_kernel(state)
        if kern is not None:
            V_r, mu, qdot_a, eta, omega1, omega2, projected = kern(
                pos, x_obj, state.kin.jacobians[:, 3:], target.u, state.A, None if res is None else res.gradient)
        else:
            V_r, mu, qdot_a, eta, omega1, omega2, projected = self._combine(state, x_obj, target, res)
        V_p = res.value if res is not None else np.zeros(len(mu))
        return self._finish(q, dq, t, pos, state.kin.jacobians, state.lam[:, 0], x_obj, normals, V_r, mu, V_p, qdot_a,
                            eta, omega1, omega2, projected)

    def _finish(self, q, dq, t, pos, jac, lam1, x_obj, normals, V_r, mu, V_p, qdot_a, eta, omega1, omega2,
                projected) -> tuple[np.ndarray, HierarchicalInfo]:
        """The step from the combined terms on: the emergency response, the nominal task, (4.4.48)-(4.4.49),
        the velocity limits and the info (shared by the fused and the separate measure calls)."""
        n = q.size
        worst = int(V_r.argmax())
        x_rel = pos - x_obj
        if V_r[worst] >= self._v_contact:  # an object at a control point: the emergency response
            qdot = self._emergency(jac, x_rel, V_r, normals)
            return qdot, HierarchicalInfo(1.0, 0.0, float(V_r[worst]), V_r, mu, V_p, lam1, eta,
                                          False, float(mu[worst]), pos, Fault.OBJECT_AT_POINT, ("object_at_point",))
        self._last_rel = x_rel
        qdot_t = self.nominal(q, dq, t) if self.nominal is not None else np.zeros(n)
        if self._cartesian_fid is not None:  # (4.4.49)
            J = self._tool_jacobian(q)
            qdot_a = qdot_a - np.linalg.pinv(J) @ (J @ qdot_a)
        qdot = (1.0 - omega1) * qdot_t + omega1 * qdot_a  # (4.4.48)
        qdot = self._limit(qdot)
        fault: Fault = Fault.NONE
        flags: tuple[str, ...] = ()
        if qdot.shape != (n,) or not all_finite(qdot):
            qdot, fault, flags = np.zeros(n), Fault.NONFINITE_OUTPUT, ("nonfinite_output",)
        return qdot, HierarchicalInfo(omega1, omega2, float(V_r[worst]), V_r, mu, V_p, lam1, eta,
                                      projected, float(mu[worst]), pos, fault, flags)

    def _witness_points(self, q, objects):
        """Whole-body mode: the control points moved to each link's witness point of its nearest object,
        their manipulability state, the objects' witness points x_obj (L, 3) and the normals n (L, 3).

        x_obj = p - max(d, 0) n, so that x_rel = p - x_obj = d n and V_r = 1/‖x_rel‖ = 1/d (module docstring);
        in contact (d ≤ 0) x_rel = 0: V_r is at its cap, the emergency response, along n."""
        assert self.body is not None
        w = self.body.evaluate(q, objects)
        li = np.arange(len(w.links))
        k = w.nearest()
        p, n, d = w.robot_points[li, k], w.normal[li, k], w.distance[li, k]
        self.cps.set_local_positions(self.body.local(li, p))
        state = manipulability(self.cps, q, weight=self.params.weight)
        x_obj = state.kin.positions - np.maximum(d, 0.0)[:, None] * n
        return state, x_obj, n

    def _emergency(self, jac, x_rel, V_r, normals=None) -> np.ndarray:
        """q̇ = -k_r Σ ψᵀJ_v with ψ^i = -V_emerg² d^i at the points in contact (module docstring); in
        whole-body mode d^i is the link's normal n^i (known also in penetration)."""
        contact = V_r >= self._v_contact
        dist = np.maximum(_norm(x_rel), 1e-12)
        psi = -x_rel / (dist**3)[:, None]  # (4.4.43)
        last = self._last_rel
        for i in np.flatnonzero(contact):
            d = np.array([-1.0, 0.0, 0.0])  # the UNDEFINED rule's u_tar = (1, 0, 0), reversed
            if normals is not None:
                d = normals[i]
            elif last is not None:
                r = float(np.linalg.norm(last[i]))
                if np.isfinite(r) and r > CONTACT_DISTANCE:
                    d = last[i] / r
            psi[i] = -self._v_e[i] ** 2 * d
        qdot_r = -self.params.k_r * (psi[:, None, :] @ jac[:, 3:])[:, 0].sum(axis=0)
        qdot = self._limit(qdot_r)
        return qdot if np.isfinite(qdot).all() else np.zeros(len(qdot))

    def _fused_kernel(self):
        """The compiled :class:`~invariance.control.hierarchical_kernel.FusedStepKernel` when it applies
        (point mode, no potential or the PSD distance with its own parameters and λ_tar > 0, compiled
        kernels, not ``use_reference``), else None."""
        if self.use_reference:
            return None
        if self._fused is None:
            from invariance.measures.result import EIG_GAP_RTOL
            from invariance.measures.target_direction import R_FLOOR

            p = self.params
            P = len(self.cps)
            lam_tar = np.broadcast_to(np.asarray(p.lam_tar, float), (P,))
            ok = (self.body is None and self.cps.compiled and p.potential in (None, "psd_distance")
                  and not p.potential_params and bool(np.all(lam_tar > 0)))
            self._fused = False
            if ok:
                kern = FusedStepKernel(P, self.cps.n, p.potential is not None, EIG_GAP_RTOL, R_FLOOR)
                kern.set_params(self._v_d, self._v_e, self._mu_th, lam_tar, p.k_r, p.k_p, p.k)
                self._fused = kern if kern.ok else False
        return self._fused or None

    def _step_kernel(self, state):
        """The compiled :class:`~invariance.control.hierarchical_kernel.StepKernel` (compiled states only)."""
        if not state.compiled:
            return None
        if self._kernel is None:
            p = self.params
            kern = StepKernel(len(self.cps), self.cps.n, self._potential is not None)
            kern.set_params(self._v_d, self._v_e, self._mu_th, p.k_r, p.k_p)
            self._kernel = kern if kern.ok else False
        return self._kernel or None

    def _combine(self, state, x_obj, target, res):
        """The same arithmetic as :class:`StepKernel`, in numpy (reference path)."""
        p = self.params
        x_rel = state.kin.positions - x_obj
        dist = np.maximum(_norm(x_rel), 1e-12)
        V_r = 1.0 / dist
        psi = -x_rel / (dist**3)[:, None]
        dVr = (psi[:, None, :] @ state.kin.jacobians[:, 3:])[:, 0]  # (4.4.43)
        qdot_r = -p.k_r * dVr.sum(axis=0)  # (4.4.52)
        u = target.u
        mu = np.sqrt(np.maximum(np.add.reduce(u * (state.A @ u[:, :, None])[:, :, 0], axis=-1), 0.0))  # (4.4.44)
        qdot_p = -p.k_p * res.gradient.sum(axis=0) if res is not None else np.zeros(len(qdot_r))  # (4.4.53)
        eta = float(((V_r - self._v_d) / (self._v_e - self._v_d)).max())  # (4.4.51)
        omega1 = min(max(eta, 0.0), 1.0)  # (4.4.50)
        omega2 = 0.0
        if res is not None:
            omega2 = min(max(float((1.0 - mu / self._mu_th).max()), 0.0), 1.0)  # (4.4.56)-(4.4.57), corrected
        rr = float(qdot_r @ qdot_r)
        projected = bool(qdot_p @ qdot_r < 0.0 and rr > 0.0)
        if projected:  # (4.4.54)
            qdot_p = qdot_p - qdot_r * (qdot_r @ qdot_p) / rr
        qdot_a = (1.0 - omega2) * qdot_r + omega2 * qdot_p  # (4.4.55)
        return V_r, mu, qdot_a, eta, omega1, omega2, projected

    def _tool_jacobian(self, q):
        import pinocchio as pin

        m, d = self.cps.model, self.cps.data
        pin.computeFrameJacobian(m, d, q, self._cartesian_fid, pin.LOCAL_WORLD_ALIGNED)
        return pin.getFrameJacobian(m, d, self._cartesian_fid, pin.LOCAL_WORLD_ALIGNED)

    def _limit(self, qdot: np.ndarray) -> np.ndarray:
        if self._vel is None:
            return qdot
        scale = float((np.abs(qdot) / self._vel).max())
        return qdot / scale if scale > 1.0 else qdot


def joint_space_nominal(q_goal, gain: float = 1.0, max_speed: float | None = None) -> Nominal:
    """q̇_t = K (q_goal - q), saturated at ``max_speed`` (the nominal task of 4.5.2: back to the start)."""
    q_goal = np.asarray(q_goal, float)

    def nominal(q, dq, t):
        v = gain * (q_goal - q)
        if max_speed is not None:
            s = np.max(np.abs(v)) / max_speed
            if s > 1.0:
                v = v / s
        return v

    return nominal
