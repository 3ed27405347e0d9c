"""The object tracker (invariance/tracking.py): the textbook Kalman filter, exact on a constant
velocity, its margin calibrated (the truth inside it as often as κ = 3 promises), latency
compensated, and through the sensor: velocities far less noisy than differenced samples."""
from __future__ import annotations

import numpy as np
import pytest

from invariance.errors import ConfigurationError
from invariance.tracking import ObjectTracker, TrackerParams
from sim.objects import Line, SimObject, Sphere, Waypoints
from sim.sensing import ObjectSensor


def _reference_filter(samples, times, sigma, accel, vmax):
    """One axis, the textbook predict/update loop in matrix form (Bar-Shalom et al. 6.3.3)."""
    x = np.array([samples[0], 0.0])
    P = np.diag([max(sigma**2, 1e-18), vmax**2])
    H = np.array([[1.0, 0.0]])
    out = [x.copy()]
    for k in range(1, len(samples)):
        tau = times[k] - times[k - 1]
        F = np.array([[1.0, tau], [0.0, 1.0]])
        G = np.array([[tau**2 / 2], [tau]])
        x, P = F @ x, F @ P @ F.T + accel**2 * G @ G.T
        S = H @ P @ H.T + max(sigma**2, 1e-18)
        K = P @ H.T / S
        x = x + (K * (samples[k] - H @ x)).ravel()
        P = (np.eye(2) - K @ H) @ P
        out.append(x.copy())
    return np.array(out)


def test_matches_the_textbook_filter_on_every_axis_and_object():
    rng = np.random.default_rng(1)
    times = np.cumsum(rng.uniform(0.005, 0.03, 60))
    Y = rng.normal(size=(60, 2, 3)).cumsum(axis=0) * 0.01
    tr = ObjectTracker(noise=0.004, accel=7.0, max_speed=1.5)
    est = []
    for s, y in zip(times, Y):
        tr.update(s, y)
        x, v, _ = tr.predict(s)
        est.append(np.stack([x, v], -1))
    est = np.array(est)  # (60, 2, 3, 2)
    for i in range(2):
        for a in range(3):
            ref = _reference_filter(Y[:, i, a], times, 0.004, 7.0, 1.5)
            np.testing.assert_allclose(est[:, i, a], ref, rtol=1e-9, atol=1e-12)


def test_exact_samples_of_a_constant_velocity_converge_to_the_truth_at_the_control_instant():
    """σ = 0 on a line: the prediction over the latency converges to the truth (the filter treats
    the velocity as a random walk, so it is exact only in the limit), within its margin throughout."""
    line = SimObject("ball", Sphere(0.05), Line((1.0, 0.2, 0.5), (-1.0, 0.5, 0.25), speed=0.8))
    sensor = ObjectSensor(rate=100.0, latency=0.04)  # kalman by default
    err = []
    for n in range(400):
        t = n * 1e-3
        seen = sensor.observe(t, {"ball": line.state(t)})
        if seen:
            truth = line.state(t)
            e = np.linalg.norm(seen[0].position - truth.position)
            assert e <= seen[0].radius - 0.05
            err.append((e, np.linalg.norm(seen[0].velocity - truth.velocity)))
    err = np.array(err)
    assert err[-1, 0] < 1e-6 and err[-1, 1] < 1e-4  # 36 samples in: within a micrometre
    assert err[-1, 0] < 0.25 * err[50, 0]  # still shrinking
    # the margin κ·σ_x over the prediction horizon τ = t - s_k (here 0.049 s): at least what an
    # acceleration of ``accel`` = 10 m/s² could add in τ, κ·a·τ²/2, and not a multiple of it
    tau = 0.399 - 0.35
    low = TrackerParams().kappa * 10.0 * tau**2 / 2
    assert low <= seen[0].radius - 0.05 < 2 * low


@pytest.mark.parametrize("rate,latency,sigma", [(1000.0, 0.0, 0.005), (30.0, 0.05, 0.002), (200.0, 0.02, 0.0)])
def test_the_margin_holds_the_truth_as_often_as_kappa_3_promises_on_a_curved_path(rate, latency, sigma):
    """The true position is within the margin (99 % promised) at ≥ 98 % of the control instants on
    a smooth path whose acceleration stays below the tracker's ``accel`` (not white noise: the
    model is an approximation, and the instants are correlated)."""
    path = SimObject("ball", Sphere(0.04), Waypoints([(0.8, 0.0, 0.5), (0.5, 0.3, 0.6), (0.2, 0.0, 0.4),
                                                      (0.4, -0.3, 0.5)], speed=0.6, smooth=True))
    sensor = ObjectSensor(rate=rate, latency=latency, noise=sigma, seed=3)
    inside, total, vel_err = 0, 0, []
    for n in range(3000):
        t = n * 1e-3
        truth = path.state(t)
        assert np.linalg.norm(truth.acceleration) <= 10.0
        seen = sensor.observe(t, {"ball": truth})
        if t < latency + 0.3:  # the filter settles from its prior
            continue
        total += 1
        inside += np.linalg.norm(seen[0].position - truth.position) <= seen[0].radius - 0.04
        vel_err.append(np.linalg.norm(seen[0].velocity - truth.velocity))
    assert inside / total >= 0.98
    if sigma > 0 and rate >= 1000:  # differenced samples: σ√2·f = 7 m/s of velocity noise per axis
        assert np.median(vel_err) < 0.3


