"""mink, imported without qpsolvers: half of a teleop process's start-up is qpsolvers importing scipy.sparse.

``mink/solve_ik.py`` imports qpsolvers at module level, though only ``mink.build_ik`` and
``mink.solve_ik`` use it, and mjteleop's IK calls neither in a control step (it builds the QP in
place and calls daqp itself, :mod:`mjteleop.ik.qp`). So while mink is imported, qpsolvers is a
stand-in module: the one attribute mink reads then (``build_ik``'s return annotation,
``qpsolvers.Problem``) reads as that string; the first attribute read after that (``build_ik``,
``solve_ik``) imports the real qpsolvers and puts it in mink's globals, so from then on mink is
exactly as if it had imported qpsolvers itself. A process that imported qpsolvers or mink before
gets the usual import. (Upstream, mink deferring ``import qpsolvers`` into the functions that use it
would make this module unnecessary.)
"""

from __future__ import annotations

import importlib
import sys
import types

_ANNOTATIONS = frozenset({"Problem"})  # the qpsolvers names mink's module body reads (build_ik's annotation)


class _DeferredQpsolvers(types.ModuleType):
    """Stands in for qpsolvers in ``mink.solve_ik``'s globals until mink first uses it."""

    def __init__(self) -> None:
        super().__init__("qpsolvers")
        self.importing_mink = True

    def __getattr__(self, name: str):
        if name.startswith("__"):
            raise AttributeError(name)  # module protocol probes, not qpsolvers' API
        if self.importing_mink and name in _ANNOTATIONS:
            return f"qpsolvers.{name}"  # an annotation, as ``from __future__ import annotations`` would keep it
        if sys.modules.get("qpsolvers") is self:
            del sys.modules["qpsolvers"]
        real = importlib.import_module("qpsolvers")
        solve_ik = sys.modules.get("mink.solve_ik")
        if solve_ik is not None and getattr(solve_ik, "qpsolvers", None) is self:
            solve_ik.qpsolvers = real
        return getattr(real, name)


def _import_mink() -> types.ModuleType:
    """``import mink``, with qpsolvers deferred unless either is imported already."""
    if "mink" in sys.modules or "qpsolvers" in sys.modules:
        return importlib.import_module("mink")
    stand_in = _DeferredQpsolvers()
    sys.modules["qpsolvers"] = stand_in
    try:
        return importlib.import_module("mink")
    finally:
        stand_in.importing_mink = False
        if sys.modules.get("qpsolvers") is stand_in:
            del sys.modules["qpsolvers"]  # a later ``import qpsolvers`` gets the real one


mink = _import_mink()
