"""Joint-space mass matrix M = Aᵀ G A and its configuration derivatives, (A.2.12)-(A.2.16).

For a tree, the block matrix A of (A.2.13) has the block row of link i

    A_ij = J_j^i = [Ad_{T_{i,j}}] A_j   if joint j is joint i or one of its ancestors, else 0,

(the body Jacobian of link i, column j), and G = diag(G_1, ..., G_n). Its derivative is
(A.2.10), (A.2.16) generalized to a tree:

    ∂A_ij/∂q_k = [ad_{J_j^i}] J_k^i   if j is a strict ancestor of k and k ⪯ i, else 0,

so ∂M/∂q_k = ∂Aᵀ/∂q_k G A + Aᵀ G ∂A/∂q_k (A.2.15) and ∂M⁻¹/∂q_k = -M⁻¹ ∂M/∂q_k M⁻¹ (A.2.14).
Rotor terms (see :mod:`modules.dynamics`): ``"armature"`` adds the constant diag(r² I_rot);
``"full"`` adds in addition the coupling C + Cᵀ with C_ij = r_i I_rot,i â_iᵀ A_{λ(i) j},
â_i = (a_i, 0) the rotor axis in {λ(i)}, differentiated with the same ∂A.
"""
from __future__ import annotations

import numpy as np

from .tree import JointTree
from .tree_kinematics import adjoint_batch, ancestor_matrix, kinematics, rotor_axes, rotor_data


def _check(rotor_model: str) -> None:
    if rotor_model not in ("armature", "full", "none"):
        raise ValueError(f"rotor_model must be 'armature', 'full' or 'none', got {rotor_model!r}")


def _bracket(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """[X, Y] = [ad_X] Y for stacked twists (..., 6) in (ω, v) order."""
    wx, vx, wy, vy = X[..., :3], X[..., 3:], Y[..., :3], Y[..., 3:]
    return np.concatenate([np.cross(wx, wy), np.cross(wx, vy) + np.cross(vx, wy)], axis=-1)


def block_jacobian(tree: JointTree, q) -> np.ndarray:
    """A of (A.2.13) for a tree, as an (n, n, 6) array: [i, j] = J_j^i (zero unless j ⪯ i)."""
    q = np.asarray(q, dtype=float).reshape(tree.dof)
    kin = kinematics(tree, q)
    ad_base = adjoint_batch(kin.poses)  # Ad_{T_{0,i}}
    ad_inv = adjoint_batch(kin.poses, inverse=True)  # Ad_{T_{i,0}}
    S = np.einsum("jab,jb->ja", ad_base, tree.screws)  # spatial screws Ad_{T_{0,j}} A_j
    A = np.einsum("iab,jb->ija", ad_inv, S)
    return A * ancestor_matrix(tree)[:, :, None]


def block_jacobian_derivative(tree: JointTree, A: np.ndarray) -> np.ndarray:
    """∂A/∂q of (A.2.10), (A.2.16) as an (n, n, n, 6) array: [k, i, j] = ∂J_j^i/∂q_k."""
    anc = ancestor_matrix(tree)
    n = tree.dof
    mask = anc.T[:, :, None] & anc[:, None, :] & ~np.eye(n, dtype=bool)[:, None, :]  # [k, i, j]
    X = A[None, :, :, :]  # J_j^i
    Y = np.transpose(A, (1, 0, 2))[:, :, None, :]  # J_k^i at [k, i]
    return _bracket(X, Y) * mask[..., None]


def _rotor_coupling_weights(tree: JointTree) -> tuple[np.ndarray, np.ndarray]:
    """Joints with a rotor on a moving parent, and w_i = r_i I_rot,i a_i (in {λ(i)})."""
    r, I_rot = rotor_data(tree)
    idx = np.flatnonzero((tree.parents >= 0) & (r * I_rot != 0.0))
    w = (r * I_rot)[idx, None] * rotor_axes(tree)[idx]
    return idx, w


def mass_matrix(tree: JointTree, q, *, rotor_model: str = "armature") -> np.ndarray:
    """M(q) = Aᵀ G A (A.2.12) plus the rotor terms of ``rotor_model``."""
    _check(rotor_model)
    A = block_jacobian(tree, q)
    M = np.einsum("ija,iab,ikb->jk", A, tree.inertias, A)
    if rotor_model in ("armature", "full"):
        M[np.diag_indices(tree.dof)] += tree.reflected_rotor_inertias
    if rotor_model == "full":
        idx, w = _rotor_coupling_weights(tree)
        C = np.zeros_like(M)
        C[idx] = np.einsum("ia,ija->ij", w, A[tree.parents[idx], :, :3])
        M += C + C.T
    return 0.5 * (M + M.T)


def mass_matrix_derivative(tree: JointTree, q, *, rotor_model: str = "armature") -> np.ndarray:
    """∂M/∂q as an (n, n, n) array, [k] = ∂M/∂q_k, by (A.2.15) with ∂A from (A.2.10), (A.2.16)."""
    _check(rotor_model)
    A = block_jacobian(tree, q)
    dA = block_jacobian_derivative(tree, A)
    half = np.einsum("kija,iab,ilb->kjl", dA, tree.inertias, A)  # ∂Aᵀ/∂q_k G A
    dM = half + np.transpose(half, (0, 2, 1))
    if rotor_model == "full":
        idx, w = _rotor_coupling_weights(tree)
        dC = np.zeros_like(dM)
        dC[:, idx] = np.einsum("ia,kija->kij", w, dA[:, tree.parents[idx], :, :3])
        dM += dC + np.transpose(dC, (0, 2, 1))
    return dM


def mass_matrix_inverse_derivative(tree: JointTree, q, *, rotor_model: str = "armature") -> np.ndarray:
    """∂M⁻¹/∂q_k = -M⁻¹ (∂M/∂q_k) M⁻¹ (A.2.14), as an (n, n, n) array."""
    Minv = np.linalg.inv(mass_matrix(tree, q, rotor_model=rotor_model))
    dM = mass_matrix_derivative(tree, q, rotor_model=rotor_model)
    return -np.einsum("ab,kbc,cd->kad", Minv, dM, Minv)
