"""Wall time per control step of a safety run with ideal sensing and kinematic actuation, with the
object sensor (``sensing:``), and with dynamic actuation (``mode: dynamic``: the joint PID in
PyBullet at 4 kHz), on ``indy7_singular_approach`` (repulsive + PSD only, 1.5 s at 1 kHz), and the
servo's own cost (``World.step`` with the :class:`~sim.joint_control.servo.JointServo` against the
kinematic ``World.step``). Also the tracking error ‖q_r - q‖∞ of the dynamic runs.

The step time is timed between the loop's first and last progress calls (setup excluded), split
into the controller's mean step time and the rest (objects, sensor, measuring, recording, world
step); the fastest of ``--repeat`` interleaved runs is shown (the machine may be shared).
Goal printed here: the servo adds < 0.5 ms per control step at pid_rate 4 kHz.

Run: ``python benchmarks/bench_sensing_actuation.py [--duration 1.5] [--repeat 3]``
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from modules import assemble  # noqa: E402
from modules.config_paths import shipped_configs  # noqa: E402
from sim.experiment_config import load_experiment  # noqa: E402
from sim.joint_control.servo import JointServo  # noqa: E402
from sim.runner import simulate  # noqa: E402
from sim.world import World  # noqa: E402

GOAL = 0.5e-3  # s per control step added by the servo at 4 kHz
CASES = {
    "ideal, kinematic": {},
    "sensing 100 Hz, 20 ms, 2 mm": {"sensing": {"rate": 100.0, "latency": 0.02, "noise": 0.002, "seed": 0}},
    "dynamic 4 kHz (gravity ff)": {"mode": "dynamic", "actuation": {"pid_rate": 4000.0}},
    "dynamic 4 kHz (inverse dynamics ff)": {"mode": "dynamic",
                                            "actuation": {"pid_rate": 4000.0, "feedforward": "inverse_dynamics"}},
}


def step_time(overrides: dict, duration: float) -> tuple[float, float, float | None]:
    """(wall time per control step, of it in the controller, max tracking error) of one run."""
    spec, data = load_experiment(shipped_configs() / "experiments" / "indy7_singular_approach.yaml",
                                 {"duration": duration, "controllers": [{"label": "psd", "potential": "psd_distance"}],
                                  **overrides})
    marks: list[tuple[int, float]] = []
    res = simulate(spec, data, progress=lambda label, k, n, t: marks.append((k, time.perf_counter())))
    (k0, t0), (k1, t1) = marks[0], marks[-1]
    m = res.metrics["psd"]
    return (t1 - t0) / (k1 - k0), m["control_time_mean"], m.get("max_tracking_error")


def world_step_time(mode: str, steps: int = 2000) -> float:
    """Wall time of World.step alone (indy7, a smooth velocity command)."""
    robot = assemble("indy7")
    with tempfile.TemporaryDirectory() as tmp:
        urdf = Path(tmp) / "indy7.urdf"
        robot.to_urdf(urdf)
        with World(urdf, mode=mode, q0=[0.0, -0.6, 0.5, 0.0, 0.0, 0.0]) as w:
            if mode == "dynamic":
                JointServo(w, robot, pid_rate=4000.0)
            v = np.array([0.2, -0.15, 0.2, 0.3, -0.3, 0.3])
            t0 = time.perf_counter()
            for k in range(steps):
                w.step(v * np.cos(2 * np.pi * 1.5e-3 * k))
            return (time.perf_counter() - t0) / steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=1.5)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    runs: dict[str, list] = {name: [] for name in CASES}
    for _ in range(args.repeat):  # interleaved, the fastest of the repeats (the machine is shared)
        for name, overrides in CASES.items():
            runs[name].append(step_time(overrides, args.duration))
    print(f"{'indy7_singular_approach, repulsive + PSD':<38} {'ms / step':>10} {'controller':>11} {'rest':>7} "
          f"{'max ‖q_r - q‖∞ [rad]':>21}")
    for name, rs in runs.items():
        best = min(rs)
        err = best[2]
        print(f"{name:<38} {1e3 * best[0]:10.3f} {1e3 * best[1]:11.3f} {1e3 * (best[0] - best[1]):7.3f} "
              f"{'-' if err is None else f'{err:.2e}':>21}")
    kin = min(world_step_time("kinematic") for _ in range(args.repeat))
    dyn = min(world_step_time("dynamic") for _ in range(args.repeat))
    verdict = "PASS" if dyn - kin < GOAL else "over"
    print(f"World.step alone: kinematic {1e3 * kin:.3f} ms, dynamic + JointServo 4 kHz {1e3 * dyn:.3f} ms; "
          f"servo adds {1e3 * (dyn - kin):.3f} ms (goal < {1e3 * GOAL:.1f} ms: {verdict})")


if __name__ == "__main__":
    main()
