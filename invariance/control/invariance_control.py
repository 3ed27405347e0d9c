"""Switching invariance controller (5.2.11)-(5.2.16) with the dangerous-initial-state correction
of section 5.3.3 and several control points and objects.

Each step, with y = h - threshold and ẏ = A U - b from a compiled
:class:`~invariance.constraints.constraint_set.ConstraintEvaluator`:

1. U_nom from the nominal controller.
2. Active set, sampled (``dt`` = the control period T; ``dt=None``: (5.2.13) as printed,
   I = {i : y_i ≥ 0 and ẏ_i(U_nom) ≥ 0}):

       I = {i : y_i + T ẏ_i(U_nom) ≥ 0}      (U_nom would leave the set within one step)

   A preparatory row is considered while the repulsive row r of the same point and object is in I
   (section 5.3.3), or would be within the horizon H (the preparatory takeover),

       y_r + H max(ẏ_r(U_nom), 0) ≥ 0,

   and stays so while y_p > 0 and y_r + 2H max(ẏ_r(U_nom), 0) ≥ 0 (a latch: the recovery's own
   motion lowers ẏ_r, which would switch the row off and on every few steps),
   or while it is in recovery (4.). The recovery needs time:
   reorienting the ellipsoid of a point whose repulsive row has no authority (A_r ≈ 0 along a
   singular direction) means turning joints by up to π/2 at the acceleration bounds, so waiting for
   r to enter I (one step ahead) starts it too late for a fast object. ``prep_horizon`` (default
   ``"auto"``) H = √(π / a_min), a_min the smallest acceleration bound min_j min(-lb_j, ub_j): ½
   a_min H² = π/2, the time a joint needs to turn by π/2 from rest (0.28 s at 40 rad/s²; H = 0
   without finite bounds or for U = τ, and ``prep_horizon: 0`` gives the thesis's rule, in I only).
3. Rates (the sampled-data rule). Each enforced row gets ẏ_i = A_i U - b_i ≤ c_i with

       c_i = max(-y_i / T,  ẏ_min,i),   ẏ_min,i = min_{lb ≤ U ≤ ub} A_i U - b_i
                                                = Σ_j min(A_ij lb_j, A_ij ub_j) - b_i,

   so that the first-order prediction y_i(t + T) ≈ y_i + T ẏ_i ≤ 0 (a row is driven to 0 within
   one step instead of being held at the overshoot ẏ(U_nom)·T of its first crossing, which (5.2.15)
   with ẏ ≤ 0 leaves), and never asks for more than the bounds give (a single row is always
   feasible; what is left over one step is the second-order term ½ T² ÿ, which does not
   accumulate because every step starts from the measured y). (dt None: c_i = 0.)
   The sampled-data margin (setting ``sampled_margin``, off by default: measured, README): that term
   is measured, not assumed. Each step keeps the prediction
   ŷ_i⁺ = y_i + T ẏ_i(U) of its command U; at the next step ε_i = max(0, y_i - ŷ_i⁻) is the
   residual the held input left (½T²ÿ of the exact step, plus whatever the arm's tracking and the
   object did that the model did not say), and the activation of 2., the rates c_i and the re-check
   of 5. use y_i + ε_i in place of y_i (ÿ is continuous, so the next step leaves about the same):

       I = {i : y_i + ε_i + T ẏ_i(U_nom) ≥ 0},   c_i = max(-(y_i + ε_i)/T, ẏ_min,i).

   Without it a row held at its threshold while ÿ_i > 0 (the input at the box's corners, the arm
   fast: ÿ ~ 10³ s⁻²) rises by ½T²ÿ every step.
4. Recovery, the dangerous initial state (5.3.29) as one QP. For a considered preparatory row p
   with y_p > 0 (its repulsive row is the partner r):

       ẏ*_p = min A_p U - b_p  s.t.  ‖U‖ ≤ r_socp,  lb ≤ U ≤ ub,  A_j U - b_j ≤ c_j for every
              repulsive row j with y_j + T ẏ_max,j ≥ 0     (ẏ_max,j = max_{lb≤U≤ub} A_j U - b_j:
              the rows some admissible input could push out within one step; all kept in the QP)
       c_p  = max(-y_p / T, ẏ*_p + ½|ẏ*_p|)

   ((5.3.29) with the repulsive rows kept, Clarabel; if the rows need more than the ball gives,
   the ball ‖U‖ ≤ ‖max(|lb|, |ub|)‖ around the bounds' box instead, where each row alone is
   feasible by the choice of c_j, its rate capped at (5.3.29)'s own -r‖A_p‖ - b_p;
   ``socp_keep_repulsive=False`` or a failed solve: without the rows, then the analytic (5.3.30)
   clipped to the bounds). Asking for ẏ*_p itself would leave the QP only the SOCP's optimal face
   (measure zero: OSQP and Clarabel then disagree on feasibility); half of it (or 1.5 times an
   unavoidable rise) keeps an interior point. A repulsive row no admissible input holds
   (c_j = ẏ_min,j > -y_j/T: it has lost its authority, e.g. A_r ≈ 0 along a singular direction)
   is dropped while a preparatory row recovers (flag ``repulsive_rows_lost``): that is
   the case the preparatory constraint exists for. The input is always
   the QP of 5.: the closest input to U_nom that keeps the repulsive rows (c_j) and lowers h_p at
   half the best rate they allow, so a repulsive row is never traded for h_p, and h_p does not rise
   whenever some admissible input lowers it (ẏ*_p ≤ 0; flag ``prep_rise_unavoidable`` when none
   does). c_p is continuous in y_p (the input law has no switch at the threshold). The label
   has hysteresis: row p enters recovery (mode DANGEROUS_INITIAL) when y_p > ``prep_violation_tol``
   with its repulsive row in I, and stays in it (and considered) while

       y_p > 0   and   y_r + T ẏ_max,r ≥ 0   (the object can still reach the set within a step);

   it leaves when y_p ≤ 0 (h_p restored) or the repulsive row is out of one step's reach.
5. U = U_nom if no row is enforced (5.2.12), else the corrective input (5.2.15) with these rates,
   min ‖U - U_nom‖² s.t. A_I U ≤ b_I + c_I, lb ≤ U ≤ ub: analytic (5.2.16) when it applies and
   respects the bounds, else OSQP (persistent, warm-started) or Clarabel. A row left out of I
   (U_nom kept it) that the corrected input would push out (y_i + T ẏ_i(U) > 0) is added and the
   QP solved once more (flag ``rows_added``). (Tried and removed: when the rows exclude each other,
   solving once more without the preparatory rows instead of relaxing. It kept a repulsive row the
   relaxed QP gave up in one safe start, but on the approach sweep it lost the preparatory action
   where it mattered: 4 newly colliding whole-body scenarios of 614, 1 newly avoiding.)

Look-ahead rows (a constraint set built with ``lookahead``, :mod:`invariance.constraints.lookahead`; the
experiment runner's default: the path 0.5 s ahead): the rows of every object's predicted copy are rows of the steps
above like the object's own (a point copy, or with ``swept`` the object's path up to τ); a correction
relaxed with copy rows among its rows, or failed even relaxed, is solved once more on the other rows
alone (flag ``lookahead_yields``): the copies give way to the real rows.

Compiled decision (setting ``compiled_decision``, default on): steps 2.-5. up to the QP's rows run as
one C call (:mod:`invariance.control.decision_kernel`) on the rows the constraint kernel just wrote,
the QP chain and the re-check of 5. after it; a state it does not decide (a non-finite row, an object
at a control point, a considered preparatory row with y_p > 0, whose rate needs the SOCP) is handed
to the numpy decision below before any latch changes, and so is every step with U = τ, without a
C compiler or on the "pairs" evaluation. The numpy decision is the reference: the tests step both in
lockstep against an oracle (the same modes, flags, rows and latches; U within 1e-9 of |U|, the sums
being C's instead of BLAS's).

Joint limits (``limits=`` a :class:`~invariance.control.joint_box.JointLimits`, given by the experiment
runner from the robot; setting ``joint_limits``, default on; U = q̈ with a finite box and ``dt`` only):
before 2., the box lb ≤ U ≤ ub of every step above (the rates c_i, the SOCP, the QP, the clip) is
the one :class:`~invariance.control.joint_box.JointLimitBox` leaves, the inputs after whose exact step
every joint can still brake to rest before its position limits and stays within its velocity limits
(flag ``joint_limits_bind`` where it differs from the fixed box). Without it the controller promises
rates from inputs the arm cannot execute (it stops at a position limit, it saturates at v̄). With the
limits the corrective QP of 5. is weighted (setting ``joint_limit_weights``, default on;
:mod:`invariance.control.joint_weights`, Chan & Dubey's weighted least norm): min (U - U_nom)ᵀ W
(U - U_nom), W = diag(w), w_j = 1 + |∂H/∂q_j| while joint j moves toward its nearer position limit
(q̇_j ∂H/∂q_j > 0), 1 otherwise, H(q) = Σ_j (q⁺_j - q⁻_j)² / (4 (q⁺_j - q_j)(q_j - q⁻_j)); solved by DAQP
itself (H = W) when it heads the chain, else as the unweighted chain in V = W^{1/2} U (rows A W^{-1/2},
box W^{1/2} [lb, ub]). The rows, rates and box are
the same, only which admissible input is taken changes: the correction flees with the joints that
have room instead of running one into its limit, where the box would then take the row's authority.

Whole-body mode (``body=`` a :class:`~invariance.measures.whole_body.WholeBody`, experiment key
``whole_body: true``): before 1., the L·K moving points of the evaluator's set (one per link and
object) are moved to coal's witness points p_lk (:mod:`invariance.control.whole_body_invariance`:
the rows are those of the material point at p_lk, the danger field on x = p_lk - x_obj with the
object's centre as for fixed points); everything after is unchanged, the rows being (link, object)
pairs instead of (control point, object) pairs.

Input contract (:mod:`invariance.control.protocol`): q, dq of any shape but (n,) raise
:class:`~invariance.errors.InputShapeError`. Everything else never raises and never returns NaN;
:class:`InvarianceInfo` says what happened:

* non-finite measurement (NaN/inf in q, q̇ or the position, velocity or acceleration of one of
  the constraint set's objects; flags ``nonfinite_input`` and ``nonfinite_q`` / ``nonfinite_dq``
  / ``nonfinite_object``), mode SENSOR_FAULT, the brake of the last finite velocity:

      U = clip(-k_brake q̇_last, lb, ub),   q̇_last = q̇ if finite, else the last finite q̇
      of an earlier step, else 0;

* an object at a control point (distance ≤ ``CONTACT_DISTANCE`` = 1e-9 m on a Cartesian row with
  y ≥ 0, or any Cartesian/preparatory row that came out non-finite from finite inputs): the row
  is taken as active and maximally violated, mode EMERGENCY, flag ``object_at_point``; the input
  is the SOCP (5.3.29) of that row with the repulsive direction d = the last finite
  (x_c - x_obj)/‖x_c - x_obj‖ of the pair (from the last step without contact; none: d = (-1, 0, 0),
  the direction the UNDEFINED rule u_tar = (1, 0, 0) of the repulsive target direction implies):

      g = Σ_pairs J_vᵀ d  (U = q̈)   or   g = M⁻¹ Σ_pairs J_vᵀ d  (U = τ),
      U = clip(socp_radius · g/‖g‖, lb, ub),

  which accelerates the point away from the object to first order (J_v q̈ · d > 0); if
  ‖g‖ ≤ ``contact_singular_tol`` · Σ‖J_v‖ (the object along a singular direction: no input can
  move the point away) the input is the brake clip(-k_brake q̇) (flag ``contact_direction_singular``);
* other rows with non-finite values (joint rows) are dropped (flag ``nonfinite_rows``); active rows
  with A_i ≈ 0 cannot be influenced by U at this instant (Fig. 1.2) and are dropped from the QP
  (``zero_rows``); more active rows than joints (``more_active_than_dof``) go to the QP;
* solver faults (an exception, MAX_ITER, an unverified INACCURATE, any other status, a
  non-finite solution) fall back along one chain, each failure appended to ``flags`` as
  ``<solver>_<status>[:<detail>]``; ``solver`` and ``status`` are the ones whose input is used:

      QP (5.2.15):   the configured solver (analytic | osqp | daqp | clarabel | qpsolvers:<name>)
                     -> the other QP solvers (osqp <-> clarabel; analytic, daqp and qpsolvers:
                        osqp, then clarabel)
                     -> the analytic solution (5.2.16), if it applies, respects lb ≤ U ≤ ub and
                        is the QP's (every multiplier ≥ 0; else flag analytic_negative_multiplier)
                     -> the relaxed least-violation QP (status RELAXED, flag ``infeasible_relaxed``)
                     -> the brake clip(-k_brake q̇) (mode FALLBACK, flag ``fallback_brake``);

  an INFEASIBLE answer is a property of the rows, not a solver fault: it skips the remaining QP
  solvers (the analytic solution is still tried, then the relaxed QP);

      SOCP (5.3.29), only for the rate ẏ*_p of 4.: clarabel (with the repulsive rows, then
                     without them) -> the analytic solution (5.3.30), clipped to the bounds
                     (never fails: A_p = 0 gives U = 0); the input is always the QP chain's.
"""
from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

