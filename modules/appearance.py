"""How an exported robot looks: one URDF ``<material>`` per module type, and its colour.

The colours only appear in the URDF's ``<visual>`` elements (PyBullet's renderer in ``sim.video``,
the browser replay in ``sim.replay``, any URDF viewer); nothing of the model, the collision shapes
or the measured distances depends on them.

Palette (it reads like the hardware: dark housings, light tubes, a blue accent on the actuators,
darker the larger the actuator):

========================  ==================================================================
material                  used for
========================  ==================================================================
``base``                  base modules (kind ``base``), a serial robot's base link
``torso``                 torso modules
``joint_large``           joint modules of size 1 (module IDs 21T, 41T), and the 1-dof module
``joint_medium``          joint modules of size 2 (22T, 42T)
``joint_small``           joint modules of size 3 (23T, 43T)
``link``                  link modules, the links of a serial robot
``tool``                  end modules, grippers, the link of a serial robot that carries the tool
========================  ==================================================================

A module file may name another palette entry with ``material:``, a serial robot's link likewise,
and a visual-only shape (``visual:`` in either file) its own.
"""
from __future__ import annotations

from typing import Literal, get_args

MaterialName = Literal["base", "torso", "joint_large", "joint_medium", "joint_small", "link", "tool"]

PALETTE: dict[str, tuple[float, float, float, float]] = {  # RGBA in [0, 1]
    "base": (0.22, 0.22, 0.24, 1.0),
    "torso": (0.34, 0.35, 0.37, 1.0),
    "joint_large": (0.05, 0.30, 0.60, 1.0),
    "joint_medium": (0.12, 0.45, 0.78, 1.0),
    "joint_small": (0.36, 0.63, 0.90, 1.0),
    "link": (0.80, 0.81, 0.83, 1.0),
    "tool": (0.13, 0.13, 0.14, 1.0),
}
assert set(PALETTE) == set(get_args(MaterialName))

JOINT_SIZES = {1: "joint_large", 2: "joint_medium", 3: "joint_small"}  # the S of module IDs 2ST / 4ST


def module_material(kind: str, module_id: int) -> str:
    """The palette entry of a module of ``kind`` and ID (see the module docstring)."""
    if kind == "joint":
        if module_id // 100 in (2, 4):
            return JOINT_SIZES.get(module_id // 10 % 10, "joint_medium")
        return "joint_large"
    return {"base": "base", "torso": "torso", "link": "link", "end": "tool", "gripper": "tool"}.get(kind, "link")


def rgba(material: str) -> tuple[float, float, float, float]:
    """The colour of a palette entry."""
    return PALETTE[material]
