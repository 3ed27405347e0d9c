"""World: URDF loading with file inertias, joint mapping, link frames, commands and limits."""
from __future__ import annotations

import numpy as np
import pybullet as pb
import pytest

from sim.world import SimError, World

from . import arm_urdf as A


def test_inertias_are_the_files(make_world, arm_path):
    w = make_world()
    for spec in A.LINKS[1:]:
        info = pb.getDynamicsInfo(w.robot, w.link_index(spec.name), physicsClientId=w.client)
        assert info[0] == spec.mass
        assert info[2] == pytest.approx(spec.inertia_diag, abs=0, rel=1e-15)
        assert info[3] == pytest.approx(spec.com, abs=1e-15)
    # Control: without URDF_USE_INERTIA_FROM_FILE PyBullet recomputes them from the geometry.
    c = pb.connect(pb.DIRECT)
    try:
        rid = pb.loadURDF(str(arm_path), useFixedBase=True, physicsClientId=c)
        recomputed = pb.getDynamicsInfo(rid, 1, physicsClientId=c)[2]
        assert np.max(np.abs(np.subtract(recomputed, A.LINKS[2].inertia_diag))) > 1e-4
    finally:
        pb.disconnect(c)


def test_joint_mapping_and_limits(make_world):
    w = make_world()
    assert w.dof == 3
    assert [j.name for j in w.joints] == ["j1", "j2", "j3"]  # the fixed tool joint is skipped
    assert [j.q_index for j in w.joints] == [0, 1, 2]
    np.testing.assert_array_equal(w.lower, A.LOWER)
    np.testing.assert_array_equal(w.upper, A.UPPER)
    np.testing.assert_array_equal(w.velocity_limits, A.VMAX)
    assert [j.effort_limit for j in w.joints] == [100.0, 80.0, 40.0]
    assert set(w.link_names) == {"base_link", "link1", "link2", "link3", "tool"}
    assert w.link_index("base_link") == -1

    w2 = make_world(joint_names=["j3", "j1", "j2"])
    w2.reset([0.3, 0.1, 0.2])  # q = (j3, j1, j2)
    states = [pb.getJointState(w2.robot, j, physicsClientId=w2.client)[0] for j in range(3)]
    assert states == [0.1, 0.2, 0.3]
    with pytest.raises(SimError, match="permutation"):
        make_world(joint_names=["j1", "j2"])


def test_link_frames_match_analytic_fk(make_world):
    pos = (0.1, -0.2, 0.3)
    quat = pb.getQuaternionFromEuler((0.1, 0.2, 0.3))
    base = np.eye(4)
    base[:3, 3] = pos
    base[:3, :3] = np.array(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)
    w = make_world(base_position=pos, base_orientation=quat)
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(50):
        q = rng.uniform(A.LOWER, A.UPPER)
        w.reset(q)
        for name, T in A.link_frames(q, base).items():
            p, R = w.link_pose(name)
            worst = max(worst, np.abs(p - T[:3, 3]).max(), np.abs(R - T[:3, :3]).max())
        off = np.array([0.01, 0.02, -0.03])
        T = A.link_frames(q, base)["link2"]
        np.testing.assert_allclose(w.point_position("link2", off), T[:3, :3] @ off + T[:3, 3], atol=1e-12)
    assert worst < 1e-12  # PyBullet's own URDF-frame items would be ~6e-8 off


def test_point_velocity_matches_finite_difference(make_world):
    w = make_world()
    q, dq, h = np.array([0.3, -0.4, 0.9]), np.array([0.5, -0.7, 1.1]), 1e-6
    off = (0.05, 0.01, -0.02)
    w.reset(q, dq)
    v = w.point_velocity("link3", off)
    w.reset(q + h * dq)
    p1 = w.point_position("link3", off)
    w.reset(q - h * dq)
    p0 = w.point_position("link3", off)
    np.testing.assert_allclose(v, (p1 - p0) / (2 * h), atol=1e-8)


