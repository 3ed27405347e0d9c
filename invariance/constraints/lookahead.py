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
threshold on the arm, and the ball then hit it); so a relaxed correction with copy rows among its
rows is solved once more on the real objects' and the joints' rows alone, and that answer is taken
(:meth:`InvarianceController._real_rows_first`, flag ``lookahead_yields``). The recorded y_r
(:meth:`InvarianceInfo.record`) is of the real objects; the copies' is ``y_r_ahead``. A copy within
1e-9 m of a control point takes the emergency of an object there, like an object.

**Slots.** A constraint set for K real objects and L look-ahead times has K (1 + L) object slots:
slot k is object k, slot K (i + 1) + k its copy at τ_i (:func:`expand`).

The default look-ahead, one copy at τ = 0.4 s, was chosen on the random safe starts
(tools/invariance_starts.py, seed 7, 0.2-0.8 s and pairs of times, README) and measured on the
approach sweeps; it is about the time the arm needs to move its tool out of the danger field's
radius at its speed limits.
"""
from __future__ import annotations

from dataclasses import replace
from typing import Sequence

import numpy as np

from invariance.errors import ConfigurationError
from invariance.objects import ObjectState

DEFAULT_LOOKAHEAD = (0.4,)  # [s] the look-ahead times of the invariance controller (module docstring)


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
    """x̂ = x + ẋτ + ½ẍτ², ẋ̂ = ẋ + ẍτ (module docstring), for arrays (..., 3)."""
    return x + tau * v + (0.5 * tau * tau) * a, v + tau * a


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


def expand(objects: Sequence[ObjectState] | None, taus: Sequence[float], n_objects: int) -> list[ObjectState]:
    """The K (1 + L) object states of the slots: the first K objects given, then each one's copy at
    each τ. None or an empty list stays empty (the constraint set then puts every slot far away);
    fewer than K objects is the caller's error, reported by the evaluator as without look-ahead."""
    if not objects:
        return []
    real = list(objects[:max(1, int(n_objects))])
    if len(real) < n_objects:
        return real  # the evaluator names the missing objects
    return real + [predicted(o, t) for t in taus for o in real]


def real_rows(object_of_row: np.ndarray, n_objects: int) -> np.ndarray:
    """Mask of the rows that are not a copy's: joint rows (object -1) and those of slots < K."""
    o = np.asarray(object_of_row, int)
    return o < max(1, int(n_objects))
