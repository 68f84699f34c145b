"""Simulators: the kinematic dry-run simulator of the vine robot behind the robot port.

``VineSim(robot, network, *, start, seed, sensors=..., faults=...)`` implements
:class:`vineplan.port.RobotPort` on its own clock; ``truth()`` gives ground truth for
tests and logs. Imports ``vineplan`` only (never ``hardware_io``). docs/simulator.md.
"""

from sims.environment import BURROW, LAB, Climate, Obstruction
from sims.faults import (
    FAULT_TYPES,
    BraceNoGrip,
    EncoderSlip,
    FaultSpec,
    ImuFrozen,
    ImuNan,
    MotorStall,
    PressureLeak,
    TendonSnap,
    TipWedged,
)
from sims.faults import Obstruction as ObstructionFault
from sims.sensors import SensorConfig
from sims.sim import Truth, VineSim

__all__ = [
    "BURROW", "FAULT_TYPES", "LAB", "BraceNoGrip", "Climate", "EncoderSlip", "FaultSpec",
    "ImuFrozen", "ImuNan", "MotorStall", "Obstruction", "ObstructionFault", "PressureLeak",
    "SensorConfig", "TendonSnap", "TipWedged", "Truth", "VineSim",
]
