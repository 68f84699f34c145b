"""The project's exceptions: one root, specific subclasses that carry their context.

Every error a user can provoke with bad input (a malformed model file, an unknown id,
a NaN from a sensor, garbage on the wire) is one of these, with a message that names
the input and what was expected.
"""

from __future__ import annotations

from pathlib import Path


class VineplanError(Exception):
    """Root of every error raised by vineplan."""


class InvalidInputError(VineplanError, ValueError):
    """A function argument is malformed: wrong shape, NaN, out of range, unknown option.

    ``name`` is the argument, ``value`` what was given, ``expected`` what is allowed.
    """

    def __init__(self, name: str, value: object, expected: str):
        self.name = name
        self.value = value
        self.expected = expected
        super().__init__(f"{name}={value!r}: expected {expected}")


class DomainError(InvalidInputError):
    """A value is outside the domain where a physical model is valid."""


class ModelFileError(VineplanError):
    """A model file (robot or network) is missing or malformed.

    ``path`` is the file, ``where`` the key, line or element, ``expected`` what was expected.
    """

    def __init__(self, path: str | Path | None, where: str | None, expected: str):
        self.path = None if path is None else Path(path)
        self.where = where
        self.expected = expected
        loc = str(self.path) if self.path is not None else "<model>"
        if where:
            loc = f"{loc}: {where}"
        super().__init__(f"{loc}: {expected}")


class OutputFileError(VineplanError):
    """A file or folder the program should write cannot be (bad name, missing folder,
    not writable). ``path`` is the file, ``problem`` what is wrong and what was expected."""

    def __init__(self, path: str | Path, problem: str):
        self.path = Path(path)
        self.problem = problem
        super().__init__(f"{self.path}: {problem}")


class NetworkFileError(ModelFileError):
    """A pipe-network file cannot be loaded (missing, unknown type, schema, EPANET content)."""


class NetworkValidationError(VineplanError):
    """A pipe network is inconsistent (dangling reference, duplicate id, zero-length pipe...).

    ``element`` names the offending node or pipe id.
    """

    def __init__(self, element: str, problem: str):
        self.element = element
        self.problem = problem
        super().__init__(f"{element}: {problem}")


class InvalidNetworkFileError(NetworkFileError, NetworkValidationError):
    """A network file parses and fits the schema, but its content is inconsistent.

    Both a :class:`NetworkFileError` (``path``, ``where``, ``expected``) and a
    :class:`NetworkValidationError` (``element``, ``problem``).
    """

    def __init__(self, path: str | Path, where: str, element: str, problem: str):
        # set both parents' context without running their (incompatible) initialisers
        self.path, self.where, self.expected = Path(path), where, problem
        self.element, self.problem = element, problem
        Exception.__init__(self, f"{self.path}: {where}: {problem}")


class UnknownIdError(VineplanError, KeyError):
    """An id (node, pipe, motor...) that does not exist; ``suggestions`` lists near matches."""

    def __init__(self, kind: str, ident: str, suggestions: list[str] | tuple[str, ...] = ()):
        self.kind = kind
        self.ident = ident
        self.suggestions = tuple(suggestions)
        msg = f"unknown {kind} {ident!r}"
        if self.suggestions:
            msg += f"; did you mean: {', '.join(self.suggestions)}?"
        super().__init__(msg)

    def __str__(self) -> str:  # KeyError would repr() the message
        return self.args[0]


class UnknownCostError(InvalidInputError):
    """A route cost name the planner does not know; ``available`` lists the known ones."""

    def __init__(self, cost: object, available: tuple[str, ...] | list[str] = ()):
        super().__init__("cost", cost, f"one of: {', '.join(available)}")
        self.available = tuple(available)
        known = f" Available: {', '.join(available)}." if available else ""
        self.args = (f"Unknown cost {cost!r}.{known}",)

    def __str__(self) -> str:
        return self.args[0]


class InfeasibleRouteError(VineplanError):
    """No route satisfies the robot's limits; ``blocked`` lists (element, reason) pairs."""

    def __init__(self, start: str, goal: str, blocked: list[tuple[str, str]] | tuple = ()):
        self.start = start
        self.goal = goal
        self.blocked = tuple(blocked)
        msg = f"no feasible route from {start!r} to {goal!r}"
        if self.blocked:
            msg += ": " + "; ".join(f"{el}: {why}" for el, why in self.blocked)
        super().__init__(msg)


class SolverError(VineplanError):
    """A numerical solver could not be built or run (not: did not converge, which is a result)."""


class LinkError(VineplanError):
    """The serial link to the robot failed (port missing, timeout, closed)."""


class ProtocolError(VineplanError):
    """Bytes on the wire do not form a valid message; ``data`` holds the offending bytes."""

    def __init__(self, message: str, data: bytes = b""):
        self.data = data
        super().__init__(f"{message} (data={data!r})" if data else message)


class LinkLostError(LinkError):
    """The link to the robot is down (unplugged, device silent); ``reason`` says why.

    Raised at once by every ``send`` and ``poll`` until ``reconnect()`` succeeds."""

    def __init__(self, reason: str):
        self.reason = reason
        super().__init__(f"link lost: {reason}")


class LinkTimeoutError(LinkError):
    """A command got no acknowledgement after all its tries; ``command``, ``tries``."""

    def __init__(self, command: object, tries: int):
        self.command = command
        self.tries = tries
        super().__init__(f"no acknowledgement for {command!r} after {tries} tries")


class CommandRefusedError(LinkError):
    """The robot refused a command (negative acknowledgement), or the protocol in use
    cannot express it. ``command``, ``code`` (RANGE, UNSUPPORTED, ...), ``reason``."""

    def __init__(self, command: object, code: str, reason: str):
        self.command = command
        self.code = code
        self.reason = reason
        super().__init__(f"{command!r} refused ({code}): {reason}")
class PlanFileError(VineplanError):
    """A plan file (vineplan/schemas/plan.schema.json) is missing, malformed or unwritable."""

    def __init__(self, path: str | Path | None, problem: str):
        self.path = None if path is None else Path(path)
        self.problem = problem
        super().__init__(f"{self.path if self.path is not None else '<plan>'}: {problem}")


class SupervisorError(VineplanError):
    """The supervisor was asked for a transition its table does not have."""

    def __init__(self, state: object, event: str):
        self.state, self.event = state, event
        name = getattr(state, "value", state)
        super().__init__(f"no transition from state {name!r} on event {event!r}")
