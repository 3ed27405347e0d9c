"""The invariance controller's decision in one compiled call (issue 15: the step's Python decision
was about 45 numpy calls on arrays of a few rows, 0.7-1.5 µs each).

:class:`DecisionKernel` runs steps 2.-5. of :mod:`invariance.control.invariance_control`'s docstring
up to the corrective QP, in C, for the common states: every row finite, no object at a control point,
no preparatory row violated (the recovery's SOCP (5.3.29) needs Clarabel). From y, A, b (copied from
the constraint kernel's output buffer right after the evaluation, :meth:`DecisionKernel.take` and
:meth:`~invariance.constraints.constraint_set.ConstraintEvaluator.kernel_buffers`), U_nom, the box
lb ≤ U ≤ ub, the sampled-data prediction ŷ⁺ and the latches (the preparatory takeover, the recovery
label) it forms in one pass

* ẏ(U_nom) = A U_nom - b; the margin y + ε, ε = max(0, y - ŷ⁻) (``sampled_margin``);
* the active set I = {i : y_i + ε_i + T ẏ_i(U_nom) ≥ 0} ((5.2.13) as printed without ``dt``);
* the takeover latch (y_r + H max(ẏ_r, 0) ≥ 0 in, y_p > 0 and y_r + 2H max(ẏ_r, 0) ≥ 0 stay);
* the rates c_i = max(-(y_i + ε_i)/T, ẏ_min,i), ẏ_min,i = Σ_j min(A_ij lb_j, A_ij ub_j) - b_i;
* the considered preparatory rows and the recovery label's hysteresis;
* the enforced rows A_I U ≤ b_I + c_I of (5.2.15) without the rows U cannot influence
  (‖A_i‖ ≤ zero_row_tol (1 + |b_i + c_i|), Fig. 1.2), written contiguous for the QP solver;

and, after the solve, the re-check of the rows left out (:meth:`DecisionKernel.recheck`: those the
corrected input would push out within one step, y_i + ε_i + T ẏ_i(U) > 0). A state outside the common
ones returns :data:`DELEGATE` before any latch is changed, and the controller takes the numpy decision
(``InvarianceController._decide``), which stays the reference: the tests step both in lockstep
(tests/invariance/control/test_decision_kernel.py). The C source is compiled once per machine into
the kernel cache (:func:`~invariance.codegen.compiler.compile_source`); it does not depend on the
robot, the rows or the points (their counts are arguments).
"""
from __future__ import annotations

import ctypes
import logging

import numpy as np

from invariance.codegen.compiler import compile_source
from invariance.constraints.constraint_set import ConstraintEvaluator

log = logging.getLogger(__name__)

DELEGATE, NOMINAL, QP, UNCONTROLLABLE = -1, 0, 1, 2
""":meth:`DecisionKernel.decide`'s codes: the numpy decision decides; U = clip(U_nom) (5.2.12); the
rows of (5.2.15) are written for the QP; every enforced row is a zero row (U = clip(U_nom))."""

FLAGS = ((1, "nominal_clipped"), (2, "rate_capped_by_bounds"), (4, "zero_rows"), (8, "more_active_than_dof"))
"""The decision's flags as the bits of :attr:`DecisionKernel.flag_bits`, in the order the numpy
decision appends them."""

