"""Look-ahead rows of the invariance controller: the repulsive constraints also against where each
object will be (setting ``lookahead``).

**Why.** The rows of (5.2.15) see the object where it is. An object that keeps coming (an arm
held against the flight of a ball, Appendix A.6's danger fields grow with the approach speed)
leaves the controller one escape once its row is reached: straight back along the line of
approach, at the speed limits, until a joint's position limit ends it
(tools/invariance_starts.py: 44 of the 45 random safe starts that left the set in the eighth round
were bound-limited so). The escapes a trajectory optimisation finds for the same starts
(tools/escape_oracle.py) begin at once and go *sideways*, out of the object's path.

**What.** With look-ahead times τ_1..τ_L (seconds), every object k gets L predicted copies, the
object as it will be at t + τ_i under constant acceleration (its state as given):

    x̂_k(τ) = x_k + ẋ_k τ + ½ ẍ_k τ²,   ẋ̂_k(τ) = ẋ_k + ẍ_k τ,   ẍ̂_k(τ) = ẍ_k,

with the same radius and shape, and every row of object k (the danger field (5.4.31), its
preparatory row (5.3.23), in whole-body mode every link's witness rows) is also a row of each
copy: the same constraint y = h(x_sc - x̂_k(τ), ẋ_sc - ẋ̂_k(τ)) - threshold ≤ 0 and its output
linearization (5.3.17)-(5.3.19) with ẍ_obj = ẍ̂_k(τ). ẋ̂, ẍ̂ are the time derivatives of x̂ along
the model, so each copy's rows are exact rows of (5.1.10) for an object that moves as predicted.
The set kept invariant is then the intersection over the copies: the arm keeps clear of the
object's path up to τ_L ahead, which is a tube along the line of flight, and the gradients of the
copies ahead of the object point out of that tube: the arm starts to move sideways while the
object is still far. The real object's rows are unchanged; a copy's row that is out of the set
(a copy first seen on the arm) is a dangerous initial state of its own (section 5.3.3), recovered
by the same rules.

**Priority.** The copies anticipate, the real rows carry the guarantee. Where the rows of both
exclude each other, the least-violation QP of all rows would follow the copy whose rate -y/T is
the largest (in scenario 1 of the reference sweep the copy is first seen 100-250 above its
threshold on the arm, and the ball then hit it); so a relaxed correction (or one that failed even
relaxed) with copy rows among its rows is solved once more on the real objects' and the joints'
rows alone, and that answer is taken
(:meth:`InvarianceController._real_rows_first`, flag ``lookahead_yields``). The recorded y_r
(:meth:`InvarianceInfo.record`) is of the real objects; the copies' is ``y_r_ahead``. A copy within
1e-9 m of a control point takes the emergency of an object there, like an object.

**Swept copies** (``swept``, :func:`tube_function`). A point copy stands at the end of the path: a
control point the object has passed, or that lies beside the path short of x̂, is drawn toward the
copy's far end, that is back across the object's line (the reference sweep's scenario 956), and the
path between x and x̂ is not seen at all. The swept copy at τ is the path itself, the segment
c(σ) = x + σ d, σ ∈ [0, 1], d = ẋτ + ½ẍτ², with the object's radius around it (a capsule): each
control point's rows are those of the segment's point nearest to it, σ* = clamp((p - x)ᵀd/dᵀd, 0, 1).
Inside the segment x_t = P⊥ (p - x) (P⊥ = I - ddᵀ/‖d‖²), which does not change as the object runs
along its path, so the rows of the path are those of a still tube and their gradient is normal to the
path: the arm is sent sideways, and never toward the object's line. Past the segment's end σ* = 1 is
the point copy; behind the object σ* = 0 the object itself. The rates ẋ_t, ẍ_t = G p̈ + a_t follow x_t
along the model (ḋ = ẍτ): :func:`tube_function` feeds (x_t, ẋ_t, G J_v, a_t) to the unchanged pair
functions, so the rows keep the exact output linearization (5.1.10) (finite differences in the
tests). A point on the path (a ball aimed at it) has no perpendicular: within SURFACE_FLOOR of the
path x_t is taken SURFACE_FLOOR long (its own direction, or a normal of d), the rows stay finite.
In whole-body mode the copy is a coal capsule (:func:`swept_copy`, resized in place every step), each
link's witness point is its point nearest to the capsule, and the same segment rows are evaluated
there. Where the copies are in a QP that fails (relaxed, or infeasible even relaxed), the correction is
solved on the real rows alone (the priority rule above). The contact check (an object within
1e-9 m of a control point) takes a swept copy's end point x̂, like a point copy.

**Slots.** A constraint set for K real objects and L look-ahead times has K (1 + L) object slots:
slot k is object k, slot K (i + 1) + k its copy at τ_i (:func:`expand`).

The default, one swept copy at τ = 0.5 s (DEFAULT_LOOKAHEAD, DEFAULT_SWEPT), was chosen on the random
safe starts (tools/invariance_starts.py, seed 7: swept 0.4 / 0.5 / 0.6 / 0.8 s lose 27 / 25 / 26 / 64
of 1,000, point copies at 0.4 s 28; README) and measured on the approach sweeps; it is about the
time the arm needs to move its tool out of the danger field's radius at its speed limits. Point
copies stay available (``swept=False``, ``swept: false`` in a file): the eighth round's rows.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Sequence

import casadi as ca
import numpy as np

from invariance.constraints.clearance import SURFACE_FLOOR
from invariance.errors import ConfigurationError
from invariance.objects import ObjectState

DEFAULT_LOOKAHEAD = (0.5,)  # [s] the look-ahead times of the invariance controller (module docstring)
DEFAULT_SWEPT = True  # the copies' kind where a set or file names none: the object's path (module docstring)


def lookahead_times(values) -> tuple[float, ...]:
    """The look-ahead times checked: finite, positive and distinct seconds (ConfigurationError naming the value)."""
    if values is None:
        return ()
    try:
        taus = tuple(float(v) for v in np.atleast_1d(np.asarray(values, dtype=float)))
    except (TypeError, ValueError):
        raise ConfigurationError(f"lookahead must be a list of times in seconds, got {values!r}") from None
    for t in taus:
        if not (np.isfinite(t) and t > 0):
            raise ConfigurationError(f"lookahead: every time must be a positive number of seconds, got {t!r}")
    if len(set(taus)) != len(taus):
        raise ConfigurationError(f"lookahead: the times must be distinct, got {list(taus)}")
    return taus


def _predict(x, v, a, tau: float):
    """x̂ = x + ẋτ + ½ẍτ², ẋ̂ = ẋ + ẍτ (module docstring), for arrays (..., 3): x + d, ẋ + ḋ of :func:`segment`."""
    d, dd = segment(v, a, tau)
    return x + d, v + dd


def predicted(obj: ObjectState, tau: float) -> ObjectState:
    """The object at t + τ under constant acceleration (module docstring): x̂, ẋ̂, ẍ̂, the same size and shape."""
    x, v = _predict(obj.position, obj.velocity, obj.acceleration, tau)
    return replace(obj, position=x, velocity=v, name=f"{obj.name}+{tau:g}s" if obj.name else f"+{tau:g}s")


def fill_copies(xo: np.ndarray, vo: np.ndarray, ao: np.ndarray, n_objects: int, taus: Sequence[float]) -> None:
    """The copies' slots of the (K (1 + L), 3) position, velocity and acceleration arrays, in place, from
    their first K rows (the real objects): the arrays of :func:`expand`'s states, without the states."""
    K = max(1, int(n_objects))
    for j, t in enumerate(taus):
        s = slice(K * (j + 1), K * (j + 2))
        xo[s], vo[s] = _predict(xo[:K], vo[:K], ao[:K], t)
        ao[s] = ao[:K]


