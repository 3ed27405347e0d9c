"""The ``invariance`` command line.

    invariance assemble CHAIN_OR_ROBOT_NAME [--urdf PATH] [--json]
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np


def _fmt_limit(lo: float, hi: float, revolute: bool) -> str:
    if revolute:
        return f"[{np.degrees(lo):7.1f}, {np.degrees(hi):7.1f}] deg"
    return f"[{lo:7.3f}, {hi:7.3f}] m"


def cmd_assemble(args) -> int:
    from modules import assemble

    robot = assemble(args.robot)
    if args.urdf:
        robot.to_urdf(args.urdf)
    summary = robot.summary()
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(f"robot: {robot.name}")
    for chain in robot.chains:
        print(f"chain: {chain}")
    print(f"joints: {robot.dof}    total mass: {robot.total_mass:.3f} kg")
    header = f"{'#':>2}  {'joint':<18} {'type':<9} {'limits':<24} {'vel':>8} {'torque':>8} {'gear':>6} {'r²·I_rot':>9}"
    print(header)
    print("-" * len(header))
    for i, j in enumerate(robot.joints):
        rev = j.type == "revolute"
        vel = f"{np.degrees(j.velocity_limit):6.1f}°/s" if rev else f"{j.velocity_limit:6.3f}m/s"
        print(f"{i + 1:>2}  {j.name:<18} {j.type:<9} {_fmt_limit(j.lower, j.upper, rev):<24} {vel:>8} "
              f"{j.torque_limit:8.1f} {j.gear_ratio:6.0f} {j.gear_ratio ** 2 * j.rotor_inertia:9.4f}")
    T = np.array(summary["tool_pose"])
    print(f"tool pose at q = 0 ({robot.tool_frames[0]}):")
    for row in T:
        print("  [" + "  ".join(f"{v:8.4f}" for v in row) + "]")
    print("mass matrix at q = 0 (kg m², with reflected rotor inertias):")
    for row in summary["mass_matrix_q0"]:
        print("  [" + "  ".join(f"{v:8.4f}" for v in row) + "]")
    if args.urdf:
        print(f"URDF written to {args.urdf}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="invariance", description="Safe reconfigurable robot arms.")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("assemble", help="assemble a robot from connection codes, module names or a robot name")
    p.add_argument("robot", help="e.g. 00010-21114-00212-22214-00512-23112-00101, "
                                 "Base-LargeA:1:180-LinkA-..., or a name in configs/robots/ (modman6, indy7)")
    p.add_argument("--urdf", metavar="PATH", help="also write the URDF export to PATH")
    p.add_argument("--json", action="store_true", help="print JSON (dof, joints, tool_pose, ...)")
    p.set_defaults(func=cmd_assemble)
    return parser


def main(argv: list[str] | None = None) -> int:
    from modules.errors import InvarianceError

    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (InvarianceError, KeyError, FileNotFoundError, SyntaxError) as exc:
        print(f"invariance {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
