"""One finiteness test for the per-step arrays of the control loop (measurements, rows, inputs).

:func:`all_finite` decides the common case with one Python sum per array: NaN and ±inf propagate
through it (inf - inf is NaN), so a finite sum means finite entries; only a non-finite sum (a
non-finite entry, or an overflow of finite ones) checks the arrays entry by entry. On the small
arrays of a step this is a few hundred ns where ``np.isfinite(a).all()`` costs about 2 µs.
"""
from __future__ import annotations

from math import isfinite

import numpy as np


def all_finite(*arrays: np.ndarray) -> bool:
    """True if every entry of every given float array is finite (module docstring)."""
    if isfinite(sum([sum(a.ravel().tolist()) for a in arrays])):
        return True
    return all(bool(np.isfinite(a).all()) for a in arrays)