def test_kinematic_velocity_is_followed_exactly_until_the_limit(make_world):
    w = make_world()
    q0 = np.array([0.2, 0.0, -0.5])
    w.reset(q0)
    v = np.array([-0.5, 1.0, 2.5])  # j2 reaches 1.5 at t = 1.5, j3 reaches 2.0 at t = 1.0
    worst = 0.0
    for k in range(1, 2001):
        w.step(v)
        t = k * w.dt
        assert w.time == t
        expected = np.clip(q0 + v * t, A.LOWER, A.UPPER)
        worst = max(worst, np.abs(w.q - expected).max())
        assert np.all(w.q >= A.LOWER) and np.all(w.q <= A.UPPER)
    assert worst < 1e-12
    np.testing.assert_array_equal(w.q[1:], [1.5, 2.0])  # held exactly at the limits
    np.testing.assert_array_equal(w.dq, [-0.5, 0.0, 0.0])
    w.step([0.0, -1.0, -1.0])  # an inward command leaves the limit at once
    np.testing.assert_allclose(w.q[1:], [1.5 - 1e-3, 2.0 - 1e-3], atol=1e-15)


def test_velocity_limits_clip_the_command(make_world):
    w = make_world()
    w.step([10.0, -10.0, 10.0])
    np.testing.assert_array_equal(w.dq, [2.0, -1.5, 3.0])
    np.testing.assert_allclose(w.q, [2e-3, -1.5e-3, 3e-3], atol=1e-16)


def test_kinematic_acceleration_integrates_exactly_with_limits(make_world):
    w = make_world(command="acceleration")
    a = np.array([4.0, -3.0, 10.0])
    ts = A.VMAX / np.abs(a)  # time to reach the velocity limit: 0.5, 0.5, 0.3 s
    for k in range(1, 1301):  # j2 reaches -1.5 at t = 1.25 s, j3 reaches 2 at 0.35 s
        w.step(a)
        t = k * w.dt
        tau = np.minimum(t, ts)
        q = 0.5 * a * tau**2 + np.sign(a) * A.VMAX * (t - tau)
        dq = np.sign(a) * np.minimum(np.abs(a) * t, A.VMAX)
        hit = (q < A.LOWER) | (q > A.UPPER)
        np.testing.assert_allclose(w.q, np.clip(q, A.LOWER, A.UPPER), atol=1e-12)
        np.testing.assert_allclose(w.dq, np.where(hit, 0.0, dq), atol=1e-12)
    # j2 (-1.5 rad limit) and j3 (2 rad) have stopped on their limits, j1 (2.9) is still moving.
    np.testing.assert_array_equal(w.q[1:], [-1.5, 2.0])
    np.testing.assert_array_equal(w.dq, [2.0, 0.0, 0.0])


def test_acceleration_limits(make_world):
    w = make_world(command="acceleration", acceleration_limits=1.0)
    w.step([5.0, -5.0, 0.5])
    np.testing.assert_allclose(w.dq, [1e-3, -1e-3, 0.5e-3], atol=1e-18)


def test_velocity_commands_are_ramped_at_the_acceleration_limits(make_world):
    """With acceleration_limits a velocity command is reached at that rate (|Δq̇| ≤ a_max dt per step),
    then clipped to the velocity limits; without, the velocity jumps to the command in one step."""
    w = make_world(acceleration_limits=[40.0, 40.0, 1.0])
    target = np.array([1.0, -10.0, 0.5])
    for k in range(1, 61):
        w.step(target)
        expect = np.clip(target, -np.array([40.0, 40.0, 1.0]) * k * w.dt, np.array([40.0, 40.0, 1.0]) * k * w.dt)
        np.testing.assert_allclose(w.dq, np.clip(expect, -A.VMAX, A.VMAX), atol=1e-12)
    np.testing.assert_allclose(w.dq, [1.0, -1.5, 0.06], atol=1e-12)  # j1 there at 25 ms, j2 at its limit
    w.step([0.0, 0.0, 0.0])  # braking is ramped too
    np.testing.assert_allclose(w.dq, [0.96, -1.46, 0.059], atol=1e-12)
    free = make_world()
    free.step(target)
    np.testing.assert_array_equal(free.dq, [1.0, -1.5, 0.5])


