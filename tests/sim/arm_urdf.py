"""A small 3-dof test arm as a URDF, with analytic geometry for oracle checks.

Layout (all lengths in metres, q = 0 shown):

- ``base_link``: box 0.2 x 0.2 x 0.1 centred at z = 0.05 (mass 2).
- ``j1`` revolute about z at z = 0.1 -> ``link1``: cylinder r = 0.05, length 0.4, centred at
  (0, 0, 0.2) of link1, axis z.
- ``j2`` revolute about y at (0, 0, 0.4) of link1 -> ``link2``: box 0.3 x 0.06 x 0.06 centred at
  (0.15, 0, 0).
- ``j3`` revolute about y at (0.3, 0, 0) of link2 -> ``link3``: sphere r = 0.04 at (0.1, 0, 0).
- ``tool_joint`` fixed at (0.14, 0, 0) of link3 -> ``tool`` (no geometry, tiny mass).

The inertias are deliberately *not* those of the collision shapes (and the inertial frames are
offset), so a PyBullet that recomputed inertia from geometry would be caught.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class LinkSpec:
    name: str
    mass: float
    com: tuple[float, float, float]
    inertia_diag: tuple[float, float, float]
    geometry: str  # URDF <geometry> body
    geometry_origin: tuple[float, float, float]


LINKS = [
    LinkSpec("base_link", 2.0, (0.01, -0.02, 0.05), (0.021, 0.022, 0.023),
             '<box size="0.2 0.2 0.1"/>', (0.0, 0.0, 0.05)),
    LinkSpec("link1", 1.5, (0.0, 0.01, 0.2), (0.011, 0.012, 0.013),
             '<cylinder radius="0.05" length="0.4"/>', (0.0, 0.0, 0.2)),
    LinkSpec("link2", 1.0, (0.15, 0.0, 0.01), (0.0031, 0.0072, 0.0083),
             '<box size="0.3 0.06 0.06"/>', (0.15, 0.0, 0.0)),
    LinkSpec("link3", 0.5, (0.1, 0.0, 0.0), (0.0011, 0.0013, 0.0017),
             '<sphere radius="0.04"/>', (0.1, 0.0, 0.0)),
]

# name, type, parent, child, origin xyz, axis, lower, upper, velocity, effort
JOINTS = [
    ("j1", "revolute", "base_link", "link1", (0, 0, 0.1), (0, 0, 1), -2.9, 2.9, 2.0, 100.0),
    ("j2", "revolute", "link1", "link2", (0, 0, 0.4), (0, 1, 0), -1.5, 1.5, 1.5, 80.0),
    ("j3", "revolute", "link2", "link3", (0.3, 0, 0), (0, 1, 0), -2.0, 2.0, 3.0, 40.0),
]
LOWER = np.array([j[6] for j in JOINTS])
UPPER = np.array([j[7] for j in JOINTS])
VMAX = np.array([j[8] for j in JOINTS])

CYL_RADIUS, CYL_LENGTH = 0.05, 0.4
BOX_HALF = np.array([0.15, 0.03, 0.03])
SPHERE_RADIUS = 0.04
BASE_HALF = np.array([0.1, 0.1, 0.05])


def _vec(v) -> str:
    return " ".join(f"{x:.17g}" for x in v)


def urdf_text() -> str:
    """The test arm's URDF as a string."""
    parts = ['<?xml version="1.0"?>', '<robot name="test_arm">']
    for s in LINKS:
        ix, iy, iz = s.inertia_diag
        geo = f'<origin xyz="{_vec(s.geometry_origin)}" rpy="0 0 0"/><geometry>{s.geometry}</geometry>'
        parts.append(
            f'<link name="{s.name}"><inertial><origin xyz="{_vec(s.com)}" rpy="0 0 0"/>'
            f'<mass value="{s.mass}"/><inertia ixx="{ix}" ixy="0" ixz="0" iyy="{iy}" iyz="0" izz="{iz}"/>'
            f'</inertial><visual>{geo}</visual><collision>{geo}</collision></link>'
        )
    parts.append('<link name="tool"><inertial><origin xyz="0 0 0"/><mass value="0.001"/>'
                 '<inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial></link>')
    for name, typ, parent, child, xyz, axis, lo, hi, vel, eff in JOINTS:
        parts.append(
            f'<joint name="{name}" type="{typ}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{_vec(xyz)}" rpy="0 0 0"/><axis xyz="{_vec(axis)}"/>'
            f'<limit lower="{lo}" upper="{hi}" velocity="{vel}" effort="{eff}"/></joint>'
        )
    parts.append('<joint name="tool_joint" type="fixed"><parent link="link3"/><child link="tool"/>'
                 '<origin xyz="0.14 0 0" rpy="0 0 0"/></joint>')
    parts.append("</robot>")
    return "\n".join(parts)


def write_urdf(path: Path) -> Path:
    """Write the test arm to ``path`` and return it."""
    Path(path).write_text(urdf_text())
    return Path(path)


# ----------------------------------------------------------------------------- analytic model
def _rot(axis: str, a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    if axis == "z":
        return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])  # y


def _T(R: np.ndarray, p) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, p
    return T


def link_frames(q, base: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """World poses (4x4) of the URDF link frames at q, for a base pose ``base`` (default I)."""
    T0 = np.eye(4) if base is None else base
    T1 = T0 @ _T(_rot("z", q[0]), (0, 0, 0.1))
    T2 = T1 @ _T(_rot("y", q[1]), (0, 0, 0.4))
    T3 = T2 @ _T(_rot("y", q[2]), (0.3, 0, 0))
    T4 = T3 @ _T(np.eye(3), (0.14, 0, 0))
    return {"base_link": T0, "link1": T1, "link2": T2, "link3": T3, "tool": T4}


def _to_local(T: np.ndarray, p: np.ndarray) -> np.ndarray:
    return T[:3, :3].T @ (p - T[:3, 3])


def _point_box(x: np.ndarray, half: np.ndarray) -> float:
    """Signed distance from a point to an axis-aligned box centred at 0 (negative inside)."""
    d = np.abs(x) - half
    return float(np.linalg.norm(np.maximum(d, 0.0)) + min(np.max(d), 0.0))


def _point_cylinder(x: np.ndarray, r: float, half_len: float) -> float:
    """Signed distance from a point to a z-axis cylinder centred at 0."""
    d = np.array([np.hypot(x[0], x[1]) - r, abs(x[2]) - half_len])
    return float(np.linalg.norm(np.maximum(d, 0.0)) + min(np.max(d), 0.0))


def sphere_distances(q, centre, radius, base: np.ndarray | None = None) -> dict[str, float]:
    """Analytic signed distance of a sphere (centre, radius) to each link's collision shape."""
    F = link_frames(q, base)
    c = np.asarray(centre, dtype=float)
    out = {}
    out["base_link"] = _point_box(_to_local(F["base_link"], c) - (0, 0, 0.05), BASE_HALF) - radius
    out["link1"] = _point_cylinder(_to_local(F["link1"], c) - (0, 0, 0.2), CYL_RADIUS, CYL_LENGTH / 2) - radius
    out["link2"] = _point_box(_to_local(F["link2"], c) - (0.15, 0, 0), BOX_HALF) - radius
    out["link3"] = float(np.linalg.norm(_to_local(F["link3"], c) - (0.1, 0, 0))) - SPHERE_RADIUS - radius
    return out
