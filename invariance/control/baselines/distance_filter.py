"""What the distance-only filters share: point kinematics, the rows on ḋ, one persistent QP.

For control point c (position x_c, translational Jacobian J_v,c from Pinocchio through
:class:`~invariance.measures.control_points.ControlPointSet`, world-aligned axes) and object o
(position x_o, velocity ẋ_o, radius r_o of its :class:`~invariance.objects.ObjectState`):

    d = ‖x_c - x_o‖ - r_o,      n = (x_c - x_o)/‖x_c - x_o‖,      ḋ = nᵀ(J_v,c q̇ - ẋ_o)

(n = 0 if x_o = x_c, where n is undefined; the row then has no authority). d is the distance of
the point, not of the link's surface: a margin d_s or d_safe that is to keep the link off the
object must include the link's radius around the point (the Indy7's links are cylinders of radius
0.05 m, the defaults' d_s = d_safe = 0.05 m: holding d ≥ d_s there means touching). A filter
(:class:`~invariance.control.baselines.velocity_damper.VelocityDamper`,
:class:`~invariance.control.baselines.distance_cbf.DistanceCBF`) only says which pairs have a row
and the lower bound β(d) of each: nᵀ(J_v q̇ - ẋ_o) ≥ β(d) - s, a slack s ≥ 0 per row. The
command is the solution of

    min_{q̇, s}  ½‖q̇ - q̇_nom‖² + ρ‖s‖² + ρ₁ 1ᵀs
    s.t.        nᵢᵀJ_v,i q̇ + sᵢ ≥ nᵢᵀẋ_o,i + β(dᵢ),   sᵢ ≥ 0   (every row i)
                -q̇_max ≤ q̇ ≤ q̇_max                              (the robot's velocity limits)

with q̇_nom = ``nominal(q, dq, t)`` (0 without a nominal). The slack keeps the QP feasible
whatever the rows and the bounds ask. The quadratic weight ρ alone would let every active row give
way by s = violation/(1 + 2ρ‖nᵀJ_v‖²) (a soft constraint); the linear weight ρ₁ makes the penalty
exact: s = 0 whenever the rows and bounds can be met with multipliers below ρ₁ (for one row,
when its violation by q̇_nom is below ρ₁‖nᵀJ_v‖²), so feasible rows hold as hard constraints.
ρ₁ = 0 gives the purely quadratic slack.

Whole-body mode (``body=`` a :class:`~invariance.measures.whole_body.WholeBody`, experiment key
``whole_body: true``): the pairs are (link l, object o) instead of (control point, object), with
d the signed surface-to-surface distance of the link's collision geometry to the object, n the unit
normal from the object to the link at the witness points and J_v the Jacobian of the link's witness
point p_lo (a moving control point), so by the envelope theorem the rows are exact first-order
conditions on the true distance of convex shapes:

    ḋ_lo = n_loᵀ(J_v(p_lo) q̇ - ẋ_o) ≥ β(d_lo) - s

(the same QP, ``max_rows`` = L · ``max_objects``, ``cp_*`` fields per link, ``cp_pos`` the nearest
witness point of each link). d_s and d_safe are then margins between surfaces, not from a point:
d_s = 0.05 m keeps 5 cm between every link and the object. The fixed points are not used then (a
point inside a link is never closer to an object than the link's surface).

Solver: one :class:`~invariance.control.qp.OsqpCorrection` (OSQP, set up once for at most
``max_rows`` = P · ``max_objects`` rows, then only ``update`` + warm-started ``solve``) in the
variables U = (q̇, s) with the weights W = diag(1, ..., 1, 2ρ, ..., 2ρ): its objective
½(U - U_nom)ᵀW(U - U_nom) with U_nom = (q̇_nom, -ρ₁/(2ρ) 1) is the objective above up to a
constant; its rows A U ≤ b are -nᵀJ_v q̇ - sᵢ ≤ -(nᵀẋ_o + β(d)), its bounds -q̇_max ≤ q̇ ≤
q̇_max, 0 ≤ s (slacks of unused rows stay 0). With more candidate rows than ``max_rows`` (more
objects than ``max_objects``) the nearest pairs are kept (``rows_dropped`` says how many were
not). When the nominal clipped to the velocity limits meets every row (or there is none), it is the
QP's solution and is returned without calling the solver (``solver`` = "nominal", exactly the
clipped nominal, no solver round-off). The command is always clipped to the velocity limits (OSQP
meets its bounds to ~1e-7). If OSQP does not report a solution, the command is its last iterate
if finite, else 0, and ``status`` says so.

Accuracy and convergence (OSQP at eps = 1e-8, polishing on: every solve it is called for has an
active set, the rows or the slacks' bounds): on 400 random instances (6 joints, up to 6 rows,
many in conflict with the velocity limits, each warm-started from the previous one), with the
exact penalty ρ₁ = 1e4 the solution is within 1e-11 of Clarabel's (median; the one solve that
reached the cap of 4000 iterations, 5.6e-5) after 300 iterations (median; 1900 at the 99th
percentile). With ρ₁ = 0 the rows with large slacks have multipliers 2ρs ~ 1e4-1e5, and ADMM
needs up to ~4e4 iterations on them (``max_iter``). In closed loop most steps need no solve, and
a solve usually takes 50-300 iterations; near a singular direction, where the rows' authority is
1e-4-1e-2, a few take thousands.

Known trap: the singular directions. If an object comes along a direction n in which the point
cannot move (nᵀJ_v,c ≈ 0, e.g. ~1e-11 along the arm of a stretched elbow), the row
nᵀJ_v q̇ + s ≥ ... has no authority: no joint velocity within the limits changes ḋ, the multiplier
of the row exceeds ρ₁ and the slack absorbs the row (s = the violation), and the command stays the
nominal (to λ‖nᵀJ_v‖, λ = ρ₁ + 2ρs the row's multiplier): in that step the filter gives no
protection. In closed loop that tiny deviation λ(nᵀJ_v)ᵀ moves q off the singular configuration,
which raises the authority, which raises the deviation: once a row is violated the arm leaves the
singular direction exponentially fast, at a rate of order λ‖∂(nᵀJ_v)/∂q‖ (in the shipped
``indy7_baselines`` experiment the authority goes from 2e-11 to 7e-3 in 6 ms, with a joint speed
jump to ~1 rad/s). That escape is not designed: it starts only when the row is already violated,
i.e. when d is below the distance at which the damper or barrier wanted the approach slowed, and
it is abrupt. The info records ``authority_min`` = min over the rows of ‖nᵀJ_v‖ and
``slack_max`` so that a run shows when this happens.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np

from invariance.control.protocol import Command, Nominal, Signal
from invariance.control.qp import OsqpCorrection, QPResult, SolveStatus
from invariance.errors import ConfigurationError
from invariance.measures.control_points import ControlPoint, ControlPointSet
from invariance.objects import ObjectState

if TYPE_CHECKING:  # coal is imported only where a WholeBody is built
    from invariance.measures.whole_body import WholeBody


def _check_positive(owner: str, **values: float) -> None:
    for name, v in values.items():
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ConfigurationError(f"{owner}: {name} must be a positive finite number, got {v!r}")


@dataclass(frozen=True)
class FilterParams:
    """Shared parameters: slack weights ρ (quadratic) and ρ₁ (linear, the exact penalty), the joint
    velocity limits q̇_max [rad/s] (None: unbounded), the number of objects the QP is sized for, and
    OSQP's iteration cap."""

    rho: float = 1e4
    rho_linear: float = 1e4
    velocity_limits: Sequence[float] | None = None
    max_objects: int = 1
    max_iter: int = 4000  # OSQP's iteration cap per solve

    def check(self, owner: str) -> None:
        """Raise :class:`~invariance.errors.ConfigurationError` for a value the filter cannot use."""
        _check_positive(owner, rho=self.rho)
        if not (math.isfinite(self.rho_linear) and self.rho_linear >= 0):
            raise ConfigurationError(f"{owner}: rho_linear must be a finite number >= 0, got {self.rho_linear!r}")
        for name in ("max_objects", "max_iter"):
            v = getattr(self, name)
            if int(v) != v or v < 1:
                raise ConfigurationError(f"{owner}: {name} must be an integer >= 1, got {v!r}")
        if self.velocity_limits is not None:
            v = np.asarray(self.velocity_limits, float)
            if not np.all(np.isfinite(v) & (v > 0)):
                raise ConfigurationError(f"{owner}: velocity_limits must be positive and finite, got {v.tolist()}")


