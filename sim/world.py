"""A PyBullet world holding one fixed-base arm (from a URDF) and scripted objects.

Each :class:`World` owns its own physics client (``DIRECT`` unless ``gui=True`` and a ``DISPLAY``
exists); nothing is global, so several worlds may live side by side (e.g. in parallel tests).

Joints and q
    The movable (revolute and prismatic) joints, in PyBullet joint-index order (the URDF order as
    PyBullet parses it) unless ``joint_names`` gives another order, are q[0..dof-1]. Fixed joints
    are skipped. Limits come from the URDF ``<limit>`` (lower, upper, velocity, effort); a joint
    without position limits (lower > upper, e.g. ``continuous``) gets (-inf, inf), one without a
    velocity limit gets +inf.

Commands and limits (the same in both modes)
    Each :meth:`World.step` applies one command for ``dt`` seconds of simulated time.

    - ``command="velocity"``: u is a joint velocity. With ``acceleration_limits`` it is first
      clipped to what the joint reaches from its velocity in one step at that acceleration
      (|u - q̇| ≤ a_max dt: the ramp of a real drive's velocity interface; without, the velocity
      jumps to u within the step, at any acceleration). It is then clipped to the velocity limits and
      to the velocity that reaches a position limit in exactly one step,
      ``(lower - q)/dt <= u <= (upper - q)/dt``, so the joint stops *at* the limit and is held
      there while the command pushes outward; it leaves the limit as soon as the command points
      inward.
    - ``command="acceleration"``: u is a joint acceleration, clipped to ``acceleration_limits``
      when given. The joint velocity is integrated exactly for constant u over the step and
      saturates at the velocity limit (mid-step if need be); if the resulting position would pass
      a position limit, the joint is put on the limit with zero velocity (an inelastic stop).

Modes
    - ``mode="kinematic"`` (default): the world integrates the command exactly (velocity:
      q+ = q + u dt; acceleration: q+ = q + dq dt + u dt²/2, dq+ = dq + u dt, with the limits
      above) and writes the joint states with ``resetJointState``; no dynamics, no gravity,
      ``stepSimulation`` is never called. The controller's command is followed exactly, as the
      thesis's velocity-level experiments assume. q and dq are kept in float64 by the world
      (PyBullet returns them unchanged).
    - ``mode="dynamic"``: PyBullet integrates the dynamics (inertias from the URDF, gravity) and
      the joints are driven by PyBullet's velocity motors (``VELOCITY_CONTROL``) with the URDF
      effort limit as maximum force (or ``max_force``). The motor's target velocity is the
      limited velocity command, or, for acceleration commands, a reference velocity integrated
      from the commanded accelerations (with the same limits). q and dq are read back from
      PyBullet after ``stepSimulation``; tracking is then only as good as the motors.
    - ``mode="dynamic"`` with an :class:`Actuator` (:meth:`World.set_actuator`, e.g.
      :class:`sim.joint_control.servo.JointServo`: torque control through the joint PID): the
      command is integrated exactly as in kinematic mode, with the same limits, but into a joint
      *reference* (q_r, q̇_r) (:attr:`World.q_ref`), which the actuator tracks over the step; q and
      dq are read back from PyBullet. The velocity motors are not used.

Objects
    :meth:`World.add_object` creates a massless (static, kinematically moved) PyBullet body with
    collision and visual shapes; :meth:`World.place_objects` moves every object to its scripted
    state at time t. Physical collisions between objects and the robot are disabled by default
    (``object_collisions=False``), so objects never push the robot even in dynamic mode; distances
    and contact are measured geometrically (see :mod:`sim.measurements`).

Frames
    Link poses are those of the URDF link frames, not PyBullet's centre-of-mass frames; they are
    composed in float64 from ``getLinkState(..., computeForwardKinematics=1)`` (see
    :meth:`World.link_pose`). The base is placed so that the base
    link's URDF frame is at ``base_position``/``base_orientation`` (quaternion x, y, z, w).
"""
from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, Sequence

import numpy as np
from numpy.typing import ArrayLike

from invariance.objects import ObjectState

from .bullet import pb
from .errors import ExperimentError
from .objects import Box, Capsule, SimObject, Sphere