try:  # numpy's C count_nonzero without its Python wrapper (the same function, 0.2 instead of 0.6 µs)
    from numpy._core._multiarray_umath import count_nonzero  # type: ignore[import-not-found]
except ImportError:  # pragma: no cover - numpy 1.x
    from numpy import count_nonzero

from invariance.constraints.clearance import object_radii
from invariance.constraints.constraint_set import ConstraintEvaluator, ConstraintValues
from invariance.constraints.design import ConstraintKind
from invariance.constraints.lookahead import expand
from invariance.control.decision_kernel import DELEGATE, NOMINAL, UNCONTROLLABLE
from invariance.control.joint_box import JointLimitBox, JointLimits
from invariance.control.joint_weights import JointLimitWeights
from invariance.control.protocol import CONTACT_DISTANCE, Command, Signal, check_joint_state, nonfinite_inputs
from invariance.control.qp import (
    ClarabelCorrection,
    ClarabelSocp,
    DaqpCorrection,
    OsqpCorrection,
    QPResult,
    QpsolversCorrection,
    SolveStatus,
    analytic_correction,
    relaxed_correction,
    socp_analytic,
)
from invariance.errors import SolverError
from invariance.finite import all_finite
from invariance.objects import ObjectState

if TYPE_CHECKING:  # coal is imported only for whole-body controllers
    from invariance.measures.whole_body import WholeBody

log = logging.getLogger(__name__)
CART, PREP = int(ConstraintKind.CARTESIAN), int(ConstraintKind.PREPARATORY)
_NO_ROWS = np.zeros(0, np.intp)  # the active rows of a nominal step (shared, read-only)
_NO_ROWS.flags.writeable = False
_UNSET = object()  # the joint-limit weights of a step not computed yet (InvarianceController._correct)


class Mode(str, Enum):
    """What the invariance controller did in a step (``code`` is the number recorded)."""

    NOMINAL = "nominal"  # I empty: U = U_nom (5.2.12)
    CORRECTIVE = "corrective"  # the corrective input (5.2.15)
    DANGEROUS_INITIAL = "dangerous_initial"  # the SOCP (5.3.29)
    FALLBACK = "fallback"  # evaluation or every solver failed: brake
    SENSOR_FAULT = "sensor_fault"  # a non-finite measurement: brake of the last finite q̇
    EMERGENCY = "emergency"  # an object at a control point: SOCP away (or brake)

    @property
    def code(self) -> int:
        """The number recorded for the mode: 0 nominal, 1 corrective, 2 dangerous initial state, 3 fallback."""
        return _MODE_CODES[self]


_MODE_CODES = {Mode.NOMINAL: 0, Mode.CORRECTIVE: 1, Mode.DANGEROUS_INITIAL: 2, Mode.FALLBACK: 3,
               Mode.SENSOR_FAULT: 4, Mode.EMERGENCY: 5}