SOURCE = r"""
#include <math.h>
#include <string.h>

typedef long long ll;
typedef unsigned char u8;

typedef struct {
    ll m, n, K, n_objects;                 /* rows, joints, objects of the set, objects given this step */
    double dt, H, prep_tol, zero_tol, contact_tol2;
    ll prep_on, has_prep, use_prep, bounded, finite_box, margin, prep_alone;
    const double *out;                     /* the constraint kernel's output: rows (m, n + 2), ..., positions */
    const double *xo;                      /* object positions (K, 3) */
    const double *u_nom, *lb, *ub, *mid, *half, *pred;  /* (n) x 5, (m): mid, half = (lb + ub)/2, (ub - lb)/2 */
    const u8 *is_cart, *is_prep;
    const ll *partner, *row_point, *row_obj;
    u8 *tk, *rec;                          /* the latches: written only when the decision is taken here */
    double *ydot, *ye, *c, *AI, *bI, *u;   /* (m), (m), (m), (m, n), (m), (n) */
    const u8 *use;                         /* the rows used: all but the preparatory ones when use_prep = 0 */
    u8 *active, *considered, *near, *tk_new, *rec_new;
    ll *idx;
    ll n_idx, k, flags;
} inv_decision;

static double dot(const double *a, const double *x, ll n) {
    double s = 0.0;
    for (ll j = 0; j < n; ++j) s += a[j] * x[j];
    return s;
}

/* min (lo = 1) or max (lo = 0) of a.U over lb <= U <= ub; infinite bounds give +-inf */
static double extreme(const double *a, const double *lb, const double *ub, ll n, int lo) {
    double s = 0.0;
    for (ll j = 0; j < n; ++j) {
        if (a[j] > 0.0) s += a[j] * (lo ? lb[j] : ub[j]);
        else if (a[j] < 0.0) s += a[j] * (lo ? ub[j] : lb[j]);
    }
    return s;
}

/* the same extremes as a.mid -+ |a|.half (the numpy decision's form for a finite box and every row used) */
static double extreme_box(const double *a, const double *mid, const double *half, ll n, int lo) {
    double s = 0.0, t = 0.0;
    for (ll j = 0; j < n; ++j) {
        s += a[j] * mid[j];
        t += fabs(a[j]) * half[j];
    }
    return lo ? s - t : s + t;
}

static ll any(const u8 *x, ll m) {
    for (ll i = 0; i < m; ++i) if (x[i]) return 1;
    return 0;
}

/* U = clip(U_nom) = np.minimum(np.maximum(U_nom, lb), ub); whether the bounds cut it */
static ll clip_nominal(inv_decision *d) {
    ll clipped = 0;
    for (ll j = 0; j < d->n; ++j) {
        double v = d->u_nom[j];
        double w = v < d->lb[j] ? d->lb[j] : v;
        w = w > d->ub[j] ? d->ub[j] : w;
        d->u[j] = w;
        if (w != v) clipped = 1;
    }
    return clipped;
}

/* (5.2.12): no row enforced */
static void nominal(inv_decision *d) {
    if (clip_nominal(d)) d->flags |= 1;
    d->n_idx = 0;
    d->k = 0;
}

static void commit(inv_decision *d) {
    memcpy(d->tk, d->tk_new, (size_t)d->m);
    memcpy(d->rec, d->rec_new, (size_t)d->m);
}

/* the enforced rows, compact: A_i and b_i + c_i of the active rows U can influence; returns k */
static ll compact(inv_decision *d) {
    ll m = d->m, n = d->n, w = n + 2, k = 0, ni = 0;
    for (ll i = 0; i < m; ++i) {
        if (!d->active[i]) continue;
        d->idx[ni++] = i;
        const double *a = d->out + i * w + 1;
        double bi = a[n] + d->c[i];
        double s = 0.0;
        for (ll j = 0; j < n; ++j) s += a[j] * a[j];
        if (sqrt(s) > d->zero_tol * (1.0 + fabs(bi))) {
            memcpy(d->AI + k * n, a, (size_t)n * sizeof(double));
            d->bI[k++] = bi;
        }
    }
    d->n_idx = ni;
    d->k = k;
    return k;
}

int inv_decide(inv_decision *d) {
    const ll m = d->m, n = d->n, w = n + 2;
    const double dt = d->dt;
    d->flags = 0;
    d->n_idx = 0;
    d->k = 0;
    /* ydot(U_nom); every row finite, else the numpy decision (its non-finite rows' rules) */
    for (ll i = 0; i < m; ++i) {
        const double *r = d->out + i * w;
        double yd = dot(r + 1, d->u_nom, n) - r[n + 1];
        if (!isfinite(yd) || !isfinite(r[0])) return -1;
        d->ydot[i] = yd;
    }
    /* every row used (the numpy decision's use = None): its box products for a finite box */
    const int products = d->finite_box && !(d->has_prep && !d->use_prep);
    /* an object at a point of a row inside its danger region: the numpy decision (the emergency) */
    if (d->n_objects > 0) {
        ll beyond = 0, some = 0;
        for (ll i = 0; i < m; ++i)
            if (d->is_cart[i] && d->use[i] && d->out[i * w] >= 0.0) {
                some = 1;
                if (d->row_obj[i] >= d->n_objects) beyond = 1;
            }
        if (some && !beyond) {
            const double *pos = d->out + m * (n + 3);
            for (ll i = 0; i < m; ++i) {
                if (!(d->is_cart[i] && d->use[i] && d->out[i * w] >= 0.0)) continue;
                const double *p = pos + 3 * d->row_point[i], *o = d->xo + 3 * d->row_obj[i];
                double x = p[0] - o[0], y = p[1] - o[1], z = p[2] - o[2];
                if (x * x + y * y + z * z <= d->contact_tol2) return -1;
            }
        }
    }
    /* the margin y + eps and the active set */
    ll n_active = 0;
    for (ll i = 0; i < m; ++i) {
        double y = d->out[i * w];
        double ye = y;
        if (d->margin) {
            double e = y - d->pred[i];
            if (isfinite(e) && e > 0.0) ye = y + e;
        }
        d->ye[i] = ye;
        u8 a = dt > 0.0 ? (ye + dt * d->ydot[i] >= 0.0) : (y >= 0.0 && d->ydot[i] >= 0.0);
        a = a && d->use[i];
        d->active[i] = a;
        n_active += a;
    }
    ll rec_on = any(d->rec, m);
    /* the preparatory takeover's latch */
    memcpy(d->tk_new, d->tk, (size_t)m);
    ll tk_on = 0;
    if (d->prep_on && d->H > 0.0) {
        ll tk_was = any(d->tk, m), entering = 0;
        u8 *enter = d->near;  /* scratch */
        for (ll i = 0; i < m; ++i) {
            double lead = d->H * (d->ydot[i] > 0.0 ? d->ydot[i] : 0.0);
            enter[i] = d->is_cart[i] && d->use[i] && d->out[i * w] + lead >= 0.0;
            entering |= enter[i];
        }
        if (tk_was || entering) {
            for (ll i = 0; i < m; ++i) {
                u8 prep = d->is_prep[i] && d->partner[i] >= 0 && d->use[i];
                if (tk_was) {
                    u8 stay = 0;
                    if (d->partner[i] >= 0) {
                        ll r = d->partner[i];
                        double lead = d->H * (d->ydot[r] > 0.0 ? d->ydot[r] : 0.0);
                        stay = d->is_cart[r] && d->use[r] && d->out[r * w] + lead + lead >= 0.0;
                    }
                    d->tk_new[i] = d->tk_new[i] && prep && d->out[i * w] > 0.0 && stay;
                }
                if (prep && enter[d->partner[i]]) d->tk_new[i] = 1;
            }
            tk_on = any(d->tk_new, m);
        }
    }
    if (!n_active && !(d->prep_on && (rec_on || d->prep_alone || tk_on))) {
        if (rec_on) memset(d->rec_new, 0, (size_t)m);
        else memcpy(d->rec_new, d->rec, (size_t)m);
        commit(d);
        nominal(d);
        return 0;
    }
    /* the rates c_i = max(-(y_i + eps_i)/T, ydot_min,i) */
    for (ll i = 0; i < m; ++i) {
        const double *r = d->out + i * w;
        double ci = dt > 0.0 ? d->ye[i] / -dt : 0.0;
        if (d->bounded) {
            double lo = (products ? extreme_box(r + 1, d->mid, d->half, n, 1)
                                  : extreme(r + 1, d->lb, d->ub, n, 1)) - r[n + 1];
            if (!isfinite(lo)) lo = -INFINITY;
            if (lo > ci) ci = lo;
        }
        d->c[i] = d->use[i] ? ci : 0.0;
    }
    /* the preparatory rows: considered, the recovery label's hysteresis */
    memcpy(d->rec_new, d->rec, (size_t)m);
    if (d->prep_on) {
        for (ll i = 0; i < m; ++i) {
            ll p = d->partner[i];
            d->considered[i] = d->is_prep[i] && d->use[i] && (p < 0 || d->active[p]);
            if (tk_on && d->tk_new[i]) d->considered[i] = 1;
        }
        if (rec_on) {
            for (ll i = 0; i < m; ++i) {
                const double *r = d->out + i * w;
                if (dt > 0.0) {
                    double hi = (products ? extreme_box(r + 1, d->mid, d->half, n, 0)
                                          : extreme(r + 1, d->lb, d->ub, n, 0)) - r[n + 1];
                    if (isnan(hi)) hi = INFINITY;
                    d->near[i] = r[0] + dt * hi >= 0.0;
                } else {
                    d->near[i] = d->active[i];
                }
            }
            for (ll i = 0; i < m; ++i) {
                ll p = d->partner[i];
                d->rec_new[i] = d->rec_new[i] && d->is_prep[i] && d->use[i] && d->out[i * w] > 0.0 &&
                                (p < 0 || d->near[p]);
            }
        }
        ll rec_any = 0;
        for (ll i = 0; i < m; ++i) {
            if (d->considered[i] && d->out[i * w] > d->prep_tol) d->rec_new[i] = 1;
            if (d->rec_new[i]) { d->considered[i] = 1; rec_any = 1; }
        }
        for (ll i = 0; i < m; ++i) {
            d->active[i] = (d->active[i] && !d->is_prep[i]) || d->considered[i];
            if (d->considered[i] && d->out[i * w] > 0.0) return -1;  /* a violated preparatory row: the SOCP */
        }
        if (rec_any) return -1;  /* a recovery label (prep_row) */
    } else {
        memset(d->rec_new, 0, (size_t)m);
        if (any(d->tk_new, m)) memset(d->tk_new, 0, (size_t)m);
    }
    commit(d);
    ll inside_capped = 0;
    for (ll i = 0; i < m; ++i)
        if (d->active[i] && d->out[i * w] >= 0.0 && d->c[i] > 0.0) inside_capped = 1;
    ll k = compact(d);
    if (d->n_idx == 0) {
        nominal(d);
        return 0;
    }
    if (dt > 0.0 && inside_capped) d->flags |= 2;
    if (k < d->n_idx) {
        d->flags |= 4;
        if (k == 0) {  /* no enforced row U can influence: U = clip(U_nom), no flag of its own */
            clip_nominal(d);
            return 2;
        }
    }
    if (k > n) d->flags |= 8;
    return 1;
}

/* the rows left out that the corrected input U pushes out within one step: added, the rows written
   again (no zero-row flag); the new row count k, or -1 if none is added */
ll inv_recheck(inv_decision *d, const double *U) {
    const ll m = d->m, n = d->n, w = n + 2;
    if (!(d->dt > 0.0) || d->n_idx >= m) return -1;
    ll added = 0;
    for (ll i = 0; i < m; ++i) {
        if (d->active[i] || !d->use[i]) continue;
        if (d->prep_on ? (d->is_prep[i] && !d->considered[i]) : (d->has_prep && d->is_prep[i])) continue;
        const double *r = d->out + i * w;
        if (d->ye[i] + d->dt * (dot(r + 1, U, n) - r[n + 1]) > 0.0) {
            d->active[i] = 1;
            added = 1;
        }
    }
    if (!added) return -1;
    return compact(d);
}
"""

