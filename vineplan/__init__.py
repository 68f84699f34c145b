"""vineplan: planning and steering controller for the externally steered vine robot.

The public entry points are imported lazily so that ``import vineplan`` stays light
and optional heavy pieces (CasADi, OMPL, FCL) load only when used.

>>> import vineplan
>>> robot = vineplan.load_robot()
>>> round(robot.r_eff * 1000, 1)   # effective radius, mm (paper: 88.3)
88.3
"""

from __future__ import annotations

import importlib
from typing import Any

from vineplan.errors import (
    DomainError,
    InfeasibleRouteError,
    InvalidInputError,
    InvalidNetworkFileError,
    LinkError,
    ModelFileError,
    NetworkFileError,
    NetworkValidationError,
    OutputFileError,
    ProtocolError,
    SolverError,
    UnknownCostError,
    UnknownIdError,
    VineplanError,
)

__version__ = "0.1.0"

# public name -> module that defines it
_LAZY = {
    "Robot": "vineplan.robot",
    "load_robot": "vineplan.robot",
    "default_robot_path": "vineplan.robot",
    "bundled_robot_path": "vineplan.robot",
    "bundled_robots": "vineplan.robot",
    "solve_ik": "vineplan.ik",
    "IKSolution": "vineplan.ik",
    "PipeNetwork": "vineplan.network",
    "load_network": "vineplan.network",
    "bundled_network_path": "vineplan.network",
    "save_network": "vineplan.network",
    "plan_route": "vineplan.planner",
    "BranchPlan": "vineplan.plan",
}

__all__ = [
    "BranchPlan",
    "DomainError",
    "IKSolution",
    "InfeasibleRouteError",
    "InvalidInputError",
    "InvalidNetworkFileError",
    "LinkError",
    "ModelFileError",
    "NetworkFileError",
    "NetworkValidationError",
    "OutputFileError",
    "PipeNetwork",
    "ProtocolError",
    "Robot",
    "SolverError",
    "UnknownCostError",
    "UnknownIdError",
    "VineplanError",
    "bundled_network_path",
    "bundled_robot_path",
    "bundled_robots",
    "default_robot_path",
    "load_network",
    "load_robot",
    "plan_route",
    "save_network",
    "solve_ik",
]


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'vineplan' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    """The module's attributes and the lazily imported public API (for dir() and completion)."""
    return sorted(set(globals()) | set(__all__))
