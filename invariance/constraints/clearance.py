"""Object size in the constraint rows: x from the objects' surfaces instead of their positions.

x = p - x_obj runs to the object's *position* (the thesis's x, section 5.3.1: a point
object). Given a clearance radius r per (point, object) (``evaluate(clearance=)``), x runs from the
object's *surface* instead,

    x_s = x · max(‖x‖ - r, SURFACE_FLOOR) / ‖x‖,       ‖x_s‖ = ‖x‖ - r  (the gap to a sphere of radius r),

and ẋ, ẍ stay those of the object's material motion (the nearest surface point c + r x/‖x‖ also slides
tangentially, by r (I - x̂x̂ᵀ)ẋ/‖x‖; the rows neglect that slide, as whole-body mode neglects the slide
of the link's witness point, :mod:`invariance.control.whole_body_invariance`: the radial part, all of
a distance term's rate, is exact). A sphere's r is its radius (:func:`object_radii`), grown by a
tracker's position margin (:mod:`invariance.tracking`) when the object is sensed, so a field's k1 is
then a gap in metres between surfaces whatever the object's size and the sensing. Gaps below
SURFACE_FLOOR (and through contact, or a tracker's margin over the point) count as SURFACE_FLOOR.
r = 0 gives x exactly (bit for bit, at any distance).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from invariance.measures.body_geometry import shape_key
from invariance.objects import ObjectState

# [m] the least ‖x‖ from a surface: closer, and through contact, the rows are those at this gap, in the
# same direction (radially out of the object), far past any threshold (h = k1/1 cm = 15 for k1 = 0.15 m).
# Not smaller: the velocity term of (5.4.31) grows as 1/‖x‖³ (at 1e-4 m it reached 1e7 and the relaxed QP
# failed, braking an arm at rest for 10 ms, approach sweep scenario 197)
SURFACE_FLOOR = 1e-2


def object_radii(objects: Sequence[ObjectState] | None, K: int) -> np.ndarray:
    """(K,) the clearance radius of each of the first K objects (module docstring): a
    sphere's radius (``shape`` a sphere, or no shape: ``radius``), 0 for a capsule or box (x then runs to
    the position; whole-body mode gives those their exact gap,
    :class:`~invariance.control.whole_body_invariance.WitnessPlacement`) and for absent objects."""
    r = np.zeros(K)
    for i, o in enumerate((objects or [])[:K]):
        key = shape_key(o)
        if key[0] == "sphere":
            r[i] = key[1]
    return r