@dataclass
class InvarianceSettings:
    """Settings of :class:`InvarianceController`: solvers, acceleration bounds, SOCP radius, tolerances, gains."""

    solver: str = "daqp"  # daqp | osqp | clarabel | analytic | qpsolvers:<name> (module docstring)
    accel_lower: np.ndarray | float | None = None
    accel_upper: np.ndarray | float | None = None
    use_preparatory: bool = True
    socp_radius: float = 10.0
    socp_solver: str = "analytic"  # analytic | clarabel
    socp_keep_repulsive: bool = True  # the SOCP keeps the enforced repulsive rows (False: (5.3.29) as printed)
    # recovery label hysteresis: a considered preparatory row enters recovery (mode DANGEROUS_INITIAL)
    # when y_p > tol and leaves it when y_p ≤ 0 (the input law itself is continuous, module docstring)
    prep_violation_tol: float = 0.05
    # look-ahead [s] of the preparatory takeover (module docstring, 2.): "auto" = √(π / a_min), the time
    # to turn a joint by π/2 from rest at the smallest acceleration bound (0 without bounds or for
    # U = τ); 0: a preparatory row is considered only while its repulsive row is in I (section 5.3.3)
    prep_horizon: float | str = "auto"
    zero_row_tol: float = 1e-9
    brake_gain: float = 10.0
    dt: float | None = 1e-3  # the control period [s] of the sampled rule; None: (5.2.13)/(5.2.15) as printed
    contact_singular_tol: float = 1e-6  # object at a point: ‖g‖ below this · Σ‖J_v‖ is a singular direction (brake)
    input: str = "acceleration"
    # the joint limits (the controller's ``limits=``) narrow the box of U = q̈ every step to the inputs
    # after which they can still be kept (invariance.control.joint_box); False: the fixed box only
    joint_limits: bool = True
    # with the joint limits: the corrective QP's norm weighted by Chan & Dubey's joint-limit weights
    # (invariance.control.joint_weights), a joint moving toward its position limit expensive; False: ‖U - U_nom‖²
    joint_limit_weights: bool = True
    # True: x from the objects' surfaces (invariance.constraints.clearance): a sphere's radius (a
    # sensed object's grown by the tracker's margin), each link's exact gap in whole-body mode.
    # False (the default): x to the objects' positions, the thesis's point objects. Measured on the
    # approach sweeps (README, issue 13's fifth round): no fewer collisions, more lost on the fresh seeds
    object_size: bool = False
    # True: the sampled-data margin (module docstring, 3.: each row's measured residual of the last held
    # command taken off the next step). False (the default): measured on the random safe starts and the
    # approach sweep (README), it did not leave fewer starts out of the set (seed 7: 6 -> 5 of 1,000;
    # seed 0: 1 -> 2 of 100, by 1.0e-3)
    sampled_margin: bool = False
    # True: steps 2.-5. up to the QP in one compiled call (invariance.control.decision_kernel) for the common
    # states (rows finite, no object at a point, no preparatory row violated); the numpy decision for the
    # rest, for U = τ, without a compiler or a compiled constraint kernel. False: always the numpy decision
    compiled_decision: bool = True


@dataclass
class InvarianceInfo:
    """One step of :class:`InvarianceController` (a :class:`~invariance.control.protocol.StepInfo`).

    ``status``/``detail``: the solve's outcome (``label`` = ``status[:detail]``); ``flags``: every
    degenerate case met; ``active``: indices of the active rows; ``prep_row``: the preparatory row
    of the SOCP (-1 if none); ``y``: all rows' y = h - threshold; ``kind``: their ConstraintKind
    codes; times in seconds."""

    mode: Mode
    solver: str
    status: SolveStatus
    flags: tuple
    active: np.ndarray
    prep_row: int
    solve_time: float
    eval_time: float
    total_time: float
    y: np.ndarray
    u_nom: np.ndarray
    kind: np.ndarray | None = None
    detail: str = ""
    real: np.ndarray | None = None  # the rows of the real objects and joints (False: look-ahead copies); None: all

    @property
    def label(self) -> str:
        """``status`` or ``status:detail`` (for flags and recordings)."""
        return f"{self.status.value}:{self.detail}" if self.detail else self.status.value

    def record(self) -> dict[str, Signal | str | list]:
        """mode code (0 nominal, 1 corrective, 2 dangerous initial state, 3 fallback, 4 sensor
        fault, 5 emergency: an object at a control point), solver,
        status, times, active-row count, flags, and y_r / y_p: the largest y of the repulsive
        (Cartesian) and of the preparatory rows."""
        out: dict = {"mode": float(self.mode.code), "status": self.label, "solver": self.solver,
                     "solve_time": self.solve_time, "eval_time": self.eval_time, "n_active": float(len(self.active)),
                     "flags": list(self.flags)}
        y = np.asarray(self.y, float)
        if self.kind is not None and y.size == len(self.kind):
            real = self.real if self.real is not None and len(self.real) == y.size else np.ones(y.size, bool)
            rep, prep = y[(self.kind == CART) & real], y[(self.kind == PREP) & real]
            out["y_r"] = float(rep.max()) if rep.size else np.nan
            out["y_p"] = float(prep.max()) if prep.size else np.nan
            if not real.all():  # the look-ahead copies' repulsive rows
                ahead = y[(self.kind == CART) & ~real]
                out["y_r_ahead"] = float(ahead.max()) if ahead.size else np.nan
        return out


