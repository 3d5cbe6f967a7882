"""Validates a demonstration file against everything replay and appending rely on, listing each problem.

Structure (layout.py), then per demo: the model_file compiles, widths fit it, values are finite,
physics-state flags are known, task parameters fit the task, the stored checksums match; per file:
the controller settings rebuild, total and masks agree with the demos, names are unique. Keys this
module does not know are ignored (other tools add their own); ``interventions`` is checked if present.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from mjteleop.data.layout import (
    DATA,
    MASK,
    VALID_EVERY,
    DataError,
    Demo,
    attr_text,
    demo_index,
    demo_names,
    model_checksum,
    open_file,
    read_demo,
)
from mjteleop.data.replay import controller_settings, rebuild_env

CHECKED_XATTR = "user.mjteleop.checked"  # set by a writer on the version it verified and wrote
NUMERIC_KINDS = "fiub"  # float, signed, unsigned, bool
H5PY_ERRORS = (OSError, RuntimeError, KeyError, ValueError, TypeError, UnicodeDecodeError)  # h5py on damaged objects


def check_file(path: str | Path, assets: str | Path | None = None) -> list[str]:
    """Every problem of the file at ``path``, one line each (empty: the file is sound); ``assets``
    as for :func:`~mjteleop.data.layout.read_demo`."""
    with open_file(path) as f:
        return file_problems(f, assets)


def file_problems(f: h5py.File, assets: str | Path | None = None) -> list[str]:
    """Every problem of an open demonstration file, one line each."""
    path = f.filename
    try:
        names = demo_names(f)
    except DataError as exc:
        return [str(exc)]
    except H5PY_ERRORS as exc:
        return [f"{path}: {DATA} is unreadable ({_first_line(exc)})"]
    problems: list[str] = []
    seen: dict[int, str] = {}
    for name in names:
        index = demo_index(name)
        if index in seen:
            problems.append(f"{path}: {DATA}/{name} has the same number as {DATA}/{seen[index]}")
        seen[index] = name
    template: dict[str, Any] | None = None
    for name in names:
        where = f"{path}: {DATA}/{name}"
        try:
            demo = read_demo(f, name, structure_checked=True, assets=None if assets is None else Path(assets))
            _check_values(where, f[DATA][name], demo)
            if template is None and demo.task_params is not None:
                template = _task_template(f, demo, where)
            if template is not None:
                _check_params(where, demo.task_params, template)
        except DataError as exc:
            problems.append(str(exc))
        except H5PY_ERRORS as exc:
            problems.append(f"{where} is unreadable ({_first_line(exc)})")
    try:
        problems += _index_problems(f, names)
    except H5PY_ERRORS as exc:
        problems.append(f"{path}: {DATA} attributes or {MASK} are unreadable ({_first_line(exc)})")
    return problems


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip()
    return f"{type(exc).__name__}: {text.splitlines()[0]}" if text else type(exc).__name__


def _check_values(where: str, group: h5py.Group, demo: Demo) -> None:
    """Finite numbers, matching checksums, no empty demo, known extras of the right shape."""
    steps = len(demo.actions)
    stored = group.attrs.get("model_sha256")
    if stored is not None and attr_text(stored) != model_checksum(demo.model_file, attr_text(group.attrs.get("task_params", ""))):
        raise DataError(f"{where} model_file or task_params does not match its checksum (damaged)")
    arrays = {"states": demo.states, "actions": demo.actions}
    if demo.physics_state is not None:
        arrays["physics_state"] = demo.physics_state
    for key in ("rewards", "dones"):
        if key in group:
            arrays[key] = group[key][()]
    for prefix in ("obs", "next_obs"):
        for key, dataset in group.get(prefix, {}).items():
            if dataset.dtype == np.uint8 and dataset.ndim == 4:
                continue  # images: any byte is a valid pixel, and replay does not read them (not read: most of the file)
            arrays[f"{prefix}/{key}"] = dataset[()]
    for key, values in arrays.items():
        if values.dtype.kind not in NUMERIC_KINDS:
            raise DataError(f"{where}/{key} holds {values.dtype} values, not numbers")
        if values.dtype.kind == "f" and not np.isfinite(values).all():
            bad = int(np.count_nonzero(~np.isfinite(values)))
            raise DataError(f"{where}/{key} has {bad} values that are NaN or infinite")
    if "interventions" in group:
        interventions = group["interventions"]
        if not isinstance(interventions, h5py.Dataset) or interventions.shape != (steps,) or interventions.dtype != bool:
            raise DataError(f"{where}/interventions is not a ({steps},) bool dataset")


def _task_template(f: h5py.File, demo: Demo, where: str) -> dict[str, Any]:
    """Task parameters the recording task draws, as a template of keys and shapes (rebuilds its env once)."""
    env = rebuild_env(controller_settings(f, demo), demo.scene, where)
    return env.task.sample(np.random.default_rng(0))


def _check_params(where: str, params: Any, template: dict[str, Any]) -> None:
    if not isinstance(params, dict) or set(params) != set(template):
        keys = ", ".join(sorted(params)) if isinstance(params, dict) else type(params).__name__
        raise DataError(f"{where} task_params has {keys or 'nothing'}, the task needs {', '.join(sorted(template))}")
    for key, expected in template.items():
        try:
            value = np.asarray(params[key], dtype=float)
        except (TypeError, ValueError):
            value = None
        if value is None or value.shape != np.shape(expected) or not np.isfinite(value).all():
            raise DataError(f"{where} task_params {key} is {json.dumps(params[key])[:40]}, expected {np.size(expected)} finite number(s)")


def _index_problems(f: h5py.File, names: list[str]) -> list[str]:
    """robomimic's total and train/valid masks, where present, must agree with the demos."""
    path, data = f.filename, f[DATA]
    problems = []
    if "total" in data.attrs:
        try:
            steps = sum(data[n]["actions"].shape[0] for n in names)
            total = int(data.attrs["total"])
        except (TypeError, ValueError, OSError, KeyError):
            total, steps = -1, 0
        if total != steps:
            problems.append(f"{path}: {DATA} total is {data.attrs['total']}, its demos have {steps} steps")
    mask = f.get(MASK)
    if mask is None:
        return problems
    if not isinstance(mask, h5py.Group):
        return [*problems, f"{path}: {MASK} is not a group"]
    listed: list[str] = []
    for key in ("train", "valid"):
        try:
            members = [attr_text(m) for m in np.atleast_1d(mask[key][()])] if key in mask else []
        except (OSError, UnicodeDecodeError, TypeError, ValueError):
            problems.append(f"{path}: {MASK}/{key} is unreadable")
            continue
        listed += members
        wanted = [n for n in names if ((demo_index(n) or 0) % VALID_EVERY == 0) == (key == "valid")]
        if "model_sha256" in _first_attrs(data, names) and sorted(members) != sorted(wanted):
            problems.append(f"{path}: {MASK}/{key} lists {len(members)} demos, expected {len(wanted)}")
    unknown = sorted(set(listed) - set(names))
    if unknown:
        problems.append(f"{path}: {MASK} names demos that do not exist ({', '.join(unknown[:3])})")
    return problems


def _first_attrs(data: h5py.Group, names: list[str]) -> h5py.AttributeManager | dict:
    """Attributes of the first demo (files mjteleop wrote carry model_sha256 and its own split)."""
    return data[names[0]].attrs if names else {}


def mark_checked(path: str | Path) -> None:
    """Note on the file (an extended attribute, where the filesystem has them) that its writer
    verified every demo of this very version, so the next append need not check them again."""
    if not hasattr(os, "setxattr"):
        return
    stat = os.stat(path)
    try:
        os.setxattr(path, CHECKED_XATTR, json.dumps([stat.st_size, stat.st_mtime_ns]).encode())
    except OSError:
        pass  # no extended attributes here (FAT, some network filesystems): the next append checks in full


def is_checked(path: str | Path) -> bool:
    """Whether the file is still the version its writer verified (same size and modification time)."""
    if not hasattr(os, "getxattr"):
        return False
    try:
        stamp = json.loads(os.getxattr(path, CHECKED_XATTR))
        stat = os.stat(path)
    except (OSError, ValueError):
        return False
    return stamp == [stat.st_size, stat.st_mtime_ns]
