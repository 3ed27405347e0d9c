"""Forward kinematics and Jacobians on a :class:`~modules.tree.JointTree` by products of
exponentials, (3.2.4)-(3.2.6) and (A.2.5)-(A.2.7).

Poses are in the world frame (the tree's ``base_pose`` applied). Jacobians are world-aligned with
rows ordered (ω, v) as in the thesis: J @ dq = (ω, ṗ) of the point, ω in world axes and ṗ the
velocity of the point in world coordinates (Pinocchio's LOCAL_WORLD_ALIGNED, rows swapped).
"""
from __future__ import annotations

import numpy as np

from . import lie
from .tree import JointTree


def link_poses(tree: JointTree, q: np.ndarray) -> np.ndarray:
    """T_{world,i}(q) for every joint's link frame {i}: (n, 4, 4)."""
    q = np.asarray(q, dtype=float)
    out = np.empty((tree.dof, 4, 4))
    for i in range(tree.dof):
        p = int(tree.parents[i])
        parent = tree.base_pose if p < 0 else out[p]
        out[i] = parent @ tree.home[i] @ lie.screw_exp(tree.screws[i], q[i])
    return out


def space_twists(tree: JointTree, poses: np.ndarray) -> np.ndarray:
    """Joint screws in world coordinates at the current pose: S_i = Ad_{T_{w,i}} A_i, (n, 6)."""
    S = np.empty((tree.dof, 6))
    for i in range(tree.dof):
        R, p = poses[i][:3, :3], poses[i][:3, 3]
        w = R @ tree.screws[i][:3]
        S[i, :3] = w
        S[i, 3:] = R @ tree.screws[i][3:] + np.cross(p, w)
    return S


def point_jacobian(tree: JointTree, q: np.ndarray, joint: int, point_world: np.ndarray,
                   poses: np.ndarray | None = None) -> np.ndarray:
    """6 x n world-aligned Jacobian (ω; ṗ) of a point fixed to link frame {joint} (-1: the base),
    given by its current world position. Columns of non-ancestor joints are zero (A.2.7)."""
    if poses is None:
        poses = link_poses(tree, q)
    J = np.zeros((6, tree.dof))
    if joint < 0:
        return J
    S = space_twists(tree, poses)
    for k in tree.ancestors(joint):
        w = S[k, :3]
        J[:3, k] = w
        J[3:, k] = S[k, 3:] + np.cross(w, point_world)
    return J
