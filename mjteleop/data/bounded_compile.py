"""Compile a stored ``model_file`` that mjteleop did not write in a child process, bounded in time and memory.

A demonstration file that someone else made can hold a few hundred bytes of MJCF that MuJoCo
expands without end (nested ``<replicate>``, a 12000 x 12000 height field): compiled in this
process it hangs ``info --check``, replay, merge and append, or takes all the memory. So the
first compile of each distinct model_file runs in a forked child with an address-space limit,
killed at a deadline; only a model_file that compiled there is compiled here. A file whose
writer stamp says this very version was written and verified by mjteleop skips the child, and
each distinct model_file is tried once per process.

Bounds (environment variables): ``MJTELEOP_COMPILE_TIMEOUT`` seconds (default 60) and
``MJTELEOP_COMPILE_MEMORY_MB`` megabytes above what this process already uses (default 2048);
0 turns a bound off. The memory bound needs Linux (``RLIMIT_AS``); there is no child where
``os.fork`` is missing (Windows).
"""

from __future__ import annotations

import hashlib
import os
import select
import signal
import time
from dataclasses import dataclass

import mujoco

try:
    import resource
except ImportError:  # Windows: no fork either, see check_compiles
    resource = None  # type: ignore[assignment]

from mjteleop.errors import MjteleopError
from mjteleop.sim.scene import SceneError

TIMEOUT_VARIABLE = "MJTELEOP_COMPILE_TIMEOUT"
MEMORY_VARIABLE = "MJTELEOP_COMPILE_MEMORY_MB"
DEFAULT_TIMEOUT = 60.0  # s: the Lift scene compiles in well under 1 s on a loaded machine
DEFAULT_MEMORY_MB = 2048.0  # MB: the Lift scene needs about 20
_MESSAGE_LIMIT = 4000  # bytes of a compile error sent back by the child
_compiled: set[str] = set()  # sha256 of each model_file that compiled within the bounds in this process
_outcomes: dict[str, str] = {}  # sha256 -> how the others ended ("error:...", "timeout", "memory", "signal ...")


class CompileBoundError(MjteleopError):
    """A model_file took longer or more memory to compile than its bound (or crashed the compiler)."""


@dataclass(frozen=True)
class CompileBounds:
    """Time (s) and memory (MB above the current process) a model_file's compile may take; 0 is no bound."""

    timeout: float = DEFAULT_TIMEOUT
    memory_mb: float = DEFAULT_MEMORY_MB

    @classmethod
    def from_environment(cls) -> CompileBounds:
        return cls(_number(TIMEOUT_VARIABLE, DEFAULT_TIMEOUT), _number(MEMORY_VARIABLE, DEFAULT_MEMORY_MB))


def _number(variable: str, default: float) -> float:
    text = os.environ.get(variable, "")
    if not text:
        return default
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not (value >= 0 and value != float("inf")):
        raise CompileBoundError(f"{variable}={text!r}: expected a number of at least 0 (0: no bound)")
    return value


def check_compiles(xml: str, where: str, bounds: CompileBounds | None = None) -> None:
    """Raise :class:`CompileBoundError` (or SceneError with MuJoCo's message) unless ``xml`` compiles within the bounds."""
    key = _key(xml)
    if key not in _compiled and key not in _outcomes:
        prepare([xml], bounds)
    outcome = "ok" if key in _compiled else _outcomes.get(key, "ok")
    if outcome == "ok":
        return
    bounds = bounds or CompileBounds.from_environment()
    if outcome.startswith("error:"):
        raise SceneError(outcome.removeprefix("error:"))
    described = {
        "timeout": f"took more than {bounds.timeout:g} s to compile (the bound: {TIMEOUT_VARIABLE})",
        "memory": f"needs more than {bounds.memory_mb:g} MB to compile (the bound: {MEMORY_VARIABLE})",
    }.get(outcome, f"crashed MuJoCo's compiler ({outcome}; memory bound {bounds.memory_mb:g} MB: {MEMORY_VARIABLE})")
    raise CompileBoundError(f"{where} model_file {described}; not compiled here")


