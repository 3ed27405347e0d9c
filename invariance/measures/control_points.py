"""Control points on the links of a robot and their Jacobians with exact derivatives.

A control point {c} is a point fixed to one link: a frame of the Pinocchio model (e.g. ``"tool"``,
``"link3"``) or a 1-based link index i (the link moved by joint i, frame ``"link{i}"``), plus an
offset expressed in that frame.

Jacobians are expressed at the point with world-aligned axes (Pinocchio's LOCAL_WORLD_ALIGNED)
and twists ordered (ω, v) as in (A.2.6). For the thesis's J^c in {c}, A^c = R_scᵀ A R_sc: the
eigenvalues are the same and directional measures agree when u^c = R_scᵀ u.

Derivatives of J follow the ad-formula (A.2.10) written for world screws S_j = (ω_j, v_j)
(Pinocchio's ``data.J``): ∂S_j/∂q_k = ad_{S_k} S_j if joint k is a strict ancestor of j. For the
point Jacobian J'_j = (ω_j, v_j + ω_j × p_c) this gives, for joints j, k supporting {c},

    ∂ω_j/∂q_k  = ω_k × ω_j              if k ≺ j (strict ancestor), else 0
    ∂v'_j/∂q_k = ω_k × v'_j              if k ≺ j
               = ω_j × v'_k              otherwise (the point moves along v'_k)

All points are evaluated at once with broadcast numpy (no Python loop over joints or pairs).
"""
from __future__ import annotations

import logging
import threading
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
import pinocchio as pin

from invariance.errors import ConfigurationError, ControlPointError, FrameNotFound
from invariance.measures.mass_derivatives import MassMatrixData, mass_matrix_derivatives
from modules.lie import skew_batch

log = logging.getLogger(__name__)

_SHARED_KERNELS: "OrderedDict[tuple, tuple[Any, Any]]" = OrderedDict()
"""Compiled kernels shared by the point sets of one thread on one model object with the same points
(key: thread, id(model), the kernel's parameters; value: (model, kernel), the model kept alive so
its id is not reused): building a kernel generates its C code (tens of ms) even when the library
is cached on disk, and a sweep or an experiment builds the same point set once per controller."""
_SHARED_MAX = 32


def _shared_kernel(key: tuple, model, build):
    """The shared kernel of ``key`` (built with ``build()`` on first use; least recently used dropped)."""
    full = (threading.get_ident(), id(model)) + key
    hit = _SHARED_KERNELS.get(full)
    if hit is not None and hit[0] is model:
        _SHARED_KERNELS.move_to_end(full)
        return hit[1]
    kern = build()
    _SHARED_KERNELS[full] = (model, kern)
    while len(_SHARED_KERNELS) > _SHARED_MAX:
        _SHARED_KERNELS.popitem(last=False)
    return kern


@dataclass(frozen=True)
class ControlPoint:
    """A point fixed to a link: ``frame`` name or 1-based ``link`` index, plus ``offset`` in it."""

    frame: str | None = None
    link: int | None = None
    offset: tuple[float, float, float] | np.ndarray = (0.0, 0.0, 0.0)
    name: str = ""

    def __post_init__(self):
        if (self.frame is None) == (self.link is None):
            raise ControlPointError(f"ControlPoint {self.name!r}: give exactly one of frame= or link= "
                                    f"(got frame={self.frame!r}, link={self.link!r})")


@dataclass(frozen=True)
class PointKinematics:
    """Kinematics of P control points at one configuration.

    positions (P, 3) world; jacobians (P, 6, n) with rows (ω, v), world-aligned axes at the point;
    djacobians (P, n, 6, n): djacobians[p, k] = ∂J_p/∂q_k.
    """

    q: np.ndarray
    positions: np.ndarray
    jacobians: np.ndarray
    djacobians: np.ndarray


