"""The simulator passes the robot-port contract suite."""

from __future__ import annotations

import pytest

from sims import VineSim

from tests.port.contract import PortContract


class TestVineSimPort(PortContract):
    @pytest.fixture
    def port(self, robot):
        p = VineSim(robot, "maze2d", seed=3)
        yield p
        p.close()
