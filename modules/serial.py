"""Robots described joint by joint (URDF convention) rather than from modules: the Indy7-like arm
and the two-link planar arm. Each joint's origin places its child link frame in the parent link
frame; the joint turns (or slides) the child about ``axis`` through the child frame's origin."""
from __future__ import annotations

import numpy as np

from . import lie
from .errors import RobotConfigError
from .module import Collision
from .robot import JointInfo, LinkInfo, Robot
from .tree import JointTree


def _inertia(values) -> np.ndarray:
    ixx, iyy, izz, ixy, iyz, ixz = values
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]], dtype=float)


def _segment_cylinder(a, b, radius, material: str | None = None) -> Collision:
    """A cylinder whose axis runs from point a to point b (link frame)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    length = float(np.linalg.norm(d))
    z = d / length
    x = np.cross([0.0, 1.0, 0.0], z) if abs(z[1]) < 0.9 else np.cross([1.0, 0.0, 0.0], z)
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = 0.5 * (a + b)
    return Collision("cylinder", T, radius=radius, length=length, material=material)


def _collisions(specs) -> tuple[Collision, ...]:
    out = []
    for c in specs or ():
        c = c.model_dump(exclude_none=True) if hasattr(c, "model_dump") else c  # SerialCollision or dict
        if "segment" in c:
            out.append(_segment_cylinder(c["segment"][0], c["segment"][1], c["radius"], c.get("material")))
        elif c["shape"] == "sphere":
            out.append(Collision("sphere", lie.translation(c.get("xyz", (0, 0, 0))), radius=c["radius"],
                                 material=c.get("material")))
        else:
            raise RobotConfigError(f"unsupported collision {c!r}: use {{segment: [a, b], radius}} or a sphere")
    return tuple(out)


def serial_robot(cfg, name: str, base_pose: np.ndarray | None = None) -> Robot:
    """Build a Robot from a validated :class:`modules.robot_config.SerialRobotSpec`."""
    link_names = [cfg.base_link] + [j.child for j in cfg.joints]
    if len(set(link_names)) != len(link_names):
        raise RobotConfigError(f"robot {name!r}: link names must be unique: {link_names}")
    frame_of_link = {cfg.base_link: -1}
    parents, homes, screws, joints = [], [], [], []
    for i, js in enumerate(cfg.joints):
        if js.parent not in frame_of_link:
            raise RobotConfigError(f"robot {name!r}: joint {js.name!r} has parent {js.parent!r}, which is not "
                                   "the base link or the child of an earlier joint")
        parents.append(frame_of_link[js.parent])
        frame_of_link[js.child] = i
        homes.append(lie.pose(js.xyz, js.rpy))
        axis = np.asarray(js.axis, float)
        screws.append(np.concatenate([axis, np.zeros(3)]) if js.type == "revolute"
                      else np.concatenate([np.zeros(3), axis]))
        lo = np.radians(js.limit_deg) if js.limit_deg is not None else np.pi
        lower, upper = (-lo, lo) if js.limits_deg is None else np.radians(js.limits_deg)
        joints.append(JointInfo(js.name, js.type, float(lower), float(upper), float(np.radians(js.velocity_deg_s)),
                                float(js.effort), js.gear_ratio, js.rotor_inertia,
                                float(js.stiffness) if js.stiffness else float("inf")))
    n = len(joints)
    link_home = {cfg.base_link: np.eye(4)}
    for i, js in enumerate(cfg.joints):
        link_home[js.child] = link_home[js.parent] @ homes[i]
    links: list[LinkInfo] = []
    inertias, base_inertia = np.zeros((n, 6, 6)), np.zeros((6, 6))
    index: dict[str, int] = {}
    for lname in link_names:
        spec = cfg.links.get(lname)
        if spec is None:
            raise RobotConfigError(f"robot {name!r}: no inertial data for link {lname!r} under 'links'")
        a = frame_of_link[lname]
        jidx = a if a >= 0 else None
        parent = -1 if a < 0 else index[cfg.joints[a].parent]
        material = spec.material or ("base" if a < 0 else "tool" if cfg.tool is not None and cfg.tool.parent == lname
                                     else "link")
        info = LinkInfo(lname, parent, jidx, None, a, np.eye(4), link_home[lname], float(spec.mass),
                        np.asarray(spec.com, float), _inertia(spec.inertia), _collisions(spec.collision),
                        _collisions(spec.visual), material)
        index[lname] = len(links)
        links.append(info)
        if a < 0:
            base_inertia += info.spatial_inertia
        else:
            inertias[a] += info.spatial_inertia
    frames = {l.name: (l.attach, np.eye(4)) for l in links}
    for i in range(n):
        frames[f"link{i + 1}"] = (i, np.eye(4))
    if cfg.tool is not None:
        frames["tool"] = (frame_of_link[cfg.tool.parent], lie.pose(cfg.tool.xyz, cfg.tool.rpy))
    else:
        frames["tool"] = (n - 1, np.eye(4))
    tree = JointTree(np.array(parents, int), np.array(homes), np.array(screws), inertias,
                     base_pose=np.eye(4) if base_pose is None else base_pose, base_inertia=base_inertia,
                     gear_ratios=np.array([j.gear_ratio for j in joints]),
                     rotor_inertias=np.array([j.rotor_inertia for j in joints]),
                     stiffness=np.array([j.stiffness for j in joints]),
                     gravity=np.asarray(cfg.gravity, float))
    return Robot(name, tree, tuple(joints), tuple(links), frames, description=cfg.description or "")
