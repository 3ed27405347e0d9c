"""numpy's symmetric eigendecomposition without its Python wrapper (the same LAPACK routine and results,
a few µs less per call): :func:`eigh` and :func:`eigh_into` for the per-step eigen-pairs of the
manipulability matrices (:mod:`invariance.measures.manipulability`,
:mod:`invariance.constraints.constraint_set`). Non-finite input or a failed decomposition goes
through :func:`numpy.linalg.eigh` itself (its values, its errors)."""
from __future__ import annotations

from typing import Any, Callable

import numpy as np

from invariance.finite import all_finite

_EIGH: Callable[..., Any] | None
try:  # numpy's eigh gufunc (lower triangle, ascending), as numpy.linalg.eigh calls it
    from numpy.linalg import _umath_linalg as _ul

    _EIGH = _ul.eigh_lo
except (ImportError, AttributeError):  # pragma: no cover - other numpy layouts
    _EIGH = None


def eigh_into(A: np.ndarray, lam: np.ndarray, U: np.ndarray) -> None:
    """lam, U = numpy.linalg.eigh(A) (ascending, lower triangle), written into the given float64 arrays.
    (Finiteness: :func:`~invariance.finite.all_finite`.)"""
    if _EIGH is not None and all_finite(A):
        _EIGH(A, signature="d->dd", out=(lam, U))
        if all_finite(lam):
            return
    lam[...], U[...] = np.linalg.eigh(A)


def eigh(A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """numpy.linalg.eigh(A) of a float64 array (..., m, m): eigenvalues ascending, eigenvectors as columns."""
    if _EIGH is not None and A.dtype == np.float64 and np.isfinite(A).all():
        lam, U = _EIGH(A, signature="d->dd")
        if np.isfinite(lam).all():
            return lam, U
    return np.linalg.eigh(A)
