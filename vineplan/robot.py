"""The robot model: a frozen dataclass in SI units, loaded from a YAML model file.

Every parameter in a model file carries ``value``, ``unit`` and ``source`` (its
provenance: the paper, derived from it, or an estimate). :func:`load_robot` converts
to SI (metres, radians, kilograms, newtons, pascals) and validates; a bad file gets a
:class:`~vineplan.errors.ModelFileError` naming the file, the key and what was
expected.

>>> robot = load_robot()
>>> round(robot.spool_radius * 1e3, 3)     # mm, from 13.0 N*mm / 7.40 N
1.757
>>> round(math.degrees(robot.joint_limit), 1)
52.5
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from importlib import resources
from pathlib import Path
from types import MappingProxyType
from typing import Any

import yaml

from vineplan.errors import ModelFileError

# unit kind -> {unit spelling: factor to SI}
_UNITS: dict[str, dict[str, float]] = {
    "length": {"m": 1.0, "cm": 1e-2, "mm": 1e-3},
    "angle": {"rad": 1.0, "deg": math.pi / 180.0},
    "mass": {"kg": 1.0, "g": 1e-3},
    "torque": {"N*m": 1.0, "N*mm": 1e-3, "mN*m": 1e-3},
    "force": {"N": 1.0, "mN": 1e-3},
    "pressure": {"Pa": 1.0, "kPa": 1e3},
    "stiffness": {"N*m/rad": 1.0, "N*mm/rad": 1e-3},
    "ratio": {"1": 1.0},
}

# (section, key, unit kind, check) in file order; check is (description, predicate on SI value)
_POSITIVE = ("a positive number", lambda v: v > 0)
_NONNEG = ("a number >= 0", lambda v: v >= 0)
_FRACTION = ("a fraction in (0, 1]", lambda v: 0 < v <= 1)
_LIMIT = ("an angle in (0, 90) deg", lambda v: 0 < v < math.pi / 2)

_SCHEMA: tuple[tuple[str, str, str, tuple[str, Any]], ...] = (
    ("geometry", "joint_radius", "length", _POSITIVE),
    ("geometry", "joint_half_height", "length", _POSITIVE),
    ("geometry", "tip_length", "length", _POSITIVE),
    ("geometry", "proximal_length", "length", _POSITIVE),
    ("geometry", "outer_diameter", "length", _POSITIVE),
    ("geometry", "joint_limit", "angle", _LIMIT),
    ("geometry", "proximal_joint_limit", "angle", _LIMIT),
    ("actuation", "spool_radius", "length", _POSITIVE),
    ("actuation", "stall_torque", "torque", _POSITIVE),
    ("actuation", "blocked_force", "force", _POSITIVE),
    ("actuation", "gear_ratio", "ratio", _POSITIVE),
    ("actuation", "torque_derating", "ratio", _FRACTION),
    ("actuation", "antagonist_pretension", "force", _NONNEG),
    ("actuation", "min_tension", "force", _NONNEG),
    ("tip", "mass", "mass", _POSITIVE),
    ("tip", "com_distance", "length", _NONNEG),
    ("tip", "joint_stiffness", "stiffness", _NONNEG),
    ("brace", "extended_diameter", "length", _POSITIVE),
    ("growth", "body_diameter", "length", _POSITIVE),
    ("growth", "operating_pressure", "pressure", _POSITIVE),
    ("growth", "max_pressure", "pressure", _POSITIVE),
    ("growth", "yield_pressure", "pressure", _NONNEG),
    ("growth", "tail_base_tension", "force", _NONNEG),
    ("growth", "tail_length", "length", _POSITIVE),
    ("growth", "wall_friction", "ratio", _NONNEG),
)


@dataclass(frozen=True)
class Robot:
    """The externally steered vine robot, SI units throughout.

    Geometry (paper Sec. IV-A, Fig. 4): ``joint_radius`` r, ``joint_half_height`` h,
    ``tip_length`` L2 (so ``r_eff = h + L2 + r``), ``proximal_length`` (rigid segment 2),
    ``outer_diameter`` (shell and retracted brace), ``joint_limit`` (distal, active
    joint, rad) and ``proximal_joint_limit`` (passive joint, rad).
    Actuation: ``spool_radius`` r_m (m), ``stall_torque`` (N*m at the spool),
    ``blocked_force`` (N), ``gear_ratio``, ``torque_derating`` (fraction of stall torque
    usable for holding), ``antagonist_pretension`` (N, cap on the right/left product
    ``F0 F1 <= P^2``), ``min_tension`` (N, the holding tension every tendon keeps).
    Tip section: ``tip_mass`` (kg), ``com_distance`` (m from the distal joint centre),
    ``joint_stiffness`` (N*m/rad). Brace: ``brace_diameter`` (m, extended).
    Growth: ``body_diameter`` (m), ``operating_pressure``, ``max_pressure``,
    ``yield_pressure`` (Pa), ``tail_base_tension`` (N), ``tail_length`` (m),
    ``wall_friction`` (capstan coefficient where a pipe has none).
    """

    name: str
    joint_radius: float
    joint_half_height: float
    tip_length: float
    proximal_length: float
    outer_diameter: float
    joint_limit: float
    proximal_joint_limit: float
    spool_radius: float
    stall_torque: float
    blocked_force: float
    gear_ratio: float
    torque_derating: float
    antagonist_pretension: float
    min_tension: float
    tip_mass: float
    com_distance: float
    joint_stiffness: float
    brace_diameter: float
    body_diameter: float
    operating_pressure: float
    max_pressure: float
    yield_pressure: float
    tail_base_tension: float
    tail_length: float
    wall_friction: float
    description: str = ""
    provenance: Mapping[str, str] = field(default_factory=dict, compare=False, repr=False)
    source_path: Path | None = field(default=None, compare=False, repr=False)

    # --- derived quantities (paper symbols) --------------------------------------
    @property
    def h(self) -> float:
        """Soft-joint half height h (m)."""
        return self.joint_half_height

    @property
    def r(self) -> float:
        """Rigid container radius r, the tendon's offset from the joint axis (m)."""
        return self.joint_radius

    @property
    def r_m(self) -> float:
        """Spool radius r_m (m)."""
        return self.spool_radius

    @property
    def r_eff(self) -> float:
        """Effective radius r_eff = h + L2 + r (m), the tip's distance from the joint."""
        return self.joint_half_height + self.tip_length + self.joint_radius

    @property
    def joint_spacing(self) -> float:
        """Distance between the centres of the proximal and distal soft joints (m)."""
        return 2.0 * self.joint_half_height + self.proximal_length

    @property
    def body_area(self) -> float:
        """Cross-sectional area A_b of the inflated body (m^2)."""
        return math.pi * self.body_diameter**2 / 4.0

    def with_(self, **changes: Any) -> Robot:
        """A copy with some parameters changed (SI units), e.g. ``robot.with_(tip_mass=0.05)``."""
        return replace(self, **changes)


