"""Lie-group helpers on SE(3) with twists ordered (ω, v), as in Appendix A.2 (A.2.2)-(A.2.4).

All functions take and return float64 numpy arrays. Pinocchio orders twists (v, ω); the single
place where the project converts between the two orderings is :func:`swap_twist_order`.
"""
from __future__ import annotations

import numpy as np


def skew(w: np.ndarray) -> np.ndarray:
    """[ω] of (A.2.4): the 3x3 skew-symmetric matrix with [ω] x = ω × x."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def rotation_exp(w: np.ndarray, theta: float) -> np.ndarray:
    """Rodrigues' formula e^{[ω]θ} for a unit axis ω."""
    k = skew(w)
    return np.eye(3) + np.sin(theta) * k + (1.0 - np.cos(theta)) * (k @ k)


def screw_exp(screw: np.ndarray, theta: float) -> np.ndarray:
    """e^{[A]θ} of (A.2.2) for a unit screw A = (ω, v): ‖ω‖ = 1 (revolute) or ω = 0, ‖v‖ = 1."""
    w, v = screw[:3], screw[3:]
    T = np.eye(4)
    if not np.any(w):
        T[:3, 3] = v * theta
        return T
    k = skew(w)
    s, c = np.sin(theta), np.cos(theta)
    T[:3, :3] = np.eye(3) + s * k + (1.0 - c) * (k @ k)
    T[:3, 3] = (theta * np.eye(3) + (1.0 - c) * k + (theta - s) * (k @ k)) @ v
    return T


def inverse(T: np.ndarray) -> np.ndarray:
    """T⁻¹ for T ∈ SE(3)."""
    R, p = T[:3, :3], T[:3, 3]
    Ti = np.eye(4)
    Ti[:3, :3] = R.T
    Ti[:3, 3] = -R.T @ p
    return Ti


def adjoint(T: np.ndarray) -> np.ndarray:
    """[Ad_T] (6x6) for twists (ω, v): V_a = [Ad_{T_ab}] V_b."""
    R, p = T[:3, :3], T[:3, 3]
    Ad = np.zeros((6, 6))
    Ad[:3, :3] = R
    Ad[3:, 3:] = R
    Ad[3:, :3] = skew(p) @ R
    return Ad


def ad(V: np.ndarray) -> np.ndarray:
    """[ad_V] (6x6), the Lie bracket [V1, V2] = [ad_V1] V2, for V = (ω, v)."""
    out = np.zeros((6, 6))
    out[:3, :3] = skew(V[:3])
    out[3:, 3:] = skew(V[:3])
    out[3:, :3] = skew(V[3:])
    return out


def translation(p) -> np.ndarray:
    """Pure translation in SE(3)."""
    T = np.eye(4)
    T[:3, 3] = p
    return T


def rpy_to_matrix(rpy) -> np.ndarray:
    """URDF convention: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def matrix_to_rpy(R: np.ndarray) -> np.ndarray:
    """Inverse of :func:`rpy_to_matrix` (URDF roll-pitch-yaw)."""
    pitch = np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0]))
    if np.isclose(np.cos(pitch), 0.0, atol=1e-12):
        roll = 0.0
        yaw = np.arctan2(-R[0, 1], R[1, 1])
    else:
        roll = np.arctan2(R[2, 1], R[2, 2])
        yaw = np.arctan2(R[1, 0], R[0, 0])
    return np.array([roll, pitch, yaw])


def pose(xyz=(0.0, 0.0, 0.0), rpy=(0.0, 0.0, 0.0)) -> np.ndarray:
    """4x4 pose from a translation and URDF roll-pitch-yaw angles."""
    T = np.eye(4)
    T[:3, :3] = rpy_to_matrix(rpy)
    T[:3, 3] = xyz
    return T


def spatial_inertia(mass: float, com, inertia_com) -> np.ndarray:
    """G (6x6, (ω, v) ordering) of a body in a frame where its centre of mass is at `com`.

    Kinetic energy ½ Vᵀ G V with V = (ω, v) the twist of that frame:
    G = [[I_c + m[p]ᵀ[p], m[p]], [-m[p], m·1]] (Lynch & Park eq. 8.32 shifted by Ad).
    """
    S = skew(np.asarray(com, dtype=float))
    G = np.zeros((6, 6))
    G[:3, :3] = np.asarray(inertia_com, dtype=float) + mass * (S.T @ S)
    G[:3, 3:] = mass * S
    G[3:, :3] = -mass * S
    G[3:, 3:] = mass * np.eye(3)
    return G


def transform_inertia(G: np.ndarray, T_ab: np.ndarray) -> np.ndarray:
    """Inertia G_b given in frame {b}, expressed in frame {a}: G_a = Ad_{T_ba}ᵀ G_b Ad_{T_ba}."""
    Ad = adjoint(inverse(T_ab))
    return Ad.T @ G @ Ad


def swap_twist_order(x: np.ndarray) -> np.ndarray:
    """(ω, v) <-> (v, ω) along the first axis: the one conversion point to Pinocchio's ordering."""
    x = np.asarray(x)
    return np.concatenate([x[3:6], x[0:3]], axis=0)