class InvarianceController:
    """The switching invariance controller (module docstring); implements
    :class:`~invariance.control.protocol.Controller` with joint accelerations (or torques for
    ``settings.input = "torque"``) as its command. ``nominal(q, dq, t)`` gives U_nom.

    Safe commands (module docstring): a non-finite measurement gives
    U = clip(-k_brake q̇_last, lb, ub) (mode SENSOR_FAULT); an object at a control point gives
    U = clip(r g/‖g‖, lb, ub), g = Σ J_vᵀ d (M⁻¹ Σ J_vᵀ d for U = τ), d the last finite unit
    direction from the object to the point (mode EMERGENCY); every solver failing gives
    U = clip(-k_brake q̇, lb, ub) (mode FALLBACK).

    ``body``: whole-body mode (:mod:`invariance.control.whole_body_invariance`): the evaluator's set
    holds the L·K moving points of :func:`~invariance.control.whole_body_invariance.body_points`,
    moved every step to each link's witness point of each object before the rows are evaluated."""

    def __init__(self, evaluator: ConstraintEvaluator, nominal, settings: InvarianceSettings | None = None,
                 body: WholeBody | None = None, limits: JointLimits | None = None):
        self.ev = evaluator
        self.nominal = nominal
        self.s = settings or InvarianceSettings()
        n = evaluator.n
        self.n = n
        lo = -np.inf if self.s.accel_lower is None else self.s.accel_lower
        hi = np.inf if self.s.accel_upper is None else self.s.accel_upper
        self.lb = np.broadcast_to(np.asarray(lo, float), (n,)).copy()
        self.ub = np.broadcast_to(np.asarray(hi, float), (n,)).copy()
        self._lb_tol, self._ub_tol = self.lb - 1e-12, self.ub + 1e-12
        self._lb0, self._ub0 = self.lb, self.ub  # the fixed box (settings; never changed in place)
        self._jbox = None  # the joint limits' box (joint_box.py), per step
        if limits is not None and self.s.joint_limits and self.s.input == "acceleration" and self.s.dt:
            self._jbox = JointLimitBox(self.lb, self.ub, limits.lower, limits.upper, limits.velocity, self.s.dt)
        self._weights = None  # the joint-limit weights of the correction (joint_weights.py)
        if self._jbox is not None and limits is not None and self.s.joint_limit_weights:
            self._weights = JointLimitWeights(limits.lower, limits.upper)
        self._w: Any = None  # this step's joint-limit weights w (None: unweighted; _UNSET: not computed yet)
        self._state: tuple = ()  # this step's (q, q̇), for the weights
        # the box each solver holds: solver -> None (this step's box) or d (the box scaled by d, V = d U); a
        # solver not in it holds an older box. Solvers get the box when they are used (_use), not every step
        self._solver_box: dict[Any, Any] = {}
        self._bounded = bool(np.isfinite(self.lb).any() or np.isfinite(self.ub).any())
        self._finite_box = bool(np.isfinite(self.lb).all() and np.isfinite(self.ub).all())
        self._box_centre(self.lb, self.ub)
        self._prod: tuple | None = None  # (A, A mid, |A| half) of this step (_box_products)
        self._recovering = np.zeros(evaluator.m, bool)  # preparatory rows in recovery (label hysteresis)
        self.prep_horizon = prep_horizon(self.s, self.lb, self.ub)
        self._takeover = np.zeros(evaluator.m, bool)  # preparatory rows taken over early (latch, module docstring)
        if self.s.dt is not None and not (np.isfinite(self.s.dt) and self.s.dt > 0):
            raise SolverError(f"dt must be a positive control period in seconds or None, got {self.s.dt!r}")
        self._masks = None
        self._prep_alone = False  # a preparatory row without a repulsive partner (considered on its own)
        self.use_reference = False  # True: the least-squares multiplier check for one row too (the tests' oracle)
        self._pairs = None  # (rows, point index per row, object index per row), cached
        solver = self.s.solver
        self._osqp = OsqpCorrection(n, evaluator.m, self.lb, self.ub)
        self._clarabel = ClarabelCorrection(n, self.lb, self.ub)  # its solvers are built on first use
        qps: dict[str, Any] = {"osqp": self._osqp, "clarabel": self._clarabel}
        self._qp: OsqpCorrection | ClarabelCorrection | DaqpCorrection | QpsolversCorrection
        if solver in ("osqp", "analytic"):
            self._qp = self._osqp
        elif solver == "clarabel":
            self._qp = self._clarabel
        elif solver == "daqp":
            self._qp = qps["daqp"] = DaqpCorrection(n, self.lb, self.ub)
        elif solver.startswith("qpsolvers:"):
            self._qp = QpsolversCorrection(n, solver.split(":", 1)[1], self.lb, self.ub)
            qps[solver] = self._qp
        else:
            raise SolverError(f"unknown solver {solver!r}: analytic, osqp, daqp, clarabel or qpsolvers:<name>")
        chain = {"analytic": ("analytic", "osqp", "clarabel"), "osqp": ("osqp", "clarabel", "analytic"),
                 "clarabel": ("clarabel", "osqp", "analytic")}.get(solver, (solver, "osqp", "clarabel", "analytic"))
        self._chain = tuple((name, qps.get(name)) for name in chain)  # (name, solver object or None: analytic)
        if self.s.socp_solver not in ("analytic", "clarabel"):
            raise SolverError(f"socp_solver must be 'analytic' or 'clarabel', got {self.s.socp_solver!r}")
        self._socp_cl: ClarabelSocp | None = None  # built on first use (kept while socp_radius is unchanged)
        self._socp_box: ClarabelSocp | None = None  # the same with the ball around the bounds' box
        box = np.maximum(np.abs(self.lb), np.abs(self.ub))
        self._box_radius = float(np.linalg.norm(box)) if np.isfinite(box).all() else None
        self.command = Command.TORQUE if self.s.input == "torque" else Command.ACCELERATION
        self._dq_last = np.zeros(n)  # the last finite q̇ (the brake of a sensor fault)
        self._pred: np.ndarray | None = None  # ŷ⁺ = y + T ẏ(U) of the last step (the sampled-data margin)
        cset = getattr(evaluator, "cset", None)
        self._n_objects = getattr(cset, "n_objects", None)  # the object slots the rows use (extra objects are ignored)
        self._taus = tuple(getattr(cset, "lookahead", ()))  # look-ahead copies of the objects (lookahead.py)
        self._n_real = getattr(cset, "n_real", self._n_objects)  # the real objects among the slots
        self._real = getattr(evaluator, "real", None)  # their rows (and the joints'); None: every row
        self._swept = bool(getattr(cset, "swept", False)) and bool(self._taus)  # copies along the path (lookahead.py)
        self._last_geometry: tuple | None = None  # (point motion, objects) of the last step without contact
        self.body = body  # whole-body mode: the points are moved to the witness points every step
        self._placement = None
        if body is not None:
            from invariance.control.whole_body_invariance import WitnessPlacement

            self._placement = WitnessPlacement(body, evaluator, self._n_objects or 1)
        self._dk = self._decision_kernel()  # the compiled decision (None: the numpy decision)

    def _decision_kernel(self):
        """The compiled decision (:mod:`invariance.control.decision_kernel`) if the settings ask for it
        and it can be built for this evaluator, else None (the numpy decision, :meth:`_decide`)."""
        s = self.s
        if not s.compiled_decision or s.input != "acceleration" or not hasattr(self.ev, "kernel_buffers"):
            return None
        from invariance.control.decision_kernel import DecisionKernel

        try:
            return DecisionKernel(self.ev, dt=s.dt, prep_horizon=self.prep_horizon, prep_tol=s.prep_violation_tol,
                                  zero_tol=s.zero_row_tol, contact_distance=CONTACT_DISTANCE,
                                  use_preparatory=s.use_preparatory, sampled_margin=s.sampled_margin,
                                  bounded=self._bounded, takeover=self._takeover, recovering=self._recovering,
                                  lb=self.lb, ub=self.ub)
        except Exception as exc:  # noqa: BLE001 - no compiler, no kernel: the numpy decision, same results
            log.info("invariance: numpy decision (%s)", exc)
            return None

    # ------------------------------------------------------------------ helpers
    def _set_box(self, lb, ub) -> None:
        """This step's box lb ≤ U ≤ ub (the joint limits' box), for the QP and SOCP solvers too."""
        self.lb, self.ub = lb, ub
        self._lb_tol, self._ub_tol = lb - 1e-12, ub + 1e-12
        self._box_centre(lb, ub)
        self._solver_box.clear()  # every solver gets the new box when it is next used (_use)
        if self._dk is not None:
            self._dk.set_box(lb, ub)

    def _box_centre(self, lb, ub) -> None:
        """The box's centre and half-widths (:meth:`_box_products`; NaN where a bound is infinite, unused then)."""
        with np.errstate(invalid="ignore"):
            self._mid, self._half = 0.5 * (lb + ub), 0.5 * (ub - lb)

    def _slots(self, objects, swept: bool = False):
        """The objects of the constraint set's slots: the real ones and their look-ahead copies
        (:mod:`invariance.constraints.lookahead`; the objects as given without a look-ahead), the
        copies as points or (``swept``: the witness placement's) capsules of their paths."""
        if not self._taus or not objects:
            return objects
        return expand(objects, self._taus, self._n_real or 1, swept=swept)

    def _clearance(self, objects):
        """The clearance radii of this step's rows (None: x to the objects' positions; settings'
        ``object_size``): the witness pairs' gaps in whole-body mode, the spheres' radii otherwise."""
        if not self.s.object_size or not objects or self._n_objects is None:
            return None
        if self._placement is not None:
            return self._placement.clearance()
        return object_radii(objects, max(self._n_objects, 1))

    def _clip(self, u):
        return np.minimum(np.maximum(u, self.lb), self.ub)

    def _brake(self, dq):
        return self._clip(-self.s.brake_gain * np.asarray(dq, float))

    def _in_bounds(self, u) -> bool:
        return bool(((u >= self._lb_tol) & (u <= self._ub_tol)).all())

    def _correct(self, u_nom, A, b, flags) -> QPResult:
        """(5.2.15) along the fallback chain of the module docstring; with this step's joint-limit
        weights W = diag(w) min (U - U_nom)ᵀ W (U - U_nom): by DAQP itself (H = W) when it heads the
        chain, else (and after a failed DAQP solve) the chain in V = W^{1/2} U."""
        w = self._w
        if w is _UNSET:  # (set only when there are weights)
            w = self._w = self._weights.weights(*self._state)  # type: ignore[union-attr]
        if w is None:
            return self._correct_chain(u_nom, A, b, flags, self.lb, self.ub)
        start, infeasible = 0, False
        name, qp = self._chain[0]
        if name == "daqp":
            r = self._use(qp).solve(u_nom, A, b, w=w)
            if r.ok:
                return r
            flags.append(f"{r.solver}_{r.label}")
            start, infeasible = 1, r.status == SolveStatus.INFEASIBLE
        d = np.sqrt(w)
        r = self._correct_chain(d * u_nom, A / d, b, flags, d * self.lb, d * self.ub, d, start, infeasible)
        if r.u is not None:
            r.u = r.u / d
        return r

    def _use(self, solver, d=None, lb=None, ub=None):
        """``solver`` holding this step's box ([lb, ub], scaled by d when given; V = d U)."""
        held = self._solver_box.get(solver, _UNSET)
        if held is not d:  # (a step's weights are a new array: no comparison of values)
            solver.set_bounds(self.lb if lb is None else lb, self.ub if ub is None else ub)
            self._solver_box[solver] = d
        return solver

    def _correct_chain(self, u_nom, A, b, flags, lb, ub, d=None, start=0, infeasible=False) -> QPResult:
        """The chain of :meth:`_correct` from entry ``start`` in the (scaled) input whose box is [lb, ub]
        (U = V / d); ``infeasible``: an earlier solver found the rows infeasible (skip the other QPs)."""
        r = None
        for name, qp in self._chain[start:]:
            if qp is None:  # analytic (5.2.16)
                r = analytic_correction(u_nom, A, b)
                if r.ok and self._in_bounds(r.u if d is None else r.u / d):
                    # (5.2.16) is the QP's solution only if every multiplier is ≥ 0: U = U_nom - Aᵀμ
                    if A.shape[0] == 1 and not self.use_reference:  # one row: μ = -aᵀ(U - U_nom)/aᵀa
                        a = A[0]
                        m1 = -float(a @ (r.u - u_nom)) / float(a @ a)
                        if m1 >= -1e-9 * (1.0 + abs(m1)):
                            return r
                        flags.append("analytic_negative_multiplier")
                        continue
                    mu = -np.linalg.lstsq(A.T, r.u - u_nom, rcond=None)[0]
                    if bool(np.all(mu >= -1e-9 * (1.0 + np.abs(mu).max(initial=0.0)))):
                        return r
                    flags.append("analytic_negative_multiplier")
                    continue
                flags.append("analytic_" + ((r.detail or r.status.value) if not r.ok else "violates_bounds"))
                continue
            if infeasible:
                continue
            r = self._use(qp, d, lb, ub).solve(u_nom, A, b)
            if r.ok:
                return r
            flags.append(f"{r.solver}_{r.label}")
            infeasible = r.status == SolveStatus.INFEASIBLE
        rr = relaxed_correction(u_nom, A, b, lb, ub)
        if rr.u is not None and np.all(np.isfinite(rr.u)) and rr.status in (SolveStatus.SOLVED, SolveStatus.INACCURATE):
            flags.append("infeasible_relaxed")
            if rr.status == SolveStatus.INACCURATE:
                rr.detail = "inaccurate"
            rr.status = SolveStatus.RELAXED
            return rr
        flags.append(f"relaxed_{rr.label}")
        return QPResult(None, rr.status, rr.solver, rr.solve_time, detail=rr.detail)

    # ------------------------------------------------------------------ step
    def step(self, q, dq, objects: Sequence[ObjectState] | None = None, t: float = 0.0):
        """One control step: (U, :class:`InvarianceInfo`). q, dq must have shape (n,)
        (:class:`~invariance.errors.InputShapeError` otherwise); non-finite measurements and an
        object at a control point give the safe commands of the class docstring."""
        t0 = time.perf_counter()
        q, dq = check_joint_state(q, dq, self.n, "InvarianceController.step")
        bad = nonfinite_inputs(q, dq, objects[:self._n_objects] if objects and self._n_objects else objects)
        if bad:
            self._pred = None  # no rows this step: no margin from it
            return self._sensor_fault(dq, bad, t0)
        self._dq_last = dq.copy()
        flags: list[str] = []
        if self._weights is not None:  # W^{1/2} of this step, computed by the first correction that needs it
            self._w, self._state = _UNSET, (q, dq)
        if self._jbox is not None:  # the box the joint limits leave this step (joint_box.py)
            if self._jbox.binds(q, dq):
                lb, ub = self._jbox.bounds(q, dq)
                if not (np.array_equal(lb, self.lb) and np.array_equal(ub, self.ub)):
                    self._set_box(lb, ub)
                if not (np.array_equal(lb, self._lb0) and np.array_equal(ub, self._ub0)):
                    flags.append("joint_limits_bind")
            elif self.lb is not self._lb0:  # back to the fixed box
                self._set_box(self._lb0, self._ub0)
        try:
            # the look-ahead copies' states, where the witnesses or the radii need them (the evaluator writes
            # its own into its buffers; the decision expands only where it needs positions)
            slots = self._slots(objects, self._swept and self._placement is not None) \
                if self._placement is not None or self.s.object_size else objects
            if self._placement is not None:  # whole-body mode: each link's witness points (coal)
                self._placement.place(q, slots)
            ro = self._clearance(slots)  # passed only when there is one (evaluators without it keep working)
            vals = self.ev.evaluate(q, dq, objects, input=self.s.input, **({} if ro is None else {"clearance": ro}))
            if self._dk is not None:  # (built only for U = q̈)
                self._dk.take()  # the rows for the compiled decision, before the nominal controller runs
        except Exception as exc:  # noqa: BLE001 - never raise in the loop
            log.warning("constraint evaluation failed: %s", exc)
            self._pred = None
            u = self._brake(dq)
            return u, InvarianceInfo(Mode.FALLBACK, "none", SolveStatus.ERROR, ("fallback_brake",),
                                     np.zeros(0, int), -1, 0.0, 0.0, time.perf_counter() - t0, np.zeros(0), u,
                                     detail=type(exc).__name__)
        t1 = time.perf_counter()
        u_nom = np.asarray(self.nominal(q, dq, t), float)
        if u_nom.shape != (self.n,) or not all_finite(u_nom):
            flags.append("nominal_nonfinite")
            u_nom = self._brake(dq)
        decide = self._decide if self._dk is None else self._decide_compiled
        u, mode, solver, r_status, active, prow, tsol = decide(vals, u_nom, q, dq, objects, flags)
        if mode != Mode.EMERGENCY:
            self._last_geometry = (vals.motion, tuple(objects) if objects else ())
        if u is None or not all_finite(u):
            flags.append("fallback_brake")
            u, mode = self._brake(dq), Mode.FALLBACK
        status, detail = r_status if isinstance(r_status, tuple) else (r_status, "")
        self._predict(vals, u)
        t2 = time.perf_counter()
        return u, InvarianceInfo(mode, solver, status, tuple(flags), active, prow, tsol, t1 - t0, t2 - t0, vals.y,
                                 u_nom, vals.kind, detail, self._real)

    def _sensor_fault(self, dq, bad, t0):
        """U = clip(-k_brake q̇_last, lb, ub): q̇ if finite, else the last finite q̇ (0 if none)."""
        if "nonfinite_dq" not in bad:
            self._dq_last = dq.copy()
        u = self._brake(self._dq_last)
        y = np.full(self.ev.m, np.nan)  # unknown this step
        return u, InvarianceInfo(Mode.SENSOR_FAULT, "none", SolveStatus.NOT_APPLICABLE, ("nonfinite_input", *bad),
                                 np.zeros(0, int), -1, 0.0, 0.0, time.perf_counter() - t0, y, u, self.ev.kind,
                                 "nonfinite_input")

    def _row_masks(self, kind, partner):
        """Masks of the row kinds and partner indices, cached for the evaluator's (fixed) arrays."""
        c = self._masks
        if c is None or c[0] is not kind or c[1] is not partner:
            is_prep = kind == PREP
            has_prep = bool(is_prep.any())
            c = self._masks = (kind, partner, (is_prep, ~is_prep, kind == CART, has_prep,
                                               np.maximum(partner, 0), partner >= 0, partner < 0))
            self._prep_alone = bool((is_prep & (partner < 0)).any())
        return c[2]

    def _row_pairs(self, rows):
        """(point index, object index) per row (-1 for joint rows), cached for the evaluator's rows."""
        c = self._pairs
        if c is None or c[0] is not rows:
            pts = np.array([r.point for r in rows], dtype=int)
            objs = np.array([r.object for r in rows], dtype=int)
            c = self._pairs = (rows, pts, objs)
        return c[1], c[2]

    def _contacts(self, vals: ConstraintValues, rows_mask, objects) -> np.ndarray:
        """Indices of the rows in ``rows_mask`` (Cartesian or preparatory rows) whose point and
        object are at most CONTACT_DISTANCE apart."""
        none = np.zeros(0, int)
        if not vals.rows or vals.motion is None or not objects:
            return none
        objects = self._slots(objects)  # the rows index the slots (with the look-ahead copies)
        motion: Any = vals.motion
        pos = motion.positions  # (P, 3)
        tol2 = CONTACT_DISTANCE * CONTACT_DISTANCE
        if len(objects) == 1:  # the common case first: is any point at the object at all? (floats: cheapest)
            ox, oy, oz = objects[0].position.tolist()
            if len(pos) <= 4:
                if min((px - ox) ** 2 + (py - oy) ** 2 + (pz - oz) ** 2 for px, py, pz in pos.tolist()) > tol2:
                    return none
            else:  # the same sums, in numpy (no loop over the points)
                x, y_, z = pos[:, 0] - ox, pos[:, 1] - oy, pos[:, 2] - oz
                if float((x * x + y_ * y_ + z * z).min()) > tol2:
                    return none
        pts, objs = self._row_pairs(vals.rows)
        idx = np.flatnonzero(rows_mask)
        o = objs[idx]
        if idx.size == 0 or o.max() >= len(objects):  # fewer objects than the set has: evaluate raised
            return none
        xo = np.array([ob.position for ob in objects])
        x = pos[pts[idx]] - xo[o]
        return idx[np.einsum("ij,ij->i", x, x) <= tol2]

    def _away(self, p: int, o: int) -> np.ndarray:
        """Unit direction from object o to point p of the last step without contact (the
        UNDEFINED rule's (-1, 0, 0) if there is none or it is shorter than CONTACT_DISTANCE)."""
        last = self._last_geometry
        objs = self._slots(list(last[1])) if last is not None and self._taus and last[1] else (last[1] if last else ())
        if last is not None and last[0] is not None and 0 <= o < len(objs):
            x = np.asarray(last[0].positions[p], float) - objs[o].position
            r = float(np.linalg.norm(x))
            if np.isfinite(r) and r > CONTACT_DISTANCE:
                return x / r
        return np.array([-1.0, 0.0, 0.0])

    def _emergency(self, vals: ConstraintValues, rows, q, dq, flags):
        """An object at a control point (rows: the rows of the pairs in contact): the SOCP away."""
        flags.append("object_at_point")
        active = np.asarray(rows, int)
        g = np.zeros(self.n)
        scale = 0.0
        if vals.rows and vals.motion is not None:
            pts, objs = self._row_pairs(vals.rows)
            motion: Any = vals.motion
            Jv = motion.Jv
            seen = set()
            for i in active:
                p, o = int(pts[i]), int(objs[i])
                if p < 0 or (p, o) in seen:
                    continue
                seen.add((p, o))
                g += Jv[p].T @ self._away(p, o)
                scale += float(np.linalg.norm(Jv[p]))
            if self.s.input == "torque" and scale > 0:
                Minv, _ = self.ev.motion.dynamics(q, dq)
                g = Minv @ g
                scale *= float(np.linalg.norm(Minv, 2))
        ng = float(np.linalg.norm(g))
        if scale > 0 and np.isfinite(ng) and ng > self.s.contact_singular_tol * scale:
            u = self._clip(self.s.socp_radius * g / ng)
            return u, Mode.EMERGENCY, "emergency", (SolveStatus.SOLVED, "object_at_point"), active, -1, 0.0
        flags.append("contact_direction_singular")
        return (self._brake(dq), Mode.EMERGENCY, "emergency", (SolveStatus.DEGENERATE, "object_at_point"), active,
                -1, 0.0)

    def _decide_compiled(self, vals: ConstraintValues, u_nom, q, dq, objects, flags):
        """:meth:`_decide` through the compiled decision (:mod:`invariance.control.decision_kernel`): its
        rows go to the QP chain of :meth:`_correct`; a state it does not decide goes to :meth:`_decide`."""
        dk = self._dk
        present = len(objects) if objects else 0
        # with the real objects given (the evaluation checked them) the copies' slots are filled too
        if present and self._taus and self._n_objects:
            present = int(self._n_objects)
        code = dk.decide(u_nom, present, self._pred)
        if code == DELEGATE:
            return self._decide(vals, u_nom, q, dq, objects, flags)
        if dk.flag_bits:
            flags.extend(dk.flags())
        if code == NOMINAL:
            return dk.u.copy(), Mode.NOMINAL, "none", SolveStatus.SOLVED, _NO_ROWS, -1, 0.0
        idx = dk.idx[:dk.n_idx].copy()
        if code == UNCONTROLLABLE:
            return dk.u.copy(), Mode.CORRECTIVE, "none", SolveStatus.UNCONTROLLABLE, idx, -1, 0.0
        k = dk.k
        r = self._correct(u_nom, dk.AI[:k], dk.bI[:k], flags)
        if r.u is not None and all_finite(r.u):
            k2 = dk.recheck(r.u)  # the rows left out that the corrected input would push out
            if k2 >= 0:
                flags.append("rows_added")
                idx = dk.idx[:dk.n_idx].copy()
                r2 = self._correct(u_nom, dk.AI[:k2], dk.bI[:k2], flags)
                if r2.u is not None and all_finite(r2.u):
                    r = r2
        if self._taus and (r.status == SolveStatus.RELAXED or r.status == SolveStatus.INFEASIBLE):
            r = self._real_rows_first(r, vals, idx, dk.c, u_nom, flags)
        return r.u, Mode.CORRECTIVE, r.solver, (r.status, r.detail), idx, -1, r.solve_time

    def _real_rows_first(self, r: QPResult, vals: ConstraintValues, idx, c, u_nom, flags) -> QPResult:
        """A correction relaxed because its rows exclude each other (or failed even relaxed), with rows of
        look-ahead copies among them (:mod:`invariance.constraints.lookahead`): solved once more on the real
        objects' (and the joints') rows of ``idx`` alone, with their rates c; that answer replaces the relaxed one (flag
        ``lookahead_yields``). The copies anticipate, the real rows carry the guarantee: where both
        cannot hold, the copies give way (a copy first seen deep inside the arm would otherwise dominate
        the least-violation QP, its rate -y/T being the largest)."""
        if self._real is None:
            return r
        real = self._real[idx]
        if real.all() or not real.any():
            return r
        keep = idx[real]
        AI, bI = vals.A[keep], vals.b[keep] + c[keep]
        nz = self._nonzero_rows(AI, bI)
        if not nz.any():
            return r
        r2 = self._correct(u_nom, AI[nz], bI[nz], flags)
        if r2.u is None or not all_finite(r2.u):
            return r
        flags.append("lookahead_yields")
        return r2

    def _decide(self, vals: ConstraintValues, u_nom, q, dq, objects, flags):
        """Steps 2.-5. of the module docstring: (U, mode, solver, status, active rows, prep row, solve time).

        One pass in the order of the module docstring, with early exits for the common cases: the
        finiteness check is one Python sum (only a non-finite sum checks the rows one by one), no
        row active and none in recovery returns the nominal input before the rates are formed,
        ẏ_max (the rows within one step's reach) is formed only when a recovery or a violated
        preparatory row needs it, and the re-check of the rows left out is skipped when every row
        is in. (The tests step it in lockstep with the plain numpy version of the same steps it
        replaced, tests/invariance/control/decide_oracle.py, bit for bit.)"""
        y, A, b, kind = vals.y, vals.A, vals.b, vals.kind
        is_prep, not_prep, is_cart, has_prep, p_idx, p_has, p_none = self._row_masks(kind, vals.partner)
        ydot = A.dot(u_nom) - b  # (ndarray.dot: the same BLAS call as @, 0.7 µs less on small arrays)
        # a finite sum means every ẏ and y is finite (a finite ẏ: a finite row of A and a finite b;
        # inf·x and nan propagate); only otherwise (a non-finite entry or an overflow) the rows are
        # checked one by one
        if all_finite(ydot, y):
            use = None
        else:
            use = np.isfinite(y) & np.all(np.isfinite(A), axis=1) & np.isfinite(b)
            if not use.all():
                flags.append("nonfinite_rows")
                # the inputs are finite (checked in step): a non-finite Cartesian row, or a
                # preparatory row of a pair in contact, is an object at (or numerically inside) its
                # point, the most dangerous case; other non-finite rows are dropped
                broken = ~use & is_cart
                if not broken.any() and (~use & is_prep).any():
                    broken[self._contacts(vals, ~use & is_prep, objects)] = True
                if broken.any():
                    return self._emergency(vals, np.flatnonzero(broken), q, dq, flags)
        inside = y >= 0
        danger = inside & is_cart
        if use is not None:
            danger &= use
        if count_nonzero(danger):  # inside a danger region: is an object at its point?
            hit = self._contacts(vals, danger, objects)
            if hit.size:
                return self._emergency(vals, hit, q, dq, flags)
        prep_on = has_prep and self.s.use_preparatory
        if has_prep and not self.s.use_preparatory:
            use = not_prep if use is None else use & not_prep
        dt = self.s.dt
        ye = self._margin(y)  # y + ε, the sampled-data margin (module docstring, 3.)
        if dt:  # the sampled activation: the nominal input would leave the set within one step
            active = ye + dt * ydot >= 0
        else:  # (5.2.13) as printed
            active = inside & (ydot >= 0)
        if use is not None:
            active &= use
        rec = self._recovering
        rec_on = bool(count_nonzero(rec))
        tk_on = prep_on and self.prep_horizon > 0.0 and self._update_takeover(y, ydot, is_cart, is_prep, p_idx,
                                                                               p_has, use)
        if not count_nonzero(active) and not (prep_on and (rec_on or self._prep_alone or tk_on)):
            # no row enforced and none considered (a preparatory row needs its repulsive row in I,
            # or a recovery, or has no partner): U = U_nom (5.2.12), what the steps below give
            if rec_on:
                rec[:] = False
            return self._nominal(u_nom, active, flags)
        # --- the right-hand sides: ẏ_i ≤ c_i (module docstring, the sampled-data rule)
        c = self._rates(ye, A, b, use)
        # --- preparatory rows: considered while their repulsive row is enforced (section 5.3.3)
        prow = -1
        if prep_on:
            prep = is_prep if use is None else use & is_prep
            considered = prep & (p_none | active[p_idx] & p_has)
            if tk_on:
                considered |= self._takeover
            near = None  # the rows some admissible input could push out within one step (when needed)
            if rec_on:  # recovery lasts until y_p ≤ 0 or the repulsive row is out of one step's reach, ...
                near = (y + dt * self._max_rates(A, b) >= 0) if dt else active
                rec &= prep & (y > 0) & (p_none | near[p_idx] & p_has)
            rec |= considered & (y > self.s.prep_violation_tol)  # ... and starts at y_p > tol (hysteresis)
            considered |= rec
            active = (active & not_prep) | considered
            # --- dangerous initial state (5.3.29): y_p > 0 is restored as fast as the enforced
            # repulsive rows and the bounds allow, c_p = max(-y_p/dt, ẏ*_p)
            viol = considered & (y > 0)
            if count_nonzero(viol):
                if dt:  # every repulsive row some admissible input could push out within one step
                    if near is None:
                        near = y + dt * self._max_rates(A, b) >= 0
                    active |= is_cart & near & (True if use is None else use)
                    # a repulsive row no admissible input holds (rate capped by the bounds: it has
                    # lost its authority, e.g. A_r ≈ 0 along a singular direction) is left to the
                    # preparatory rows (section 5.3.3): kept neither in the SOCP nor in the QP
                    lost = active & is_cart & (c > -ye / dt)
                    if lost.any():
                        flags.append("repulsive_rows_lost")
                        active &= ~lost
                rep = active & is_cart
                for i in np.flatnonzero(viol):
                    if vals.prep_repeated[i]:
                        flags.append("lambda1_repeated")
                    best = self._socp_rate(A[i], b[i], A[rep], b[rep] + c[rep], flags)
                    if best > 0:
                        flags.append("prep_rise_unavoidable")  # no admissible input lowers h_p now
                    best += 0.5 * abs(best)  # half the best rate: the QP keeps an interior point
                    c[i] = max(c[i], best) if dt else best  # dt None: -y_p/dt = -inf
            if count_nonzero(rec):
                prow = int(np.flatnonzero(rec)[np.argmax(y[rec])])
        elif rec_on:
            rec[:] = False
        if not prep_on and count_nonzero(self._takeover):
            self._takeover[:] = False
        idx = active.nonzero()[0]
        mode_on = Mode.DANGEROUS_INITIAL if prow >= 0 else Mode.CORRECTIVE
        if idx.size == 0:
            return self._nominal(u_nom, active, flags)
        if dt and count_nonzero(active & inside & (c > 0)):
            flags.append("rate_capped_by_bounds")  # no admissible input holds a row that is out: it rises
        AI, bI = A.take(idx, axis=0), (b + c).take(idx)  # ẏ = A U - b ≤ c  ⇔  A U ≤ b + c
        nz = self._nonzero_rows(AI, bI)
        k = int(count_nonzero(nz))
        if k < nz.size:
            flags.append("zero_rows")
            if k == 0:
                u = self._clip(u_nom)
                return u, mode_on, "none", SolveStatus.UNCONTROLLABLE, idx, prow, 0.0
            AI, bI = AI[nz], bI[nz]
        if k > self.n:
            flags.append("more_active_than_dof")
        r = self._correct(u_nom, AI, bI, flags)
        if dt and idx.size < len(y) and r.u is not None and np.isfinite(r.u).all():
            # the rows left out because U_nom kept them: does the corrected input push one out?
            out = ~active & (ye + dt * (A.dot(r.u) - b) > 0)
            if use is not None:
                out &= use
            if prep_on:
                out &= ~is_prep | considered
            elif has_prep:
                out &= not_prep
            if count_nonzero(out):
                flags.append("rows_added")
                active |= out
                idx = np.flatnonzero(active)
                AI, bI = A[idx], b[idx] + c[idx]
                keep = self._nonzero_rows(AI, bI)
                r2 = self._correct(u_nom, AI[keep], bI[keep], flags)
                if r2.u is not None and np.isfinite(r2.u).all():
                    r = r2
        if self._taus and (r.status == SolveStatus.RELAXED or r.status == SolveStatus.INFEASIBLE):
            r = self._real_rows_first(r, vals, idx, c, u_nom, flags)
        return r.u, mode_on, r.solver, (r.status, r.detail), idx, prow, r.solve_time

    def _predict(self, vals: ConstraintValues, u) -> None:
        """Keep ŷ⁺ = y + T ẏ(U) of this step's command (the sampled-data margin, module docstring 3.)."""
        dt = self.s.dt
        if dt and self.s.sampled_margin and len(vals.y) and u is not None:
            with np.errstate(invalid="ignore", over="ignore"):
                self._pred = vals.y + dt * (vals.A.dot(u) - vals.b)
        else:
            self._pred = None

    def _margin(self, y) -> np.ndarray:
        """y + ε, ε = max(0, y - ŷ⁻) the residual the last step's held command left (module docstring 3.);
        y itself before the first step, without dt, or where the prediction is not finite."""
        pred = self._pred
        if pred is None or pred.shape != y.shape:
            return y
        eps = y - pred
        if not all_finite(eps):
            eps = np.where(np.isfinite(eps), eps, 0.0)
        if not count_nonzero(eps > 0.0):
            return y
        return y + np.maximum(eps, 0.0)

    def _nonzero_rows(self, AI, bI) -> np.ndarray:
        """The rows U can influence: ‖A_i‖ > zero_row_tol (1 + |b_i + c_i|) (Fig. 1.2; ‖A_i‖ as np.linalg.norm)."""
        return np.sqrt(np.add.reduce(AI * AI, axis=1)) > self.s.zero_row_tol * (1.0 + np.abs(bI))

    def _nominal(self, u_nom, active, flags):
        """U = clip(U_nom) with no row enforced (5.2.12); flag ``nominal_clipped`` if the bounds cut it."""
        u = self._clip(u_nom)
        if count_nonzero(u != u_nom):
            flags.append("nominal_clipped")
        return u, Mode.NOMINAL, "none", SolveStatus.SOLVED, active.nonzero()[0], -1, 0.0

    def _update_takeover(self, y, ydot, is_cart, is_prep, p_idx, p_has, use) -> bool:
        """The preparatory takeover of the module docstring (2.), a latch per preparatory row p with a
        repulsive partner r: in when y_r + H max(ẏ_r(U_nom), 0) ≥ 0, kept while y_p > 0 and
        y_r + 2H max(ẏ_r(U_nom), 0) ≥ 0 (the hysteresis: the recovery's own motion lowers ẏ_r, which
        would otherwise switch the row off and on every few steps). Whether any row is taken over."""
        H = self.prep_horizon
        tk = self._takeover
        lead = H * np.maximum(ydot, 0.0)
        reach = y + lead  # y_r + H max(ẏ_r, 0)
        enter = is_cart & (reach >= 0)
        if use is not None:
            enter &= use
        tk_on = count_nonzero(tk)
        if not tk_on and not count_nonzero(enter):  # the common case: no repulsive row within reach
            return False
        prep = is_prep & p_has
        if use is not None:
            prep = prep & use
        if tk_on:
            stay = is_cart & (reach + lead >= 0)  # y_r + 2H max(ẏ_r, 0) ≥ 0
            if use is not None:
                stay &= use
            tk &= prep & (y > 0) & stay[p_idx]
        tk |= prep & enter[p_idx]
        return bool(count_nonzero(tk))

    def _box_products(self, A, use):
        """(A, A mid, |A| half) of the box lb ≤ U ≤ ub (mid = (lb + ub)/2, half = (ub - lb)/2) when the
        bounds are finite and every row is (``use`` None), else None: then the extremes of A_i U over
        the box are A_i mid ∓ |A_i| half (two matrix-vector products, no (m, n) temporaries); kept for
        :meth:`_max_rates` of the same A."""
        if not self._finite_box or use is not None:
            self._prod = None
            return None
        self._prod = (A, A.dot(self._mid), np.abs(A).dot(self._half))  # finite · finite: no invalid value
        return self._prod

    def _max_rates(self, A, b) -> np.ndarray:
        """ẏ_max,i = max over lb ≤ U ≤ ub of A_i U - b_i (inf without bounds)."""
        prod = self._prod
        if prod is not None and prod[0] is A:  # finite bounds, finite rows: the products of _rates
            hi = prod[1] + prod[2] - b
            return np.where(np.isnan(hi), np.inf, hi)
        with np.errstate(invalid="ignore", over="ignore"):
            hi = np.where(A > 0, A * self.ub, np.where(A < 0, A * self.lb, 0.0)).sum(axis=1) - b
        return np.where(np.isnan(hi), np.inf, hi)

    def _rates(self, y, A, b, use) -> np.ndarray:
        """c of ẏ_i ≤ c_i: max(-y_i/dt, ẏ_min,i), ẏ_min,i = min over lb ≤ U ≤ ub of A_i U - b_i
        (0 instead of -y/dt when dt is None)."""
        dt = self.s.dt
        c = y / -dt if dt else np.zeros_like(y)  # = -y/dt exactly (IEEE negation), one operation
        if self._bounded:
            prod = self._box_products(A, use)
            if prod is not None:
                lo = prod[1] - prod[2] - b
                if not all_finite(lo):  # an overflow (finite rows and bounds otherwise)
                    lo = np.where(np.isfinite(lo), lo, -np.inf)
            else:
                with np.errstate(invalid="ignore", over="ignore"):
                    lo = np.where(A > 0, A * self.lb, np.where(A < 0, A * self.ub, 0.0)).sum(axis=1) - b
                lo = np.where(np.isfinite(lo), lo, -np.inf)
            c = np.maximum(c, lo)
        if use is not None:
            c = np.where(use, c, 0.0)
        return c

    def _socp_rate(self, a, bp, G, h, flags) -> float:
        """ẏ*_p = min A_p U - b_p over ‖U‖ ≤ r, lb ≤ U ≤ ub and G U ≤ h (the enforced repulsive
        rows; (5.3.29) with them kept): Clarabel; without the rows if they and the ball exclude
        each other; analytic (5.3.30) clipped to the bounds as the last resort (then an upper
        estimate: the QP is relaxed if it is not reachable)."""
        s = self.s
        keep = s.socp_keep_repulsive and G is not None and len(G)
        if s.socp_solver == "clarabel" or keep:
            if self._socp_cl is None or self._socp_cl.r != float(s.socp_radius):
                self._socp_cl = ClarabelSocp(self.n, s.socp_radius, self.lb, self.ub)
            r = self._use(self._socp_cl).solve(a, G if keep else None, h if keep else None)
            if self._socp_usable(r, G if keep else None, h if keep else None):
                return float(a @ r.u - bp)
            flags.append(f"{r.solver}_{r.label}")
            if keep and self._box_radius is not None:
                # the rows need more than the ball ‖U‖ ≤ r gives: the ball around the box instead
                # (each row alone is feasible within the bounds by the choice of c_j)
                if self._socp_box is None:
                    self._socp_box = ClarabelSocp(self.n, self._box_radius, self.lb, self.ub)
                rb = self._use(self._socp_box).solve(a, G, h)
                if rb.u is not None and (rb.ok or rb.status == SolveStatus.INACCURATE) and bool(
                        np.all(G @ rb.u - h <= 1e-6)):
                    flags.append("socp_ball_widened")
                    # never asked faster than (5.3.29) itself, -r‖A_p‖ - b_p: the ball r bounds the effort
                    return max(float(a @ rb.u - bp), -float(s.socp_radius) * float(np.linalg.norm(a)) - bp)
                flags.append(f"{rb.solver}_box_{rb.label}")
            if keep:
                flags.append("socp_repulsive_rows_dropped")
                r = self._use(self._socp_cl).solve(a)
                if self._socp_usable(r):
                    return float(a @ r.u - bp)
                flags.append(f"{r.solver}_{r.label}")
        r = socp_analytic(a, s.socp_radius)
        u = self._clip(r.u) if r.u is not None else np.zeros(self.n)
        return float(a @ u - bp)

    def _socp_usable(self, r: QPResult, G=None, h=None) -> bool:
        """SOLVED, or Clarabel's INACCURATE whose solution verifies (‖U‖ ≤ r, bounds, G U ≤ h to 1e-6)."""
        if r.ok:
            return True
        if r.status != SolveStatus.INACCURATE or r.u is None or not np.isfinite(r.u).all():
            return False
        u, tol = r.u, 1e-6
        ok = bool(np.linalg.norm(u) <= self.s.socp_radius * (1 + tol)) and bool(
            ((u >= self.lb - tol) & (u <= self.ub + tol)).all())
        if ok and G is not None and len(G):
            ok = bool(np.all(G @ u - h <= tol))
        return ok


