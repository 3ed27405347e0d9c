"""Flexible-joint inverse dynamics (section 3.4): rigid limit, closed form, derivatives, simulation."""
from __future__ import annotations

from math import factorial

import numpy as np
import pytest

from modules import dynamics as dyn
from modules import lie
from modules.flexible import flexible_inverse_dynamics
from modules.tree import JointTree

from .random_trees import random_tree


def with_stiffness(tree: JointTree, K) -> JointTree:
    return JointTree(**{**tree.__dict__, "stiffness": np.broadcast_to(np.asarray(K, float), (tree.dof,)).copy()})


def polynomial_trajectory(rng, n, degree=5):
    """q(t) = Σ_m c_m t^m / m!, returned as a function of (t, derivative order)."""
    c = [rng.uniform(-1.0, 1.0, size=n) for _ in range(degree + 1)]

    def q(t, k=0):
        return sum(c[m] * t ** (m - k) / factorial(m - k) for m in range(k, degree + 1))

    return q


def derivatives(traj, t):
    return [traj(t, k) for k in range(5)]


@pytest.fixture(scope="module")
def tree():
    return random_tree(np.random.default_rng(21), 8, branched=True, prismatic=0.25)


def test_rigid_joints_give_rigid_inverse_dynamics(tree):
    rng = np.random.default_rng(0)
    s = derivatives(polynomial_trajectory(rng, tree.dof), 0.4)
    tau_rigid = dyn.inverse_dynamics(tree, *s[:3])
    for t in (tree, with_stiffness(tree, np.inf)):
        res = flexible_inverse_dynamics(t, *s)
        assert np.abs(res.tau - tau_rigid).max() < 1e-10
        assert np.array_equal(res.theta, s[0]) and np.array_equal(res.ddtheta, s[2])
        tau_none = dyn.inverse_dynamics(tree, *s[:3], rotor_model="none")
        assert np.abs(res.spring_torque - tau_none).max() < 1e-10


def test_error_to_rigid_model_falls_like_one_over_K(tree):
    rng = np.random.default_rng(1)
    s = derivatives(polynomial_trajectory(rng, tree.dof), 0.2)
    tau_rigid = dyn.inverse_dynamics(tree, *s[:3])
    Ks = np.logspace(3, 7, 9)
    err_tau, err_theta = [], []
    for K in Ks:
        res = flexible_inverse_dynamics(with_stiffness(tree, K), *s)
        err_tau.append(np.abs(res.tau - tau_rigid).max())
        err_theta.append(np.abs(res.theta - s[0]).max())
    slope_tau = np.polyfit(np.log(Ks), np.log(err_tau), 1)[0]
    slope_theta = np.polyfit(np.log(Ks), np.log(err_theta), 1)[0]
    assert abs(slope_tau + 1.0) < 0.01 and abs(slope_theta + 1.0) < 0.01
    assert err_tau[0] > 1e-3  # the flexible model really differs at K = 1e3


def test_one_joint_arm_matches_closed_form_two_mass_model():
    """Link I_l q̈ + m g l cos q = K (θ - q), motor B θ̈ + K (θ - q) = τ, B = r² I_rot.

    Revolute joint about x through the origin; centre of mass at (0, l, 0) at q = 0, so its height
    is l sin q and the gravity torque is m g l cos q.
    """
    m, l, g0, K, r, I_rot = 1.7, 0.35, 9.81, 2.0e3, 100.0, 3.0e-5
    I_c = np.diag([0.02, 0.01, 0.015])
    tree = JointTree(
        parents=np.array([-1]),
        home=np.eye(4)[None],
        screws=np.array([[1.0, 0, 0, 0, 0, 0]]),
        inertias=lie.spatial_inertia(m, [0.0, l, 0.0], I_c)[None],
        gear_ratios=np.array([r]),
        rotor_inertias=np.array([I_rot]),
        stiffness=np.array([K]),
        gravity=np.array([0.0, 0.0, -g0]),
    )
    traj = polynomial_trajectory(np.random.default_rng(2), 1)
    for t in (0.0, 0.3, 0.8):
        q, dq, ddq, d3q, d4q = (x[0] for x in derivatives(traj, t))
        I_l = I_c[0, 0] + m * l**2
        u = I_l * ddq + m * g0 * l * np.cos(q)
        du = I_l * d3q - m * g0 * l * np.sin(q) * dq
        ddu = I_l * d4q - m * g0 * l * (np.cos(q) * dq**2 + np.sin(q) * ddq)
        theta, ddtheta = q + u / K, ddq + ddu / K
        res = flexible_inverse_dynamics(tree, *derivatives(traj, t))
        assert res.theta[0] == pytest.approx(theta, abs=1e-12)
        assert res.dtheta[0] == pytest.approx(dq + du / K, abs=1e-12)
        assert res.ddtheta[0] == pytest.approx(ddtheta, abs=1e-12)
        assert res.tau[0] == pytest.approx(r**2 * I_rot * ddtheta + u, abs=1e-10)