# YAML key -> dataclass field where they differ
_FIELD_OF = {("tip", "mass"): "tip_mass", ("brace", "extended_diameter"): "brace_diameter"}


def default_robot_path() -> Path:
    """Path of the bundled default robot (the paper's device)."""
    return Path(str(resources.files("vineplan._bundled.robots") / "default.yaml"))


def bundled_robot_path(name: str) -> Path:
    """Path of a bundled robot model by stem, e.g. ``"long_reach"``."""
    path = Path(str(resources.files("vineplan._bundled.robots") / f"{name}.yaml"))
    if not path.is_file():
        available = sorted(
            p.name.removesuffix(".yaml")
            for p in resources.files("vineplan._bundled.robots").iterdir()
            if p.name.endswith(".yaml")
        )
        raise ModelFileError(path, None, f"no bundled robot {name!r}; available: {', '.join(available)}")
    return path


def load_robot(path: str | Path | None = None) -> Robot:
    """Load a robot model file (YAML), or the bundled default when ``path`` is None."""
    path = default_robot_path() if path is None else Path(path)
    if not path.is_file():
        raise ModelFileError(path, None, "file not found (expected a robot model YAML file)")
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else None
        raise ModelFileError(path, where, f"not valid YAML ({getattr(exc, 'problem', exc)})") from None
    except UnicodeDecodeError:
        raise ModelFileError(path, None, "not a UTF-8 text file") from None
    return robot_from_dict(data, path)


