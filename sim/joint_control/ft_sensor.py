"""A simulated 6-axis force-torque sensor at a link (the tool) of a PyBullet arm, and external pushes.

The sensor is PyBullet's joint force-torque sensor (``enableJointForceTorqueSensor``) on the fixed
joint that carries the link. PyBullet reports, in the joint (= child link) frame, the wrench that
the child exerts on the parent side; for the massless tool link the project's URDF writes, that is
minus the external wrench acting on the tool. :meth:`ForceTorqueSensor.external_wrench` returns
the external wrench in world coordinates, (f, m) with m about the tool origin:

    f = -R r_f,   m = -R r_m      (r the PyBullet reading, R the link's world rotation).

(The sign convention is checked in tests against a force applied with ``applyExternalForce``.)
"""
from __future__ import annotations

import numpy as np

from ..bullet import pb
from ..world import World


class ForceTorqueSensor:
    """Sensor on the fixed joint that carries ``link`` (default "tool")."""

    def __init__(self, world: World, link: str = "tool") -> None:
        self.world = world
        self.link = link
        self.index = world.link_index(link)
        pb.enableJointForceTorqueSensor(world.robot, self.index, 1, physicsClientId=world.client)

    def reading(self) -> np.ndarray:
        """PyBullet's raw reading (f_x, f_y, f_z, m_x, m_y, m_z) in the joint frame."""
        return np.asarray(pb.getJointState(self.world.robot, self.index, physicsClientId=self.world.client)[2],
                          dtype=float)

    def external_wrench(self) -> np.ndarray:
        """External wrench on the link in world coordinates, (f, m), m about the link origin."""
        r = self.reading()
        _, R = self.world.link_pose(self.link)
        return np.concatenate((-R @ r[:3], -R @ r[3:]))


def push(world: World, link: str, force, point=None) -> None:
    """Apply a world-frame force on a link for the next ``stepSimulation`` (PyBullet clears external
    forces after every step: call it before each one), at ``point`` (world; default the link origin)."""
    if point is None:
        point, _ = world.link_pose(link)
    pb.applyExternalForce(world.robot, world.link_index(link), [float(f) for f in force],
                          [float(p) for p in point], pb.WORLD_FRAME, physicsClientId=world.client)
