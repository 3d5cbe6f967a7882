"""daqp's C solver called on arrays allocated once: ``daqp.solve``'s floats without its Python wrapper.

``daqp.solve`` is a Cython function that, on every call, takes memoryviews of its six arrays,
allocates the solution, the multipliers and (without ``sense``) the constraint types, fills a
settings struct from its keyword defaults and builds an info dict: in the control loop that is
about 12 us around 4 us of solving. It then calls ``daqp_quadprog(result, problem, settings)``,
which the extension module exports. :class:`DirectDAQP` calls that function through ctypes with
the problem, settings and result structs built once over the QP's own arrays, and its settings
are daqp's own defaults (``daqp_default_settings``, the same numbers as ``daqp.solve``'s keyword
defaults), so it returns the same solution, bit for bit. Where the structs might not be the ones
this was written against (another daqp release than those checked, daqp's defaults read back
differently, or a check QP gives another answer than ``daqp.solve``), :func:`direct_daqp` returns
None and the caller keeps ``daqp.solve``.
"""

from __future__ import annotations

import ctypes
import functools
from importlib.metadata import PackageNotFoundError, version

import daqp
import numpy as np

# daqp releases whose structs below were read back and checked (a wrong layout would crash, not fail a check)
KNOWN_RELEASES = frozenset({"0.11.0"})

_int, _double, _pointer = ctypes.c_int, ctypes.c_double, ctypes.c_void_p


class _Problem(ctypes.Structure):
    """daqp's DAQPProblem (include/types.h)."""

    _fields_ = [("n", _int), ("m", _int), ("ms", _int), ("H", _pointer), ("f", _pointer), ("A", _pointer),
                ("bupper", _pointer), ("blower", _pointer), ("sense", _pointer), ("break_points", _pointer),
                ("nh", _int), ("problem_type", _int)]


class _Result(ctypes.Structure):
    """daqp's DAQPResult (include/api.h), with room after it should a later daqp add fields."""

    _fields_ = [("x", _pointer), ("lam", _pointer), ("fval", _double), ("soft_slack", _double), ("exitflag", _int),
                ("iter", _int), ("nodes", _int), ("solve_time", _double), ("setup_time", _double),
                ("room", ctypes.c_char * 192)]


class _Settings(ctypes.Structure):
    """daqp's DAQPSettings (include/types.h), with room after it."""

    _fields_ = [("primal_tol", _double), ("dual_tol", _double), ("zero_tol", _double), ("pivot_tol", _double),
                ("progress_tol", _double), ("cycle_tol", _int), ("iter_limit", _int), ("fval_bound", _double),
                ("eps_prox", _double), ("eta_prox", _double), ("rho_soft", _double), ("rel_subopt", _double),
                ("abs_subopt", _double), ("sing_tol", _double), ("refactor_tol", _double), ("time_limit", _double),
                ("w_soft", _double), ("eq_reduction", _int), ("presolve", _int), ("room", ctypes.c_char * 256)]


# daqp.solve's keyword defaults (daqp 0.11.0), which daqp_default_settings must write for the direct call to match
_DEFAULTS = {"primal_tol": 1e-6, "dual_tol": 1e-12, "zero_tol": 1e-11, "pivot_tol": 1e-8, "progress_tol": 1e-14,
             "cycle_tol": 10, "iter_limit": 10000, "fval_bound": 1e30, "eps_prox": -1e-6, "eta_prox": -1.0,
             "rho_soft": 1e-6, "rel_subopt": 0.0, "abs_subopt": 0.0, "sing_tol": 3.7e-11, "refactor_tol": 1e-9,
             "time_limit": 0.0, "w_soft": 0.0, "eq_reduction": 0, "presolve": 1}


class DirectDAQP:
    """``daqp.solve(H, f, A, bupper, blower)`` for arrays whose memory stays put; :meth:`solve` reads them as they are."""

    def __init__(self, function, settings: _Settings, H: np.ndarray, f: np.ndarray, A: np.ndarray,
                 bupper: np.ndarray, blower: np.ndarray) -> None:
        for array in (H, f, A, bupper, blower):
            if array.dtype != np.float64 or not array.flags.c_contiguous:
                raise ValueError("daqp's arrays must be C-contiguous float64")
        n, m = f.size, bupper.size
        self._keep = (H, f, A, bupper, blower)  # the structs point into them
        self._out = np.zeros(n + m)  # x | lam, zeroed before each solve as daqp.solve's fresh arrays are
        self.x = self._out[:n]
        self._sense = np.zeros(m, dtype=np.intc)  # every row an inequality
        self._problem = _Problem(n=n, m=m, ms=m - A.shape[0], H=H.ctypes.data, f=f.ctypes.data, A=A.ctypes.data,
                                 bupper=bupper.ctypes.data, blower=blower.ctypes.data, sense=self._sense.ctypes.data,
                                 break_points=None, nh=0, problem_type=0)  # a QP, no hierarchy
        self._result = _Result(x=self.x.ctypes.data, lam=self._out[n:].ctypes.data)
        # fval .. setup_time as bytes, zeroed before each solve as daqp.solve's fresh struct is (one numpy call)
        self._result_fields = np.frombuffer(self._result, dtype=np.uint8)[_Result.fval.offset:_Result.room.offset]
        self._settings = settings
        self._args = (ctypes.byref(self._result), ctypes.byref(self._problem), ctypes.byref(settings))
        self._function = function

    def solve(self) -> tuple[np.ndarray, int]:
        """(x, exitflag) of the QP as its arrays are now; x is reused by the next solve."""
        self._out.fill(0.0)
        self._result_fields.fill(0)
        self._function(*self._args)
        return self.x, self._result.exitflag


def direct_daqp(H: np.ndarray, f: np.ndarray, A: np.ndarray, bupper: np.ndarray, blower: np.ndarray) -> DirectDAQP | None:
    """A :class:`DirectDAQP` over these arrays, or None where this daqp's structs are not the known ones."""
    if _release() not in KNOWN_RELEASES:
        return None
    try:
        library = ctypes.CDLL(daqp.__file__)
        function, defaults = library.daqp_quadprog, library.daqp_default_settings
    except (OSError, AttributeError):
        return None
    function.argtypes = [ctypes.POINTER(_Result), ctypes.POINTER(_Problem), ctypes.POINTER(_Settings)]
    function.restype = ctypes.c_int
    defaults.argtypes = [ctypes.POINTER(_Settings)]
    settings = _Settings()
    defaults(ctypes.byref(settings))
    if any(getattr(settings, name) != value for name, value in _DEFAULTS.items()) or not _agrees(function, settings):
        return None
    return DirectDAQP(function, settings, H, f, A, bupper, blower)


@functools.cache
def _release() -> str | None:
    """The installed daqp's version (None when it has no distribution metadata)."""
    try:
        return version("daqp")
    except PackageNotFoundError:
        return None


def _agrees(function, settings: _Settings) -> bool:
    """Whether the direct call solves a small QP with an active constraint exactly as ``daqp.solve`` does."""
    H = np.array([[2.0, 0.5, 0.0], [0.5, 1.0, 0.1], [0.0, 0.1, 3.0]])
    f = np.array([-1.0, 0.3, -0.7])
    A = np.array([[1.0, 1.0, 0.0], [0.0, -1.0, 2.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    bupper, blower = np.array([0.1, 0.05, 0.3, np.inf]), np.full(4, -1e30)
    expected, _, flag, _ = daqp.solve(H, f, A, bupper, blower)
    x, direct_flag = DirectDAQP(function, settings, H, f, A, bupper, blower).solve()
    return bool(direct_flag == flag and np.array_equal(x, expected))