def prepare(xmls: list[str], bounds: CompileBounds | None = None) -> None:
    """Try the model_files not tried yet in one child, in turn (one fork for a whole file's demos)."""
    pending = list(dict.fromkeys(k for k in map(_key, xmls) if k not in _compiled and k not in _outcomes))
    if not pending or not hasattr(os, "fork"):
        return
    bounds = bounds or CompileBounds.from_environment()
    if bounds.timeout == 0 and bounds.memory_mb == 0:
        _compiled.update(pending)
        return
    by_key = {_key(x): x for x in xmls}
    while pending:
        outcomes = _compile_in_child([by_key[k] for k in pending], bounds)
        for key, outcome in zip(pending, outcomes):
            if outcome == "ok":
                _compiled.add(key)
            else:
                _outcomes[key] = outcome
        pending = pending[len(outcomes):]  # the child stopped at a bound: the rest get a child of their own


def _key(xml: str) -> str:
    return hashlib.sha256(xml.encode(errors="surrogateescape")).hexdigest()


def _compile_in_child(xmls: list[str], bounds: CompileBounds) -> list[str]:
    """One outcome per model_file compiled, in order, up to and including the first that hit a bound:
    "ok", "error:<MuJoCo's message>", "timeout", "memory" or the signal that ended the child."""
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: compile, say how each went, and leave without running any of the parent's cleanup
        status = 0
        try:
            os.close(read_end)
            _die_with_parent()
            mujoco.set_mju_user_warning(lambda message: None)  # the parent reports; the child stays quiet
            if bounds.memory_mb and resource is not None:
                _limit_address_space(bounds.memory_mb)
            for xml in xmls:
                line = _child_compile(xml, bounds.memory_mb).replace("\n", " ")
                os.write(write_end, line.encode(errors="replace")[:_MESSAGE_LIMIT] + b"\n")
        except BaseException:  # noqa: BLE001 - nothing may escape a forked child
            status = 1
        finally:
            os._exit(status)
    os.close(write_end)
    outcomes: list[str] = []
    buffer, timed_out = b"", False
    try:
        while len(outcomes) < len(xmls):
            deadline = time.monotonic() + bounds.timeout if bounds.timeout else None
            line, buffer, timed_out = _read_line(read_end, buffer, deadline)
            if line is None:
                break
            outcomes.append(line)
    finally:
        os.close(read_end)
    if timed_out:
        os.kill(pid, signal.SIGKILL)
    _, status = os.waitpid(pid, 0)
    if len(outcomes) < len(xmls):
        if timed_out:
            outcomes.append("timeout")
        elif os.WIFSIGNALED(status):
            outcomes.append(f"signal {signal.Signals(os.WTERMSIG(status)).name}")
        else:  # an allocation failure MuJoCo could not turn into an error
            outcomes.append("memory" if bounds.memory_mb else f"exit status {os.WEXITSTATUS(status)}")
    return outcomes


def _read_line(fd: int, buffer: bytes, deadline: float | None) -> tuple[str | None, bytes, bool]:
    """The next line the child writes, the rest, and whether the deadline came first (line None then,
    or when the child closed its end without one)."""
    while b"\n" not in buffer:
        wait = None if deadline is None else max(0.0, deadline - time.monotonic())
        ready, _, _ = select.select([fd], [], [], wait)
        if not ready:
            return None, buffer, True
        chunk = os.read(fd, 65536)
        if not chunk:
            return None, buffer, False
        buffer += chunk
    line, _, rest = buffer.partition(b"\n")
    return line.decode(errors="replace"), rest, False


def _child_compile(xml: str, memory_mb: float) -> str:
    """In the child: the outcome of parsing and compiling ``xml`` (under the memory bound already set).

    Scene.from_xml's canonical round trip after it is of the same size, so this bounds it too.
    """
    try:
        mujoco.MjSpec.from_string(xml).compile()
    except ValueError as exc:
        text = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        return "memory" if memory_mb and ("alloc" in text.lower() or "memory" in text.lower()) else f"error:{text}"
    except MemoryError:
        return "memory"
    return "ok"


def _die_with_parent() -> None:
    """Linux: the kernel kills the child when the parent dies (nobody else would end a hostile compile)."""
    try:
        import ctypes

        ctypes.CDLL(None).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _limit_address_space(memory_mb: float) -> None:
    """RLIMIT_AS at what this process maps now plus ``memory_mb`` (Linux: /proc/self/statm)."""
    try:
        with open("/proc/self/statm") as handle:
            mapped = int(handle.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return
    limit = mapped + int(memory_mb * 1024 * 1024)
    hard = resource.getrlimit(resource.RLIMIT_AS)[1]
    resource.setrlimit(resource.RLIMIT_AS, (limit if hard == resource.RLIM_INFINITY else min(limit, hard), hard))
