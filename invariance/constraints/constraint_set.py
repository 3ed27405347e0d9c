"""All constraints of all control points and objects of one robot, evaluated in one compiled call.

A :class:`ConstraintSet` assigns constraints to (control point, object) pairs: a Cartesian or
preparatory constraint gets one pair per point and object it applies to, a joint constraint one
instance. :meth:`ConstraintSet.build` groups pairs by constraint, maps each constraint's pair
function over its pairs (CasADi ``map``), stacks everything into one CasADi Function with one
packed input and one packed output, and compiles it (:mod:`invariance.codegen.compiler`, cached on disk
by a hash of the generated code, i.e. keyed by the constraint set and its sizes).

**Object size**: ``evaluate(clearance=)`` takes x from the objects' surfaces
(:mod:`invariance.constraints.clearance`).

Per control step (:meth:`ConstraintEvaluator.evaluate`): one Pinocchio pass for the points
(:mod:`invariance.measures.point_motion`), the major eigen-pair and its time derivative for points with a
preparatory constraint (:mod:`invariance.measures.eigen_rates`, A.3 along Ȧ), packing into the input
buffer, one compiled call, and for U = τ the conversion (5.1.9)

    A_τ = A M⁻¹,   b_τ = b + A M⁻¹ (c + g).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass
from typing import Sequence

import casadi as ca
import numpy as np
import pinocchio as pin

from invariance.codegen.compiler import CompiledFunction
from invariance.constraints.clearance import SURFACE_FLOOR
from invariance.constraints.design import CartesianConstraint, Constraint, ConstraintKind, JointConstraint
from invariance.constraints.lookahead import DEFAULT_SWEPT, copies, fill_copies, lookahead_times, segment, tube_function
from invariance.constraints.preparatory import PreparatoryConstraint
from invariance.errors import (
    ConfigurationError,
    ConstraintError,
    ConstraintTypeError,
    ControlPointNotFound,
    IndexOutOfRange,
    InputShapeError,
    UnknownParameterError,
)
from invariance.measures.control_points import ControlPoint, ControlPointSet
from invariance.measures.eigen_rates import inverse_mass_rate, major_axis_rates
from invariance.measures.point_motion import PointMotion, PointMotionState
from invariance.objects import ObjectState, stack

log = logging.getLogger(__name__)


FAR_AWAY = 1e6  # [m] where absent objects are put: their rows are inactive, their values finite


def object_arrays(objects: Sequence[ObjectState] | None, K: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Positions, velocities, accelerations (K, 3) of the first K objects; none given: far away."""
    if not objects:
        far = np.full((K, 3), FAR_AWAY)
        return far, np.zeros((K, 3)), np.zeros((K, 3))
    if len(objects) < K:
        raise InputShapeError("objects", f"at least {K} object states (the constraint set has {K} objects)",
                              f"{len(objects)}", "ConstraintEvaluator.evaluate")
    return stack(objects[:K])


@dataclass
class _Entry:
    constraint: Constraint
    points: np.ndarray  # (N,) point index per pair (Cartesian/preparatory)
    objects: np.ndarray  # (N,) object index per pair
    params: np.ndarray  # (N, n_params_total) parameter values per pair


@dataclass(frozen=True)
class RowInfo:
    """What one row of y, A, b is: its constraint, kind, point, object and row within the constraint."""

    constraint: str
    kind: ConstraintKind
    point: int  # -1 for joint constraints
    object: int  # -1 for joint constraints
    row: int  # row within a vector-valued joint constraint


@dataclass
class ConstraintValues:
    """y (m,), A (m, n), b (m,) of ẏ = A U - b; row metadata; manipulability status.

    kind (m,) the rows' :class:`~invariance.constraints.design.ConstraintKind` codes; partner (m,) for a
    preparatory row the index of the repulsive row of the same point and object (-1 otherwise);
    prep_repeated (m,) True where λ1 is repeated (u1 not unique) for a preparatory row; input is
    "acceleration" or "torque".
    """

    y: np.ndarray
    A: np.ndarray
    b: np.ndarray
    kind: np.ndarray
    partner: np.ndarray
    rows: tuple
    prep_repeated: np.ndarray
    input: str = "acceleration"
    motion: object = None

    def ydot(self, U: np.ndarray) -> np.ndarray:
        """ẏ = A U - b (5.1.9)-(5.1.10) for the input U."""
        return self.A @ U - self.b