def slots(n_objects: int, taus: Sequence[float]) -> int:
    """The object slots of a constraint set for ``n_objects`` real objects and these look-ahead times."""
    return max(1, int(n_objects)) * (1 + len(taus))


def copies(objects, taus: Sequence[float], n_objects: int) -> list[int]:
    """The slots of the objects selected by a constraint entry (indices, None or "all": every object)
    together with their copies (module docstring, slots)."""
    K = max(1, int(n_objects))
    ks = range(K) if objects is None or (isinstance(objects, str) and objects == "all") else \
        [int(k) for k in np.atleast_1d(objects)]
    return [K * i + k for i in range(1 + len(taus)) for k in ks]


def expand(objects: Sequence[ObjectState] | None, taus: Sequence[float], n_objects: int,
           swept: bool = False) -> list[ObjectState]:
    """The K (1 + L) object states of the slots: the first K objects given, then each one's copy at
    each τ. None or an empty list stays empty (the constraint set then puts every slot far away);
    fewer than K objects is the caller's error, reported by the evaluator as without look-ahead."""
    if not objects:
        return []
    real = list(objects[:max(1, int(n_objects))])
    if len(real) < n_objects:
        return real  # the evaluator names the missing objects
    copy = swept_copy if swept else predicted
    return real + [copy(o, t) for t in taus for o in real]


def real_rows(object_of_row: np.ndarray, n_objects: int) -> np.ndarray:
    """Mask of the rows that are not a copy's: joint rows (object -1) and those of slots < K."""
    o = np.asarray(object_of_row, int)
    return o < max(1, int(n_objects))


SEGMENT_EPS = 1e-12  # [m²] regularizes σ of a segment of length 0 (an object at rest: the copy is the object)