def test_derivatives_match_finite_differences_along_a_trajectory(tree):
    """u̇, ü of the backward iteration (Ḟ, F̈) and θ̇, θ̈ (Step 2) against central differences."""
    traj = polynomial_trajectory(np.random.default_rng(3), tree.dof)
    flex = with_stiffness(tree, np.where(np.arange(tree.dof) % 3 == 0, np.inf, 50.0))
    res = lambda t: flexible_inverse_dynamics(flex, *derivatives(traj, t))  # noqa: E731
    h, t0 = 1e-4, 0.25
    r0, rp, rm = res(t0), res(t0 + h), res(t0 - h)
    for x, dx, ddx in (
        ("spring_torque", "spring_torque_rate", "spring_torque_accel"),
        ("theta", "dtheta", "ddtheta"),
    ):
        fd1 = (getattr(rp, x) - getattr(rm, x)) / (2 * h)
        fd2 = (getattr(rp, x) - 2 * getattr(r0, x) + getattr(rm, x)) / h**2
        assert np.abs(getattr(r0, dx) - fd1).max() < 1e-6 * np.abs(fd1).max()
        assert np.abs(getattr(r0, ddx) - fd2).max() < 1e-5 * np.abs(fd2).max()


def test_rigid_joints_in_a_flexible_tree(tree):
    """Motors do not load the links (section 3.4's assumption): a rigid joint's τ is the rigid one."""
    K = np.where(np.arange(tree.dof) % 2 == 0, np.inf, 300.0)
    s = derivatives(polynomial_trajectory(np.random.default_rng(4), tree.dof), 0.1)
    res = flexible_inverse_dynamics(with_stiffness(tree, K), *s)
    rigid = np.isinf(K)
    assert np.array_equal(res.theta[rigid], s[0][rigid])
    assert np.abs(res.tau[rigid] - dyn.inverse_dynamics(tree, *s[:3])[rigid]).max() < 1e-10
    assert np.abs(res.theta[~rigid] - s[0][~rigid]).min() > 1e-6
    B = np.linspace(0.1, 0.8, tree.dof)
    res_B = flexible_inverse_dynamics(with_stiffness(tree, K), *s, motor_inertias=B)
    expected = res.tau + (B - tree.reflected_rotor_inertias) * res.ddtheta
    assert np.abs(res_B.tau - expected).max() < 1e-10


def test_torques_drive_the_flexible_arm_along_the_trajectory():
    """Simulate M(q) q̈ + h = K (θ - q), B θ̈ = τ(t) - K (θ - q) (RK4) with τ(t) from the inverse
    dynamics and the consistent initial state: the links must follow q(t)."""
    tree = with_stiffness(random_tree(np.random.default_rng(5), 3, branched=True, prismatic=0.3), 2.0e3)
    traj = polynomial_trajectory(np.random.default_rng(6), tree.dof, degree=4)
    K, B, n = tree.stiffness, tree.reflected_rotor_inertias, tree.dof

    def f(t, x):
        q, dq, th, dth = np.split(x, 4)
        spring = K * (th - q)
        tau = flexible_inverse_dynamics(tree, *derivatives(traj, t)).tau
        ddq = dyn.forward_dynamics(tree, q, dq, spring, rotor_model="none")
        return np.concatenate([dq, ddq, dth, (tau - spring) / B])

    r0 = flexible_inverse_dynamics(tree, *derivatives(traj, 0.0))
    x = np.concatenate([traj(0.0), traj(0.0, 1), r0.theta, r0.dtheta])
    dt, steps = 1e-3, 300
    for k in range(steps):
        t = k * dt
        k1 = f(t, x)
        k2 = f(t + dt / 2, x + dt / 2 * k1)
        k3 = f(t + dt / 2, x + dt / 2 * k2)
        k4 = f(t + dt, x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    T = steps * dt
    assert np.abs(x[:n] - traj(T)).max() < 1e-7
    rT = flexible_inverse_dynamics(tree, *derivatives(traj, T))
    assert np.abs(x[2 * n : 3 * n] - rT.theta).max() < 1e-7
    assert np.abs(traj(T) - traj(0.0)).max() > 0.05  # it did move
