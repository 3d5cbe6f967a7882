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

# daqp's structs (include/types.h, include/api.h), as 64-bit words:
# DAQPProblem: int n, m, ms; double *H, *f, *A, *bupper, *blower; int *sense, *break_points; int nh, problem_type
_PROBLEM_WORDS = 10
# DAQPResult: double *x, *lam; double fval, soft_slack; int exitflag, iter, nodes; double solve_time, setup_time
_RESULT_WORDS = 32  # 8 used; the rest is room, should a later daqp add fields
_EXITFLAG = 8  # int32 index of exitflag
# DAQPSettings as daqp_default_settings writes it: (offset, type, value) for every field, daqp.solve's defaults
_DEFAULTS = (
    (0, "d", 1e-6), (8, "d", 1e-12), (16, "d", 1e-11), (24, "d", 1e-8), (32, "d", 1e-14),  # primal .. progress tol
    (40, "i", 10), (44, "i", 10000), (48, "d", 1e30),  # cycle tol, iteration limit, fval bound
    (56, "d", -1e-6), (64, "d", -1.0), (72, "d", 1e-6),  # eps_prox, eta_prox, rho_soft
    (80, "d", 0.0), (88, "d", 0.0), (96, "d", 3.7e-11), (104, "d", 1e-9),  # rel/abs subopt, sing tol, refactor tol
    (112, "d", 0.0), (120, "d", 0.0), (128, "i", 0), (132, "i", 1),  # time limit, w_soft, eq_reduction, presolve
)
_SETTINGS_BYTES = 512  # 136 used


class DirectDAQP:
    """``daqp.solve(H, f, A, bupper, blower)`` for arrays whose memory stays put; :meth:`solve` reads them as they are."""

    def __init__(self, function, settings: ctypes.Array, H: np.ndarray, f: np.ndarray, A: np.ndarray,
                 bupper: np.ndarray, blower: np.ndarray) -> None:
        for array in (H, f, A, bupper, blower):
            if array.dtype != np.float64 or not array.flags.c_contiguous:
                raise ValueError("daqp's arrays must be C-contiguous float64")
        n, m = f.size, bupper.size
        self._keep = (H, f, A, bupper, blower)  # the structs point into them
        self._out = np.zeros(n + m)  # x | lam, zeroed before each solve as daqp.solve's fresh arrays are
        self.x = self._out[:n]
        self._sense = np.zeros(m, dtype=np.intc)  # every row an inequality
        self._problem = np.zeros(_PROBLEM_WORDS, dtype=np.int64)
        ints = self._problem.view(np.int32)
        ints[0], ints[1], ints[2] = n, m, m - A.shape[0]
        self._problem[2:9] = [H.ctypes.data, f.ctypes.data, A.ctypes.data, bupper.ctypes.data, blower.ctypes.data,
                              self._sense.ctypes.data, 0]  # no break points: nh = 0, problem_type = 0 (a QP)
        self._result = np.zeros(_RESULT_WORDS, dtype=np.int64)
        self._result[:2] = [self.x.ctypes.data, self._out[n:].ctypes.data]
        self._result_tail = self._result[2:]  # fval .. setup_time, zeroed before each solve
        self._exitflag = self._result.view(np.int32)[_EXITFLAG:_EXITFLAG + 1]
        self._settings = settings
        self._args = (self._result.ctypes.data, self._problem.ctypes.data, ctypes.addressof(settings))
        self._function = function

    def solve(self) -> tuple[np.ndarray, int]:
        """(x, exitflag) of the QP as its arrays are now; x is reused by the next solve."""
        self._out.fill(0.0)
        self._result_tail.fill(0)
        self._function(*self._args)
        return self.x, int(self._exitflag[0])


def direct_daqp(H: np.ndarray, f: np.ndarray, A: np.ndarray, bupper: np.ndarray, blower: np.ndarray) -> DirectDAQP | None:
    """A :class:`DirectDAQP` over these arrays, or None where this daqp's structs are not the known ones."""
    if _release() not in KNOWN_RELEASES:
        return None
    try:
        library = ctypes.CDLL(daqp.__file__)
        function, defaults = library.daqp_quadprog, library.daqp_default_settings
    except (OSError, AttributeError):
        return None
    function.argtypes = [ctypes.c_void_p] * 3
    function.restype = ctypes.c_int
    defaults.argtypes = [ctypes.c_void_p]
    settings = ctypes.create_string_buffer(_SETTINGS_BYTES)
    defaults(settings)
    raw = settings.raw
    if any(np.frombuffer(raw, dtype=kind, count=1, offset=offset)[0] != value for offset, kind, value in _DEFAULTS):
        return None
    if not _agrees(function, settings):
        return None
    return DirectDAQP(function, settings, H, f, A, bupper, blower)


@functools.cache
def _release() -> str | None:
    """The installed daqp's version (None when it has no distribution metadata)."""
    try:
        return version("daqp")
    except PackageNotFoundError:
        return None


def _agrees(function, settings: ctypes.Array) -> bool:
    """Whether the direct call solves a small QP with an active constraint exactly as ``daqp.solve`` does."""
    H = np.array([[2.0, 0.5, 0.0], [0.5, 1.0, 0.1], [0.0, 0.1, 3.0]])
    f = np.array([-1.0, 0.3, -0.7])
    A = np.array([[1.0, 1.0, 0.0], [0.0, -1.0, 2.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    bupper, blower = np.array([0.1, 0.05, 0.3, np.inf]), np.full(4, -1e30)
    expected, _, flag, _ = daqp.solve(H, f, A, bupper, blower)
    x, direct_flag = DirectDAQP(function, settings, H, f, A, bupper, blower).solve()
    return bool(direct_flag == flag and np.array_equal(x, expected))
