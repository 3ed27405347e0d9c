"""Manipulability matrices A = Φ J W Jᵀ Φᵀ of control points (4.1.12), their exact derivatives
(4.3.40), eigen-decompositions (4.3.34) and eigen-derivatives (A.3.22)-(A.3.24).

* W = I (``weight="kinematic"``) or W = M⁻¹ (``weight="dynamic"``); with W = M⁻¹ and the
  translational selection, A is K_robot of (4.1.4), the inverse Cartesian mass at {c}.
* Φ: ``"translational"`` = (0 I) with twists ordered (ω, v) (A.2.2), ``"full"`` = I (6x6), or
  any (m, 6) array acting on (ω, v) (e.g. rows v_x, v_y for a planar arm).
* ∂A/∂q_k = Φ(∂J W Jᵀ + J ∂W Jᵀ + J W ∂Jᵀ)Φᵀ (4.3.40), ∂W/∂q_k = -M⁻¹ ∂M/∂q_k M⁻¹ (A.2.14).
* Eigenvalues are sorted λ1 ≥ ... ≥ λm (4.2.15, corrected: diag{λ1, λ2, λ3}); eigenvectors are
  the columns of U as numpy's eigh returns them (sign arbitrary).

Everything is batched over the P control points of a :class:`ControlPointSet`. Two paths give
the same state (to rounding, tests/invariance/test_kernel.py): the numpy reference (Pinocchio
Jacobians + broadcast numpy, used when ``kin``/``mass`` are given or ``cps.compiled`` is False),
and by default one compiled call of :class:`invariance.measures.manipulability_kernel.ManipulabilityKernel`
(q, M⁻¹ -> J, ∂J, ∂M⁻¹, A, ∂A), numpy's eigh, one call of
:class:`invariance.measures.manipulability_kernel.EigenKernel`.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from invariance.errors import ConfigurationError, InputShapeError
from invariance.measures.control_points import ControlPointSet, PointKinematics
from invariance.measures.linalg import eigh
from invariance.measures.mass_derivatives import MassMatrixData
from invariance.measures.result import EIG_GAP_RTOL

TRANSLATIONAL = np.hstack([np.zeros((3, 3)), np.eye(3)])
FULL = np.eye(6)


def selection_matrix(selection) -> np.ndarray:
    """Φ of (4.1.12) for twists ordered (ω, v)."""
    if isinstance(selection, str):
        if selection == "translational":
            return TRANSLATIONAL
        if selection == "full":
            return FULL
        raise ConfigurationError(f"selection must be 'translational', 'full' or an (m, 6) array, got {selection!r}")
    Phi = np.asarray(selection, dtype=float)
    if Phi.ndim != 2 or Phi.shape[1] != 6:
        raise InputShapeError("selection", "(m, 6)", Phi.shape)
    return Phi


@dataclass(frozen=True)
class ManipulabilityState:
    """A (P, m, m), dA (P, n, m, m) with dA[p, k] = ∂A_p/∂q_k, and what the measures reuse.

    lam (P, m) descending, U (P, m, m) eigenvectors as columns, dlam (P, n, m) = ∂λ_i/∂q_k
    (A.3.22), dU (P, n, m, m) = ∂U/∂q_k (A.3.24), B (P, n, m, m) = Uᵀ ∂A/∂q_k U,
    degenerate (P, m, m) bool: |λi - λj| <= EIG_GAP_RTOL·λ1 (i ≠ j), whose terms are left out of
    dU. Js = ΦJ (P, m, n), dJs (P, n, m, n), W (n, n), dW (n, n, n) or None for W = I.
    """

    kin: PointKinematics
    selection: np.ndarray
    weight: str
    Js: np.ndarray
    dJs: np.ndarray
    W: np.ndarray
    dW: np.ndarray | None
    A: np.ndarray
    dA: np.ndarray
    lam: np.ndarray
    U: np.ndarray
    B: np.ndarray
    dlam: np.ndarray
    dU: np.ndarray
    degenerate: np.ndarray
    compiled: bool = False  # from the compiled kernels: the measures may use theirs too

    @property
    def n(self) -> int:
        """Number of joints n."""
        return self.Js.shape[-1]

    @property
    def m(self) -> int:
        """Number of selected task coordinates m (the size of A)."""
        return self.Js.shape[1]


def manipulability_matrix(Js, dJs, W=None, dW=None):
    """A = Js W Jsᵀ and dA[k] = ∂A/∂q_k (4.3.40) for Js (P, m, n), dJs (P, n, m, n)."""
    JsT = np.swapaxes(Js, -1, -2)
    if W is None:
        A = Js @ JsT
        T = dJs @ JsT[:, None]
        dA = T + np.swapaxes(T, -1, -2)
        return A, dA
    JW = Js @ W
    A = JW @ JsT
    T = dJs @ np.swapaxes(JW, -1, -2)[:, None]
    dA = T + np.swapaxes(T, -1, -2) + Js[:, None] @ dW[None] @ JsT[:, None]  # J ∂W Jᵀ
    return A, dA


_OFFDIAG: dict[int, np.ndarray] = {}


def _offdiag(m: int) -> np.ndarray:
    """~I (1, m, m) bool, built once per size."""
    if m not in _OFFDIAG:
        _OFFDIAG[m] = ~np.eye(m, dtype=bool)[None]
        _OFFDIAG[m].setflags(write=False)
    return _OFFDIAG[m]


def eigen_decomposition(A: np.ndarray, dA: np.ndarray):
    """Sorted eigen-pairs of A and their derivatives (A.3.22)-(A.3.24), batched.

    Returns lam (P, m) descending, U (P, m, m), B = Uᵀ dA U (P, n, m, m), dlam (P, n, m),
    dU (P, n, m, m), degenerate (P, m, m). Pairs of (numerically) equal eigenvalues are left out
    of (A.3.24) (their eigenvectors are not differentiable); measures that need them flag it.
    """
    lam, U = np.linalg.eigh(A)
    lam, U = lam[:, ::-1], U[:, :, ::-1]
    B = np.swapaxes(U, -1, -2)[:, None] @ dA @ U[:, None]
    dlam = np.diagonal(B, axis1=-2, axis2=-1)
    gap = lam[:, None, :] - lam[:, :, None]  # [p, j, i] = λi - λj
    scale = np.maximum(np.abs(lam[:, :1]), 1e-300)[:, :, None]
    offdiag = _offdiag(lam.shape[1])
    degenerate = (np.abs(gap) <= EIG_GAP_RTOL * scale) & offdiag
    F = np.divide(1.0, gap, out=np.zeros_like(gap), where=offdiag & ~degenerate)  # F[j, i] = 1/(λi - λj)
    dU = U[:, None] @ (F[:, None] * B)
    return lam, U, B, dlam, dU, degenerate


def manipulability(
    cps: ControlPointSet,
    q: np.ndarray,
    weight: str = "kinematic",
    selection="translational",
    kin: PointKinematics | None = None,
    mass: MassMatrixData | None = None,
) -> ManipulabilityState:
    """Manipulability state of all control points at q (compiled kernels, or the numpy reference)."""
    if weight not in ("kinematic", "dynamic"):
        raise ConfigurationError(f"weight must be 'kinematic' (W = I) or 'dynamic' (W = M⁻¹), got {weight!r}")
    Phi = selection_matrix(selection)
    if kin is None and mass is None:
        kern = cps.kernel(weight, Phi)
        if kern is not None:
            return _compiled_state(cps, kern, np.asarray(q, dtype=float), weight, Phi)
    if kin is None:
        kin = cps.kinematics(q)
    if Phi is TRANSLATIONAL:
        Js, dJs = kin.jacobians[:, 3:], kin.djacobians[:, :, 3:]
    elif Phi is FULL:
        Js, dJs = kin.jacobians, kin.djacobians
    else:
        Js, dJs = Phi @ kin.jacobians, Phi @ kin.djacobians
    if weight == "dynamic":
        if mass is None:
            mass = cps.mass_matrix(q)
        W, dW = mass.Minv, mass.dMinv
        A, dA = manipulability_matrix(Js, dJs, W, dW)
    else:
        W, dW = np.eye(cps.n), None
        A, dA = manipulability_matrix(Js, dJs)
    lam, U, B, dlam, dU, deg = eigen_decomposition(A, dA)
    return ManipulabilityState(
        kin=kin, selection=Phi, weight=weight, Js=Js, dJs=dJs, W=W, dW=dW, A=A, dA=dA,
        lam=lam, U=U, B=B, dlam=dlam, dU=dU, degenerate=deg,
    )


def _compiled_state(cps: ControlPointSet, kern, q: np.ndarray, weight: str, Phi: np.ndarray) -> ManipulabilityState:
    """The same state from one call of the compiled kernel (:mod:`invariance.measures.manipulability_kernel`) + eigh."""
    Minv = pin.computeMinverse(cps.model, cps.data, q) if weight == "dynamic" else None
    o = kern.evaluate(q, Minv)
    kin = PointKinematics(q=q.copy(), positions=o["positions"], jacobians=o["jacobians"], djacobians=o["djacobians"])
    W, dW = (o["W"], o["dW"]) if weight == "dynamic" else (cps.eye, None)
    A, dA = o["A"], o["dA"]
    ek = cps.eigen_kernel(Phi.shape[0])
    if ek.compiled.mode == "compiled":
        lam, U = eigh(A)  # numpy.linalg.eigh's gufunc, without its wrapper
        lam, U = lam[:, ::-1], U[:, :, ::-1]
        B, dlam, dU, deg = ek.evaluate(lam, U, dA)
    else:
        lam, U, B, dlam, dU, deg = eigen_decomposition(A, dA)
    return ManipulabilityState(
        kin=kin, selection=Phi, weight=weight, Js=o["Js"], dJs=o["dJs"], W=W, dW=dW, A=A, dA=dA,
        lam=lam, U=U, B=B, dlam=dlam, dU=dU, degenerate=deg, compiled=True,
    )


def compiled_matrices(cps: ControlPointSet, q: np.ndarray, weight: str = "kinematic"):
    """The compiled path of :func:`manipulability` (translational Φ) up to the matrices A, ∂A, without
    their eigen-pairs: the kernel's outputs by name, or None when the kernels are not compiled (the
    hierarchical controller's fused step, :class:`~invariance.control.hierarchical_kernel.FusedStepKernel`,
    computes the eigen-pairs and the rest in one call)."""
    kern = cps.kernel(weight, TRANSLATIONAL)
    if kern is None or kern.compiled.mode != "compiled":
        return None
    q = np.asarray(q, dtype=float)
    Minv = pin.computeMinverse(cps.model, cps.data, q) if weight == "dynamic" else None
    return kern.evaluate(q, Minv)
