"""Pinocchio models for the invariance tests: from ``modules.assemble`` when it is available,
otherwise built here with the ``pin.Model`` API (planar 2R, Indy7-like from the public Indy7
parameters, a random branched tree)."""
from __future__ import annotations

import numpy as np
import pinocchio as pin

INDY7_JOINTS = [  # xyz, rpy of each joint in its parent link (URDF), revolute about child z
    ([0.0, 0.0, 0.0775], [0.0, 0.0, 0.0]),
    ([0.0, -0.109, 0.222], [1.570796327, 1.570796327, 0.0]),
    ([-0.45, 0.0, -0.0305], [0.0, 0.0, 0.0]),
    ([-0.267, 0.0, -0.075], [-1.570796327, 0.0, 1.570796327]),
    ([0.0, -0.114, 0.083], [1.570796327, 1.570796327, 0.0]),
    ([-0.168, 0.0, 0.069], [-1.570796327, 0.0, 1.570796327]),
]
INDY7_LINKS = [  # mass, com, [ixx, iyy, izz, ixy, iyz, ixz] of link1..link6
    (11.44444535, [-0.00023749, -0.04310313, 0.13245396], [0.35065005, 0.30479800, 0.06003147, 0.00011931, -0.10984447, -0.00037553]),
    (5.84766553, [-0.29616699, 0.00002254, 0.04483069], [0.03599743, 0.72293306, 0.70024119, -0.00004693, 0.00000176, -0.05240346]),
    (2.68206064, [-0.16804016, 0.00021421, -0.07000383], [0.01617210, 0.11364055, 0.10022522, -0.00011817, -0.00004371, 0.03341882]),
    (2.12987371, [-0.00026847, -0.07098440, 0.07649128], [0.02798891, 0.01443076, 0.01496211, 0.00003893, -0.01266296, -0.00004768]),
    (2.22412271, [-0.09796232, -0.00023114, 0.06445892], [0.01105297, 0.03698291, 0.02754795, 0.00005517, -0.00003740, -0.01481977]),
    (0.38254932, [0.00008147, -0.00046556, 0.03079097], [0.00078982, 0.00079764, 0.00058319, -0.00000034, -0.00000508, 0.00000083]),
]


def _inertia(mass, com, I6):
    ixx, iyy, izz, ixy, iyz, ixz = I6
    I = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    return pin.Inertia(mass, np.array(com), I)


def planar2_model() -> pin.Model:
    """Two-link planar arm, unit links, revolute about z; link frames at the joints, tool at the tip."""
    model = pin.Model()
    model.name = "planar2"
    parent = 0
    for i in range(2):
        placement = pin.SE3(np.eye(3), np.array([1.0 if i else 0.0, 0.0, 0.0]))
        jid = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i + 1}")
        model.appendBodyToJoint(jid, pin.Inertia(1.0, np.array([0.5, 0.0, 0.0]), np.diag([0.01, 0.08, 0.08])), pin.SE3.Identity())
        model.addFrame(pin.Frame(f"link{i + 1}", jid, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
        parent = jid
    model.addFrame(pin.Frame("tool", parent, pin.SE3(np.eye(3), np.array([1.0, 0.0, 0.0])), pin.FrameType.OP_FRAME))
    model.gravity = pin.Motion.Zero()
    return model


def indy7_model() -> pin.Model:
    """Indy7-like 6-dof arm from the public Indy7 parameters (base link fixed, not modelled)."""
    model = pin.Model()
    model.name = "indy7"
    parent = 0
    for i, ((xyz, rpy), link) in enumerate(zip(INDY7_JOINTS, INDY7_LINKS)):
        placement = pin.SE3(pin.rpy.rpyToMatrix(np.array(rpy)), np.array(xyz))
        jid = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i}")
        model.appendBodyToJoint(jid, _inertia(*link), pin.SE3.Identity())
        model.addFrame(pin.Frame(f"link{i + 1}", jid, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
        parent = jid
    model.addFrame(pin.Frame("tool", parent, pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.06])), pin.FrameType.OP_FRAME))
    model.armature = np.array([0.3, 0.3, 0.2, 0.05, 0.05, 0.05])
    return model


def tree_model(seed: int = 3) -> pin.Model:
    """A random 7-joint branched tree (a torso with two arms), mixed revolute/prismatic joints."""
    rng = np.random.default_rng(seed)
    model = pin.Model()
    model.name = "tree7"
    parents = [0, 1, 2, 3, 2, 5, 6]  # joint 5 branches off joint 2
    for i, par in enumerate(parents):
        R = pin.rpy.rpyToMatrix(rng.uniform(-np.pi, np.pi, 3))
        placement = pin.SE3(R, rng.uniform(-0.4, 0.4, 3))
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        jm = pin.JointModelPrismaticUnaligned(axis) if i == 3 else pin.JointModelRevoluteUnaligned(axis)
        jid = model.addJoint(par, jm, placement, f"joint{i + 1}")
        A = rng.normal(size=(3, 3))
        model.appendBodyToJoint(jid, pin.Inertia(rng.uniform(0.5, 3), rng.uniform(-0.2, 0.2, 3), A @ A.T * 0.05 + 0.01 * np.eye(3)), pin.SE3.Identity())
        model.addFrame(pin.Frame(f"link{i + 1}", jid, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    model.armature = rng.uniform(0.0, 0.2, 7)
    return model


def assembled_model(name: str) -> pin.Model | None:
    """``assemble(name).to_pinocchio()`` if modules.assemble works, else None."""
    try:
        from modules import assemble  # type: ignore

        return assemble(name).to_pinocchio()
    except Exception:  # noqa: BLE001 - assembly not available yet
        return None