class ConstraintSet:
    """Assignment of constraints to control points and objects of one robot model."""

    def __init__(self, model, points: Sequence[ControlPoint], n_objects: int = 1, lookahead=(), swept=None):
        """``n_objects`` real objects; ``lookahead``: times τ [s] at which every object's predicted copy
        gets the same rows (:mod:`invariance.constraints.lookahead`). ``n_objects`` is then the number of
        object *slots*, K (1 + L) (``n_real``: K); the rows of :meth:`add` with ``objects=`` include the
        copies of the objects selected, explicit ``pairs=`` name slots."""
        self.model = model
        self.points = tuple(points)
        self.n = model.nv
        self.lookahead = lookahead_times(lookahead)
        self.n_real = int(n_objects)
        self.n_objects = self.n_real * (1 + len(self.lookahead))
        self.swept = DEFAULT_SWEPT if swept is None else bool(swept)
        self.entries: list[_Entry] = []
        ControlPointSet(model, self.points)  # validates the points now

    def _index(self, which, names, count, what) -> np.ndarray:
        if which is None or (isinstance(which, str) and which == "all"):
            return np.arange(count)
        out = []
        for w in np.atleast_1d(which):
            if isinstance(w, (str, np.str_)):
                if w not in names:
                    raise ControlPointNotFound(str(w), names)
                out.append(names.index(w))
            else:
                if not 0 <= int(w) < count:
                    raise IndexOutOfRange(w, count, what)
                out.append(int(w))
        return np.array(out, dtype=int)

    def add(self, constraint: Constraint, points=None, objects=None, pairs=None) -> "ConstraintSet":
        """Apply ``constraint`` to the given points (indices or names, default all) and objects (every
        point with every object), or to the explicit (point, object) ``pairs`` (a sequence of index
        pairs: e.g. each moving point of a whole-body set against its own object only)."""
        if any(e.constraint.name == constraint.name for e in self.entries):
            raise ConstraintError(f"a constraint named {constraint.name!r} is already in the set")
        if isinstance(constraint, JointConstraint):
            if constraint.n != self.n:
                raise ConstraintError(f"{constraint.name}: built for {constraint.n} joints, robot has {self.n}")
            self.entries.append(_Entry(constraint, np.array([-1]), np.array([-1]), constraint.defaults[None].copy()))
            return self
        if not isinstance(constraint, (CartesianConstraint, PreparatoryConstraint)):
            raise ConstraintTypeError(f"unsupported constraint type {type(constraint).__name__}")
        names = [p.name for p in self.points]
        if pairs is not None:
            if points is not None or objects is not None:
                raise ConstraintError(f"{constraint.name}: give pairs= or points=/objects=, not both")
            pp = np.asarray(pairs, dtype=int).reshape(-1, 2)
            if len(pp) == 0:
                raise ConstraintError(f"{constraint.name}: pairs= is empty")
            P = self._index(pp[:, 0], names, len(self.points), "control point")
            O = self._index(pp[:, 1], [], self.n_objects, "object")
        else:
            pi = self._index(points, names, len(self.points), "control point")
            oi = self._index(objects, [], self.n_real, "object")
            if self.lookahead:  # the selected objects' copies too (lookahead.copies)
                oi = np.array(copies(oi, self.lookahead, self.n_real), dtype=int)
            P, O = np.meshgrid(pi, oi, indexing="ij")
            P, O = P.ravel(), O.ravel()
        if isinstance(constraint, PreparatoryConstraint):
            rep = [e for e in self.entries if e.constraint is constraint.repulsive]
            prep_defaults = np.r_[constraint.repulsive.defaults, constraint.defaults]
            params = np.tile(prep_defaults, (len(P), 1))
            self._prep_link = getattr(self, "_prep_link", {})
            self._prep_link[constraint.name] = rep[0].constraint.name if rep else None
        else:
            params = np.tile(constraint.defaults, (len(P), 1))
        self.entries.append(_Entry(constraint, P, O, params))
        return self

    def set_param(self, constraint: str, **values) -> None:
        """Change parameters of one constraint (no rebuild, no recompile): a scalar sets the value for all
        its pairs, an array (N,) one value per pair in the order of :meth:`add` (e.g. λ_tar per link).
        The other parameters keep their values.

        Parameters of a repulsive constraint also update the preparatory constraints built on it."""
        for e in self.entries:
            c = e.constraint
            if c.name == constraint:
                if isinstance(c, PreparatoryConstraint):
                    _replace(e.params, c.repulsive.n_params, c.param_names, values, c.name)
                else:
                    _replace(e.params, 0, c.param_names, values, c.name)
            elif isinstance(c, PreparatoryConstraint) and c.repulsive.name == constraint:
                _replace(e.params, 0, c.repulsive.param_names, values, c.name)
        for ev in getattr(self, "_evaluators", []):
            ev.refresh_params()

    def build(self, compile: bool = True, kernel: bool = True) -> "ConstraintEvaluator":
        """A :class:`ConstraintEvaluator` of this set (compiled unless ``compile=False``); later parameter
        changes reach it."""
        ev = ConstraintEvaluator(self, compile=compile, kernel=kernel)
        self._evaluators = getattr(self, "_evaluators", []) + [ev]
        return ev