_u8p = ctypes.POINTER(ctypes.c_uint8)
_dp = ctypes.POINTER(ctypes.c_double)
_llp = ctypes.POINTER(ctypes.c_longlong)


class _Decision(ctypes.Structure):
    _fields_ = ([(f, ctypes.c_longlong) for f in ("m", "n", "K", "n_objects")]
                + [(f, ctypes.c_double) for f in ("dt", "H", "prep_tol", "zero_tol", "contact_tol2")]
                + [(f, ctypes.c_longlong) for f in ("prep_on", "has_prep", "use_prep", "bounded", "finite_box",
                                                    "margin", "prep_alone")]
                + [(f, _dp) for f in ("out", "xo", "u_nom", "lb", "ub", "mid", "half", "pred")]
                + [(f, _u8p) for f in ("is_cart", "is_prep")]
                + [(f, _llp) for f in ("partner", "row_point", "row_obj")]
                + [(f, _u8p) for f in ("tk", "rec")]
                + [(f, _dp) for f in ("ydot", "ye", "c", "AI", "bI", "u")]
                + [(f, _u8p) for f in ("use", "active", "considered", "near", "tk_new", "rec_new")]
                + [("idx", _llp)]
                + [(f, ctypes.c_longlong) for f in ("n_idx", "k", "flags")])


