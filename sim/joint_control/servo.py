"""Dynamic actuation of a safety experiment: the joint PID tracks the controller's command in PyBullet.

``mode: dynamic`` (:class:`sim.experiment_config.ActuationSpec`). The control loop runs at 1/dt
(1 kHz); the world integrates each command, with the kinematic mode's law and limits, into a joint
reference (q_r, q̇_r) (:class:`sim.world.World`, :meth:`~sim.world.World.set_actuator`), and
:class:`JointServo` tracks it over the control period with, at ``pid_rate`` = N/dt (PyBullet's
fixed time step is 1/pid_rate):

    q_r(t)  = q_r,k + (q_r,k+1 - q_r,k) (t - t_k) / dt        the chord of the period (exact at both ends)
    τ_ff    = g(q_r,k)                                         ``feedforward="gravity"`` (default)
            = RNEA(q_r,k, (q_r,k+1 - q_r,k)/dt, (q̇_r,k+1 - q̇_r,k)/dt)   ``"inverse_dynamics"``
            = 0                                                ``"none"`` (the hardware's plain PID)
    τ       = JointPID(q_r(t) - q; gains from tune_pid(robot, rate=pid_rate, bandwidth=2π f_bw,
              include_rotor=True)) + τ_ff                     (thesis 2.3.1, saturated at τ_max)

(Pinocchio, rotor inertia B included in RNEA; for velocity commands the inverse-dynamics
acceleration is the one that makes the period's velocity step within the period).

and applies τ through :class:`~sim.joint_control.torque.TorqueDriver` with the rotor inertia
emulated (the arm obeys (M + B) q̈ + h = τ). The measured q, q̇ that the controller gets at the
next step are PyBullet's; ‖q_r - q‖∞ is recorded as ``tracking_error``.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pybullet as pb

from invariance.control.joint.gains import tune_pid
from invariance.control.joint.pid import JointPID, PIDGains

from ..world import SimError, World
from .torque import TorqueDriver

FEEDFORWARD = ("none", "gravity", "inverse_dynamics")


class JointServo:
    """Torque-level tracking of a dynamic-mode :class:`World`'s joint reference (module docstring).

    ``robot``: the assembled :class:`modules.Robot` the world was loaded from (q in the same order);
    ``pid_rate`` [Hz], a whole multiple of 1/``world.dt``; ``bandwidth`` [Hz] of the PID design
    (None: tune_pid's default); ``feedforward``: one of :data:`FEEDFORWARD`; ``gains`` replace the
    designed ones. Attaches itself to the world.
    """

    def __init__(self, world: World, robot, *, pid_rate: float = 4000.0, bandwidth: float | None = None,
                 feedforward: str = "gravity", gains: PIDGains | None = None) -> None:
        if feedforward not in FEEDFORWARD:
            raise SimError(f"feedforward={feedforward!r}: expected one of {FEEDFORWARD}")
        if world.mode != "dynamic":
            raise SimError(f"JointServo needs a World in dynamic mode, got mode={world.mode!r}")
        sub = pid_rate * world.dt
        if not (pid_rate > 0 and abs(sub - round(sub)) <= 1e-9 * max(1.0, sub) and round(sub) >= 1):
            raise SimError(f"pid_rate={pid_rate!r}: must be a whole multiple of the control rate "
                           f"1/dt = {1 / world.dt:g} Hz")
        if robot.dof != world.dof:
            raise SimError(f"JointServo: robot {robot.name!r} has {robot.dof} joints, the world {world.dof}")
        self.world = world
        self.substeps = int(round(sub))
        self.rate = float(pid_rate)
        self.model = robot.to_pinocchio()
        self.data = self.model.createData()
        self.gains = gains or tune_pid(robot, rate=self.rate, include_rotor=True,
                                       bandwidth=None if bandwidth is None else 2 * np.pi * float(bandwidth))
        pb.setPhysicsEngineParameter(fixedTimeStep=1.0 / self.rate, physicsClientId=world.client)
        self.driver = TorqueDriver(world, self.model, rotor_emulation=True,
                                   torque_limits=[j.torque_limit for j in robot.joints], dt=1.0 / self.rate)
        self.pid = JointPID(self.gains, self.rate)
        self.feedforward = feedforward
        world.set_actuator(self)

    def reset(self, q: np.ndarray, dq: np.ndarray) -> None:
        """Clear the PID (integral, derivative filter) and hold q."""
        self.pid.reset(q)

    def follow(self, t: float, q_ref: np.ndarray, dq_ref: np.ndarray, q_next: np.ndarray,
               dq_next: np.ndarray) -> None:
        """Track the period's reference chord from t to t + dt (``substeps`` PID and physics steps)."""
        dt = self.world.dt
        v = (q_next - q_ref) / dt
        ff = None
        if self.feedforward == "gravity":
            ff = pin.computeGeneralizedGravity(self.model, self.data, q_ref)
        elif self.feedforward == "inverse_dynamics":
            ff = pin.rnea(self.model, self.data, q_ref, v, (dq_next - dq_ref) / dt)  # includes model.armature * q̈
        self.pid.set_reference(t, q_ref, v)
        h, pid, driver = 1.0 / self.rate, self.pid, self.driver
        for j in range(self.substeps):
            state = driver.state()
            driver.step(pid.update(t + j * h, state[0], ff), state=state)
