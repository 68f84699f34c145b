"""Fixtures: a virtual device around a test double, and a link to it over its pty."""

from __future__ import annotations

import pytest

from hardware_io.firmware import Firmware
from hardware_io.link import SerialLink
from hardware_io.virtual import VirtualDevice
from tests.hardware_io.doubles import SensorPort


@pytest.fixture
def make_device(tmp_path):
    """make_device(port=None, **kw): a started VirtualDevice (closed afterwards)."""
    made = []

    def make(port=None, **kw):
        kw.setdefault("link_path", tmp_path / f"ttyVINE{len(made)}")
        if not isinstance(port, Firmware):
            # a generous dead man: real-time tests on a loaded 2-core machine
            kw.setdefault("heartbeat_period_s", 0.2)
        dev = VirtualDevice(SensorPort() if port is None else port, **kw).start()
        made.append(dev)
        return dev

    yield make
    for dev in made:
        dev.close()


@pytest.fixture
def make_link():
    """make_link(device, **kw): a SerialLink to the device's pty (closed afterwards)."""
    made = []

    def make(device, **kw):
        kw.setdefault("speed", device.speed)
        kw.setdefault("protocol", device.firmware.protocol)
        link = SerialLink(device.path, **kw)
        made.append(link)
        return link

    yield make
    for link in made:
        link.close()
