"""Validates a demonstration file against everything replay and appending rely on, listing each problem.

Structure (layout.py); the /data header (env one of our tasks, env_info, env_args and mjteleop's
settings JSON objects, control rates numbers above 0); then per demo: the model_file compiles,
widths fit it, values are finite, actions within [-1, 1], states floats with a rising time column,
attribute types (num_samples an integer, success a bool, seed an integer), physics-state flags
known, task parameters fit the task, the stored checksums match, the image keys those env_args
names and the observation keys those of the first demo; per file: the controller settings rebuild,
total and masks agree with the demos, names are unique. Keys this module does not know are ignored
(other tools add their own); ``interventions`` is checked if present.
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
    IMAGE_SUFFIX,
    MASK,
    SETTINGS_ATTR,
    VALID_EVERY,
    DataError,
    Demo,
    attr_text,
    control_freq,
    demo_index,
    demo_names,
    model_checksum,
    open_file,
    read_demo,
    read_json_attr,
    read_settings,
)
from mjteleop.data.replay import controller_settings, rebuild_env
from mjteleop.tasks import TASKS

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
    try:
        problems, cameras = _header_problems(f)
    except H5PY_ERRORS as exc:
        problems, cameras = [f"{path}: {DATA} attributes are unreadable ({_first_line(exc)})"], None
    demos = _demo_problems(f, names, cameras, assets, rebuild=not problems)  # settings that fail the header rebuild nothing
    seen: dict[int, str] = {}
    for name in names:
        index = demo_index(name)
        if index in seen:
            problems.append(f"{path}: {DATA}/{name} has the same number as {DATA}/{seen[index]}")
        seen[index] = name
    problems += demos
    try:
        problems += _index_problems(f, names)
    except H5PY_ERRORS as exc:
        problems.append(f"{path}: {DATA} attributes or {MASK} are unreadable ({_first_line(exc)})")
    return problems


def _demo_problems(f: h5py.File, names: list[str], cameras: list[str] | None, assets: str | Path | None,
                   rebuild: bool) -> list[str]:
    """Each demo's problems: what it holds, its attributes, its keys against the first demo's, its
    task parameters against the task (its environment rebuilt once, when ``rebuild``)."""
    path, problems = f.filename, []
    template: dict[str, Any] | None = None
    first_keys: tuple[str, set[str]] | None = None
    for name in names:
        where = f"{path}: {DATA}/{name}"
        try:
            demo = read_demo(f, name, structure_checked=True, assets=None if assets is None else Path(assets))
            _check_values(where, f[DATA][name], demo)
            _check_attrs(where, f[DATA][name].attrs)
            keys = _obs_keys(where, f[DATA][name], cameras)
            if first_keys is None:
                first_keys = (name, keys)
            elif keys != first_keys[1]:
                lacks, has = sorted(first_keys[1] - keys), sorted(keys - first_keys[1])
                said = "; ".join(part for part in (f"lacks {', '.join(lacks)}" if lacks else "",
                                                   f"has {', '.join(has)}" if has else "") if part)
                raise DataError(f"{where}/obs {said}, unlike {DATA}/{first_keys[0]}")
            if rebuild and template is None and demo.task_params is not None:
                template = _task_template(f, demo, where)
            if template is not None:
                _check_params(where, demo.task_params, template)
        except DataError as exc:
            problems.append(str(exc))
        except H5PY_ERRORS as exc:
            problems.append(f"{where} is unreadable ({_first_line(exc)})")
    return problems


def _header_problems(f: h5py.File) -> tuple[list[str], list[str] | None]:
    """Problems of the /data attributes, and the cameras env_args names (None: it names none)."""
    path, attrs = f.filename, f[DATA].attrs
    problems = []
    names = sorted(cls.name for cls in TASKS.values())
    if "env" not in attrs:
        problems.append(f"{path}: {DATA} lacks the attribute env (the task: {', '.join(names)})")
    else:
        env = attrs["env"]
        if not isinstance(env, (str, bytes)) or attr_text(env) not in names:
            problems.append(f"{path}: {DATA} attribute env is {_short(env)}, not one of {', '.join(names)}")
    parsed = {}
    for key in ("env_info", "env_args"):
        if key in attrs:
            try:
                parsed[key] = read_json_attr(f, key)
            except (DataError, UnicodeDecodeError, TypeError, RecursionError) as exc:
                problems.append(str(exc) if isinstance(exc, DataError) else f"{path}: {DATA} attribute {key} is not JSON text")
                continue
            if not isinstance(parsed[key], dict):
                problems.append(f"{path}: {DATA} attribute {key} is not a JSON object")
                del parsed[key]
    cameras = None
    kwargs = parsed.get("env_args", {}).get("env_kwargs", {})
    if not isinstance(kwargs, dict):
        problems.append(f"{path}: {DATA} attribute env_args has env_kwargs that are not a JSON object")
    else:
        if "control_freq" in kwargs:
            try:
                control_freq(kwargs["control_freq"], f"{path}: {DATA} attribute env_args")
            except DataError as exc:
                problems.append(str(exc))
        if "camera_names" in kwargs or "use_camera_obs" in kwargs:
            cameras = kwargs.get("camera_names", []) if kwargs.get("use_camera_obs", True) else []
            if isinstance(cameras, str):
                cameras = [cameras]  # robosuite takes one name as a string too
            if not isinstance(cameras, list) or not all(isinstance(c, str) for c in cameras):
                problems.append(f"{path}: {DATA} attribute env_args has camera_names {_short(cameras)}, not a list of names")
                cameras = None
    try:
        settings = read_settings(f)
    except (DataError, UnicodeDecodeError, TypeError, RecursionError) as exc:
        problems.append(str(exc) if isinstance(exc, DataError) else f"{path}: {DATA} attribute {SETTINGS_ATTR} is not JSON text")
    else:
        if settings is not None and settings.get("task") not in TASKS:
            problems.append(f"{path}: {DATA} attribute {SETTINGS_ATTR} names the task {_short(settings.get('task'))}, "
                            f"not one of {', '.join(TASKS)}")
        elif settings is not None and "env" in attrs and TASKS[settings["task"]].name != attr_text(attrs["env"]):
            problems.append(f"{path}: {DATA} attribute env is {_short(attrs['env'])}, its settings' task {settings['task']}")
    return problems, cameras


def _short(value: Any) -> str:
    """A stored value for a message: JSON-like, at most 40 characters."""
    if isinstance(value, bytes):
        value = value.decode(errors="replace")
    if isinstance(value, np.generic):
        value = value.item()
    try:
        text = json.dumps(value)
    except (TypeError, ValueError):
        text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _check_attrs(where: str, attrs: h5py.AttributeManager) -> None:
    """The demo attributes replay, info and robomimic read as numbers have the types they need."""
    checks = (
        ("num_samples", lambda v: isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)), "an integer"),
        ("success", lambda v: isinstance(v, (bool, np.bool_)), "true or false"),
        ("seed", lambda v: isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)), "an integer"),
    )
    for key, fits, wanted in checks:
        if key in attrs:
            value = attrs[key]
            if isinstance(value, np.ndarray) and value.shape in ((), (1,)):
                value = value.reshape(-1)[0]
            if not fits(value):
                raise DataError(f"{where} attribute {key} is {_short(value)}, not {wanted}")


def _obs_keys(where: str, group: h5py.Group, cameras: list[str] | None) -> set[str]:
    """The demo's observation keys, after checking its image keys against the cameras env_args names."""
    keys = set(group["obs"]) if isinstance(group.get("obs"), h5py.Group) else set()
    if cameras is None:
        return keys
    wanted = {camera + IMAGE_SUFFIX for camera in cameras}
    for prefix in ("obs", "next_obs"):
        sub = group.get(prefix)
        present = {k for k in sub if k.endswith(IMAGE_SUFFIX)} if isinstance(sub, h5py.Group) else set()
        if present != wanted:
            missing, extra = sorted(wanted - present), sorted(present - wanted)
            said = "; ".join(part for part in (f"no {', '.join(missing)}" if missing else "",
                                               f"{', '.join(extra)} that env_args does not name" if extra else "") if part)
            raise DataError(f"{where}/{prefix} has {said} (env_args names the cameras {', '.join(cameras) or 'none'})")
    return keys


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
    for key in ("states", "physics_state"):
        if key in arrays and arrays[key].dtype.kind != "f":
            raise DataError(f"{where}/{key} holds {arrays[key].dtype} values, not floats (a state rounded to integers)")
    outside = np.abs(demo.actions) > 1.0
    if outside.any():
        row, column = np.argwhere(outside)[0]
        raise DataError(f"{where}/actions has {int(outside.sum())} values outside [-1, 1] "
                        f"(first: {float(demo.actions[row, column]):g} at step {row})")
    time = demo.states[:, 0]
    if steps > 1 and not (np.diff(time) > 0).all():
        step = int(np.argmax(np.diff(time) <= 0)) + 1
        raise DataError(f"{where}/states time does not rise: {time[step]:g} s at step {step} after {time[step - 1]:g} s")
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
            extra, missing = sorted(set(members) - set(wanted), key=_order), sorted(set(wanted) - set(members), key=_order)
            twice = sorted({m for m in members if members.count(m) > 1}, key=_order)
            said = "; ".join(part for part in (f"lists {', '.join(extra[:3])} that belong elsewhere" if extra else "",
                                               f"lacks {', '.join(missing[:3])}" if missing else "",
                                               f"lists {', '.join(twice[:3])} twice" if twice else "") if part)
            problems.append(f"{path}: {MASK}/{key} lists {len(members)} demos, expected {len(wanted)}: {said}")
    unknown = sorted(set(listed) - set(names))
    if unknown:
        problems.append(f"{path}: {MASK} names demos that do not exist ({', '.join(unknown[:3])})")
    return problems


def _order(name: str) -> int:
    return demo_index(name) or 0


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