def tube_function(n: int) -> ca.Function:
    """The relative kinematics of a control point to the *swept* copy of an object (segment model).

    The copy at τ is the segment c(σ) = x + σ d, σ ∈ [0, 1], d = ẋτ + ½ẍτ² (the object's path up to
    x̂(τ)), with the object's radius along it. Its point nearest to the control point p,
    σ* = clamp((p - x)ᵀd / (dᵀd + ε), 0, 1), gives the relative position

        x_t = r - σ*(r, d) d,     r = p - x,

    (inside the segment x_t = P⊥ r, P⊥ = I - ddᵀ/‖d‖²: the perpendicular from the path; σ* = 1 is the
    point copy x̂(τ), σ* = 0 the object itself). Along the model (ṙ = ṗ - ẋ, r̈ = p̈ - ẍ, ḋ = ẍτ, d̈ = 0)
    its rates are ẋ_t = ∂x_t/∂r ṙ + ∂x_t/∂d ḋ and ẍ_t = G p̈ + a_t with G = ∂x_t/∂r, so the pair
    functions' inputs (x, ẋ, J_v, a0) become (x_t, ẋ_t, G J_v, a_t): the exact output linearization
    (5.1.10) of the distance rows to the nearest point of the segment, which moves with the
    object (inside the segment x_t does not change with the motion along d: a path that keeps its
    place while the object runs along it).

    (r, ṙ, d, ḋ, J_v (3 x n), a0 - ẍ) -> x_t, ẋ_t, G J_v, a_t."""

    r, rd, d, dd = (ca.SX.sym(s, 3) for s in ("r", "rd", "d", "dd"))
    a_rel = ca.SX.sym("a_rel", 3)
    Jv = ca.SX.sym("Jv", 3, n)
    sigma = ca.fmin(ca.fmax(ca.dot(r, d) / (ca.dot(d, d) + SEGMENT_EPS), 0.0), 1.0)
    xt = r - sigma * d
    # on the path (within SURFACE_FLOOR of it: an object aimed at the point) the perpendicular is
    # taken SURFACE_FLOOR long (its direction, or any normal of d where it has none): finite rows
    # instead of k/‖x_t‖ without bound; the rates are the path's
    nt = ca.norm_2(xt)
    axis = ca.if_else(ca.fabs(d[0]) < 0.9 * ca.norm_2(d), ca.DM([1.0, 0.0, 0.0]), ca.DM([0.0, 1.0, 0.0]))
    nrm = ca.cross(d, axis)
    nn = ca.norm_2(nrm)
    normal = ca.if_else(nn > 0, nrm / ca.if_else(nn > 0, nn, 1.0), ca.DM([1.0, 0.0, 0.0]))
    tiny = nt <= 1e-12 * (1.0 + ca.norm_2(r))
    x_out = ca.if_else(nt >= SURFACE_FLOOR, xt,
                       SURFACE_FLOOR * ca.if_else(tiny, normal, xt / ca.if_else(tiny, 1.0, nt)))
    z, zd = ca.vertcat(r, d), ca.vertcat(rd, dd)
    xtd = ca.jtimes(xt, z, zd)
    G = ca.jacobian(xt, r)
    w, wd = ca.vertcat(r, d, rd, dd), ca.vertcat(rd, dd, a_rel, ca.SX.zeros(3))
    at = ca.jtimes(xtd, w, wd)  # = G (a0 - ẍ) + the terms of second order in (ṙ, ḋ)
    return ca.Function("tube", [r, rd, d, dd, Jv, a_rel], [x_out, xtd, G @ Jv, at])


def segment(v, a, tau):
    """d = ẋτ + ½ẍτ², ḋ = ẍτ: the path up to τ (:func:`tube_function`; τ a number or an array that
    broadcasts, e.g. one per column of CasADi (3, N) matrices)."""
    return tau * v + (0.5 * tau * tau) * a, tau * a


def segment_point(p: np.ndarray, x: np.ndarray, d: np.ndarray) -> np.ndarray:
    """The points (N, 3) of the segment x .. x + d nearest to p (N, 3): σ* of :func:`tube_function`."""
    s = np.clip((p - x) @ d / (float(d @ d) + SEGMENT_EPS), 0.0, 1.0)
    return x + s[:, None] * d


@dataclass(frozen=True)
class SweptShape:
    """The capsule an object sweeps up to τ ahead (:func:`swept_copy`): the object's bounding radius [m]
    around the segment from x to x + d, of ``length`` ‖d‖ [m] along the unit ``axis``."""

    radius: float
    length: float
    axis: tuple


def bounding_radius(obj: ObjectState) -> float:
    """The radius of a sphere about the object's position that holds it: a sphere's radius, a box's
    half diagonal, a capsule's radius plus half its length; no shape: ``radius``."""
    shape = obj.shape
    if shape is None:
        return float(obj.radius)
    if hasattr(shape, "half_extents"):
        return float(np.linalg.norm(shape.half_extents))
    return float(shape.radius) + 0.5 * float(getattr(shape, "length", 0.0) or 0.0)


def swept_copy(obj: ObjectState, tau: float) -> ObjectState:
    """The swept copy at τ as a capsule (whole-body mode's witness points, coal): the segment x..x + d
    (:func:`segment`) with the object's :func:`bounding_radius`, centred on x + d/2."""
    d, _ = segment(obj.velocity, obj.acceleration, tau)
    L = float(np.linalg.norm(d))
    axis = tuple(d / L) if L > 0 else (0.0, 0.0, 1.0)
    r = bounding_radius(obj)
    return ObjectState(obj.position + 0.5 * d, obj.velocity, obj.acceleration, radius=r,
                       shape=SweptShape(r, L, axis), name=f"{obj.name}~{tau:g}s" if obj.name else f"~{tau:g}s")
