"""Hardware I/O: the serial link to the robot's base-station ESP32, and a virtual one.

- ``hardware_io.codec``: the robust line protocol, pure (``encode``, ``Decoder``).
- ``hardware_io.paper``: the paper's ``motor,pwm,duration`` protocol, pure.
- ``hardware_io.firmware``: what the device does (``Firmware``), on an injected clock.
- ``hardware_io.virtual``: ``VirtualDevice``, any robot port behind a pseudo-terminal.
- ``hardware_io.reader``: pyserial's ReaderThread, bytes to callbacks.
- ``hardware_io.link``: ``SerialLink``, the robot port over ``serial.serial_for_url``.

Imports ``vineplan`` and pyserial, never ``sims``. The wire is docs/protocol.md.
"""
