"""Object trajectories: position, velocity and acceleration agree (finite differences)."""
from __future__ import annotations

import numpy as np
import pytest

from sim.objects import Approach, Box, Line, SimObject, Sphere, Static, Waypoints


def fd_check(traj, times, h=1e-5, atol_v=1e-8, atol_a=1e-6):
    """Central differences of p and v against the reported v and a at each time."""
    for t in times:
        s, sp, sm = traj.state(t), traj.state(t + h), traj.state(t - h)
        np.testing.assert_allclose(s.velocity, (sp.position - sm.position) / (2 * h), atol=atol_v)
        np.testing.assert_allclose(s.acceleration, (sp.velocity - sm.velocity) / (2 * h), atol=atol_a)


def test_static():
    s = Static((1.0, 2.0, 3.0)).state(5.0)
    np.testing.assert_array_equal(s.position, [1, 2, 3])
    assert not s.velocity.any() and not s.acceleration.any()


def test_line():
    tr = Line(start=(1.0, 0.0, 0.5), direction=(-2.0, 0.0, 0.0), speed=0.3, t_start=0.5, t_end=2.0)
    fd_check(tr, np.linspace(0.6, 1.9, 7))
    np.testing.assert_allclose(tr.state(1.5).position, [1.0 - 0.3, 0.0, 0.5], atol=1e-15)
    np.testing.assert_allclose(tr.state(1.5).velocity, [-0.3, 0, 0])
    np.testing.assert_array_equal(tr.state(0.2).position, [1.0, 0.0, 0.5])  # waits before t_start
    np.testing.assert_allclose(tr.state(3.0).position, [1.0 - 0.45, 0.0, 0.5], atol=1e-15)  # holds after t_end
    assert not tr.state(3.0).velocity.any()


def test_approach_fixed_point_stops_at_the_stop_distance():
    tr = Approach(start=(1.0, 1.0, 0.0), target=(0.0, 0.0, 0.0), speed=0.5, stop_distance=0.2)
    u = -np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    fd_check(tr, [0.1, 0.7, 1.5])
    np.testing.assert_allclose(tr.state(1.0).position, [1, 1, 0] + 0.5 * u, atol=1e-15)
    np.testing.assert_allclose(tr.state(1.0).velocity, 0.5 * u, atol=1e-15)
    t_stop = (np.sqrt(2) - 0.2) / 0.5
    end = tr.state(t_stop + 1.0)
    assert np.linalg.norm(end.position) == pytest.approx(0.2, abs=1e-15)
    assert not end.velocity.any()


def circle(t):
    """A target on a circle, with its velocity."""
    w = 1.5
    return (np.array([0.3 * np.cos(w * t), 0.3 * np.sin(w * t), 0.5]),
            np.array([-0.3 * w * np.sin(w * t), 0.3 * w * np.cos(w * t), 0.0]))


@pytest.mark.parametrize("with_velocity", [True, False])
def test_approach_pursues_a_moving_target(with_velocity):
    target = circle if with_velocity else (lambda t: circle(t)[0])
    tr = Approach(start=(1.0, 0.0, 0.5), target=target, speed=0.8, stop_distance=0.05)
    h, n = 2e-4, 10001  # 2 s; the target runs at 0.45 m/s, the pursuer at 0.8 m/s
    states = [tr.state(k * h) for k in range(n)]
    P = np.array([s.position for s in states])
    V = np.array([s.velocity for s in states])
    Acc = np.array([s.acceleration for s in states])
    G = np.array([circle(k * h)[0] for k in range(n)])
    dist = np.linalg.norm(G - P, axis=1)
    moving = dist > 0.05 + 1e-3
    # Explicit Euler on the sampling grid: p_{k+1} = p_k + v_k h exactly while pursuing.
    k = np.flatnonzero(moving[:-1])
    np.testing.assert_allclose((P[k + 1] - P[k]) / h, V[k], atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(V[k], axis=1), 0.8, atol=1e-12)
    # The reported acceleration is the derivative of the reported velocity (O(h) scheme).
    k = k[(k > 1) & (k < n - 2)]
    fd = (V[k + 1] - V[k - 1]) / (2 * h)
    # Without a target velocity, g' is a backward difference, off by ~|g''| h / 2, which the
    # acceleration amplifies by speed / distance (<= 0.8 / 0.05).
    extra = 0.0 if with_velocity else (0.8 / 0.05) * (0.3 * 1.5**2) * h
    assert np.abs(fd - Acc[k]).max() < 2e-3 * max(1.0, np.abs(Acc[k]).max()) + extra
    assert not moving[-1000:].any()  # caught up: it keeps within the stop distance (+ one step)
    assert dist.max() <= dist[0] and dist[-1] <= 0.05 + 0.45 * h + 1e-12
    with pytest.raises(ValueError, match="backwards"):
        tr.state(0.5)
    tr.reset()
    np.testing.assert_array_equal(tr.state(0.0).position, [1.0, 0.0, 0.5])


@pytest.mark.parametrize("smooth", [False, True])
def test_waypoints(smooth):
    pts = [(0.0, 0.0, 0.0), (0.3, 0.0, 0.0), (0.3, 0.4, 0.0), (0.3, 0.4, 0.6)]
    tr = Waypoints(pts, speed=0.5, smooth=smooth, t_start=0.2)
    times = 0.2 + np.array([0.0, 0.6, 1.4, 2.6])  # arrival at each waypoint at 0.5 m/s
    assert tr.duration == pytest.approx(2.6)
    for t, p in zip(times, pts):
        np.testing.assert_allclose(tr.state(t).position, p, atol=1e-12)
    inner = [0.25, 0.5, 0.9, 1.2, 1.9, 2.5, 2.75]  # away from the corners (linear case)
    fd_check(tr, inner, atol_v=1e-8, atol_a=1e-5)
    np.testing.assert_array_equal(tr.state(10.0).position, pts[-1])
    assert not tr.state(10.0).velocity.any()
    if smooth:  # C²: velocity zero at both ends, acceleration continuous at the waypoints
        assert np.abs(tr.state(0.2 + 1e-9).velocity).max() < 1e-8
        for t in times[1:-1]:
            np.testing.assert_allclose(tr.state(t - 1e-7).acceleration, tr.state(t + 1e-7).acceleration, atol=1e-5)
    else:
        np.testing.assert_allclose(tr.state(1.0).velocity, [0.0, 0.5, 0.0], atol=1e-15)


def test_sim_object_state_and_validation():
    obj = SimObject("ball", Sphere(0.1), Static((0.0, 0.0, 1.0)))
    s = obj.state(0.0)
    assert s.name == "ball" and s.shape == Sphere(0.1)
    assert Box((0.1, 0.2, 0.3)).half_extents == (0.1, 0.2, 0.3)
    with pytest.raises(ValueError, match="radius"):
        Sphere(0.0)
    with pytest.raises(ValueError, match="half_extents"):
        Box((0.1, 0.2))
    with pytest.raises(ValueError, match="coincide"):
        Waypoints([(0, 0, 0), (0, 0, 0)], speed=1.0)
    with pytest.raises(ValueError, match="speed"):
        Approach((0, 0, 0), (1, 0, 0), speed=0.0)
