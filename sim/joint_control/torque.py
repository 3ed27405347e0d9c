"""Torque control of a :class:`~sim.world.World`'s arm, straight through PyBullet.

``World.step`` drives the joints with velocity motors; the joint controllers here need torque
inputs, so :class:`TorqueDriver` uses the world's body and client directly: ``TORQUE_CONTROL``
with the world's velocity motors already disabled (``World`` sets their force to 0 on load),
PyBullet's default link damping set to 0 (the model has none), one ``stepSimulation`` per call at
the world's ``dt`` (``World`` sets ``fixedTimeStep = dt`` in dynamic mode; use
``World(..., mode="dynamic", dt=1/12000)`` for the 12 kHz joint loop), or at ``dt`` when the caller
set another ``fixedTimeStep`` (:class:`sim.joint_control.servo.JointServo`). The world's own clock and
``q``/``dq`` are not updated: read :meth:`TorqueDriver.state`.

Rotor inertia. PyBullet has no rotor (armature) model: its arm obeys M(q) q̈ + h = τ, while the
geared arm obeys (M(q) + B) q̈ + h = τ with B = diag(r_i² I_rot,i) (``model.armature``). With
``rotor_emulation=True`` (default) the driver applies

    τ_bullet = τ - B q̈*,   q̈* = (M + B)⁻¹ (τ + τ_ext - h)   (Pinocchio ABA with armature, current state),

τ_ext = Jᵀ f the joint torques of the external forces applied for that step (the caller passes
them, see :meth:`TorqueDriver.step`), so PyBullet's acceleration M⁻¹(τ_bullet + τ_ext - h) equals
q̈*: the simulated arm has the rotors' reflected inertia (exact up to the mismatch between
PyBullet's and Pinocchio's M and h, tested to be at rounding level for the URDF inertias). Rotor
friction and joint elasticity are not simulated.
Torques are saturated at the joints' torque limits (``torque_limits``, default the URDF effort).
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pybullet as pb

from ..world import SimError, World


class TorqueDriver:
    """Apply joint torques to a dynamic-mode :class:`World` and step it (see the module docstring)."""

    def __init__(self, world: World, model: pin.Model | None = None, *, rotor_emulation: bool = True,
                 torque_limits=None, dt: float | None = None) -> None:
        if world.mode != "dynamic":
            raise SimError(f"TorqueDriver needs a World in dynamic mode, got mode={world.mode!r}")
        if rotor_emulation and model is None:
            raise SimError("rotor_emulation=True needs the Pinocchio model (with armature) of the arm")
        self.world = world
        self.model = model
        self.data = None if model is None else model.createData()
        self.rotor_emulation = bool(rotor_emulation)
        self.armature = np.zeros(world.dof) if model is None else np.asarray(model.armature, dtype=float).copy()
        self.torque_limits = np.array([j.effort_limit for j in world.joints]) if torque_limits is None else \
            np.broadcast_to(np.asarray(torque_limits, dtype=float), (world.dof,)).copy()
        self.dt = world.dt if dt is None else float(dt)  # the physics step (fixedTimeStep) of one call
        self.time = 0.0
        self.steps = 0
        c, body = world.client, world.robot
        for link in range(-1, pb.getNumJoints(body, physicsClientId=c)):
            pb.changeDynamics(body, link, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                              physicsClientId=c)
        self._idx = [j.bullet_index for j in world.joints]
        self.last_torque = np.zeros(world.dof)

    def reset(self, q, dq=None) -> None:
        """Set the joint state (through ``World.reset``) and the driver's clock to 0."""
        self.world.reset(q, dq)
        self.time, self.steps = 0.0, 0

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, q̇) as PyBullet has them now."""
        s = pb.getJointStates(self.world.robot, self._idx, physicsClientId=self.world.client)
        return np.array([x[0] for x in s]), np.array([x[1] for x in s])

    def step(self, tau, external=None, state=None) -> None:
        """Apply the torques τ (saturated) for one dt. ``external``: the joint torques J^T F of
        external forces applied to the body for this step (with ``applyExternalForce``); the rotor
        emulation needs them, since the rotors resist the acceleration they cause too. ``state``:
        (q, q̇) if the caller has just read :meth:`state` (saves reading it again)."""
        tau = np.clip(np.asarray(tau, dtype=float), -self.torque_limits, self.torque_limits)
        self.last_torque = tau
        applied = tau
        if self.rotor_emulation and np.any(self.armature):
            q, dq = self.state() if state is None else state
            total = tau if external is None else tau + np.asarray(external, dtype=float)
            ddq = pin.aba(self.model, self.data, q, dq, total)
            applied = tau - self.armature * ddq
        pb.setJointMotorControlArray(self.world.robot, self._idx, pb.TORQUE_CONTROL, forces=applied.tolist(),
                                     physicsClientId=self.world.client)
        pb.stepSimulation(physicsClientId=self.world.client)
        self.steps += 1
        self.time = self.steps * self.dt
