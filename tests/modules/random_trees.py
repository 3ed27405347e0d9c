"""Random, physically valid JointTrees for the dynamics tests (serial or branched)."""
from __future__ import annotations

import numpy as np

from modules import lie
from modules.tree import JointTree


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    Q, R = np.linalg.qr(rng.normal(size=(3, 3)))
    Q = Q @ np.diag(np.sign(np.diag(R)))
    return Q if np.linalg.det(Q) > 0 else -Q


def random_inertia(rng: np.random.Generator) -> np.ndarray:
    """G (ω, v) of a rigid body: mass 0.5-3 kg, centre of mass within 0.15 m of the frame origin.

    The rotational inertia at the centre of mass comes from positive second moments (a, b, c), so
    it is positive definite and satisfies the triangle inequalities.
    """
    m = rng.uniform(0.5, 3.0)
    a, b, c = rng.uniform(0.002, 0.05, size=3)
    R = random_rotation(rng)
    I_c = R @ np.diag([b + c, a + c, a + b]) @ R.T
    return lie.spatial_inertia(m, rng.uniform(-0.15, 0.15, size=3), I_c)


def random_screw(rng: np.random.Generator, prismatic: bool) -> np.ndarray:
    """Unit screw (ω, v) in the link frame: a revolute axis through a random point, or a direction."""
    u = rng.normal(size=3)
    u /= np.linalg.norm(u)
    if prismatic:
        return np.concatenate([np.zeros(3), u])
    p = rng.uniform(-0.1, 0.1, size=3)
    return np.concatenate([u, -np.cross(u, p)])


def random_tree(
    rng: np.random.Generator,
    n: int,
    *,
    branched: bool | str = False,
    prismatic: float = 0.0,
    rotors: bool = True,
    stiffness: float | np.ndarray | None = None,
) -> JointTree:
    """Random tree of n joints; ``prismatic`` is the probability that a joint is prismatic.

    ``branched`` picks each parent uniformly among the base and the ancestors of the previous joint
    (itself included), so joints come in depth-first order: Pinocchio's CRBA assumes every subtree
    occupies contiguous indices (it silently returns a wrong M otherwise). ``branched="any"``
    picks among all earlier joints, a valid JointTree that need not be depth-first. Otherwise the
    chain is serial. Rotors: gear ratios 20-160, rotor inertias 1e-6-5e-5
    kg m², i.e. reflected inertias up to about 1.3 kg m².
    """
    if branched == "any":
        parents = np.array([-1] + [int(rng.integers(-1, i)) for i in range(1, n)])
    elif branched:
        parents = [-1]
        for i in range(1, n):
            chain, j = [-1], i - 1
            while j >= 0:
                chain.append(j)
                j = parents[j]
            parents.append(int(rng.choice(chain)))
        parents = np.array(parents)
    else:
        parents = np.arange(n) - 1
    home = np.array(
        [lie.pose(rng.uniform(-0.3, 0.3, size=3), rng.uniform(-np.pi, np.pi, size=3)) for _ in range(n)]
    )
    screws = np.array([random_screw(rng, rng.random() < prismatic) for _ in range(n)])
    inertias = np.array([random_inertia(rng) for _ in range(n)])
    kwargs = {}
    if rotors:
        kwargs["gear_ratios"] = rng.uniform(20.0, 160.0, size=n)
        kwargs["rotor_inertias"] = rng.uniform(1e-6, 5e-5, size=n)
    if stiffness is not None:
        kwargs["stiffness"] = np.broadcast_to(np.asarray(stiffness, dtype=float), (n,)).copy()
    base = lie.pose(rng.uniform(-0.5, 0.5, size=3), rng.uniform(-np.pi, np.pi, size=3))
    return JointTree(parents, home, screws, inertias, base_pose=base, **kwargs)


def random_state(rng: np.random.Generator, n: int, order: int = 2) -> list[np.ndarray]:
    """q, q̇, q̈, ... up to the given derivative order, each entry of order one."""
    return [rng.uniform(-np.pi, np.pi, size=n)] + [rng.normal(size=n) for _ in range(order)]
