"""The simulator's compiled CasADi functions: generated as C once, cached on disk.

:func:`compiled_function` compiles a CasADi Function with the machine's C compiler
through the IK's own :func:`vineplan.ik_backends.compile_library` (no network needed)
into the IK's cache folder (:func:`vineplan.ik_backends.cache_dir`), under a key that
covers the function's expressions (and whatever else the caller names), so a changed
model never loads a stale library. Without a compiler it raises
:class:`vineplan.errors.SolverError` saying so (and that ``compiled_model=False``
evaluates the same functions in CasADi's interpreter). :class:`Evaluator` calls one
through numpy buffers it owns.
"""

from __future__ import annotations

import hashlib
import logging
from typing import Any

_log = logging.getLogger("vineplan.sim")


def compiled_function(function: Any, key: Any = (), what: str = "") -> Any:
    """``function`` (a CasADi Function of SX) loaded from its compiled library, built in
    the cache on first use. ``key`` : anything else the library depends on (its repr is
    hashed with the expressions and CasADi's version); ``what`` : for the log line."""
    import casadi as ca

    from vineplan.ik_backends import cache_dir, compile_library

    name = function.name()
    text = [str(e) for e in function.call(function.sx_in())]
    digest = hashlib.sha256(repr((ca.__version__, key, text)).encode()).hexdigest()[:20]
    library = cache_dir() / f"{name}_{digest}.so"
    if not library.is_file():
        _log.info("compiling %s (first use; cached in %s)", what or name, library.parent)
        compile_library([function], name, library,
                        user=f"the simulator's compiled {what or name}",
                        instead="pass compiled_model=False to VineSim (interpreted, slower)")
    return ca.external(name, str(library))


class Evaluator:
    """A CasADi Function called through numpy buffers it owns (one per input, one per
    output); not shared between threads (each simulator component owns its own).
    ``inputs[i]`` and ``outputs[i]`` are the buffers; ``evaluate()`` runs it (keep the
    Evaluator itself while using ``evaluate``: it owns the CasADi buffer)."""

    def __init__(self, function: Any):
        from vineplan.ik_backends import bind_buffers

        self.function = function
        self.inputs, self.outputs, self._buf, self.evaluate = bind_buffers(function)


__all__ = ["Evaluator", "compiled_function"]