def _replace(params: np.ndarray, offset: int, names, values, owner: str) -> None:
    """Write ``values`` (name -> scalar, or one value per pair) into the columns offset + index(name) of
    ``params`` (N, ·) in place; unknown names raise UnknownParameterError, a wrong count ConstraintError."""
    for k in values:
        if k not in names:
            raise UnknownParameterError(k, names)
    for k, v in values.items():
        a = np.asarray(v, dtype=float)
        if a.ndim > 1 or (a.ndim == 1 and a.size != len(params)):
            raise ConstraintError(f"{owner}: {k} has {a.size} values for {len(params)} pairs; give one value "
                                  "or one per pair")
        params[:, offset + names.index(k)] = a


class _LazyMotion:
    """The :class:`PointMotionState` of one evaluation, built from the kernel output on first use."""

    __slots__ = ("_out", "_layout", "_state")

    def __init__(self, out, layout):
        self._out, self._layout, self._state = out, layout, None

    def __getattr__(self, name):
        if name.startswith("_"):  # the attribute protocol (copy, pickle), not an input error
            raise AttributeError(name)
        if name == "positions" and self._state is None:  # alone (the controllers' contact check)
            a, b, shape = self._layout[0]
            return self._out[a:b].reshape(shape)
        if self._state is None:
            o = self._out
            p, v, Jv, Jdv, Jdq, R = (o[a:b].reshape(shape) for a, b, shape in self._layout)
            self._state = PointMotionState(positions=p, velocities=v, Jv=Jv, Jdot_v=Jdv, Jdot_dq=Jdq, rotations=R)
        return getattr(self._state, name)