def test_dynamic_mode_tracks_velocity_with_motors(make_world):
    w = make_world(mode="dynamic")
    v = np.array([0.5, 0.8, -1.0])
    for _ in range(400):
        w.step(v)
    assert np.abs(w.dq - v).max() < 1e-3
    assert np.abs(w.q - v * w.time).max() < 5e-3
    for _ in range(2500):  # j2 reaches 1.5 rad and j3 -2 rad: motors hold them at the limits
        w.step(v)
        assert np.all(w.q >= A.LOWER - 1e-3) and np.all(w.q <= A.UPPER + 1e-3)
    np.testing.assert_allclose(w.q[1:], [1.5, -2.0], atol=2e-3)


def test_worlds_are_independent(make_world):
    w1, w2 = make_world(), make_world()
    assert w1.client != w2.client
    w1.step([1.0, 1.0, 1.0])
    assert np.all(w2.q == 0.0)
    assert pb.getJointState(w2.robot, 0, physicsClientId=w2.client)[0] == 0.0


def test_invalid_set_ups_are_rejected(make_world, tmp_path):
    with pytest.raises(SimError, match="mode"):
        make_world(mode="magic")
    with pytest.raises(SimError, match="no such file"):
        World(tmp_path / "missing.urdf")
    with pytest.raises(SimError, match=r"q\[1\]=2.0 outside"):
        make_world(q0=[0.0, 2.0, 0.0])
    w = make_world()
    with pytest.raises(SimError, match="3 entries"):
        w.step([1.0, 2.0])
    with pytest.raises(SimError, match="not finite"):
        w.step([np.nan, 0.0, 0.0])
    with pytest.raises(SimError, match="link 'nope'"):
        w.link_pose("nope")


def test_dynamic_mode_with_acceleration_commands(make_world):
    """Motors track the velocity reference integrated from the accelerations."""
    kin, dyn = make_world(command="acceleration"), make_world(command="acceleration", mode="dynamic")
    a = np.array([1.0, -0.8, 2.0])
    for _ in range(500):
        kin.step(a)
        dyn.step(a)
    np.testing.assert_allclose(dyn.dq, kin.dq, atol=2e-3)  # 0.5 s: dq = (0.5, -0.4, 1.0)
    np.testing.assert_allclose(dyn.q, kin.q, atol=2e-3)


def test_gui_without_display_falls_back_to_direct(make_world, monkeypatch, caplog):
    monkeypatch.delenv("DISPLAY", raising=False)
    with caplog.at_level("WARNING", logger="sim.world"):
        w = make_world(gui=True)
    assert pb.getConnectionInfo(w.client)["connectionMethod"] == pb.DIRECT
    assert "no DISPLAY" in caplog.text


def test_quat_to_matrix_is_the_lie_formula_bit_for_bit():
    """The PyBullet fast path of quat_to_matrix equals modules.lie.matrix_from_quaternion exactly."""
    from modules.lie import matrix_from_quaternion, quaternion_from_matrix
    from sim.world import quat_to_matrix

    rng = np.random.default_rng(5)
    for _ in range(2000):
        q = rng.normal(size=4)
        q = tuple(q / np.linalg.norm(q))
        assert np.array_equal(quat_to_matrix(q), matrix_from_quaternion(q))
        R = matrix_from_quaternion(q)
        np.testing.assert_allclose(matrix_from_quaternion(quaternion_from_matrix(R)), R, atol=1e-15)