def test_differenced_samples_are_still_available_and_are_noisy():
    still = SimObject("s", Sphere(0.05), Line((0.5, 0.0, 0.5), (1.0, 0.0, 0.0), speed=0.0))
    raw = ObjectSensor(rate=1000.0, noise=0.005, seed=1, filter="difference")
    kal = ObjectSensor(rate=1000.0, noise=0.005, seed=1)
    vr, vk = [], []
    for n in range(1000):
        t = n * 1e-3
        vr.append(raw.observe(t, {"s": still.state(t)})[0].velocity)
        vk.append(kal.observe(t, {"s": still.state(t)})[0].velocity)
    assert np.std(vr[500:]) > 4.0 and np.std(vk[500:]) < 0.2


def test_bad_parameters_and_order_are_named():
    with pytest.raises(ConfigurationError, match="accel"):
        TrackerParams(accel=0.0)
    with pytest.raises(ConfigurationError, match="noise"):
        TrackerParams(noise=float("nan"))
    tr = ObjectTracker()
    with pytest.raises(ConfigurationError, match="before the first sample"):
        tr.predict(0.0)
    tr.update(1.0, np.zeros((1, 3)))
    with pytest.raises(ConfigurationError, match="went back"):
        tr.update(0.5, np.zeros((1, 3)))


def test_the_shapes_grow_by_the_margin():
    from sim.objects import Box, Capsule
    from sim.sensing import grown

    assert grown(Sphere(0.05), 0.01).radius == pytest.approx(0.06)
    cap = grown(Capsule(0.04, 0.3, (1.0, 0.0, 0.0)), 0.01)
    assert (cap.radius, cap.length, cap.axis) == (pytest.approx(0.05), 0.3, (1.0, 0.0, 0.0))
    assert grown(Box((0.1, 0.2, 0.3)), 0.01).half_extents == pytest.approx((0.11, 0.21, 0.31))
    assert grown(None, 0.01) is None and grown(Sphere(0.05), 0.0) == Sphere(0.05)


def test_the_cached_transition_is_the_rebuilt_one_bit_for_bit(monkeypatch):
    """F(τ), Q(τ) kept per τ equal cv_model's fresh arrays exactly, and a tracker fed a noisy
    sampled track as sim.sensing feeds it (samples at j/f delivered L late, predictions at the
    control instants k·dt) gives the same predictions bit for bit as one that rebuilds F and Q at
    every call, while building them for a few τ only."""
    import invariance.tracking as tracking
    from invariance.tracking import cv_model

    rng = np.random.default_rng(3)
    cached, fresh = ObjectTracker(noise=0.004, accel=7.0), ObjectTracker(noise=0.004, accel=7.0)
    for tau in (0.0, 1e-3, 0.004, 1 / 240, 0.0123, 1e-3):  # 1e-3 twice: the second from the cache
        for a, b in zip(cached.transition(tau), cv_model(tau, 7.0)):
            assert a.tobytes() == b.tobytes()
    assert len(cached._fq) == 5
    cached._fq.clear()
    fresh.transition = lambda tau: cv_model(tau, 7.0)  # type: ignore[method-assign]  # no cache
    builds: list[float] = []
    monkeypatch.setattr(tracking, "cv_model", lambda tau, a: builds.append(tau) or cv_model(tau, a))
    dt, rate, latency = 1e-3, 250.0, 0.01
    x0, v = rng.normal(size=(2, 3)), rng.normal(size=(2, 3))
    j, calls = 0, 0
    for k in range(2000):
        t = k * dt
        if j / rate + latency <= t + 1e-12:  # sample j arrives now
            y = x0 + (j / rate) * v + rng.normal(scale=0.004, size=(2, 3))
            cached.update(j / rate, y)
            fresh.update(j / rate, y)
            j, calls = j + 1, calls + 1
        if cached.started:
            (x1, v1, m1), (x2, v2, m2) = cached.predict(t), fresh.predict(t)
            assert x1.tobytes() == x2.tobytes() and v1.tobytes() == v2.tobytes() and m1 == m2, k
            calls += 1
    # ~2400 propagations; F and Q built once per τ met, a few dozen τ (the rounding of t - s)
    assert calls > 1900 and 0 < len(builds) < 100 and len(set(builds)) == len(builds) == len(cached._fq)
