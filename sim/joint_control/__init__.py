"""Joint-level control in simulation: discrete PID with EWMA derivative and saturated integral
(thesis 2.3.1), automatic gains from the dynamic model, torque control of PyBullet with rotor
emulation, a simulated F/T sensor and admittance control of the tool."""
from .admittance import Admittance, AdmittanceParams, AdmittanceReference
from .gains import design_inertia, tune_pid
from .pid import JointPID, PIDGains
from .torque import TorqueDriver

__all__ = ["Admittance", "AdmittanceParams", "AdmittanceReference", "design_inertia", "tune_pid", "JointPID",
           "PIDGains", "TorqueDriver"]
