"""PyBullet torque driver: rotor emulation reproduces (M + B) q̈ = τ + Jᵀf - h; the F/T sensor
returns the applied external force in world coordinates."""
import numpy as np
import pinocchio as pin
import pytest

from modules import assemble
from sim.joint_control.ft_sensor import ForceTorqueSensor, push
from sim.joint_control.torque import TorqueDriver
from sim.robots import robot_world
from sim.world import SimError

Q = np.array([0.1, 0.5, -0.3, 0.8, 0.2, -0.4])
DQ = np.array([0.2, -0.1, 0.3, 0.0, 0.5, 0.1])
TAU = np.array([5.0, 40.0, -10.0, 3.0, 1.0, 0.5])
F = np.array([10.0, -5.0, 3.0])


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    robot = assemble("modman6")
    world = robot_world(robot, tmp_path_factory.mktemp("urdf") / "m6.urdf", mode="dynamic", dt=1 / 12000)
    yield robot, world
    world.close()


@pytest.mark.parametrize("emulate", [False, True])
@pytest.mark.parametrize("external", [False, True])
def test_one_step_acceleration_matches_pinocchio(setup, emulate, external):
    robot, world = setup
    model = robot.to_pinocchio()
    if not emulate:
        model.armature = np.zeros(6)
    drv = TorqueDriver(world, model, rotor_emulation=emulate)
    drv.reset(Q, DQ)
    ext = None
    if external:
        push(world, "tool", F)
        ext = robot.jacobian(Q, "tool")[3:].T @ F
    drv.step(TAU, ext)
    _, dq1 = drv.state()
    want = pin.aba(model, model.createData(), Q, DQ, TAU + (0 if ext is None else ext))
    np.testing.assert_allclose((dq1 - DQ) * 12000, want, rtol=1e-6, atol=1e-6)


def test_sensor_reads_the_applied_force(setup):
    robot, world = setup
    model = robot.to_pinocchio()
    drv = TorqueDriver(world, model)
    drv.reset(Q)
    sensor = ForceTorqueSensor(world, "tool")
    g = pin.computeGeneralizedGravity(model, model.createData(), Q)
    push(world, "tool", F)
    drv.step(g, robot.jacobian(Q, "tool")[3:].T @ F)
    w = sensor.external_wrench()
    np.testing.assert_allclose(w[:3], F, atol=1e-6)
    np.testing.assert_allclose(w[3:], 0.0, atol=1e-6)  # applied at the sensor origin
    # a force off the origin gives the moment r x f about the tool origin
    p, R = world.link_pose("tool")
    r = R @ np.array([0.0, 0.0, 0.05])
    push(world, "tool", F, p + r)
    drv.step(g)
    np.testing.assert_allclose(sensor.external_wrench(), np.concatenate((F, np.cross(r, F))), atol=1e-3)


def test_driver_needs_dynamic_mode(tmp_path):
    robot = assemble("planar2")
    world = robot_world(robot, tmp_path / "p2.urdf")
    try:
        with pytest.raises(SimError):
            TorqueDriver(world, robot.to_pinocchio())
    finally:
        world.close()