@dataclass(frozen=True)
class DistanceFilterInfo:
    """One step of a :class:`DistanceFilter` (a :class:`~invariance.control.protocol.StepInfo`).

    Per control point (P,): ``cp_distance`` d to the nearest object (inf without objects),
    ``authority`` ‖nᵀJ_v‖ towards that object, positions ``cp_pos`` (P, 3). Scalars: the number of
    rows in the QP, ``authority_min`` (min of ‖nᵀJ_v‖ over the rows, NaN without rows),
    ``slack_max`` (0 without rows), ``rows_dropped``, the solver's status, iterations and wall time
    (0 when the clipped nominal was the solution and OSQP was not called: ``solver`` = "nominal")."""

    cp_distance: np.ndarray
    authority: np.ndarray
    cp_pos: np.ndarray
    n_rows: int
    authority_min: float
    slack_max: float
    status: str
    iterations: int
    solve_time: float
    rows_dropped: int = 0
    solver: str = "nominal"  # "osqp" when the QP was solved, "nominal" when the clipped nominal was the solution
    slack: np.ndarray | None = None  # (n_rows,) s of the rows, in the order of ``rows``
    rows: tuple[tuple[int, int], ...] = ()  # (point index, object index) of each row

    def record(self) -> dict[str, Signal | str]:
        """Columns: the per-point arrays, the scalars, the status text (not the row lists)."""
        return {"cp_distance": self.cp_distance, "authority": self.authority, "n_rows": float(self.n_rows),
                "authority_min": self.authority_min, "slack_max": self.slack_max, "status": self.status,
                "iterations": float(self.iterations), "solve_time": self.solve_time,
                "rows_dropped": float(self.rows_dropped), "qp_solved": self.solver != "nominal",
                "cp_pos": self.cp_pos}