_library: ctypes.CDLL | None = None


def _load() -> ctypes.CDLL:
    """The compiled decision, built once per machine (kernel cache) and loaded once per process."""
    global _library
    if _library is None:
        lib = compile_source(SOURCE, "invariance_decision")
        lib.inv_decide.argtypes = [ctypes.POINTER(_Decision)]
        lib.inv_decide.restype = ctypes.c_int
        lib.inv_recheck.argtypes = [ctypes.POINTER(_Decision), _dp]
        lib.inv_recheck.restype = ctypes.c_longlong
        _library = lib
    return _library


def _ptr(a: np.ndarray, kind):
    return a.ctypes.data_as(kind)


class DecisionKernel:
    """The compiled decision of one controller (module docstring) on its own preallocated buffers.

    Built from the evaluator (rows, kinds, partners, pairs: fixed), the controller's settings and
    latches (``takeover``, ``recovering``: the controller's own bool arrays, updated in place), and
    the box. :class:`~invariance.errors.CompileError` if there is no compiler or the evaluator has no
    compiled kernel (the controller then keeps the numpy decision)."""

    def __init__(self, ev: ConstraintEvaluator, *, dt, prep_horizon: float, prep_tol: float, zero_tol: float,
                 contact_distance: float, use_preparatory: bool, sampled_margin: bool, bounded: bool,
                 takeover: np.ndarray, recovering: np.ndarray, lb: np.ndarray, ub: np.ndarray):
        from invariance.constraints.design import ConstraintKind
        from invariance.errors import CompileError

        bufs = ev.kernel_buffers()
        if bufs is None:
            raise CompileError("the evaluator has no compiled kernel (path 'pairs'): the numpy decision")
        out, xo = bufs
        if not (out.flags.c_contiguous and xo.flags.c_contiguous):
            raise CompileError("the constraint kernel's buffers are not contiguous")
        P = len(ev.cset.points)
        self._lib = _load()
        m, n = int(ev.m), int(ev.n)
        self.m, self.n = m, n
        kind = np.asarray(ev.kind)
        keep: list[np.ndarray] = []
        self._keep = keep  # every array the structure points into (kept alive here)

        def arr(a, dtype):
            a = np.ascontiguousarray(a, dtype=dtype)
            keep.append(a)
            return a

        is_cart = arr(kind == int(ConstraintKind.CARTESIAN), np.uint8)
        is_prep = arr(kind == int(ConstraintKind.PREPARATORY), np.uint8)
        rows = ev.rows
        partner = arr(ev.partner if m else [0], np.int64)
        row_point = arr([r.point for r in rows] or [0], np.int64)
        row_obj = arr([r.object for r in rows] or [0], np.int64)
        has_prep = bool(is_prep.any())
        # the rows used (the numpy decision's use, fixed per controller): all but the preparatory rows when
        # the settings switch them off
        use = arr(~(is_prep.astype(bool) & (not use_preparatory)) if m else [0], np.uint8)
        if takeover.dtype != np.bool_ or recovering.dtype != np.bool_ or takeover.shape != (m,) or \
                recovering.shape != (m,):
            raise CompileError("the latches must be (m,) bool arrays")
        d = _Decision()
        d.m, d.n, d.K = m, n, int(xo.shape[0])
        d.dt = float(dt) if dt else 0.0
        d.H, d.prep_tol, d.zero_tol = float(prep_horizon), float(prep_tol), float(zero_tol)
        d.contact_tol2 = float(contact_distance) ** 2
        d.prep_on = int(has_prep and use_preparatory)
        d.has_prep, d.use_prep, d.bounded = int(has_prep), int(use_preparatory), int(bounded)
        d.margin = 0
        d.prep_alone = int(bool((is_prep.astype(bool) & (partner[:m] < 0)).any()))
        self._sampled_margin = bool(sampled_margin and dt)
        self.u_nom = arr(np.zeros(n), np.float64)
        self.lb, self.ub = arr(np.zeros(n), np.float64), arr(np.zeros(n), np.float64)
        self.mid, self.half = arr(np.zeros(n), np.float64), arr(np.zeros(n), np.float64)
        self.pred = arr(np.zeros(max(m, 1)), np.float64)
        self.ydot, self.ye, self.c = (arr(np.zeros(max(m, 1)), np.float64) for _ in range(3))
        self.AI = arr(np.zeros((max(m, 1), n)), np.float64)
        self.bI = arr(np.zeros(max(m, 1)), np.float64)
        self.u = arr(np.zeros(n), np.float64)
        self.active = arr(np.zeros(max(m, 1)), np.uint8)
        self.considered, near, tk_new, rec_new = (arr(np.zeros(max(m, 1)), np.uint8) for _ in range(4))
        self.idx = arr(np.zeros(max(m, 1)), np.int64)
        # the kernel's output up to the positions and the object positions, copied by take() right after
        # the evaluation (a nominal controller that evaluates the same evaluator cannot change them)
        self._src_out, self._src_xo = out[:m * (n + 3) + 3 * P], xo
        self._out, self._xo = arr(np.zeros(self._src_out.size), np.float64), arr(np.zeros(xo.shape), np.float64)
        keep += [takeover, recovering]
        d.out, d.xo = _ptr(self._out, _dp), _ptr(self._xo, _dp)
        d.u_nom, d.lb, d.ub, d.mid, d.half, d.pred = (_ptr(a, _dp) for a in (self.u_nom, self.lb, self.ub, self.mid,
                                                                          self.half, self.pred))
        d.is_cart, d.is_prep = _ptr(is_cart, _u8p), _ptr(is_prep, _u8p)
        d.partner, d.row_point, d.row_obj = (_ptr(a, _llp) for a in (partner, row_point, row_obj))
        d.tk, d.rec = takeover.ctypes.data_as(_u8p), recovering.ctypes.data_as(_u8p)
        d.ydot, d.ye, d.c, d.AI, d.bI, d.u = (_ptr(a, _dp) for a in (self.ydot, self.ye, self.c, self.AI, self.bI,
                                                                     self.u))
        d.use, d.active, d.considered, d.near, d.tk_new, d.rec_new = (
            _ptr(a, _u8p) for a in (use, self.active, self.considered, near, tk_new, rec_new))
        d.idx = _ptr(self.idx, _llp)
        self._d = d
        self._ref = ctypes.byref(d)
        self._decide_fn, self._recheck_fn = self._lib.inv_decide, self._lib.inv_recheck
        self._recheck_u = arr(np.zeros(n), np.float64)
        self._recheck_ptr = _ptr(self._recheck_u, _dp)
        self.set_box(lb, ub)

    def set_box(self, lb: np.ndarray, ub: np.ndarray) -> None:
        """This step's box lb ≤ U ≤ ub (the controller's :meth:`_set_box`), its centre and half-widths."""
        self.lb[:] = lb
        self.ub[:] = ub
        finite = bool(np.isfinite(self.lb).all() and np.isfinite(self.ub).all())
        self._d.finite_box = int(finite)
        if finite:
            self.mid[:] = 0.5 * (self.lb + self.ub)
            self.half[:] = 0.5 * (self.ub - self.lb)

    def take(self) -> None:
        """Copy the constraint kernel's last output (rows, positions) and object positions: called right
        after the evaluation whose rows :meth:`decide` decides on (two copies, ~1 µs)."""
        np.copyto(self._out, self._src_out)
        np.copyto(self._xo, self._src_xo)

    def decide(self, u_nom: np.ndarray, n_objects: int, pred: np.ndarray | None) -> int:
        """One decision on the rows of the last :meth:`take` (module docstring): a code of
        :data:`DELEGATE`, :data:`NOMINAL`, :data:`QP`, :data:`UNCONTROLLABLE`. ``pred``: ŷ⁺ of the
        last step (the sampled-data margin), None for none."""
        self.u_nom[:] = u_nom
        d = self._d
        d.n_objects = n_objects
        if pred is not None and self._sampled_margin and pred.shape == (self.m,):
            self.pred[:] = pred
            d.margin = 1
        else:
            d.margin = 0
        return self._decide_fn(self._ref)

    def recheck(self, u: np.ndarray) -> int:
        """After a QP with the solution ``u``: the rows left out it pushes out are added and the rows
        written again; the new row count, or -1 if none is added."""
        self._recheck_u[:] = u
        return self._recheck_fn(self._ref, self._recheck_ptr)

    @property
    def flag_bits(self) -> int:
        """The last decision's flags as bits (:data:`FLAGS`); 0: none."""
        return self._d.flags

    @property
    def n_idx(self) -> int:
        """How many rows the last decision enforces (their indices: ``idx[:n_idx]``)."""
        return self._d.n_idx

    @property
    def k(self) -> int:
        """How many of them go to the QP (``AI[:k]``, ``bI[:k]``: the rows U can influence)."""
        return self._d.k

    def flags(self) -> list[str]:
        """The decision's flags (:data:`FLAGS`) in the numpy decision's order."""
        bits = self._d.flags
        return [name for bit, name in FLAGS if bits & bit]
