"""Design a constraint and see it act on a moving ball (invariance control, chapter 5).

    python examples/constraint_on_a_moving_ball.py [--duration 1.6]

A ball comes at the tool of the Indy7-like arm from outside (horizontally, away from the base) at
0.5 m/s and stops where the tool was. The constraint is written in one line
of CasADi, h(x, ẋ) = k/‖x‖ - c (x·ẋ)/‖x‖ ≤ 1 on the tool-ball offset x = x_tool - x_ball (a
closing-speed danger field: large when the ball is near or coming closer fast); the framework
differentiates it, chains it through the arm's kinematics and compiles it. Two runs in PyBullet at
1 kHz, joint accelerations as the command: the nominal PD alone (it holds the pose: the ball hits
the arm) and the invariance controller with the constraint (it moves the tool away just enough:
for a ball at rest h ≤ 1 means ‖x‖ ≥ k, the tool stays k = 0.2 m from the ball's centre).
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import casadi as ca
import numpy as np

from invariance.constraints.constraint_set import ConstraintSet
from invariance.constraints.design import CartesianConstraint
from invariance.control.invariance_control import InvarianceController, InvarianceSettings
from invariance.control.nominal import PDNominal
from invariance.control.protocol import Command, SimpleInfo
from invariance.measures.control_points import ControlPoint
from modules import assemble
from sim.loop import run_loop
from sim.objects import Approach, SimObject, Sphere
from sim.recorder import Recorder
from sim.robots import robot_world


class NominalOnly:
    """The nominal PD alone, as a controller (no constraint)."""

    command = Command.ACCELERATION

    def __init__(self, nominal):
        self.nominal = nominal

    def step(self, q, dq, objects, t):
        """U = U_nom."""
        return self.nominal(q, dq, t), SimpleInfo({"mode": 0.0})


def main() -> None:
    """Run both controllers and print what the constraint did."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=1.6, help="simulated seconds (default 1.6)")
    args = parser.parse_args()

    robot = assemble("indy7")
    model = robot.to_pinocchio()
    closing = CartesianConstraint(  # h(x, ẋ; p) ≤ threshold, any CasADi expression of x, ẋ and parameters
        "closing_speed", lambda x, xd, p: p["k"] / ca.norm_2(x) - p["c"] * ca.dot(x, xd) / ca.norm_2(x),
        {"k": 0.2, "c": 0.5}, threshold=1.0)
    evaluator = ConstraintSet(model, [ControlPoint(frame="tool", name="tool")], n_objects=1).add(closing).build()
    q0 = np.radians([0, -30, 90, 0, 60, 0])
    nominal = PDNominal(q0, kp=4.0, kd=4.0)
    tool = robot.tool_pose(q0)[:3, 3]
    outward = tool * [1.0, 1.0, 0.0] / np.linalg.norm(tool[:2])  # horizontal, away from the base's axis
    runs = {"nominal PD only": NominalOnly(nominal),
            "invariance control": InvarianceController(evaluator, nominal,
                                                       InvarianceSettings(solver="osqp", accel_lower=-40.0,
                                                                          accel_upper=40.0))}
    print(f"a ball of radius 5 cm starts 0.6 m out from the tool and comes at it at 0.5 m/s "
          f"({args.duration} s simulated)")
    with tempfile.TemporaryDirectory() as tmp:
        for label, controller in runs.items():
            ball = SimObject("ball", Sphere(0.05), Approach(tool + 0.6 * outward, tool, speed=0.5))
            rec = Recorder()
            with robot_world(robot, Path(tmp) / "indy7.urdf", q0=q0, command="acceleration") as world:
                run_loop(world, [ball], controller, args.duration, rec)
            a = rec.arrays()
            corrective = float(np.mean(a["mode"] >= 1)) * args.duration
            moved = float(np.degrees(np.abs(rec.matrix("q")[-1] - q0).max()))
            print(f"  {label:<20} min distance {np.nanmin(a['d_ball']):+.3f} m   "
                  f"collision {bool(a['contact_ball'].max())!s:<5}   corrective for {corrective:.2f} s   "
                  f"largest joint move {moved:.1f} deg")


if __name__ == "__main__":
    main()
