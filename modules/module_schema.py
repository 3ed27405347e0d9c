"""Pydantic schema of a module file ``configs/modules/<name>.yaml`` (the data structure of Fig. 3.3).

Units: SI; angles in degrees wherever the field name says ``_deg``. Every coordinate is in the
module frame {i} (section 3.1). See ``configs/modules/README.md`` for a commented example.
"""
from __future__ import annotations

from typing import Annotated, Literal, Optional

from annotated_types import Ge, Gt, Le
from pydantic import BaseModel, ConfigDict, Field

from .appearance import MaterialName
from .quantities import (
    MAX_GEAR_RATIO,
    MAX_INERTIA,
    MAX_JOINT_SPEED_DEG,
    MAX_SPEED,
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
    Size3,
    StrictInt,
)

Vec3 = tuple[Length, Length, Length]  # a direction (a unit vector is checked by the loader)


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class CollisionSpec(_Strict):
    """A collision primitive of a link; its frame is (xyz, rpy_deg) in the module frame."""

    shape: Literal["cylinder", "box", "sphere"]
    radius: Optional[PositiveLength] = None
    length: Optional[PositiveLength] = None
    size: Optional[Size3] = None
    xyz: Position3 = (0.0, 0.0, 0.0)
    rpy_deg: RpyDeg = (0.0, 0.0, 0.0)


class VisualSpec(CollisionSpec):
    """A visual-only shape of a link (drawn, never collided with: it closes gaps between the collision
    shapes of neighbouring links); ``material`` a palette entry (:mod:`modules.appearance`), default
    the module's."""

    material: Optional[MaterialName] = None


class LinkSpec(_Strict):
    """A link element: mass, centre of mass and inertia about the COM in module-frame axes."""

    name: str
    mass: Mass
    com: Position3 = (0.0, 0.0, 0.0)
    inertia: tuple[InertiaEntry, InertiaEntry, InertiaEntry, InertiaEntry, InertiaEntry, InertiaEntry] = Field(
        default=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0), description="[ixx, iyy, izz, ixy, iyz, ixz] (URDF order)"
    )
    collision: list[CollisionSpec] = Field(default_factory=list)
    visual: list[VisualSpec] = Field(default_factory=list)  # drawn in addition to the collision shapes


class JointSpec(_Strict):
    """A joint element. Its screw moves the higher-indexed of its two links (incidence matrix column)
    relative to the lower-indexed one; q keeps that meaning whichever way the module is connected."""

    name: str
    type: Literal["revolute", "prismatic"]
    axis: Vec3
    point: Position3 = (0.0, 0.0, 0.0)
    limits_deg: Optional[tuple[AngleDeg, AngleDeg]] = None  # revolute
    limits_m: Optional[tuple[Length, Length]] = None  # prismatic
    velocity_limit_deg_s: Optional[Annotated[Finite, Gt(0), Le(MAX_JOINT_SPEED_DEG)]] = None
    velocity_limit_m_s: Optional[Annotated[Finite, Gt(0), Le(MAX_SPEED)]] = None
    torque_limit: Annotated[Finite, Gt(0), Le(MAX_TORQUE)] = Field(description="N m (revolute) or N (prismatic)")
    gear_ratio: Annotated[Finite, Gt(0), Le(MAX_GEAR_RATIO)] = 1.0
    rotor_inertia: Annotated[Finite, Ge(0), Le(MAX_INERTIA)] = Field(
        default=0.0, description="kg m^2, motor side, about the axis")
    stiffness: Optional[Annotated[Finite, Gt(0), Le(MAX_STIFFNESS)]] = Field(default=None,
                                                                           description="K_i of section 3.4")


class PortSpec(_Strict):
    """A bidirectional connection port: z = outward normal, x = reference line of the offset angle."""

    name: str
    link: str
    xyz: Position3 = (0.0, 0.0, 0.0)
    rpy_deg: RpyDeg = (0.0, 0.0, 0.0)


class BranchSpec(_Strict):
    """The tree (branch) digit of the protocol: which port faces the parent and which the child."""

    parent: Optional[str] = None
    child: Optional[str] = None
    root_link: Optional[str] = None  # base modules (no parent port): the link fixed to the world


class ToolSpec(_Strict):
    """The tool frame T_{i,e} of an end module: the link it is fixed to and its pose on it."""

    link: str
    xyz: Position3 = (0.0, 0.0, 0.0)
    rpy_deg: RpyDeg = (0.0, 0.0, 0.0)


class ModuleSpec(_Strict):
    """One module file: the module data structure of Fig. 3.3 (links, joints, ports, X_I, branches)."""

    name: str = Field(pattern=r"^[A-Za-z][A-Za-z0-9_]*$")
    id: Annotated[StrictInt, Ge(0), Le(999)]
    kind: Literal["base", "link", "joint", "end", "gripper", "torso"]
    material: Optional[MaterialName] = None  # URDF material of its visuals; default from kind and id (appearance)
    description: str = ""
    sources: dict[str, str] = Field(default_factory=dict)
    links: list[LinkSpec] = Field(min_length=1)
    joints: list[JointSpec] = Field(default_factory=list)
    ports: list[PortSpec] = Field(min_length=1)
    incidence: list[list[StrictInt]] = Field(
        description="N_L x N_J incidence matrix X_I (3.1.1)")
    branches: dict[StrictInt, BranchSpec] = Field(min_length=1)
    tool: Optional[ToolSpec] = None
