"""A control step's physics steps in one call into MuJoCo, bit for bit as a Python loop of ctrl writes and ``mj_step``."""

from __future__ import annotations

import mujoco
import mujoco.rollout
import numpy as np

from mjteleop.sim.indexing import as_slice

_PHYSICS = mujoco.mjtState.mjSTATE_FULLPHYSICS.value  # what rollout sets data from before the first physics step
_USER = mujoco.mjtState.mjSTATE_USER.value  # the user inputs rollout writes before each physics step (ctrl first)


class PhysicsBatch:
    """A control step's physics steps in one call into MuJoCo (``mujoco.rollout``), so Python runs once per control step.

    ``run(rows)`` leaves ``data`` bit for bit as a Python loop of ``data.ctrl[actuators] = row; mj_step`` does:
    rollout sets ``data`` from its own physics state and warmstart (no change); it writes every user input before
    each physics step (ctrl with the row, the rest as they were: it would reset applied forces, mocap and equality
    switches it is not given); it resets MuJoCo's warning counters, which are put back. Rollout stops after a physics
    step that warned (the loop goes on): then the control step runs again from its start as the Python loop.
    """

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, steps: int, actuators: np.ndarray) -> None:
        """Room for ``steps`` physics steps whose rows are the ctrl of ``actuators`` (ids, in the rows' order)."""
        self.model, self.data, self.steps = model, data, steps
        self._rollout = mujoco.rollout.Rollout(nthread=0)  # on this thread, with this data
        self._models, self._datas = [model], [data]
        self._start = np.zeros((1, mujoco.mj_stateSize(model, _PHYSICS)))
        self._start_row = self._start[0]
        self._warmstart = np.zeros(model.nv)
        self._data_warmstart = data.qacc_warmstart  # views of data's arrays, fetched once
        self.inputs = np.zeros((steps, mujoco.mj_stateSize(model, _USER)))  # before each physics step; ctrl is columns :nu
        self._first = self.inputs[0]
        self._rest = self.inputs[1:]
        self._columns = as_slice(actuators)
        self._warnings = data.warning.number  # a view of data's warning counters
        self._no_warnings = bytes(self._warnings.nbytes)

    def run(self, rows: np.ndarray) -> None:
        """``steps`` physics steps, the actuators' ctrl set to the next of ``rows`` before each."""
        model, data = self.model, self.data
        mujoco.mj_getState(model, data, self._start_row, _PHYSICS)
        mujoco.mj_getState(model, data, self._first, _USER)
        self._rest[:] = self._first
        self.inputs[:, self._columns] = rows
        np.copyto(self._warmstart, self._data_warmstart)
        warnings = self._warnings.tobytes()
        self._rollout.rollout(self._models, self._datas, self._start, self.inputs, control_spec=_USER, skip_checks=True,
                              nstep=self.steps, initial_warmstart=self._warmstart)
        if self._warnings.tobytes() != self._no_warnings:  # rollout stopped early: redo the control step as a loop
            self._loop(rows, warnings)
        elif warnings != self._no_warnings:
            self._warnings[:] = np.frombuffer(warnings, dtype=self._warnings.dtype)

    def _loop(self, rows: np.ndarray, warnings: bytes) -> None:
        """The control step again from its start as the Python loop, with the warning counters it began with
        (only the arm's ctrl written before each step: after a warning's reset of data the other inputs stay reset)."""
        model, data, columns = self.model, self.data, self._columns
        mujoco.mj_setState(model, data, self._start_row, _PHYSICS)
        mujoco.mj_setState(model, data, self._first, _USER)
        self._data_warmstart[:] = self._warmstart
        self._warnings[:] = np.frombuffer(warnings, dtype=self._warnings.dtype)
        for row in rows:
            data.ctrl[columns] = row
            mujoco.mj_step(model, data)
