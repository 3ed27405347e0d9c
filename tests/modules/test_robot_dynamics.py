"""Robot dynamics API against Pinocchio on the exported models, for every shipped robot."""
import json

import numpy as np
import pinocchio as pin
import pytest

from modules import assemble
from sim.cli import main

TOL = 1e-9


def test_dynamics_match_pinocchio_with_armature(robot, rng):
    model = robot.to_pinocchio()
    data = model.createData()
    assert np.allclose(model.armature, robot.tree.reflected_rotor_inertias)
    for _ in range(5):
        q, dq, ddq, tau = (robot.random_configuration(rng), rng.normal(size=robot.dof),
                           rng.normal(size=robot.dof), rng.normal(size=robot.dof) * 5)
        M_pin = pin.crba(model, data, q)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        assert np.abs(robot.mass_matrix(q) - M_pin).max() < TOL
        g_pin = pin.computeGeneralizedGravity(model, data, q)
        assert np.abs(robot.gravity(q) - g_pin).max() < TOL
        c_pin = pin.nonLinearEffects(model, data, q, dq) - g_pin
        assert np.abs(robot.coriolis(q, dq) - c_pin).max() < TOL
        assert np.abs(robot.inverse_dynamics(q, dq, ddq) - pin.rnea(model, data, q, dq, ddq)).max() < TOL
        assert np.abs(robot.forward_dynamics(q, dq, tau) - pin.aba(model, data, q, dq, tau)).max() < 1e-8


def test_algorithm_1_equals_pinocchio_composite_inertia_of_fixed_joints(rng, tmp_path):
    """The Gripper's jaw joints are inactive: Algorithm 1 lumps them into the last link. Pinocchio,
    reading the URDF where those joints are fixed, merges the same bodies its own way."""
    robot = assemble("00010-21114-00212-22214-00512-23112-00401")
    path = tmp_path / "g.urdf"
    robot.to_urdf(path)
    model = pin.buildModelFromUrdf(str(path))
    data = model.createData()
    assert model.nq == 6
    # the lumped spatial inertia of the last joint body: mass and first moments, Pinocchio's frame
    pin_last = model.inertias[6]
    assert pin_last.mass == pytest.approx(robot.tree.inertias[5][3, 3], rel=1e-12)
    for _ in range(10):
        q = robot.random_configuration(rng)
        M_pin = pin.crba(model, data, q)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        assert np.abs(robot.mass_matrix(q, rotor_model="none") - M_pin).max() < TOL
        assert np.abs(robot.gravity(q) - pin.computeGeneralizedGravity(model, data, q)).max() < TOL


def test_mass_matrix_derivative_matches_central_differences(rng):
    robot = assemble("modman7")
    q = robot.random_configuration(rng)
    dM = robot.mass_matrix_derivative(q)
    h = 1e-6
    for k in range(robot.dof):
        e = np.zeros(robot.dof)
        e[k] = h
        fd = (robot.mass_matrix(q + e) - robot.mass_matrix(q - e)) / (2 * h)
        assert np.abs(dM[k] - fd).max() < 1e-6 * max(1.0, np.abs(fd).max())


def test_cli_json_reports_mass_rotor_inertia_and_mass_matrix(capsys):
    assert main(["assemble", "modman6", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["total_mass"] == pytest.approx(20.93)
    assert data["reflected_rotor_inertia"] == pytest.approx([1.0, 1.0, 0.4, 0.4, 0.12, 0.12])
    M0 = np.array(data["mass_matrix_q0"])
    assert M0.shape == (6, 6) and np.allclose(M0, M0.T) and np.all(np.linalg.eigvalsh(M0) > 0)
