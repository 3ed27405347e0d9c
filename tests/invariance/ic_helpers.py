"""Helpers of the invariance-control tests: robots, trajectories, a ZOH integrator of q̈ = U."""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from modules import assemble


@lru_cache(maxsize=None)
def robot_model(name: str):
    robot = assemble(name)
    return robot, robot.to_pinocchio()


def smooth_input(n: int, seed: int, scale: float = 2.0):
    """U(t) = Σ a_i sin(ω_i t + φ_i), a smooth random joint acceleration/torque signal."""
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(3, n)) * scale
    w = rng.uniform(1.0, 6.0, size=(3, n))
    ph = rng.uniform(0, 2 * np.pi, size=(3, n))
    return lambda t: np.sum(a * np.sin(w * t + ph), axis=0)


def rk4(f, x, t, dt):
    k1 = f(t, x)
    k2 = f(t + dt / 2, x + dt / 2 * k1)
    k3 = f(t + dt / 2, x + dt / 2 * k2)
    k4 = f(t + dt, x + dt * k3)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def zoh_step(q, dq, u, dt):
    """Exact integration of q̈ = u held constant over dt."""
    return q + dq * dt + 0.5 * u * dt**2, dq + u * dt