class ConstraintEvaluator:
    """Compiled evaluation of a :class:`ConstraintSet` (see module docstring).

    By default the point motion, the manipulability matrices, their eigen-pairs and eigen-rates are
    compiled too (:class:`~invariance.constraints.constraint_kernel.ConstraintKernel`: one call for all
    rows); ``path`` says which evaluation is
    used: ``"kernel"`` or, if the symbolic kinematics cannot be built for the model, ``"pairs"``
    (Pinocchio + numpy point motion packed into the mapped pair functions).
    """

    def __init__(self, cset: ConstraintSet, compile: bool = True, kernel: bool = True):
        self.cset = cset
        n = cset.n
        self.n = n
        self.motion = PointMotion(cset.model, cset.points)
        off, self._layout = 0, []
        rows, kinds = [], []
        for e in cset.entries:
            c = e.constraint
            d, N = c.input_size(n), len(e.points)
            self._layout.append((e, off, d, N))
            off += d * N
            for k in range(N):
                for r in range(c.n_out):
                    rows.append(RowInfo(c.name, c.kind, int(e.points[k]), int(e.objects[k]), r))
                    kinds.append(int(c.kind))
        self.rows = tuple(rows)
        self.kind = np.array(kinds, dtype=int)
        self.m = len(rows)
        self.partner = self._partners()
        # rows of the real objects and joints (False: a look-ahead copy's, invariance.constraints.lookahead)
        self.real = np.array([r.object < max(cset.n_real, 1) for r in rows], dtype=bool)
        self._taus = cset.lookahead
        self._K_real = max(cset.n_real, 1) if cset.lookahead else max(cset.n_objects, 1)  # objects given per step
        self._kernel = None
        self._ro_set = False  # clearance radii written into the kernel's buffer (reset to 0 when dropped)
        self._P, self._K = len(cset.points), max(cset.n_objects, 1)
        if kernel:
            from invariance.constraints.constraint_kernel import ConstraintKernel

            try:
                self._kernel = ConstraintKernel(cset, self._layout, self.m, compile=compile)
            except ValueError as exc:  # e.g. a joint type the symbolic kinematics do not describe
                log.warning("invariance: no constraint kernel for %s (%s); using Pinocchio + numpy point "
                            "motion", cset.model.name, exc)
        if self._kernel is not None:
            self.path = "kernel"
            self.compiled = self._kernel.compiled
            self.function = self._kernel.function
            self._mn = self.m * (n + 2)
            if self._kernel.dynamic:
                self._mdata = cset.model.createData()
        else:
            self.path = "pairs"
            self._build_pairs(compile)
        self.refresh_params()

    def _build_pairs(self, compile: bool) -> None:
        cset, n = self.cset, self.n
        zs = ca.MX.sym("z", sum(d * N for (_, _, d, N) in self._layout))
        outs = []
        for (e, off, d, N) in self._layout:
            f = e.constraint.pair_function(n)
            fN = f.map(N) if N > 1 else f
            outs.append(ca.reshape(fN(ca.reshape(zs[off:off + d * N], d, N)), -1, 1))
        F = ca.Function("constraint_step", [zs], [ca.densify(ca.vertcat(*outs))])
        self.function = F
        self.compiled = CompiledFunction(F, compile=compile)
        views = self.compiled.input_views([(k, d * N) for k, (_, _, d, N) in enumerate(self._layout)])
        self._views = [views[k].reshape(N, d) for k, (_, _, d, N) in enumerate(self._layout)]
        # points that need a manipulability state, per weight
        self._prep_points: dict[str, set[int]] = {}
        for e in cset.entries:
            if isinstance(e.constraint, PreparatoryConstraint):
                self._prep_points.setdefault(e.constraint.weight, set()).update(int(p) for p in e.points)
        self._manip = {}
        for w, point_set in self._prep_points.items():
            pts = np.array(sorted(point_set), dtype=int)
            slot = -np.ones(len(cset.points), dtype=int)
            slot[pts] = np.arange(len(pts))
            self._manip[w] = (pts, slot)
        if "dynamic" in self._manip:
            self._mdata = cset.model.createData()
        # swept copies (lookahead.tube_function): per entry, its copy pairs, their real objects and τ
        self._tubes: list = []
        Kr = max(int(cset.n_real), 1)
        tube = tube_function(n) if cset.lookahead and cset.swept else None
        for e in cset.entries:
            ci = np.flatnonzero(e.objects >= Kr) if tube is not None and e.objects[0] >= 0 else np.zeros(0, int)
            if len(ci) == 0:
                self._tubes.append(None)
                continue
            tau = np.array([cset.lookahead[o // Kr - 1] for o in e.objects[ci]])[:, None]
            assert tube is not None  # ci is empty without it
            self._tubes.append((ci, e.objects[ci] % Kr, tau, tube.map(len(ci)) if len(ci) > 1 else tube))

    def _partners(self) -> np.ndarray:
        index = {(r.constraint, r.point, r.object): i for i, r in enumerate(self.rows)
                 if r.kind == ConstraintKind.CARTESIAN}
        link = getattr(self.cset, "_prep_link", {})
        out = -np.ones(self.m, dtype=int)
        for i, r in enumerate(self.rows):
            if r.kind == ConstraintKind.PREPARATORY and link.get(r.constraint):
                out[i] = index.get((link[r.constraint], r.point, r.object), -1)
        return out

    def refresh_params(self) -> None:
        """Copy the parameter values of the set into the input buffer."""
        if self._kernel is not None:
            for (e, *_), V in zip(self._layout, self._kernel.params):
                V[...] = e.params
            return
        for (e, _, d, N), V in zip(self._layout, self._views):
            c = e.constraint
            if isinstance(c, JointConstraint):
                V[:, 2 * self.n:] = e.params
            elif isinstance(c, PreparatoryConstraint):
                o = 9 + 3 * self.n
                V[:, o:o + c.n_params_total] = e.params
            else:
                V[:, 9 + 3 * self.n:] = e.params

    def set_local_positions(self, local: np.ndarray) -> None:
        """Move the control points on their links: ``local`` (P, 3) in the frames of their parent joints
        (the moving control points of whole-body mode, :mod:`invariance.control.whole_body_invariance`,
        placed anew every step). Parent joints and supports stay; the compiled kernel reads p_loc from
        its input buffer (no rebuild), the numpy path from its point set."""
        self.motion.cps.set_local_positions(local)  # checks the shape (ControlPointError)
        if self._kernel is not None:
            self._kernel.local[...] = local

    def kernel_buffers(self) -> tuple[np.ndarray, np.ndarray] | None:
        """(output, object positions) of the compiled kernel's own buffers, None on the "pairs" path.
        The output vector holds the last :meth:`evaluate`'s rows [y | A | b] (m, n + 2) row-major from
        its start and the points' positions (P, 3) from m (n + 3); the object positions (K, 3) are the
        ones that evaluation used. Both are overwritten in place by the next evaluation: a consumer
        (the compiled decision, :mod:`invariance.control.decision_kernel`) copies them right after it."""
        if self._kernel is None:
            return None
        return self._kernel.compiled.output_buffer, self._kernel.xo

    def evaluate(self, q, dq, objects: Sequence[ObjectState] | None = None,
                 input: str = "acceleration", clearance=None) -> ConstraintValues:
        """y, A, b of all rows at (q, q̇) for U = q̈ (5.1.10) or U = τ (5.1.9).

        q, q̇ must have shape (n,) (:class:`~invariance.errors.InputShapeError` otherwise, never
        broadcast). ``objects``: the states of the set's objects (at least ``n_objects``; extra ones are
        ignored; a set with a look-ahead takes the K real objects and appends their copies,
        :func:`~invariance.constraints.lookahead.expand`); None or empty puts them far away (their rows inactive).
        ``clearance``: None (x to the
        objects' positions) or the clearance radii r [m], (K,) per object (e.g.
        :func:`~invariance.constraints.clearance.object_radii`) or (P, K) per (point, object): x from the
        objects' surfaces (:mod:`invariance.constraints.clearance`)."""
        if input != "acceleration" and input != "torque":
            raise ConfigurationError(f"input must be 'acceleration' or 'torque', got {input!r}")
        n = self.n
        sq = q.shape if type(q) is np.ndarray else np.shape(q)
        sdq = dq.shape if type(dq) is np.ndarray else np.shape(dq)
        if sq != (n,) or sdq != (n,):  # never broadcast (a scalar or (n, 1) would be, silently)
            bad = "q" if sq != (n,) else "dq"
            raise InputShapeError(bad, (n,), sq if bad == "q" else sdq, "ConstraintEvaluator.evaluate")
        ro = self._clearance(clearance)
        if self._kernel is None:
            return self._evaluate_pairs(q, dq, objects, input, ro)
        k, m = self._kernel, self.m
        if ro is not None or self._ro_set:
            k.ro[...] = 0.0 if ro is None else ro
            self._ro_set = ro is not None
        k.q[:] = q
        k.dq[:] = dq
        if k.dynamic:
            model, data = self.cset.model, self._mdata
            q = np.asarray(q, float)
            k.Minv[...] = pin.computeMinverse(model, data, q)
            k.C[...] = pin.computeCoriolisMatrix(model, data, q, np.asarray(dq, float))
        self._write_objects(objects, k.xo, k.vo, k.ao)
        out = k.compiled.call_buffer().copy()
        mn = self._mn
        R = out[:mn].reshape(m, n + 2)
        y, A, b = R[:, 0], R[:, 1:n + 1], R[:, n + 1]
        if input == "torque":
            Minv, nle = self.motion.dynamics(np.asarray(q, float), np.asarray(dq, float))
            A = A @ Minv
            b = b + A @ nle
        return ConstraintValues(y=y, A=A, b=b, kind=self.kind, partner=self.partner, rows=self.rows,
                                prep_repeated=out[mn:mn + m] != 0.0, input=input,
                                motion=_LazyMotion(out, k.out_motion))

    def _clearance(self, clearance) -> np.ndarray | None:
        """``clearance`` of :meth:`evaluate` checked: (K,) or (P, K) radii, finite and ≥ 0 (None: none).
        Returned as given (written into (P, K) by broadcasting): a per-step call, ~1 µs."""
        if clearance is None:
            return None
        r = clearance if type(clearance) is np.ndarray and clearance.dtype == np.float64 else \
            np.asarray(clearance, float)
        K = self._K
        if r.shape != (K,) and r.shape != (self._P, K):
            raise InputShapeError("clearance", f"({K},) or ({self._P}, {K})", r.shape, "ConstraintEvaluator.evaluate")
        if not (r.min() >= 0.0 and r.max() < np.inf):  # NaN fails both
            raise ConfigurationError(f"clearance radii must be finite and >= 0, got {np.asarray(clearance).tolist()}")
        return r

    def _write_objects(self, objects, xo: np.ndarray, vo: np.ndarray, ao: np.ndarray) -> None:
        """The slots' positions, velocities and accelerations (K, 3) in place: the first objects given
        (:func:`object_arrays` without its three arrays), and with a look-ahead their copies
        (:func:`~invariance.constraints.lookahead.fill_copies`); none given: far away."""
        Kr = self._K_real
        if objects and len(objects) >= Kr:
            for i in range(Kr):
                o = objects[i]
                xo[i], vo[i], ao[i] = o.position, o.velocity, o.acceleration
            if self._taus:
                fill_copies(xo, vo, ao, Kr, self._taus)
        elif objects:
            object_arrays(objects, Kr)  # raises: fewer objects than the set has
        else:
            xo[...], vo[...], ao[...] = object_arrays(objects, len(xo))

    def _evaluate_pairs(self, q, dq, objects, input, ro=None) -> ConstraintValues:
        q = np.asarray(q, float)
        dq = np.asarray(dq, float)
        n = self.n
        st = self.motion.evaluate(q, dq)
        xo, vo, ao = (np.empty((self._K, 3)) for _ in range(3))
        self._write_objects(objects, xo, vo, ao)
        manip, repeated_pt = {}, {}
        for w, (pts, slot) in self._manip.items():
            W = Wdot = None
            if w == "dynamic":
                W, Wdot = inverse_mass_rate(self.cset.model, self._mdata, q, dq)
            lam1, u1, dlam1, du1, rep = major_axis_rates(st.Jv[pts], st.Jdot_v[pts], W, Wdot)
            manip[w] = (slot, np.column_stack([lam1, u1, dlam1, du1]))
            repeated_pt[w] = rep
        prep_rep = []
        for (e, _, d, N), V, tb in zip(self._layout, self._views, self._tubes):
            c = e.constraint
            if isinstance(c, JointConstraint):
                V[0, :n] = q
                V[0, n:2 * n] = dq
                prep_rep.append(np.zeros(c.n_out, bool))
                continue
            P, O = e.points, e.objects
            x = st.positions[P] - xo[O]
            V[:, 3:6] = st.velocities[P] - vo[O]
            V[:, 6:6 + 3 * n] = st.Jv[P].transpose(0, 2, 1).reshape(N, 3 * n)
            V[:, 6 + 3 * n:9 + 3 * n] = st.Jdot_dq[P] - ao[O]
            if tb is not None:  # swept copies: to the segment's nearest point (the kernel's _swept)
                ci, k, tau, f = tb
                Pc, Nc = P[ci], len(ci)
                d, dd = segment(vo[k], ao[k], tau)
                out = f((st.positions[Pc] - xo[k]).T, (st.velocities[Pc] - vo[k]).T, d.T, dd.T,
                        st.Jv[Pc].transpose(1, 0, 2).reshape(3, Nc * n), (st.Jdot_dq[Pc] - ao[k]).T)
                x[ci] = np.array(out[0]).T
                V[ci, 3:6] = np.array(out[1]).T
                GJ = np.array(out[2]).reshape(3, Nc, n).transpose(1, 2, 0)  # (Nc, n, 3): J's column-major
                V[ci, 6:6 + 3 * n] = GJ.reshape(Nc, 3 * n)
                V[ci, 6 + 3 * n:9 + 3 * n] = np.array(out[3]).T
            if ro is not None:  # from the surface (:mod:`invariance.constraints.clearance`), as the kernel
                d, r = np.linalg.norm(x, axis=1), np.broadcast_to(ro, (self._P, self._K))[P, O]
                x = x * np.where(r > 0, np.maximum(d - r, SURFACE_FLOOR) / d, 1.0)[:, None]
            V[:, 0:3] = x
            if isinstance(c, PreparatoryConstraint):
                slot, M = manip[c.weight]
                V[:, -8:] = M[slot[P]]
                prep_rep.append(repeated_pt[c.weight][slot[P]])
            else:
                prep_rep.append(np.zeros(N, bool))
        out = self.compiled.call_buffer().reshape(self.m, n + 2)
        y, A, b = out[:, 0].copy(), out[:, 1:n + 1].copy(), out[:, n + 1].copy()
        if input == "torque":
            Minv, nle = self.motion.dynamics(q, dq)
            AM = A @ Minv
            b = b + AM @ nle
            A = AM
        elif input != "acceleration":
            raise ConfigurationError(f"input must be 'acceleration' or 'torque', got {input!r}")
        return ConstraintValues(y=y, A=A, b=b, kind=self.kind, partner=self.partner, rows=self.rows,
                                prep_repeated=np.concatenate(prep_rep) if prep_rep else np.zeros(0, bool),
                                input=input, motion=st)