class ControlPointSet:
    """A Pinocchio model, its data and a set of control points, evaluated in one pass.

    The model must have only 1-dof joints (nq = nv = number of joints), as assembled robots do.
    """

    def __init__(self, model: pin.Model, points: Sequence[ControlPoint], compiled: bool = True):
        if model.nq != model.nv or model.njoints - 1 != model.nv:
            raise ConfigurationError(
                f"ControlPointSet needs 1-dof joints only (nq={model.nq}, nv={model.nv}, "
                f"joints={model.njoints - 1})"
            )
        if len(points) == 0:
            raise ControlPointError("ControlPointSet needs at least one control point")
        self.model = model
        self.data = model.createData()
        self.points = tuple(points)
        n = model.nv
        self.n = n
        self.eye = np.eye(n)  # W = I of the kinematic measures (shared, read-only)
        self.eye.setflags(write=False)
        idx_v = np.array([model.joints[j].idx_v for j in range(1, model.njoints)])
        self._vcol = idx_v  # velocity column of joint id j+1
        parent_joint, local = [], []
        for cp in self.points:
            jid, placement = self._resolve(cp)
            parent_joint.append(jid)
            off = np.asarray(cp.offset, dtype=float).reshape(3)
            local.append(placement.rotation @ off + placement.translation)
        self.parent_joint = np.array(parent_joint, dtype=int)  # Pinocchio joint ids (>= 1)
        self.local_positions = np.array(local)  # (P, 3) in the parent joint frame
        # support mask m[p, col]: joint at velocity column col moves point p
        sup = np.zeros((len(self.points), n))
        for p, jid in enumerate(self.parent_joint):
            for j in model.supports[int(jid)][1:]:
                sup[p, model.joints[j].idx_v] = 1.0
        self.support = sup
        # strict ancestry a[k, j] (velocity columns): joint k is a strict ancestor of joint j
        anc = np.zeros((n, n))
        for j in range(1, model.njoints):
            for k in model.supports[j][1:-1]:
                anc[model.joints[k].idx_v, model.joints[j].idx_v] = 1.0
        self.ancestor = anc
        self._unique_joints, self._point_slot = np.unique(self.parent_joint, return_inverse=True)
        # masks of the derivative formula, (P, n_k, 1, n_j)
        mm = sup[:, :, None] * sup[:, None, :]  # [p, k, j] = m_pk m_pj
        self._mask_anc = (mm * anc[None, :, :])[:, :, None, :]
        self._mask_rest = (mm * (1.0 - anc[None, :, :]))[:, :, None, :]
        self._mask_w = (sup[:, None, :] * anc[None, :, :])[:, :, None, :]
        # manipulability() through :mod:`invariance.measures.manipulability_kernel` (one C call)
        self.compiled = compiled
        self._kernels: dict[tuple, Any] = {}  # ManipulabilityKernel (or None: numpy path) / EigenKernel per key

    def _resolve(self, cp: ControlPoint) -> tuple[int, pin.SE3]:
        model = self.model
        name = cp.frame if cp.frame is not None else f"link{cp.link}"
        if model.existFrame(name):
            fr = model.frames[model.getFrameId(name)]
            return int(fr.parentJoint), fr.placement
        if cp.link is not None and 1 <= cp.link < model.njoints:
            return int(cp.link), pin.SE3.Identity()
        raise FrameNotFound(name, [f.name for f in model.frames], model.name, f"ControlPoint {cp.name!r}")

    def __len__(self) -> int:
        return len(self.points)

    def set_local_positions(self, local: np.ndarray) -> None:
        """Move the points on their links: ``local`` (P, 3) in the frames of their parent joints (the
        moving control points of :mod:`invariance.measures.whole_body`, placed anew every step). The
        parent joints, and so the supports, stay; the compiled manipulability kernels take the new offsets
        as inputs (no rebuild)."""
        local = np.array(local, dtype=float)
        if local.shape != self.local_positions.shape:
            raise ControlPointError(f"set_local_positions: expected {self.local_positions.shape}, got {local.shape}")
        self.local_positions = local
        for kern in self._kernels.values():
            if hasattr(kern, "set_offsets"):
                kern.set_offsets(local)

    def kinematics(self, q: np.ndarray) -> PointKinematics:
        """Forward kinematics, point Jacobians and their exact derivatives, one Pinocchio pass."""
        model, data = self.model, self.data
        q = np.asarray(q, dtype=float)
        pin.computeJointJacobians(model, data, q)
        Jw = data.J  # (6, n) world frame, (v, ω)
        w, v = Jw[3:], Jw[:3]
        Rt = [data.oMi[int(j)] for j in self._unique_joints]
        R = np.array([M.rotation for M in Rt])[self._point_slot]
        t = np.array([M.translation for M in Rt])[self._point_slot]
        pos = np.einsum("pij,pj->pi", R, self.local_positions) + t
        # J'_j = (ω_j, v_j + ω_j × p) = (ω_j, v_j - [p] ω_j)
        vp = v[None] - skew_batch(pos) @ w[None]  # (P, 3, n)
        J = np.empty((len(pos), 6, self.n))
        J[:, :3] = w[None] * self.support[:, None, :]
        J[:, 3:] = vp * self.support[:, None, :]
        Wk = skew_batch(w.T)  # (n, 3, 3), [ω_k]
        X = Wk[None] @ vp[:, None]  # (P, n_a, 3, n_b) = ω_a × v'_b
        Y = Wk @ w  # (n_a, 3, n_b) = ω_a × ω_b
        dJ = np.empty((len(pos), self.n, 6, self.n))  # [p, k, row, j]
        dJ[:, :, :3] = Y[None] * self._mask_w
        dJ[:, :, 3:] = X * self._mask_anc + X.transpose(0, 3, 2, 1) * self._mask_rest
        return PointKinematics(q=q.copy(), positions=pos, jacobians=J, djacobians=dJ)

    def mass_matrix(self, q: np.ndarray) -> MassMatrixData:
        """M, M⁻¹ and ∂M⁻¹/∂q_k = -M⁻¹ ∂M/∂q_k M⁻¹ (A.2.14); call after :meth:`kinematics`(q)."""
        return mass_matrix_derivatives(self.model, self.data, q, self._mass_cache())

    def kernel(self, weight: str, Phi: np.ndarray):
        """The compiled :class:`~invariance.measures.manipulability_kernel.ManipulabilityKernel` for (W, Φ),
        built on first use and shared with the other point sets of this thread on the same model object
        with the same points (:data:`_SHARED_KERNELS`); None (numpy path) if compiled evaluation is off, no C
        compiler works, or the kernel cannot be built. Kernels own their buffers: one ControlPointSet per thread."""
        key = (weight, Phi.shape, Phi.tobytes())
        if key not in self._kernels:
            kern = None
            if self.compiled:
                shared = ("manip", weight, Phi.shape, Phi.tobytes(), self.parent_joint.tobytes(),
                          self.local_positions.tobytes(), self.support.tobytes())
                kern = _shared_kernel(shared, self.model, lambda: self._build_kernel(weight, Phi))
            self._kernels[key] = kern
        return self._kernels[key]

    def _build_kernel(self, weight: str, Phi: np.ndarray):
        from invariance.measures.manipulability_kernel import ManipulabilityKernel

        try:
            kern = ManipulabilityKernel(self, weight, Phi)
        except Exception as exc:  # noqa: BLE001 - e.g. a joint type exp6 does not describe
            log.warning("invariance: no manipulability kernel for %s (%s); using numpy", self.model.name, exc)
            return None
        if kern.compiled.mode != "compiled":
            return None  # interpreted CasADi is no faster than the numpy path (warning logged)
        return kern

    def eigen_kernel(self, m: int):
        """The compiled :class:`~invariance.measures.manipulability_kernel.EigenKernel` for m x m manipulability
        matrices."""
        key = ("eig", m)
        if key not in self._kernels:
            from invariance.measures.manipulability_kernel import EigenKernel
            from invariance.measures.result import EIG_GAP_RTOL

            self._kernels[key] = _shared_kernel(("eig", len(self), self.n, m, EIG_GAP_RTOL), None,
                                                lambda: EigenKernel(len(self), self.n, m, EIG_GAP_RTOL))
        return self._kernels[key]

    def _mass_cache(self):
        if not hasattr(self, "_mcache"):
            from invariance.measures.mass_derivatives import MassMatrixStructure

            self._mcache = MassMatrixStructure(self.model)
        return self._mcache
