"""The object sensor (sim/sensing.py): delivery instants, interpolation, velocity, noise, seed (the
raw samples: ``filter="difference"``; the tracker: tests/invariance/test_tracking.py), and
that only the controller sees it (the world, the recording and the distances keep the truth)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from invariance.control.protocol import Command, SimpleInfo
from sim.loop import run_loop
from sim.measurements import Measurer
from sim.objects import Line, SimObject, Sphere, Static
from sim.recorder import Recorder
from sim.sensing import ObjectSensor, SensorParams
from sim.world import SimError

DT = 1e-3
BALL = SimObject("ball", Sphere(0.05), Line((1.0, 0.2, 0.5), (-1.0, 0.5, 0.25), speed=0.4))


def _observe(sensor: ObjectSensor, obj: SimObject, steps: int):
    """(t_n, truth state, what the sensor delivers) at the control instants t_n = n·dt (as World.time)."""
    out = []
    for n in range(steps):
        t = n * DT
        truth = obj.state(t)
        out.append((t, truth, sensor.observe(t, {obj.name: truth}), sensor.delivered))
    return out


def test_delivery_at_sample_plus_latency_exactly():
    rate, latency = 100.0, 0.025  # a sample every 10 steps, delivered 25 steps after it is taken
    rows = _observe(ObjectSensor(rate=rate, latency=latency, filter="difference"), BALL, 200)
    for n, (t, _, seen, k) in enumerate(rows):
        if n < 25:
            assert seen == [] and k is None  # nothing delivered yet: the controller sees no object
            continue
        assert k == (n - 25) // 10
        s = k / rate
        np.testing.assert_array_equal(seen[0].position, BALL.state(10 * k * DT).position)  # x(s_k), no noise
        assert abs(s + latency - (25 + 10 * k) * DT) < 1e-12  # delivered at the step where s_k + L is reached
        expected_v = np.zeros(3) if k == 0 else (BALL.state(s).position - BALL.state(s - 1 / rate).position) * rate
        np.testing.assert_allclose(seen[0].velocity, expected_v, atol=1e-12)
        np.testing.assert_array_equal(seen[0].acceleration, np.zeros(3))
        assert (seen[0].radius, seen[0].shape, seen[0].name) == (0.05, Sphere(0.05), "ball")


def test_rate_not_dividing_the_control_rate_samples_between_steps():
    rate = 30.0  # s_k = k/30 s falls between control instants: interpolated (exact for a line)
    rows = _observe(ObjectSensor(rate=rate, filter="difference"), BALL, 400)
    for n, (t, _, seen, k) in enumerate(rows):
        assert k == math.floor(n * DT * rate + 1e-9)
        np.testing.assert_allclose(seen[0].position, BALL.state(k / rate).position, atol=1e-12)
    np.testing.assert_allclose(rows[-1][2][0].velocity, BALL.state(0.2).velocity, atol=1e-9)


def test_noise_is_gaussian_with_the_given_sigma_and_deterministic_in_the_seed():
    sigma, steps = 0.004, 12000
    still = SimObject("still", Sphere(0.05), Static((0.3, -0.2, 0.6)))

    def noise(seed):
        rows = _observe(ObjectSensor(rate=1000.0, noise=sigma, seed=seed, filter="difference"), still, steps)
        return np.array([r[2][0].position for r in rows]) - still.state(0.0).position

    e = noise(7)
    assert e.shape == (steps, 3)
    std_err = sigma / math.sqrt(2 * steps)  # standard error of a sample standard deviation
    np.testing.assert_allclose(e.std(axis=0), sigma, atol=5 * std_err)
    np.testing.assert_allclose(e.mean(axis=0), 0.0, atol=5 * sigma / math.sqrt(steps))
    lag1 = [np.corrcoef(e[1:, i], e[:-1, i])[0, 1] for i in range(3)]
    assert max(map(abs, lag1)) < 5 / math.sqrt(steps)  # independent samples
    assert abs(np.corrcoef(e[:, 0], e[:, 1])[0, 1]) < 5 / math.sqrt(steps)  # independent axes
    np.testing.assert_array_equal(e, noise(7))  # the same seed: the same noise
    assert not np.allclose(e, noise(8))


def test_sensor_parameters_and_time_order_are_checked():
    with pytest.raises(SimError, match="rate"):
        SensorParams(rate=0.0)
    with pytest.raises(SimError, match="latency"):
        SensorParams(latency=-0.01)
    s = ObjectSensor(rate=100.0)
    s.observe(0.01, {"ball": BALL.state(0.01)})
    with pytest.raises(SimError, match="time went back"):
        s.observe(0.0, {"ball": BALL.state(0.0)})
    with pytest.raises(SimError, match="objects changed"):
        s.observe(0.02, {"other": BALL.state(0.02)})


class _Spy:
    """A constant-velocity controller that keeps the objects it was given."""

    command = Command.VELOCITY

    def __init__(self):
        self.seen: list = []

    def step(self, q, dq, objects, t):
        self.seen.append(list(objects))
        return np.array([0.2, -0.1, 0.3]), SimpleInfo({})


def _run(make_world, sensor):
    w = make_world(q0=[0.0, 0.0, -0.5])
    obj = SimObject("ball", Sphere(0.05), Line((0.8, 0.0, 0.5), (-1.0, 0.0, 0.0), speed=0.5))
    spy, rec = _Spy(), Recorder()
    run_loop(w, [obj], spy, 0.3, rec, measurer=Measurer(w, {"tip": "tool"}), sensor=sensor)
    return spy, rec.arrays()


def test_only_the_controller_sees_the_sensor(make_world):
    ideal_spy, ideal = _run(make_world, None)
    latency = 0.05
    spy, sensed = _run(make_world, ObjectSensor(rate=1000.0, latency=latency, filter="difference"))
    # the world, the distances and the recorded object positions are the truth, unchanged
    for key in ("o_ball_x", "o_ball_y", "o_ball_z", "d_ball", "p_tip_x", "q_0"):
        np.testing.assert_array_equal(sensed[key], ideal[key])
    assert not any(k.startswith("seen_") for k in ideal)
    # the controller got what the sensor delivered, recorded as seen_ball_*: the truth L earlier
    lag = round(latency / DT)
    seen = np.stack([sensed[f"seen_ball_{x}"] for x in "xyz"], 1)
    truth = np.stack([sensed[f"o_ball_{x}"] for x in "xyz"], 1)
    assert np.all(np.isnan(seen[:lag])) and all(objs == [] for objs in spy.seen[:lag])
    np.testing.assert_array_equal(seen[lag:], truth[:-lag])
    np.testing.assert_array_equal(np.array([o[0].position for o in spy.seen[lag:]]), seen[lag:])
    # without a sensor the controller sees the truth itself, velocity included
    np.testing.assert_array_equal(np.array([o[0].position for o in ideal_spy.seen]), truth)
    np.testing.assert_array_equal(np.array([o[0].velocity for o in ideal_spy.seen]), np.tile([-0.5, 0, 0], (300, 1)))


def test_experiment_with_sensing_records_the_truth_and_what_was_seen():
    from modules.config_paths import shipped_configs
    from sim.experiment_config import load_experiment
    from sim.runner import simulate

    def run(extra):
        spec, data = load_experiment(shipped_configs() / "experiments" / "indy7_singular_approach.yaml",
                                     {"duration": 0.4, "objects.0.trajectory.distance": 0.45,
                                      "objects.0.trajectory.speed": 0.6,
                                      "controllers": [{"label": "psd", "potential": "psd_distance"}], **extra})
        return simulate(spec, data).recorders["psd"].arrays()

    ideal = run({})
    sigma, latency = 0.002, 0.02
    sensed = run({"sensing": {"rate": 500.0, "latency": latency, "noise": sigma, "seed": 5,
                                  "filter": "difference"}})
    assert not any(k.startswith("seen_") for k in ideal)
    truth = np.stack([sensed[f"o_ball_{x}"] for x in "xyz"], 1)
    np.testing.assert_array_equal(truth, np.stack([ideal[f"o_ball_{x}"] for x in "xyz"], 1))  # scripted truth
    seen = np.stack([sensed[f"seen_ball_{x}"] for x in "xyz"], 1)
    lag = round(latency / DT)
    assert np.all(np.isnan(seen[:lag])) and np.all(np.isfinite(seen[lag:]))
    # row n sees sample k = (n - lag) // 2 (500 Hz), taken at row 2k: its truth plus the noise
    n = np.arange(lag, len(seen))
    e = seen[n] - truth[2 * ((n - lag) // 2)]
    assert 0.5 * sigma < e.std() < 1.5 * sigma and np.abs(e).max() < 6 * sigma
    assert not np.array_equal(sensed["q_0"], ideal["q_0"])  # the controller acted on what it saw


def test_a_sensor_started_late_samples_from_its_first_call_on():
    s = ObjectSensor(rate=100.0, latency=0.01, filter="difference")
    assert s.observe(2.0, {"ball": BALL.state(2.0)}) == []  # s_200 = 2.0 is taken now, delivered at 2.01
    assert s.observe(2.005, {"ball": BALL.state(2.005)}) == []
    seen = s.observe(2.01, {"ball": BALL.state(2.01)})
    assert s.delivered == 200
    np.testing.assert_array_equal(seen[0].position, BALL.state(2.0).position)
