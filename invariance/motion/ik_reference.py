"""Reference IK: Pinocchio's closed-loop inverse kinematics example (``inverse-kinematics.py`` of
the Pinocchio examples), for tests and benchmarks of :mod:`invariance.motion.ik`.

    err = log6(oMf⁻¹ oMdes)                      (local error twist, Pinocchio (v, ω) order)
    J   = -Jlog6(oMdes⁻¹ oMf) J_frame,local
    v   = -Jᵀ (J Jᵀ + damp I)⁻¹ err,   q ← integrate(q, dt v)

(the example uses the joint frame; here the frame is any model frame). With ``dt = 1`` it is a
damped Gauss-Newton method; the example's dt = 0.1 converges linearly. Joint limits are not
handled by the example: iterates are clipped to the model's limits here.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from .ik import IKResult
from .se3 import pose_error


def clik_pinocchio(model: pin.Model, frame: str, T_des, q0, *, tolerance: float = 1e-10,
                   max_iterations: int = 1000, dt: float = 1.0, damp: float = 1e-12,
                   lower=None, upper=None, data=None) -> IKResult:
    """Pinocchio CLIK from q0 (one attempt); converged when the log6 error norm ≤ tolerance."""
    data = data or model.createData()
    fid = model.getFrameId(frame)
    oMdes = pin.SE3(np.asarray(T_des, dtype=float))
    lo = model.lowerPositionLimit if lower is None else np.asarray(lower, float)
    hi = model.upperPositionLimit if upper is None else np.asarray(upper, float)
    q = np.array(q0, dtype=float)
    eye = np.eye(6)
    ok, it = False, 0
    for it in range(max_iterations):
        pin.framesForwardKinematics(model, data, q)
        iMd = data.oMf[fid].actInv(oMdes)
        err = pin.log(iMd).vector
        if np.linalg.norm(err) < tolerance:
            ok = True
            break
        J = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL)
        J = -pin.Jlog6(iMd.inverse()) @ J
        v = -J.T @ np.linalg.solve(J @ J.T + damp * eye, err)
        q = np.clip(pin.integrate(model, q, v * dt), lo, hi)
    pin.framesForwardKinematics(model, data, q)
    dp, dr = pose_error(data.oMf[fid].homogeneous, oMdes.homogeneous)
    return IKResult(q, ok, it, 1, dp, dr)
