"""Named robots in ``robots/<name>.yaml`` of the configuration directories (the shipped ones plus
``INVARIANCE_CONFIGS`` / ``--configs``, see :mod:`modules.config_paths`): an assembly of modules
(``chain``, ``chains`` for a tree, or ``names``) or a joint-by-joint (``serial``) description, plus an
optional base pose."""
from __future__ import annotations

from pathlib import Path
from typing import Annotated, Literal, Optional

import numpy as np
from annotated_types import Ge, Gt, Le
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from . import lie
from .appearance import MaterialName
from .config_paths import find_config, list_configs
from .errors import ConfigNotFoundError, RobotConfigError
from .module import UNIT_TOLERANCE, inertia_problem
from .quantities import (
    MAX_ANGLE_DEG,
    MAX_GEAR_RATIO,
    MAX_INERTIA,
    MAX_JOINT_SPEED_DEG,
    MAX_STIFFNESS,
    MAX_TORQUE,
    AngleDeg,
    Finite,
    InertiaEntry,
    Length,
    Mass,
    Position3,
    PositiveLength,
    RpyDeg,
    RpyRad,
)
from .yaml_lines import LocatedYaml

Vec3 = tuple[Length, Length, Length]  # a direction (a unit vector is checked)
Accel = Annotated[Finite, Ge(-1e3), Le(1e3)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class BasePose(_Strict):
    """Pose of the robot base in the world: position [m] and roll-pitch-yaw [deg]."""

    xyz: Position3 = (0.0, 0.0, 0.0)
    rpy_deg: RpyDeg = (0.0, 0.0, 0.0)


class SerialJoint(_Strict):
    """One joint of a serial robot: its parent and child links, origin, axis, limits and drive data."""

    name: str
    parent: str
    child: str
    type: Literal["revolute", "prismatic"] = "revolute"
    xyz: Position3
    rpy: RpyRad = (0.0, 0.0, 0.0)
    axis: Vec3 = (0.0, 0.0, 1.0)
    limit_deg: Optional[Annotated[Finite, Gt(0), Le(MAX_ANGLE_DEG)]] = None
    limits_deg: Optional[tuple[AngleDeg, AngleDeg]] = None
    velocity_deg_s: Annotated[Finite, Gt(0), Le(MAX_JOINT_SPEED_DEG)]
    effort: Annotated[Finite, Gt(0), Le(MAX_TORQUE)]
    gear_ratio: Annotated[Finite, Gt(0), Le(MAX_GEAR_RATIO)] = 1.0
    rotor_inertia: Annotated[Finite, Ge(0), Le(MAX_INERTIA)] = 0.0
    stiffness: Optional[Annotated[Finite, Gt(0), Le(MAX_STIFFNESS)]] = None

    @model_validator(mode="after")
    def _physical(self):
        if abs(float(np.linalg.norm(self.axis)) - 1.0) > UNIT_TOLERANCE:
            raise ValueError(f"joint axis must be a unit vector (value: {list(self.axis)})")
        if self.limits_deg is not None and not self.limits_deg[0] < self.limits_deg[1]:
            raise ValueError(f"lower limit must be below upper limit (value: {list(self.limits_deg)})")
        return self


class SerialCollision(_Strict):
    """``{segment: [a, b], radius}`` (a cylinder from a to b) or ``{shape: sphere, radius, xyz}``."""

    segment: Optional[tuple[Position3, Position3]] = None
    shape: Optional[Literal["sphere"]] = None
    radius: PositiveLength
    xyz: Position3 = (0.0, 0.0, 0.0)

    @model_validator(mode="after")
    def _one(self):
        if (self.segment is None) == (self.shape is None):
            raise ValueError("give segment: [a, b] or shape: sphere")
        if self.segment is not None and np.linalg.norm(np.subtract(*self.segment)) < 1e-9:
            raise ValueError(f"segment has zero length (value: {[list(p) for p in self.segment]})")
        return self


class SerialVisual(SerialCollision):
    """A visual-only shape (drawn, never collided with), e.g. a joint housing that closes the gap
    between two links' collision shapes; ``material`` a palette entry (default: the link's)."""

    material: Optional[MaterialName] = None


class SerialLink(_Strict):
    """One link of a serial robot: mass, COM and inertia (ixx, iyy, izz, ixy, iyz, ixz), collision
    shapes, visual-only shapes and the material of its visuals (:mod:`modules.appearance`; default
    ``base`` for the base link, ``tool`` for the tool's link, else ``link``)."""

    mass: Mass
    com: Position3 = (0.0, 0.0, 0.0)
    inertia: tuple[InertiaEntry, InertiaEntry, InertiaEntry, InertiaEntry, InertiaEntry, InertiaEntry] = (0.0,) * 6
    collision: list[SerialCollision] = Field(default_factory=list)
    visual: list[SerialVisual] = Field(default_factory=list)
    material: Optional[MaterialName] = None

    @model_validator(mode="after")
    def _physical(self):
        ixx, iyy, izz, ixy, iyz, ixz = self.inertia
        problem = inertia_problem(self.mass, np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]))
        if problem is not None:
            raise ValueError(problem[0] + ("" if problem[1] is None else f" {problem[1]}"))
        return self


class SerialTool(_Strict):
    """The tool frame of a serial robot: its parent link and its pose on it."""

    parent: str
    xyz: Position3 = (0.0, 0.0, 0.0)
    rpy: RpyRad = (0.0, 0.0, 0.0)


class SerialRobotSpec(_Strict):
    """A joint-by-joint (URDF-like) robot: base link, joints, link inertias, optional tool."""

    base_link: str
    joints: list[SerialJoint] = Field(min_length=1)
    links: dict[str, SerialLink]
    tool: Optional[SerialTool] = None
    gravity: tuple[Accel, Accel, Accel] = (0.0, 0.0, -9.81)
    description: str = ""

    @model_validator(mode="after")
    def _unique(self):
        names = [j.name for j in self.joints]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"joint names must be unique: {dup} given more than once")
        return self


class RobotSpec(_Strict):
    """One robot file: exactly one of chain, chains, names or serial, plus an optional base pose."""

    name: str
    description: str = ""
    source: str = ""
    chain: Optional[str] = None
    chains: Optional[list[str]] = None
    names: Optional[str] = None
    serial: Optional[SerialRobotSpec] = None
    base_pose: BasePose = BasePose()


def robot_config_path(name: str) -> Path | None:
    """The file of the named robot (a user's file wins over a shipped one), None if there is none."""
    try:
        return find_config("robots", name)
    except ConfigNotFoundError:
        return None


def available_robots() -> list[str]:
    """Names of the shipped robots and the user's, sorted."""
    return list(list_configs("robots"))


def load_robot_spec(path: str | Path) -> RobotSpec:
    """The validated :class:`RobotSpec` of a robot file (errors name file, line and field)."""
    doc = LocatedYaml.from_file(path)
    try:
        spec = RobotSpec.model_validate(doc.data)
    except ValidationError as exc:
        err = exc.errors()[0]
        raise RobotConfigError(f"{doc.where(tuple(err['loc']))}: {err['msg']} (value: {err.get('input')!r})") from None
    given = [k for k in ("chain", "chains", "names", "serial") if getattr(spec, k) is not None]
    if len(given) != 1:
        raise RobotConfigError(f"{path}: give exactly one of chain, chains, names, serial (got {given or 'none'})")
    return spec


def base_pose_matrix(spec: RobotSpec) -> np.ndarray:
    """The 4x4 base pose T_{world, base} of a robot file."""
    return lie.pose(spec.base_pose.xyz, np.radians(spec.base_pose.rpy_deg))
