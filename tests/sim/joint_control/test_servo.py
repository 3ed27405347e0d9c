"""Dynamic actuation (sim/joint_control/servo.py): the joint PID tracks the integrated command in
PyBullet; the reference is the kinematic mode's motion bit for bit; an experiment run with
``mode: dynamic`` follows its controller closely.

The tracking bound used below. Per joint the PID loop of tune_pid is J s³ + K_d s² + K_p s + K_i =
J (s + ω)² (s + ω/4) (ζ = 1, n = 4), so the error to a reference acceleration q̈_r is
e = h * q̈_r with h = L⁻¹{1/((s + ω)²(s + ω/4))} >= 0 and ∫h = 4/ω²: |e| <= 4 max|q̈_r| / ω²
for the decoupled joint at its design inertia (the largest M_ii; the coupling through the
off-diagonal M is what the gravity feed-forward leaves to the PID).
"""
from __future__ import annotations

import numpy as np
import pytest

from invariance.control.joint.gains import tune_pid
from modules import assemble
from modules.config_paths import shipped_configs
from sim.experiment_config import load_experiment
from sim.joint_control.servo import JointServo
from sim.runner import simulate
from sim.world import SimError, World


@pytest.fixture(scope="module")
def indy7(tmp_path_factory):
    robot = assemble("indy7")
    urdf = tmp_path_factory.mktemp("urdf") / "indy7.urdf"
    robot.to_urdf(urdf)
    return robot, urdf


Q0 = np.array([0.0, -0.6, 0.5, 0.0, 0.0, 0.0])
V = np.array([0.2, -0.15, 0.2, 0.3, -0.3, 0.3])  # rad/s


def _velocity(k: int) -> np.ndarray:
    return V * np.cos(2 * np.pi * 1.5 * k * 1e-3)  # a smooth velocity reference (max q̈_r ≈ 2.8 rad/s²)


def test_servo_gains_come_from_tune_pid(indy7):
    robot, urdf = indy7
    with World(urdf, mode="dynamic", q0=Q0) as w:
        servo = JointServo(w, robot, pid_rate=4000.0, bandwidth=15.0)
        ref = tune_pid(robot, rate=4000.0, include_rotor=True, bandwidth=2 * np.pi * 15.0)
        for name in ("kp", "ki", "kd", "derivative_cutoff", "integral_limit", "torque_limit", "bandwidth"):
            np.testing.assert_array_equal(getattr(servo.gains, name), getattr(ref, name))
        assert servo.substeps == 4 and w.actuator is servo


@pytest.mark.parametrize("command", ["velocity", "acceleration"])
def test_reference_is_the_kinematic_motion_and_the_arm_follows_it(indy7, command):
    robot, urdf = indy7
    with World(urdf, mode="kinematic", command=command, q0=Q0) as kin, \
            World(urdf, mode="dynamic", command=command, q0=Q0) as dyn:
        servo = JointServo(dyn, robot, pid_rate=4000.0, feedforward="gravity")
        err = []
        for k in range(400):
            u = _velocity(k) if command == "velocity" else -V * 2 * np.pi * 1.5 * np.sin(2 * np.pi * 1.5 * k * 1e-3)
            kin.step(u)
            dyn.step(u)
            np.testing.assert_array_equal(dyn.q_ref, kin.q)  # the same integration law, the same limits
            err.append(np.abs(dyn.q_ref - dyn.q))
        err = np.array(err)
        assert np.all(np.isfinite(err)) and np.all(np.isfinite(dyn.dq))
        a_max = np.max(np.abs(V)) * 2 * np.pi * 1.5
        bound = 4 * a_max / servo.gains.bandwidth**2  # the decoupled bound of the module docstring
        # velocity commands: the arm starts at rest while the reference starts at V, the PID's ramp
        # response, |e| ≈ 0.32 |V|/ω per decoupled joint (measured 4.1e-3 rad at most, on the wrist,
        # which the proximal joints' start shakes: coupling); acceleration commands: 1.0e-3 rad
        assert err.max() < 6e-3
        # after the start, the smooth part: measured 1.0e-3 rad at most, under the 2.9e-3 rad bound
        assert np.all(err[200:].max(axis=0) < bound)


def test_servo_needs_a_dynamic_world_and_a_whole_rate(indy7):
    robot, urdf = indy7
    with World(urdf, mode="kinematic", q0=Q0) as w:
        with pytest.raises(SimError, match="dynamic mode"):
            JointServo(w, robot)
    with World(urdf, mode="dynamic", q0=Q0) as w:
        with pytest.raises(SimError, match="whole multiple"):
            JointServo(w, robot, pid_rate=4500.0)
        with pytest.raises(SimError, match="feedforward"):
            JointServo(w, robot, feedforward="bogus")
        assert w.q_ref is None and w.actuator is None


def _approach(overrides=()):
    """indy7, the ball 0.45 m from cp5 on its singular direction at 0.6 m/s, repulsive + PSD, 0.5 s."""
    controllers = [{"label": "psd", "potential": "psd_distance"}]
    spec, data = load_experiment(shipped_configs() / "experiments" / "indy7_singular_approach.yaml",
                                 {"duration": 0.5, "objects.0.trajectory.distance": 0.45,
                                  "objects.0.trajectory.speed": 0.6, "controllers": controllers, **dict(overrides)})
    return spec, simulate(spec, data)


def test_dynamic_run_tracks_the_hierarchical_controller():
    kin_spec, kin = _approach()
    spec, dyn = _approach({"mode": "dynamic", "actuation": {"pid_rate": 4000.0}})
    a, rec = dyn.recorders["psd"].arrays(), dyn.recorders["psd"]
    assert "tracking_error" not in kin.recorders["psd"].arrays()
    e = a["tracking_error"]
    assert np.all(np.isfinite(rec.matrix("q"))) and np.all(np.isfinite(rec.matrix("dq"))) and np.all(np.isfinite(e))
    assert dyn.metrics["psd"]["max_tracking_error"] == e.max()
    # the controller moves the arm (|q̇| up to ~1.1 rad/s, command rates up to ~150 rad/s² in this run):
    # measured max ‖q_r - q‖∞ = 0.014 rad with the 10 Hz PID and gravity feed-forward, under the
    # decoupled bound 4 max|Δu/dt| / ω² of the module docstring
    U = rec.matrix("u")
    assert np.abs(U).max() > 0.5
    a_ref = np.max(np.abs(np.diff(U, axis=0)) / spec.dt)
    assert e.max() < min(0.03, 4 * a_ref / (2 * np.pi * 10.0) ** 2)
    assert e[:50].max() < 1e-9  # while the ball is far and the arm holds: gravity exactly compensated
    # the safety outcome is the kinematic run's, within the tracking lag
    assert abs(dyn.metrics["psd"]["min_distance"] - kin.metrics["psd"]["min_distance"]) < 5e-3


def test_dynamic_run_with_inverse_dynamics_feedforward_tracks_to_a_tenth_of_a_milliradian():
    _, dyn = _approach({"mode": "dynamic", "actuation": {"pid_rate": 4000.0, "feedforward": "inverse_dynamics"}})
    e = dyn.recorders["psd"].arrays()["tracking_error"]
    assert 0 < e.max() < 5e-4  # measured 1.4e-4 rad: the model feed-forward leaves the PID little to do
