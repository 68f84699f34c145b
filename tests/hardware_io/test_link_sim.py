"""The port contract over the link, against the virtual device wrapping the simulator:
the same tests the simulator passes in process, now through a pty and the wire."""

from __future__ import annotations

import pytest

from sims import VineSim
from tests.port.contract import PortContract


class TestLinkOverVirtualSim(PortContract):
    @pytest.fixture
    def port(self, robot, make_device, make_link):
        return make_link(make_device(VineSim(robot, "maze2d", seed=3), speed=4.0))