class DistanceFilter:
    """The QP of the module docstring as a :class:`~invariance.control.protocol.Controller`:
    ``step(q, dq, objects, t) -> (q̇, DistanceFilterInfo)``. Subclasses define :meth:`bound`."""

    command = Command.VELOCITY
    name = "distance_filter"

    def __init__(self, model, points: Sequence[ControlPoint], params: FilterParams,
                 nominal: Nominal | None = None, body: WholeBody | None = None):
        params.check(type(self).__name__)
        self.params = params
        self.body = body  # whole-body mode: the links' witness points instead of ``points``
        if body is None:
            self.cps: ControlPointSet | None = ControlPointSet(model, points)
            self.names = [p.name or f"cp{i}" for i, p in enumerate(points)]
        else:
            self.cps = None
            self.names = list(body.names)
        self.nominal = nominal
        n = model.nv
        self.n = n
        self.max_rows = len(self.names) * int(params.max_objects)
        vel = np.full(n, np.inf) if params.velocity_limits is None else np.asarray(params.velocity_limits, float)
        if vel.shape != (n,):
            raise ConfigurationError(f"{type(self).__name__}: velocity_limits has {vel.size} values, the robot "
                                     f"{n} joints")
        self.q_max = vel
        m = self.max_rows
        lb = np.r_[-vel, np.zeros(m)]
        ub = np.r_[vel, np.full(m, np.inf)]
        weights = np.r_[np.ones(n), np.full(m, 2.0 * params.rho)]
        # built once: every step only updates and solves (warm-started)
        self.qp = OsqpCorrection(n + m, m, lb, ub, max_iter=int(params.max_iter), polish=True, weights=weights)
        self._u_nom = np.r_[np.zeros(n), np.full(m, -params.rho_linear / (2.0 * params.rho))]
        self._A = np.zeros((m, n + m))

    # ---------------------------------------------------------------- what a filter defines
    def bound(self, d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(which pairs have a row, the lower bound β(d) of ḋ) for the distances d (P, K)."""
        raise NotImplementedError

    # ---------------------------------------------------------------- one step
    def step(self, q: np.ndarray, dq: np.ndarray, objects: Sequence[ObjectState] = (),
             t: float = 0.0) -> tuple[np.ndarray, DistanceFilterInfo]:
        """One control step: the rows of the objects near the points, the QP, the joint velocities."""
        q = np.asarray(q, float)
        n = self.n
        qdot_nom = np.zeros(n) if self.nominal is None else np.asarray(self.nominal(q, dq, t), float)
        if self.body is not None:
            return self._step_rows(qdot_nom, *self._witness_rows(q, objects))
        assert self.cps is not None  # set whenever body is None
        kin = self.cps.kinematics(q)
        pos, Jv = kin.positions, kin.jacobians[:, 3:]  # (P, 3), (P, 3, n)
        P = len(pos)
        if not objects:
            return self._clip(qdot_nom), DistanceFilterInfo(np.full(P, np.inf), np.full(P, np.nan), pos, 0,
                                                           math.nan, 0.0, SolveStatus.SOLVED.value, 0, 0.0)
        X = np.array([o.position for o in objects], float)  # (K, 3)
        V = np.array([o.velocity for o in objects], float)
        r = np.array([o.radius for o in objects], float)
        x_rel = pos[:, None, :] - X[None, :, :]  # (P, K, 3)
        dist = np.linalg.norm(x_rel, axis=-1)
        nrm = np.divide(x_rel, dist[..., None], out=np.zeros_like(x_rel), where=dist[..., None] > 0)
        d = dist - r[None, :]
        a = np.einsum("pki,pij->pkj", nrm, Jv)  # nᵀJ_v, (P, K, n)
        n_vo = np.einsum("pki,ki->pk", nrm, V)  # nᵀẋ_o
        return self._step_rows(qdot_nom, pos, d, a, n_vo)

    def _witness_rows(self, q: np.ndarray, objects: Sequence[ObjectState]):
        """Whole-body mode: (the links' nearest witness points (L, 3), d, nᵀJ_v, nᵀẋ_o) of every (link, object)
        pair (:mod:`invariance.measures.whole_body`); without objects the points are NaN and d is (L, 0)."""
        assert self.body is not None
        w = self.body.evaluate(q, objects)
        L = len(w.links)
        if not objects:
            return np.full((L, 3), np.nan), w.distance, np.zeros((L, 0, self.n)), np.zeros((L, 0))
        V = np.array([o.velocity for o in objects], float)
        n_vo = np.einsum("lki,ki->lk", w.normal, V)  # nᵀẋ_o
        return w.robot_points[np.arange(L), w.nearest()], w.distance, w.rows, n_vo

    def _step_rows(self, qdot_nom: np.ndarray, pos: np.ndarray, d: np.ndarray, a: np.ndarray,
                   n_vo: np.ndarray) -> tuple[np.ndarray, DistanceFilterInfo]:
        """The rows nᵀJ_v q̇ + s ≥ nᵀẋ_o + β(d) of the pairs (P, K) the filter selects, and the QP."""
        P = len(pos)
        if d.shape[1] == 0:
            return self._clip(qdot_nom), DistanceFilterInfo(np.full(P, np.inf), np.full(P, np.nan), pos, 0,
                                                           math.nan, 0.0, SolveStatus.SOLVED.value, 0, 0.0)
        auth = np.linalg.norm(a, axis=-1)  # (P, K)
        near = np.argmin(d, axis=1)
        idx = np.arange(P)
        cp_d, cp_auth = d[idx, near], auth[idx, near]
        active, beta = self.bound(d)
        pk = np.argwhere(active)
        if len(pk) > self.max_rows:  # keep the nearest pairs
            order = np.argsort(d[active], kind="stable")
            pk = pk[np.sort(order[: self.max_rows])]
        dropped = int(active.sum()) - len(pk)
        m = len(pk)
        if m == 0:
            return self._clip(qdot_nom), DistanceFilterInfo(cp_d, cp_auth, pos, 0, math.nan, 0.0,
                                                           SolveStatus.SOLVED.value, 0, 0.0, dropped)
        p_i, k_i = pk[:, 0], pk[:, 1]
        rows_a = a[p_i, k_i]  # (m, n)
        rhs = n_vo[p_i, k_i] + beta[p_i, k_i]  # nᵀJ_v q̇ + s ≥ rhs
        qdot, slack, res = self.solve_rows(qdot_nom, rows_a, rhs)
        info = DistanceFilterInfo(cp_d, cp_auth, pos, m, float(auth[p_i, k_i].min()), float(slack.max()),
                                  res.label, res.iterations, res.solve_time, dropped, res.solver, slack,
                                  tuple((int(i), int(k)) for i, k in pk))
        return qdot, info

    def solve_rows(self, qdot_nom: np.ndarray, rows: np.ndarray, rhs: np.ndarray):
        """The QP for given rows a_i q̇ + s_i ≥ rhs_i (rows (m, n), m ≤ ``max_rows``), on the persistent
        solver: (q̇, s, :class:`~invariance.control.qp.QPResult`)."""
        n, m = self.n, len(rows)
        rows, rhs = np.asarray(rows, float), np.asarray(rhs, float)
        q_c = self._clip(np.asarray(qdot_nom, float))
        if np.all(rows @ q_c >= rhs):  # the clipped nominal meets every row with s = 0: the QP's solution
            return q_c, np.zeros(m), QPResult(q_c, SolveStatus.SOLVED, "nominal", 0.0)
        A = self._A[:m]
        A[:, :n] = -rows
        A[:, n:] = 0.0
        A[np.arange(m), n + np.arange(m)] = -1.0
        u_nom = self._u_nom.copy()
        u_nom[:n] = qdot_nom
        res = self.qp.solve(u_nom, A, -rhs)
        x = res.u
        if x is None or not np.all(np.isfinite(x)):
            return np.zeros(n), np.full(m, np.nan), res
        return self._clip(x[:n]), np.maximum(x[n:n + m], 0.0), res

    def _clip(self, qdot: np.ndarray) -> np.ndarray:
        return np.clip(qdot, -self.q_max, self.q_max)
