"""URDF export: every link's inertia, inactive joints fixed, masses, PyBullet and Pinocchio load it."""
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pybullet as p
import pytest

from modules import assemble, available_robots
from modules.urdf import urdf_link_frame_offsets

WITH_GRIPPER = "00010-21114-00212-22214-00512-23112-00401"


def _parse(robot):
    return ET.fromstring(robot.to_urdf())


@pytest.mark.parametrize("name", available_robots() + [WITH_GRIPPER])
def test_urdf_carries_every_link_inertia(name):
    robot = assemble(name)
    root = _parse(robot)
    links = {l.get("name"): l for l in root.findall("link")}
    offsets = urdf_link_frame_offsets(robot)
    for k, link in enumerate(robot.links):
        el = links[link.name]
        assert float(el.find("inertial/mass").get("value")) == pytest.approx(link.mass, abs=1e-12)
        if link.mass > 0:
            xyz = np.array(el.find("inertial/origin").get("xyz").split(), float)
            assert np.allclose(xyz, link.com - offsets[k], atol=1e-11)
            I = el.find("inertial/inertia")
            assert float(I.get("ixx")) == pytest.approx(link.inertia[0, 0], rel=1e-11)
            assert float(I.get("iyz")) == pytest.approx(link.inertia[1, 2], rel=1e-11, abs=1e-15)
    total = sum(float(l.find("inertial/mass").get("value")) for l in links.values())
    assert total == pytest.approx(robot.total_mass, rel=1e-12)


def test_inactive_joints_export_as_fixed_and_mass_is_the_sum_of_modules():
    robot = assemble(WITH_GRIPPER)
    root = _parse(robot)
    joints = {j.get("name"): j.get("type") for j in root.findall("joint")}
    assert joints["m6_Gripper_jaw_left_inactive"] == "fixed"
    assert joints["m6_Gripper_jaw_right_inactive"] == "fixed"
    assert sum(t in ("revolute", "prismatic") for t in joints.values()) == 6
    module_mass = sum(m.module.mass for m in robot.modules)
    urdf_mass = sum(float(l.find("inertial/mass").get("value")) for l in root.findall("link"))
    assert urdf_mass == pytest.approx(module_mass, rel=1e-12)
    assert "gear_ratio 100" in robot.to_urdf() and "rotor_inertia" in robot.to_urdf()


@pytest.mark.parametrize("name", ["modman6", "indy7", "modman_dual_arm"])
def test_pybullet_loads_the_urdf_with_file_inertias(name, tmp_path):
    robot = assemble(name)
    path = tmp_path / "r.urdf"
    robot.to_urdf(path)
    cid = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(path), useFixedBase=True, flags=p.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        movable = [j for j in range(p.getNumJoints(body, physicsClientId=cid))
                   if p.getJointInfo(body, j, physicsClientId=cid)[2] != p.JOINT_FIXED]
        assert len(movable) == robot.dof
        by_name = {l.name: l for l in robot.links}
        for j in range(p.getNumJoints(body, physicsClientId=cid)):
            link_name = p.getJointInfo(body, j, physicsClientId=cid)[12].decode()
            if link_name not in by_name:
                continue  # tool frames
            mass, _, inertia_diag = p.getDynamicsInfo(body, j, physicsClientId=cid)[:3]
            link = by_name[link_name]
            assert mass == pytest.approx(link.mass, abs=1e-9)
            if link.mass > 0:
                principal = np.sort(np.linalg.eigvalsh(link.inertia))
                assert np.allclose(np.sort(inertia_diag), principal, rtol=1e-6)
    finally:
        p.disconnect(cid)


def test_pinocchio_urdf_model_has_the_robot_mass(tmp_path):
    robot = assemble("modman7")
    path = tmp_path / "r.urdf"
    robot.to_urdf(path)
    model = pin.buildModelFromUrdf(str(path))
    assert sum(i.mass for i in model.inertias) == pytest.approx(robot.total_mass)