def robot_from_dict(data: Any, path: str | Path | None = None) -> Robot:
    """Build a :class:`Robot` from the parsed contents of a model file."""
    if not isinstance(data, dict):
        raise ModelFileError(path, None, "expected a mapping with sections geometry, actuation, tip, brace, growth")
    values: dict[str, Any] = {}
    provenance: dict[str, str] = {}
    for section, key, kind, (check_text, check) in _SCHEMA:
        where = f"{section}.{key}"
        block = data.get(section)
        if not isinstance(block, dict):
            raise ModelFileError(path, section, "missing section (expected a mapping of parameters)")
        if key not in block:
            raise ModelFileError(path, where, "missing key")
        entry = block[key]
        if not isinstance(entry, dict) or "value" not in entry or "unit" not in entry:
            raise ModelFileError(path, where, "expected a mapping with 'value', 'unit' and 'source'")
        value, unit = entry["value"], str(entry["unit"])
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise ModelFileError(path, where, f"value {value!r} is not a finite number")
        if unit not in _UNITS[kind]:
            allowed = ", ".join(_UNITS[kind])
            raise ModelFileError(path, where, f"unit {unit!r} is not a {kind} unit (expected one of: {allowed})")
        if not entry.get("source"):
            raise ModelFileError(path, where, "missing 'source' (provenance: paper, derived or estimate)")
        si = float(value) * _UNITS[kind][unit]
        if not check(si):
            raise ModelFileError(path, where, f"value {value} {unit} out of range (expected {check_text})")
        name = _FIELD_OF.get((section, key), key)
        values[name] = si
        provenance[name] = str(entry["source"])
    robot = Robot(
        name=str(data.get("name", Path(path).stem if path else "robot")),
        description=str(data.get("description", "")),
        provenance=MappingProxyType(provenance),
        source_path=None if path is None else Path(path),
        **values,
    )
    _check_consistency(robot, path)
    _check_tendon_tensions(robot, path)
    return robot


def _check_consistency(robot: Robot, path: str | Path | None) -> None:
    """Cross-parameter checks that a single range check cannot see."""
    if robot.max_pressure < robot.operating_pressure:
        raise ModelFileError(path, "growth.max_pressure",
                             f"{robot.max_pressure:g} Pa is below operating_pressure "
                             f"{robot.operating_pressure:g} Pa (expected max >= operating)")
    if robot.brace_diameter <= robot.outer_diameter:
        raise ModelFileError(path, "brace.extended_diameter",
                             f"{robot.brace_diameter * 1e3:g} mm is not larger than the outer diameter "
                             f"{robot.outer_diameter * 1e3:g} mm (expected the brace to reach beyond the shell)")
    if 2 * robot.joint_radius >= robot.outer_diameter:
        raise ModelFileError(path, "geometry.joint_radius",
                             f"tendon radius {robot.joint_radius * 1e3:g} mm does not fit inside the "
                             f"{robot.outer_diameter * 1e3:g} mm shell (expected 2 r < outer_diameter)")


def _check_tendon_tensions(robot: Robot, path: str | Path | None) -> None:
    """Every tendon keeps min_tension: both of the antagonist pair must fit under the
    product cap (min^2 <= P^2), and it must be below the motors' holding limit."""
    if robot.min_tension > robot.antagonist_pretension:
        raise ModelFileError(path, "actuation.min_tension",
                             f"{robot.min_tension:g} N exceeds antagonist_pretension "
                             f"{robot.antagonist_pretension:g} N (expected min_tension <= "
                             f"antagonist_pretension: both tendons of the pair hold it at once)")
    holding = robot.stall_torque * robot.torque_derating / robot.spool_radius
    if robot.min_tension >= holding:
        raise ModelFileError(path, "actuation.min_tension",
                             f"{robot.min_tension:g} N is not below the holding limit {holding:.4g} N "
                             f"(stall_torque * torque_derating / spool_radius)")


def robot_summary(robot: Robot) -> list[tuple[str, str, str]]:
    """Rows (parameter, value with unit, provenance) for printing, in display units."""
    show = {
        "length": (1e3, "mm"), "angle": (180 / math.pi, "deg"), "mass": (1e3, "g"),
        "torque": (1e3, "N*mm"), "force": (1.0, "N"), "pressure": (1e-3, "kPa"),
        "stiffness": (1.0, "N*m/rad"), "ratio": (1.0, ""),
    }
    kinds = {_FIELD_OF.get((s, k), k): kind for s, k, kind, _ in _SCHEMA}
    rows = []
    for f in fields(robot):
        if f.name in kinds:
            scale, unit = show[kinds[f.name]]
            value = getattr(robot, f.name) * scale
            rows.append((f.name, f"{value:.4g} {unit}".strip(), robot.provenance.get(f.name, "")))
    return rows


__all__ = [
    "Robot",
    "bundled_robot_path",
    "default_robot_path",
    "load_robot",
    "robot_from_dict",
    "robot_summary",
]
