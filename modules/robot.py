"""An assembled robot: its joint tree plus everything needed to name, export and simulate it."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import kinematics, lie
from .errors import AssemblyError
from .module import Collision, Module
from .tree import JointTree


@dataclass(frozen=True)
class JointInfo:
    """Per-joint data, in the order of q."""

    name: str
    type: str  # revolute | prismatic
    lower: float
    upper: float
    velocity_limit: float
    torque_limit: float
    gear_ratio: float
    rotor_inertia: float
    stiffness: float
    module: str | None = None  # instance label of the module that holds it
    module_joint: str | None = None


@dataclass(frozen=True)
class LinkInfo:
    """A physical link. ``attach`` is the joint whose link frame carries it (-1: the base), with the
    constant pose ``offset`` of the link frame in that joint's link frame. ``parent`` and ``joint``
    describe the link tree for URDF export: ``joint`` is the active joint between ``parent`` and this
    link, None for a rigid connection (a port connection or an inactive joint, named ``fixed_name``)."""

    name: str
    parent: int  # index into Robot.links, -1 for the root
    joint: int | None
    fixed_name: str | None
    attach: int
    offset: np.ndarray
    home: np.ndarray  # pose in the base frame at q = 0
    mass: float
    com: np.ndarray  # in the link frame
    inertia: np.ndarray  # 3x3 about the COM, link-frame axes
    collisions: tuple[Collision, ...] = ()
    visuals: tuple[Collision, ...] = ()  # drawn only: the URDF's <visual> without <collision>
    material: str = "link"  # palette entry of its visuals (modules.appearance)

    @property
    def spatial_inertia(self) -> np.ndarray:
        """G of the link in its link frame, (ω, v) ordering."""
        return lie.spatial_inertia(self.mass, self.com, self.inertia)


@dataclass(frozen=True)
class ModuleInstance:
    """A module placed in the assembly with its connection-dependent parameters (section 3.2)."""

    label: str  # e.g. m1_LargeA
    module: Module
    codes: tuple[str, ...]  # connection code(s) that placed it (one per tree digit used)
    parent: int | None  # index of the parent instance
    parent_port: str | None
    child_ports: tuple[str, ...]
    offset_deg: int | None  # φ_i of (3.2.7), None for the base
    home: np.ndarray  # module frame in the base frame at q = 0
    branches: tuple[tuple, ...]  # B^i (3.2.3) per child port: (p_pa, j(1), ..., j(k), p_ch)
    activity: np.ndarray  # X_A
    joint_indices: tuple[int, ...]  # robot joint index of each module joint, -1 if inactive

    @property
    def inactivity(self) -> np.ndarray:
        """X_IA = X_I - X_A (section 3.3)."""
        return self.module.incidence - self.activity


@dataclass(frozen=True)
class Robot:
    """An assembled robot: the joint tree plus joints, links, named frames and modules (section 3.2)."""

    name: str
    tree: JointTree
    joints: tuple[JointInfo, ...]
    links: tuple[LinkInfo, ...]
    frames: dict  # name -> (attach joint, 4x4 offset in that joint's link frame)
    modules: tuple[ModuleInstance, ...] = ()
    chains: tuple[str, ...] = ()
    tool_frames: tuple[str, ...] = ("tool",)
    description: str = ""
    notes: dict = field(default_factory=dict)

    # ---------------------------------------------------------------- basics
    @property
    def dof(self) -> int:
        """Number of active joints n (the length of q)."""
        return self.tree.dof

    @property
    def joint_names(self) -> list[str]:
        """Joint names in the order of q."""
        return [j.name for j in self.joints]

    @property
    def lower_limits(self) -> np.ndarray:
        """Lower joint position limits (n,) [rad or m]."""
        return np.array([j.lower for j in self.joints])

    @property
    def upper_limits(self) -> np.ndarray:
        """Upper joint position limits (n,) [rad or m]."""
        return np.array([j.upper for j in self.joints])

    @property
    def velocity_limits(self) -> np.ndarray:
        """Joint velocity limits (n,) [rad/s or m/s]."""
        return np.array([j.velocity_limit for j in self.joints])

    @property
    def total_mass(self) -> float:
        """Total mass of all links [kg]."""
        return float(sum(link.mass for link in self.links))

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A q drawn uniformly within the joint limits, clipped to [-π, π]."""
        lo = np.maximum(self.lower_limits, -np.pi)
        hi = np.minimum(self.upper_limits, np.pi)
        return rng.uniform(lo, hi)

    def _q(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float).reshape(-1)
        if q.shape != (self.dof,):
            raise ValueError(f"robot {self.name!r} has {self.dof} joints, got q of shape {q.shape}")
        return q

    def _frame(self, name: str) -> tuple[int, np.ndarray]:
        try:
            return self.frames[name]
        except KeyError:
            raise KeyError(f"robot {self.name!r} has no frame {name!r}; frames: {sorted(self.frames)}") from None

    # ---------------------------------------------------------------- kinematics
    def link_poses(self, q) -> np.ndarray:
        """T_{world,i}(q) of the link frames {i} of all joints, (dof, 4, 4)."""
        return kinematics.link_poses(self.tree, self._q(q))

    def frame_pose(self, q, name: str) -> np.ndarray:
        """4x4 world pose of a named frame: a link (``m1_LargeA_l2``, ``link3``), a port
        (``m1_LargeA_p1``), ``tool``, or ``link{i}`` (the link frame of joint i, 1-based)."""
        attach, offset = self._frame(name)
        if attach < 0:
            return self.tree.base_pose @ offset
        return self.link_poses(q)[attach] @ offset

    def tool_pose(self, q, tool: str | None = None) -> np.ndarray:
        """4x4 world pose of a tool frame (default: the first one) at q."""
        return self.frame_pose(q, tool or self.tool_frames[0])

    def module_transform(self, q, i: int) -> np.ndarray:
        """Modular kinematics of module i (3.2.6): T_{p_pa^i, p_pa^{i+1}} from its parent port frame
        to the parent port frame of its (first) child module; for the base, T_{0, p_pa^1}."""
        child = next((k for k, m in enumerate(self.modules) if m.parent == i), None)
        if child is None:
            raise ValueError(f"module {i} ({self.modules[i].label}) has no child module")
        c = self.modules[child]
        T_child = self.frame_pose(q, f"{c.label}_{c.parent_port}")
        m = self.modules[i]
        if m.parent_port is None:
            return lie.inverse(self.tree.base_pose) @ T_child
        return lie.inverse(self.frame_pose(q, f"{m.label}_{m.parent_port}")) @ T_child

    def jacobian(self, q, frame: str, point=None) -> np.ndarray:
        """6 x dof Jacobian of a point on a frame, world-aligned, rows ordered (ω, v) as in the thesis:
        ``J @ dq = (ω, ṗ)`` with ω the angular velocity and ṗ the velocity of the point, both in world
        coordinates. ``point`` is given in the frame's coordinates (default: its origin)."""
        q = self._q(q)
        attach, offset = self._frame(frame)
        poses = kinematics.link_poses(self.tree, q)
        T = (self.tree.base_pose if attach < 0 else poses[attach]) @ offset
        p = T[:3, 3] if point is None else T[:3, :3] @ np.asarray(point, float) + T[:3, 3]
        return kinematics.point_jacobian(self.tree, q, attach, p, poses)

    # ---------------------------------------------------------------- dynamics (section 3.3, A.2)
    def mass_matrix(self, q, *, rotor_model: str = "armature") -> np.ndarray:
        """M(q) = Aᵀ G A (A.2.12) plus the rotors (Lynch & Park 8.9.3; "armature" adds r² I_rot)."""
        from .mass_matrix import mass_matrix

        return mass_matrix(self.tree, self._q(q), rotor_model=rotor_model)

    def mass_matrix_derivative(self, q, *, rotor_model: str = "armature") -> np.ndarray:
        """∂M/∂q_k for all k, (dof, dof, dof) with [k] = ∂M/∂q_k, by (A.2.12)-(A.2.16)."""
        from .mass_matrix import mass_matrix_derivative

        return mass_matrix_derivative(self.tree, self._q(q), rotor_model=rotor_model)

    def coriolis(self, q, dq, *, rotor_model: str = "armature") -> np.ndarray:
        """The vector c(q, dq) of (A.2.11)."""
        from .dynamics import coriolis

        return coriolis(self.tree, self._q(q), self._q(dq), rotor_model=rotor_model)

    def gravity(self, q, *, rotor_model: str = "armature") -> np.ndarray:
        """g(q) of (A.2.11)."""
        from .dynamics import gravity

        return gravity(self.tree, self._q(q), rotor_model=rotor_model)

    def inverse_dynamics(self, q, dq, ddq, *, rotor_model: str = "armature") -> np.ndarray:
        """τ = M q̈ + c + g by recursive Newton-Euler (Lynch & Park 8.9.3 with rotors)."""
        from .dynamics import inverse_dynamics

        return inverse_dynamics(self.tree, self._q(q), self._q(dq), self._q(ddq), rotor_model=rotor_model)

    def forward_dynamics(self, q, dq, tau, *, rotor_model: str = "armature") -> np.ndarray:
        """q̈ = M⁻¹ (τ - c - g)."""
        from .dynamics import forward_dynamics

        return forward_dynamics(self.tree, self._q(q), self._q(dq), self._q(tau), rotor_model=rotor_model)

    def flexible_inverse_dynamics(self, q, dq, ddq, d3q, d4q, **kwargs):
        """Motor torques, motor angles and rates of a robot with flexible joints (section 3.4)."""
        from .flexible import flexible_inverse_dynamics

        return flexible_inverse_dynamics(self.tree, self._q(q), self._q(dq), self._q(ddq), self._q(d3q),
                                         self._q(d4q), **kwargs)

    # ---------------------------------------------------------------- export
    def to_urdf(self, path=None) -> str:
        """URDF text (and file, if `path`): loadable by Pinocchio and by PyBullet (with
        URDF_USE_INERTIA_FROM_FILE). Rotor inertia and gear ratio stay in this model only."""
        from .urdf import robot_to_urdf

        text = robot_to_urdf(self)
        if path is not None:
            from pathlib import Path

            Path(path).write_text(text, encoding="utf-8")
        return text

    def to_pinocchio(self):
        """A pinocchio.Model with the same q, frames ``link{i}``, every link, port and tool frame,
        and ``armature`` = r² I_rot."""
        from .pinocchio_model import robot_to_pinocchio

        try:
            return robot_to_pinocchio(self)
        except AssemblyError:
            raise
        except (RuntimeError, ValueError) as exc:  # Pinocchio refuses a value (inertia, placement)
            raise AssemblyError(f"robot {self.name!r}: no Pinocchio model: {' '.join(str(exc).split())}") from None

    def summary(self) -> dict:
        """Plain-data description (for the command line's --json).

        Raises :class:`~modules.errors.AssemblyError` when the tool pose or the mass matrix at q = 0
        is not finite (a model no number of which can be trusted)."""
        out = self._summary()
        for key in ("tool_pose", "mass_matrix_q0", "reflected_rotor_inertia", "total_mass"):
            if not np.all(np.isfinite(np.asarray(out[key], dtype=float))):
                raise AssemblyError(f"robot {self.name!r}: {key.replace('_', ' ')} is not finite "
                                    f"({np.asarray(out[key]).tolist()}): check the modules' masses, inertias "
                                    "and gear ratios")
        return out

    def _summary(self) -> dict:
        return {
            "name": self.name,
            "chains": list(self.chains),
            "dof": self.dof,
            "total_mass": self.total_mass,
            "joints": [
                {
                    "name": j.name,
                    "type": j.type,
                    "module": j.module,
                    "parent": (self.joints[int(self.tree.parents[i])].name if self.tree.parents[i] >= 0 else None),
                    "lower": j.lower,
                    "upper": j.upper,
                    "velocity_limit": j.velocity_limit,
                    "torque_limit": j.torque_limit,
                    "gear_ratio": j.gear_ratio,
                    "rotor_inertia": j.rotor_inertia,
                    "reflected_rotor_inertia": j.gear_ratio**2 * j.rotor_inertia,
                    "stiffness": None if np.isinf(j.stiffness) else j.stiffness,
                }
                for i, j in enumerate(self.joints)
            ],
            "modules": [
                {"label": m.label, "id": f"{m.module.id:03d}", "codes": list(m.codes), "parent_port": m.parent_port,
                 "child_ports": list(m.child_ports), "offset_deg": m.offset_deg,
                 "branches": [list(b) for b in m.branches]}
                for m in self.modules
            ],
            "tool_pose": self.tool_pose(np.zeros(self.dof)).tolist(),
            "reflected_rotor_inertia": self.tree.reflected_rotor_inertias.tolist(),
            "mass_matrix_q0": self.mass_matrix(np.zeros(self.dof)).tolist(),
        }

