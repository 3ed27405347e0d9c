"""Assemble your own arm from modules and print its model.

    python examples/assemble_your_arm.py ["Base-LargeA:1:180-LinkA-..."] [--urdf arm.urdf]

The chain names the modules from the base to the end (``Name[:tree[:offset_deg]]``, see the
README's connection protocol); the default is a five-joint arm that is not one of the shipped
robots. Prints the joints, the connection codes, the tool pose, a Jacobian and the mass matrix, and
checks the mass matrix against Pinocchio's on the exported model.
"""
from __future__ import annotations

import argparse

import numpy as np
import pinocchio as pin

from modules import assemble

DEFAULT = "Base-LargeA:1:180-LinkA:1:90-MedB:1:180-LinkB:1:90-SmallB:1:0-Dummy"


def main() -> None:
    """Assemble the chain given on the command line and print its model."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("chain", nargs="?", default=DEFAULT, help="modules from the base to the end")
    parser.add_argument("--urdf", help="also write the URDF export here")
    args = parser.parse_args()

    robot = assemble(args.chain)
    print(f"{args.chain}\n  = {' / '.join(robot.chains)}  ({robot.dof} joints, {robot.total_mass:.2f} kg)")
    for i, j in enumerate(robot.joints):
        print(f"  joint {i + 1}: {j.name:<16} {j.type:<9} limits [{np.degrees(j.lower):7.1f}, "
              f"{np.degrees(j.upper):6.1f}] deg  gear {j.gear_ratio:.0f}")
    q = np.radians(np.linspace(10, 50, robot.dof))
    np.set_printoptions(precision=3, suppress=True)
    print(f"q = {np.degrees(q).round(1)} deg\ntool pose T(q):\n{robot.tool_pose(q)}")
    print(f"tool Jacobian (rows ω, v):\n{robot.jacobian(q, 'tool')}")
    M = robot.mass_matrix(q)
    print(f"mass matrix M(q) [kg m²] (reflected rotor inertias on the diagonal):\n{M}")
    model = robot.to_pinocchio()
    M_pin = pin.crba(model, model.createData(), q)
    M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
    print(f"Pinocchio's CRBA on the exported model agrees to {np.abs(M - M_pin).max():.1e}")
    same = assemble(robot.chains[0])  # the connection codes describe the same arm
    print(f"assemble({robot.chains[0]!r}): the same M(q): {np.allclose(same.mass_matrix(q), M, rtol=0, atol=1e-12)}")
    if args.urdf:
        robot.to_urdf(args.urdf)
        print(f"URDF written to {args.urdf}")


if __name__ == "__main__":
    main()
