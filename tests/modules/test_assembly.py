"""Assembly: branches B^i, activity matrices, reversed (bidirectional) connections, trees, lumping."""
import numpy as np
import pytest

from modules import assemble, connection_transform, lie


def test_connection_transform_is_3_2_7():
    for phi in (0, 90, 180, 270):
        T = connection_transform(phi)
        R = T[:3, :3]
        assert np.allclose(R.T @ R, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
        assert np.allclose(R[:, 2], [0, 0, -1])  # facing ports: normals opposite
        c, s = np.cos(np.radians(phi)), np.sin(np.radians(phi))
        assert np.allclose(R[:, 0], [c, s, 0])  # reference lines turned by φ


def test_activity_matrix_of_the_generalized_module_of_fig_3_2(test_catalog):
    # v4 to the parent, v2 and v3 to children (two chains sharing the module): e2, e3 active
    robot = assemble(["00010-95014-00101", "00010-95024-00101"], catalog=test_catalog)
    inst = next(m for m in robot.modules if m.module.name == "Fig32")
    X_I = inst.module.incidence
    active_cols = [j for j in range(5) if inst.activity[:, j].any()]
    assert [inst.module.joints[j].name for j in active_cols] == ["e2", "e3"]
    assert np.array_equal(inst.activity[:, active_cols], X_I[:, active_cols])
    assert np.array_equal(inst.inactivity, X_I - inst.activity)
    assert inst.branches == (("p4", "e3", "p2"), ("p4", "e3", "e2", "p3"))
    assert robot.dof == 2 and robot.tree.parents.tolist() == [-1, 0]
    assert len(robot.tool_frames) == 2
    # e3 is traversed from v4 to v2: against its direction (v2 < v4), so its screw is negated
    e3 = inst.module.joints[2]
    assert np.allclose(robot.tree.screws[0], -e3.screw)


def test_tree_digit_selects_branch(test_catalog):
    robot = assemble("00010-95034-00101", catalog=test_catalog)  # v2 to the parent, v4 to the child
    inst = robot.modules[1]
    assert inst.branches == (("p2", "e3", "p4"),)
    assert np.allclose(robot.tree.screws[0], inst.module.joints[2].screw)  # v2 -> v4: as written


def _port_to_port(robot, q, label, a, b):
    return lie.inverse(robot.frame_pose(q, f"{label}_{a}")) @ robot.frame_pose(q, f"{label}_{b}")


@pytest.mark.parametrize("module", ["LargeA", "MedB", "SmallB", "OneDof", "LinkA"])
def test_reversed_connection_is_the_inverse_motion(module, rng):
    """Bidirectional module: connected output-first, the transform from its parent port (p1) to its
    child port (p0) is the inverse of the forward transform p0 -> p1, at the same joint readings."""
    fwd = assemble(f"Base-LargeA-{module}:1:90-Dummy")
    rev = assemble(f"Base-LargeA-{module}:2:90-Dummy")
    assert fwd.dof == rev.dof
    n = fwd.dof - 2
    for _ in range(10):
        q_mod = rng.uniform(-2, 2, size=n)
        qf = np.concatenate([rng.uniform(-2, 2, 2), q_mod])
        # in the reversed module the joints come in the opposite order
        qr = np.concatenate([qf[:2], q_mod[::-1]])
        T_f = _port_to_port(fwd, qf, f"m2_{module}", "p0", "p1")
        T_r = _port_to_port(rev, qr, f"m2_{module}", "p1", "p0")
        assert np.allclose(T_r, lie.inverse(T_f), atol=1e-12)
        # and the module hangs on the parent port with p1 facing it
        T_conn = _port_to_port(rev, qr, "m1_LargeA", "p1", "p1")
        assert np.allclose(T_conn, np.eye(4))
        facing = lie.inverse(rev.frame_pose(qr, "m1_LargeA_p1")) @ rev.frame_pose(qr, f"m2_{module}_p1")
        assert np.allclose(facing, connection_transform(90), atol=1e-12)


def test_dual_arm_tree_shares_base_and_torso():
    robot = assemble("modman_dual_arm")
    assert robot.dof == 12
    assert [m.module.name for m in robot.modules].count("Torso") == 1
    torso = next(m for m in robot.modules if m.module.name == "Torso")
    assert torso.child_ports == ("p1", "p2")
    assert robot.tree.parents[0] == -1 and robot.tree.parents[6] == -1  # both arms start at the fixed torso
    q_arm = np.random.default_rng(3).uniform(-2, 2, 6)
    q = np.concatenate([q_arm, q_arm])
    left, right = robot.tool_pose(q, "tool"), robot.tool_pose(q, "tool_2")
    assert left[1, 3] > 0.1 and right[1, 3] < -0.1  # left arm on +y, right arm on -y
    # the same chain after the torso: the same motion relative to its shoulder port
    rel_left = lie.inverse(robot.frame_pose(q, "m1_Torso_p1")) @ left
    rel_right = lie.inverse(robot.frame_pose(q, "m1_Torso_p2")) @ right
    assert np.allclose(rel_left, rel_right, atol=1e-12)


def test_algorithm_1_lumps_inactive_gripper_jaws_into_the_last_link():
    robot = assemble("00010-21114-00212-22214-00512-23112-00401")
    assert robot.dof == 6  # the jaws are inactive (not on any branch)
    grip = robot.modules[-1]
    assert not grip.activity.any() and np.array_equal(grip.inactivity, grip.module.incidence)
    # composite inertia of the last link frame: SmallA's output body + Gripper body and jaws
    small = robot.modules[-2]
    T_small, T_grip = small.home, grip.home
    G = lie.transform_inertia(small.module.links[2].spatial_inertia, np.eye(4))
    for link in grip.module.links:
        G = G + lie.transform_inertia(link.spatial_inertia, lie.inverse(T_small) @ T_grip)
    assert np.allclose(robot.tree.inertias[5], G, atol=1e-12)
    assert robot.tree.inertias[5][3, 3] == pytest.approx(0.4 + 1.06)
    assert robot.total_mass == pytest.approx(3.0 + 4.8 + 3.88 + 3.4 + 3.4 + 2.2 + 1.06)


def test_forward_kinematics_is_the_product_of_modular_kinematics(rng):
    """(3.2.4): T_0e = T_{0,p_pa^1} T_{p_pa^1,p_pa^2} ... T_{p_pa^{m-1},p_pa^m} T_{p_pa^m,e}."""
    robot = assemble("modman7")
    last = robot.modules[-1]
    for _ in range(5):
        q = robot.random_configuration(rng)
        T = np.eye(4)
        for i in range(len(robot.modules) - 1):
            T = T @ robot.module_transform(q, i)
        T_end = lie.inverse(robot.frame_pose(q, f"{last.label}_{last.parent_port}")) @ robot.tool_pose(q)
        assert np.allclose(T @ T_end, robot.tool_pose(q), atol=1e-12)
        # a link module has no joint: its modular kinematics is constant, port to port
        link_a = next(k for k, m in enumerate(robot.modules) if m.module.name == "LinkA")
        assert np.allclose(robot.module_transform(q, link_a), robot.module_transform(np.zeros(robot.dof), link_a))