log = logging.getLogger(__name__)

MODES = ("kinematic", "dynamic")
COMMANDS = ("velocity", "acceleration")


class SimError(ExperimentError, ValueError):
    """A simulation set-up or command is invalid (the message names the value)."""


class Actuator(Protocol):
    """Drives a dynamic-mode world's arm along a joint reference over one step (see the module docstring)."""

    def reset(self, q: np.ndarray, dq: np.ndarray) -> None:
        """The world was reset to (q, q̇): clear the actuator's state."""

    def follow(self, t: float, q_ref: np.ndarray, dq_ref: np.ndarray, q_next: np.ndarray,
               dq_next: np.ndarray) -> None:
        """Drive the arm from t to t + dt, the reference going from (q_ref, dq_ref) to (q_next, dq_next)."""


@dataclass(frozen=True)
class JointSpec:
    """A movable joint: its q index, PyBullet index, child link and URDF limits."""

    name: str
    q_index: int
    bullet_index: int
    link_name: str
    kind: str  # "revolute" or "prismatic"
    lower: float
    upper: float
    velocity_limit: float
    effort_limit: float


def quat_to_matrix(quat: Sequence[float]) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion (x, y, z, w): :func:`modules.lie.matrix_from_quaternion`.

    Bullet's C call is kept as a fast path: it computes the same formula in double precision, bit
    for bit equal to the lie function (tests/sim/test_world.py), and is ~1.4x faster per call,
    which counts here (two calls per link per pose query, every step).
    """
    return np.array(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)


class World:
    """One PyBullet physics client with one fixed-base arm; see the module docstring.

    Parameters
    ----------
    urdf_path: the arm's URDF (loaded with ``URDF_USE_INERTIA_FROM_FILE`` and
        ``URDF_USE_IMPLICIT_CYLINDER``, so inertias and cylinders are exactly the file's).
    base_position, base_orientation: pose of the base link's URDF frame (quaternion x, y, z, w).
    dt: simulated time per step [s] (1 ms by default, as in the thesis).
    mode: "kinematic" or "dynamic". command: "velocity" or "acceleration".
    q0, dq0: initial joint state (default zeros; q0 must satisfy the position limits).
    joint_names: order of q by joint name (default: PyBullet order of the movable joints).
    acceleration_limits: optional |ddq| bounds [rad/s²], the joints' acceleration capability for either
        command (an acceleration command is clipped to them, a velocity command ramped at them).
    gravity: world gravity, used in dynamic mode only.
    max_force: motor force/torque bound in dynamic mode (default: the URDF effort limits).
    object_collisions: let objects collide physically with the robot (dynamic mode).
    gui: open a GUI when a DISPLAY exists (falls back to DIRECT with a warning otherwise).
    """

    def __init__(
        self,
        urdf_path: str | os.PathLike,
        *,
        base_position: ArrayLike = (0.0, 0.0, 0.0),
        base_orientation: ArrayLike = (0.0, 0.0, 0.0, 1.0),
        dt: float = 1e-3,
        mode: str = "kinematic",
        command: str = "velocity",
        q0: ArrayLike | None = None,
        dq0: ArrayLike | None = None,
        joint_names: Sequence[str] | None = None,
        acceleration_limits: Sequence[float] | float | None = None,
        gravity: Sequence[float] = (0.0, 0.0, -9.81),
        max_force: Sequence[float] | float | None = None,
        object_collisions: bool = False,
        gui: bool = False,
    ) -> None:
        if mode not in MODES:
            raise SimError(f"mode={mode!r}: expected one of {MODES}")
        if command not in COMMANDS:
            raise SimError(f"command={command!r}: expected one of {COMMANDS}")
        if not dt > 0.0:
            raise SimError(f"dt={dt!r}: must be positive")
        path = Path(urdf_path)
        if not path.is_file():
            raise SimError(f"urdf_path={str(path)!r}: no such file")
        self.dt = float(dt)
        self.mode = mode
        self.command_type = command
        self.object_collisions = bool(object_collisions)
        self.time = 0.0
        self.steps = 0
        self.client = self._connect(gui)
        self._closed = False
        try:
            self._load(path, base_position, base_orientation, joint_names)
        except Exception:
            self.close()
            raise
        self.acceleration_limits = self._per_joint(acceleration_limits, np.inf, "acceleration_limits")
        self._ramped = bool(np.isfinite(self.acceleration_limits).any())  # velocity commands ramped (_ramp)
        forces = np.array([j.effort_limit for j in self.joints]) if max_force is None else \
            self._per_joint(max_force, np.inf, "max_force")
        self.max_force = forces
        if mode == "dynamic":
            pb.setGravity(*gravity, physicsClientId=self.client)
            pb.setPhysicsEngineParameter(fixedTimeStep=self.dt, physicsClientId=self.client)
        self._objects: dict[str, SimObject] = {}
        self._bodies: dict[str, int] = {}
        self.actuator: Actuator | None = None
        self.reset(np.zeros(self.dof) if q0 is None else q0, dq0)

    # ------------------------------------------------------------------ set-up
    @staticmethod
    def _connect(gui: bool) -> int:
        if gui and os.environ.get("DISPLAY"):
            client = pb.connect(pb.GUI)
        else:
            if gui:
                log.warning("gui=True but no DISPLAY: using DIRECT mode")
            client = pb.connect(pb.DIRECT)
        if client < 0:
            raise SimError("could not connect to a PyBullet physics server")
        return client

    def _load(self, path: Path, position, orientation, joint_names) -> None:
        c = self.client
        flags = pb.URDF_USE_INERTIA_FROM_FILE | pb.URDF_USE_IMPLICIT_CYLINDER
        self.robot = pb.loadURDF(str(path), basePosition=list(position), baseOrientation=list(orientation),
                                 useFixedBase=True, flags=flags, physicsClientId=c)
        self.urdf_path = path
        self.base_link_name = pb.getBodyInfo(self.robot, physicsClientId=c)[0].decode()
        self._base_inertial = pb.getDynamicsInfo(self.robot, -1, physicsClientId=c)[3:5]
        self._link_index = {self.base_link_name: -1}
        movable = []
        for j in range(pb.getNumJoints(self.robot, physicsClientId=c)):
            info = pb.getJointInfo(self.robot, j, physicsClientId=c)
            link = info[12].decode()
            self._link_index[link] = j
            if info[2] in (pb.JOINT_REVOLUTE, pb.JOINT_PRISMATIC):
                lo, hi = float(info[8]), float(info[9])
                if lo > hi:  # PyBullet's marker of "no position limit"
                    lo, hi = -np.inf, np.inf
                vel = float(info[11]) if info[11] > 0 else np.inf
                eff = float(info[10]) if info[10] > 0 else np.inf
                kind = "revolute" if info[2] == pb.JOINT_REVOLUTE else "prismatic"
                movable.append((info[1].decode(), j, link, kind, lo, hi, vel, eff))
        if joint_names is not None:
            by_name = {m[0]: m for m in movable}
            unknown = [n for n in joint_names if n not in by_name]
            if unknown or len(set(joint_names)) != len(movable):
                raise SimError(f"joint_names={list(joint_names)!r}: must be a permutation of the "
                               f"movable joints {sorted(by_name)} of {path}")
            movable = [by_name[n] for n in joint_names]
        self.joints = tuple(JointSpec(m[0], i, m[1], m[2], m[3], *m[4:]) for i, m in enumerate(movable))
        self.dof = len(self.joints)
        self._bullet_idx = [j.bullet_index for j in self.joints]
        self.lower = np.array([j.lower for j in self.joints])
        self.upper = np.array([j.upper for j in self.joints])
        self.velocity_limits = np.array([j.velocity_limit for j in self.joints])
        # Drop PyBullet's default velocity motors (they would hold the joints in dynamic mode).
        pb.setJointMotorControlArray(self.robot, self._bullet_idx, pb.VELOCITY_CONTROL,
                                     forces=[0.0] * self.dof, physicsClientId=c)
        log.debug("loaded %s: %d movable joints %s", path, self.dof, [j.name for j in self.joints])

    def _per_joint(self, value, default: float, name: str) -> np.ndarray:
        if value is None:
            return np.full(self.dof, default)
        arr = np.broadcast_to(np.asarray(value, dtype=float), (self.dof,)).copy()
        if np.any(arr <= 0):
            raise SimError(f"{name}={value!r}: must be positive")
        return arr

    # ------------------------------------------------------------------ state
    @property
    def q(self) -> np.ndarray:
        """Joint positions (copy)."""
        return self._q.copy()

    @property
    def dq(self) -> np.ndarray:
        """Joint velocities (copy)."""
        return self._dq.copy()

    def reset(self, q: ArrayLike, dq: ArrayLike | None = None, time: float = 0.0) -> None:
        """Set the joint state (and the clock); q must satisfy the position limits."""
        q = np.asarray(q, dtype=float).reshape(-1)
        dq = np.zeros(self.dof) if dq is None else np.asarray(dq, dtype=float).reshape(-1)
        if q.shape != (self.dof,) or dq.shape != (self.dof,):
            raise SimError(f"reset: q and dq must have {self.dof} entries, got {q.shape}, {dq.shape}")
        bad = np.flatnonzero((q < self.lower) | (q > self.upper))
        if bad.size:
            j = self.joints[bad[0]]
            raise SimError(f"reset: q[{bad[0]}]={q[bad[0]]} outside the limits [{j.lower}, {j.upper}] "
                           f"of joint {j.name!r}")
        self._q, self._dq = q.copy(), dq.copy()
        self._v_ref = dq.copy()
        self._q_ref, self._dq_ref = q.copy(), dq.copy()
        self._time0, self.steps = float(time), 0
        self.time = self._time0
        self._write_joint_states()
        if self.actuator is not None:
            self.actuator.reset(self.q, self.dq)

    def set_actuator(self, actuator: Actuator) -> None:
        """Let ``actuator`` drive the arm along the integrated reference (dynamic mode only)."""
        if self.mode != "dynamic":
            raise SimError(f"an actuator needs a World in dynamic mode, got mode={self.mode!r}")
        self.actuator = actuator
        self._q_ref, self._dq_ref = self.q, self.dq
        actuator.reset(self.q, self.dq)

    @property
    def q_ref(self) -> np.ndarray | None:
        """The joint reference the actuator tracks (copy; None without an actuator)."""
        return None if self.actuator is None else self._q_ref.copy()

    def _write_joint_states(self) -> None:
        for k, j in enumerate(self._bullet_idx):
            pb.resetJointState(self.robot, j, self._q[k], self._dq[k], physicsClientId=self.client)

    def _read_joint_states(self) -> None:
        states = pb.getJointStates(self.robot, self._bullet_idx, physicsClientId=self.client)
        self._q = np.array([s[0] for s in states])
        self._dq = np.array([s[1] for s in states])

    # ------------------------------------------------------------------ stepping
    def limit_velocity(self, v: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Clip a joint velocity to the velocity limits and to what reaches a position limit in dt."""
        v = np.clip(v, -self.velocity_limits, self.velocity_limits)
        return np.clip(v, (self.lower - q) / self.dt, (self.upper - q) / self.dt)

    def _integrate(self, q: np.ndarray, dq: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(q, dq) after one step of the (limited) command u from (q, dq): the kinematic mode's law."""
        if self.command_type == "velocity":
            v = self.limit_velocity(self._ramp(u, dq), q)
            return np.clip(q + v * self.dt, self.lower, self.upper), v
        return self._integrate_acceleration(q, dq, u)

    def _ramp(self, v: np.ndarray, v0: np.ndarray) -> np.ndarray:
        """A velocity command v reached from v0 at most at the acceleration limits within one step."""
        if not self._ramped:
            return v
        step = self.acceleration_limits * self.dt
        return np.clip(v, v0 - step, v0 + step)

    def _integrate_acceleration(self, q: np.ndarray, dq: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Exact constant-acceleration step with velocity saturation and inelastic position stops."""
        dt, dq, vmax = self.dt, np.clip(dq, -self.velocity_limits, self.velocity_limits), self.velocity_limits
        v1 = dq + a * dt
        q1 = q + dq * dt + 0.5 * a * dt * dt
        sat = np.abs(v1) > vmax
        if np.any(sat):
            vs = np.sign(a[sat]) * vmax[sat]
            tau = (vs - dq[sat]) / a[sat]  # in [0, dt]: time to reach the velocity limit
            q1[sat] = q[sat] + dq[sat] * tau + 0.5 * a[sat] * tau * tau + vs * (dt - tau)
            v1[sat] = vs
        stop = (q1 < self.lower) | (q1 > self.upper)
        q1 = np.clip(q1, self.lower, self.upper)
        v1[stop] = 0.0
        return q1, v1

    def step(self, command: ArrayLike) -> None:
        """Apply one command (velocity or acceleration, per ``command_type``) for dt seconds."""
        u = np.asarray(command, dtype=float).reshape(-1)
        if u.shape != (self.dof,):
            raise SimError(f"step: command must have {self.dof} entries, got shape {np.shape(command)}")
        if not np.all(np.isfinite(u)):
            raise SimError(f"step: command {u.tolist()} is not finite at t={self.time}")
        if self.command_type == "acceleration":
            u = np.clip(u, -self.acceleration_limits, self.acceleration_limits)
        if self.mode == "kinematic":
            self._q, self._dq = self._integrate(self._q, self._dq, u)
            self._write_joint_states()
        elif self.actuator is not None:
            q_next, dq_next = self._integrate(self._q_ref, self._dq_ref, u)
            self.actuator.follow(self.time, self._q_ref, self._dq_ref, q_next, dq_next)
            self._q_ref, self._dq_ref = q_next, dq_next
            self._read_joint_states()
        else:
            if self.command_type == "velocity":
                v = self.limit_velocity(self._ramp(u, self._v_ref), self._q)
            else:
                v = self.limit_velocity(self._v_ref + u * self.dt, self._q)
            self._v_ref = v
            pb.setJointMotorControlArray(self.robot, self._bullet_idx, pb.VELOCITY_CONTROL,
                                         targetVelocities=v.tolist(), forces=self.max_force.tolist(),
                                         physicsClientId=self.client)
            pb.stepSimulation(physicsClientId=self.client)
            self._read_joint_states()
        self.steps += 1
        self.time = self._time0 + self.steps * self.dt  # no drift from summing dt

    # ------------------------------------------------------------------ links
    @property
    def link_names(self) -> list[str]:
        """All link names (base first, then PyBullet link order)."""
        return list(self._link_index)

    def link_index(self, name: str) -> int:
        """PyBullet link index of a URDF link (-1 for the base link)."""
        try:
            return self._link_index[name]
        except KeyError:
            raise SimError(f"link {name!r} is not in {self.urdf_path} (links: {self.link_names})") from None

    def link_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """World position (3,) and rotation matrix (3, 3) of a link's URDF frame.

        Computed in float64 as (COM frame) x (local inertial frame)^-1 from ``getLinkState``
        items 0-3: PyBullet's own URDF-frame items 4-5 are rounded to single precision
        (errors up to ~6e-8 m and ~6e-7 rad), the composition is exact to ~1e-15.
        """
        return self._link_frame(self.link_index(name))

    def _link_frame(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        c = self.client
        if index == -1:  # the base pose PyBullet reports is the base's inertial frame
            com_pos, com_orn = pb.getBasePositionAndOrientation(self.robot, physicsClientId=c)
            loc_pos, loc_orn = self._base_inertial
        else:
            s = pb.getLinkState(self.robot, index, computeForwardKinematics=1, physicsClientId=c)
            com_pos, com_orn, loc_pos, loc_orn = s[0], s[1], s[2], s[3]
        R = quat_to_matrix(com_orn) @ quat_to_matrix(loc_orn).T
        return np.asarray(com_pos, dtype=float) - R @ np.asarray(loc_pos, dtype=float), R

    def link_poses(self, names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
        """URDF-frame positions (n, 3) and rotations (n, 3, 3) of several links in one PyBullet call."""
        idx = [self.link_index(n) for n in names]
        pos, rot = np.zeros((len(idx), 3)), np.zeros((len(idx), 3, 3))
        moving = [k for k, i in enumerate(idx) if i >= 0]
        for k, i in enumerate(idx):
            if i < 0:
                pos[k], rot[k] = self._link_frame(-1)
        if moving:
            states = pb.getLinkStates(self.robot, [idx[k] for k in moving], computeForwardKinematics=1,
                                      physicsClientId=self.client)
            for k, s in zip(moving, states):
                R = quat_to_matrix(s[1]) @ quat_to_matrix(s[3]).T
                pos[k], rot[k] = np.asarray(s[0]) - R @ np.asarray(s[2]), R
        return pos, rot

    def point_position(self, link: str, offset: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
        """World position of a point given in a link's URDF frame."""
        pos, R = self.link_pose(link)
        return pos + R @ np.asarray(offset, dtype=float)

    def point_velocity(self, link: str, offset: Sequence[float] = (0.0, 0.0, 0.0)) -> np.ndarray:
        """World velocity of a point fixed in a link (from PyBullet's COM twist of the link)."""
        index = self.link_index(link)
        if index == -1:
            return np.zeros(3)  # fixed base
        s = pb.getLinkState(self.robot, index, computeLinkVelocity=1, computeForwardKinematics=1,
                            physicsClientId=self.client)
        R = quat_to_matrix(s[1]) @ quat_to_matrix(s[3]).T
        origin = np.asarray(s[0]) - R @ np.asarray(s[2])
        p = origin + R @ np.asarray(offset, dtype=float)
        return np.array(s[6]) + np.cross(np.array(s[7]), p - np.array(s[0]))

    # ------------------------------------------------------------------ objects
    @property
    def objects(self) -> dict[str, SimObject]:
        """Objects in the world by name."""
        return dict(self._objects)

    def body_id(self, name: str) -> int:
        """PyBullet body id of an object."""
        return self._bodies[name]

    def add_object(self, obj: SimObject) -> int:
        """Create the object's PyBullet body at its position at the current time; return its id."""
        if obj.name in self._objects:
            raise SimError(f"an object named {obj.name!r} is already in the world")
        c, shape = self.client, obj.shape
        if isinstance(shape, Sphere):
            col = pb.createCollisionShape(pb.GEOM_SPHERE, radius=shape.radius, physicsClientId=c)
            vis = pb.createVisualShape(pb.GEOM_SPHERE, radius=shape.radius, rgbaColor=list(obj.color),
                                       physicsClientId=c)
        elif isinstance(shape, Box):
            he = list(shape.half_extents)
            col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=he, physicsClientId=c)
            vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=he, rgbaColor=list(obj.color), physicsClientId=c)
        elif isinstance(shape, Capsule):  # along its local z, turned onto its axis by obj.orientation
            col = pb.createCollisionShape(pb.GEOM_CAPSULE, radius=shape.radius, height=shape.length, physicsClientId=c)
            vis = pb.createVisualShape(pb.GEOM_CAPSULE, radius=shape.radius, length=shape.length,
                                       rgbaColor=list(obj.color), physicsClientId=c)
        else:
            raise SimError(f"object {obj.name!r}: unsupported shape {shape!r}")
        state = obj.state(self.time)
        body = pb.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=col, baseVisualShapeIndex=vis,
                                  basePosition=state.position.tolist(), baseOrientation=list(obj.orientation),
                                  physicsClientId=c)
        if not self.object_collisions:
            for link in self._link_index.values():
                pb.setCollisionFilterPair(self.robot, body, link, -1, 0, physicsClientId=c)
        self._objects[obj.name] = obj
        self._bodies[obj.name] = body
        return body

    def place_objects(self, t: float | None = None) -> dict[str, ObjectState]:
        """Move every object to its scripted state at time t (default: now) and return the states."""
        t = self.time if t is None else t
        states = {}
        for name, obj in self._objects.items():
            s = obj.state(t)
            pb.resetBasePositionAndOrientation(self._bodies[name], s.position.tolist(), list(obj.orientation),
                                               physicsClientId=self.client)
            states[name] = s
        return states

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        """Disconnect this world's physics client (idempotent)."""
        if not getattr(self, "_closed", True):
            pb.disconnect(physicsClientId=self.client)
            self._closed = True

    def __enter__(self) -> "World":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:  # best effort; prefer close() or a with-block
        try:
            self.close()
        except Exception:
            pass
