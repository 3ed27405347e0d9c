"""Fixtures for the simulation tests: the small test arm's URDF and a world factory."""
from __future__ import annotations

import pytest

from sim.world import World

from . import arm_urdf


@pytest.fixture(scope="session")
def arm_path(tmp_path_factory):
    """Path of the 3-dof test arm's URDF (see tests/sim/arm_urdf.py)."""
    return arm_urdf.write_urdf(tmp_path_factory.mktemp("urdf") / "test_arm.urdf")


@pytest.fixture
def make_world(arm_path):
    """Factory of worlds on the test arm; every world made is closed after the test."""
    worlds = []

    def make(**kwargs) -> World:
        w = World(kwargs.pop("urdf_path", arm_path), **kwargs)
        worlds.append(w)
        return w

    yield make
    for w in worlds:
        w.close()