def prep_horizon(settings: InvarianceSettings, lb: np.ndarray, ub: np.ndarray) -> float:
    """The look-ahead H [s] of the preparatory takeover (module docstring, 2.) from ``settings.prep_horizon``.

    A number: that many seconds (≥ 0, finite). ``"auto"``: H = √(π / a_min), a_min = min_j min(-lb_j, ub_j)
    the smallest acceleration every joint has in both directions, the time a joint needs to turn by
    π/2 from rest (½ a_min H² = π/2; π/2 is the largest angle between u1 and u_tar that h_p (5.3.23)
    measures; a joint without finite bounds does not count); 0 (the thesis's rule) when no joint has
    finite bounds (the recovery is then not limited by them), when a joint cannot accelerate both ways
    (a_min ≤ 0) or when the input is a torque (the bounds are no accelerations). Anything else raises
    :class:`~invariance.errors.SolverError`."""
    h = settings.prep_horizon
    if isinstance(h, str):
        if h != "auto":
            raise SolverError(f"prep_horizon must be 'auto' or a non-negative number of seconds, got {h!r}")
        if settings.input == "torque":
            return 0.0
        a = float(np.min(np.minimum(-np.asarray(lb, float), np.asarray(ub, float)), initial=np.inf))
        if not (np.isfinite(a) and a > 0.0):
            return 0.0
        return float(np.sqrt(np.pi / a))
    if isinstance(h, bool) or not isinstance(h, (int, float)) or not (np.isfinite(h) and h >= 0.0):
        raise SolverError(f"prep_horizon must be 'auto' or a non-negative number of seconds, got {h!r}")
    return float(h)
