"""The demonstration file: robosuite's HDF5 layout, robomimic's extras and the exact physics state.

::

    /data                  attrs date, time, repository_version, env, env_info   (robosuite)
                                 env_args, total                                 (robomimic)
                                 mjteleop (JSON: what rebuilds the recording controller),
                                 image_convention ("upright" or robosuite's flipped "opengl")
    /data/demo_<k>         attrs model_file, num_samples                         (robosuite, robomimic)
                                 success, seed, task_params, device, ended_by, wall_time,
                                 mujoco_version, mjteleop_version,
                                 model_sha256 (of model_file and task_params)    (mjteleop)
        states             (T, 1+nq+nv) float64  [time, qpos, qvel] before actions[i]
        actions            (T, 7) float64        [dx, dy, dz, drx, dry, drz, gripper]
        physics_state      (T, S) float64        mj_getState(INTEGRATION), attr flags (names)
        rewards, dones     (T,)                  every dataset carries HDF5's fletcher32 checksum
        obs/<key>, next_obs/<key>   (T, ...)     robosuite's low-dim keys, <camera>_image uint8
    /mask/train, /mask/valid   demo names (bytes), every tenth demo is held out for validation

Reading checks the structure and raises :class:`DataError` naming the file and the problem.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
import math
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
from h5py._hl.filters import guess_chunk  # the chunk shape h5py gives a dataset without one
import mujoco
import numpy as np

from mjteleop.data.bounded_compile import CompileBoundError, check_compiles, prepare
from mjteleop.data.foreign_assets import relocate_assets
from mjteleop.errors import MjteleopError
from mjteleop.paths import regular_file
from mjteleop.sim.scene import Scene, SceneError

DATA = "data"
MASK = "mask"
DEMO_PREFIX = "demo_"
ACTION_DIM = 7
VALID_EVERY = 10  # demo_<k> with k % 10 == 0 goes to mask/valid (robomimic's default 10 % split)
IMAGE_SUFFIX = "_image"
HEADER_ATTRS = ("date", "time", "repository_version", "env", "env_info")
SETTINGS_ATTR = "mjteleop"  # mjteleop's own settings; files before it kept them in env_info["mjteleop"]
IMAGE_CONVENTION_ATTR = "image_convention"
IMAGE_CONVENTIONS = ("upright", "opengl")  # row 0 at the top, or robosuite's renderer's vertically flipped images
DEFAULT_IMAGE_CONVENTION = IMAGE_CONVENTIONS[0]  # also what files without the attribute hold
_DEMO_NAME = re.compile(r"demo_(\d+)")

# The elementary mjtState flags inside INTEGRATION, by name: their integer values moved in MuJoCo 4.
STATE_FLAG_NAMES: tuple[str, ...] = tuple(
    name
    for name, flag in mujoco.mjtState.__members__.items()
    if name != "mjNSTATE"
    and int(flag).bit_count() == 1
    and int(flag) & int(mujoco.mjtState.mjSTATE_INTEGRATION)
)
STATE_FLAGS = int(mujoco.mjtState.mjSTATE_INTEGRATION)
ROBOSUITE_STATE = int(mujoco.mjtState.mjSTATE_TIME | mujoco.mjtState.mjSTATE_QPOS | mujoco.mjtState.mjSTATE_QVEL)


class DataError(MjteleopError):
    """A demonstration file is unreadable, has the wrong layout, or does not fit the request."""


def package_version() -> str:
    """mjteleop's installed version (robosuite's repository_version)."""
    try:
        return importlib.metadata.version("mjteleop")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def demo_name(index: int) -> str:
    """robosuite's group name of the ``index``-th demonstration (numbered from 1)."""
    return f"{DEMO_PREFIX}{index}"


def demo_index(name: str) -> int | None:
    """The number in ``demo_<k>``, or None for any other name."""
    match = _DEMO_NAME.fullmatch(name)
    return int(match.group(1)) if match else None


def state_flags(names: Any, where: str) -> int:
    """The mjtState bit mask of stored flag names in this MuJoCo version."""
    members = mujoco.mjtState.__members__
    value = 0
    for name in np.atleast_1d(names):
        name = name.decode() if isinstance(name, bytes) else str(name)
        if name not in members:
            raise DataError(f"{where}: physics_state flag {name!r} is unknown to MuJoCo {mujoco.__version__}")
        value |= int(members[name])
    return value


def open_file(path: str | Path, mode: str = "r") -> h5py.File:
    """Open an existing demonstration file; every failure becomes one :class:`DataError` line."""
    path = Path(path)
    if not path.exists():
        raise DataError(f"{path}: no such file")
    if path.is_dir():
        raise DataError(f"{path}: is a folder, not an HDF5 file")
    regular_file(path, DataError)
    if not h5py.is_hdf5(path):
        raise DataError(f"{path}: not an HDF5 file")
    try:
        return h5py.File(path, mode)
    except OSError as exc:
        message = str(exc)
        if "truncated file" in message:
            size = re.search(r"stored_eof = (\d+)", message)
            expected = f" of {size.group(1)}" if size else ""
            raise DataError(f"{path}: truncated HDF5 file ({os.path.getsize(path)}{expected} bytes)") from exc
        raise DataError(f"{path}: cannot open HDF5 file ({message})") from exc


def demo_names(f: h5py.File) -> list[str]:
    """The file's demonstrations in numeric order, after checking the whole structure."""
    path = f.filename
    data = f.get(DATA)
    if not isinstance(data, h5py.Group):
        raise DataError(f"{path}: no '{DATA}' group (not a robosuite demonstration file)")
    names = list(data.keys())
    for name in names:
        if demo_index(name) is None:
            raise DataError(f"{path}: unexpected entry '{DATA}/{name}' (demonstrations are named demo_<k>)")
    names.sort(key=lambda n: demo_index(n) or 0)
    for name in names:
        _check_demo(path, name, data)
    return names


def _check_demo(path: str, name: str, data: h5py.Group) -> None:
    where = f"{path}: {DATA}/{name}"
    try:
        _check_demo_group(where, data[name])
    except (KeyError, OSError, RuntimeError) as exc:  # h5py's errors for damaged objects
        raise DataError(f"{where} is unreadable ({exc})") from exc


def _check_demo_group(where: str, group: Any) -> None:
    if not isinstance(group, h5py.Group):
        raise DataError(f"{where} is not a group")
    if "model_file" not in group.attrs:
        raise DataError(f"{where} has no model_file attribute")
    for key in ("states", "actions"):
        if not isinstance(group.get(key), h5py.Dataset):
            raise DataError(f"{where} has no '{key}' dataset")
    states, actions = group["states"], group["actions"]
    if states.ndim != 2 or states.shape[1] < 1:
        raise DataError(f"{where}/states has shape {states.shape}, expected (T, 1+nq+nv)")
    steps = states.shape[0]
    if actions.shape != (steps, ACTION_DIM):
        raise DataError(f"{where}/actions has shape {actions.shape}, expected ({steps}, {ACTION_DIM})")
    if "num_samples" in group.attrs:
        samples = group.attrs["num_samples"]
        if not isinstance(samples, (int, float, np.integer, np.floating)) or not np.isfinite(samples):
            raise DataError(f"{where} attribute num_samples is {str(samples)[:40]!r}, not a number of steps")
        if int(samples) != steps:
            raise DataError(f"{where} has num_samples {int(samples)} but {steps} states")
    for key in ("physics_state", "rewards", "dones"):
        if key in group and (not isinstance(group[key], h5py.Dataset) or group[key].shape[:1] != (steps,)):
            raise DataError(f"{where}/{key} does not have {steps} rows")
    for obs in ("obs", "next_obs"):
        if obs in group:
            for key, dataset in group[obs].items():
                if not isinstance(dataset, h5py.Dataset) or dataset.shape[:1] != (steps,):
                    raise DataError(f"{where}/{obs}/{key} does not have {steps} rows")


@dataclass
class Demo:
    """One demonstration read back: what replay and image export need."""

    name: str
    model_file: str
    states: np.ndarray  # (T, 1+nq+nv)
    actions: np.ndarray  # (T, 7)
    physics_state: np.ndarray | None  # (T, S) or None in files written by robosuite
    state_flags: int  # mjtState mask of physics_state in this MuJoCo version
    task_params: dict[str, Any] | None
    scene: Scene  # the compiled model_file


def read_demo(f: h5py.File, name: str, structure_checked: bool = False, assets: Path | None = None) -> Demo:
    """Load one demonstration after checking its structure (unless ``demo_names`` just did), that
    its model_file compiles and that the model fits its states; asset paths that do not exist here
    are looked up under ``assets`` (None: an installed robosuite's), see
    :mod:`mjteleop.data.foreign_assets`."""
    path = f.filename
    data = f.get(DATA)
    if not isinstance(data, h5py.Group):
        raise DataError(f"{path}: no '{DATA}' group (not a robosuite demonstration file)")
    if name not in data or demo_index(name) is None:
        names = sorted((n for n in data if demo_index(n) is not None), key=demo_index)
        listing = f"{names[0]} .. {names[-1]}" if names else "none"
        raise DataError(f"{path}: no demonstration {name!r} (demos: {listing})")
    if not structure_checked:
        _check_demo(path, name, data)
    group = data[name]
    where = f"{path}: {DATA}/{name}"
    if group["actions"].shape[0] == 0:
        raise DataError(f"{where} has no steps")
    try:
        model_file = attr_text(group.attrs["model_file"])
        params_text = attr_text(group.attrs["task_params"]) if "task_params" in group.attrs else None
    except (UnicodeDecodeError, OSError, TypeError) as exc:
        raise DataError(f"{where} has a text attribute that is not valid UTF-8 (damaged)") from exc
    try:
        xml = relocate_assets(model_file, assets, where)
        if not _written_by_mjteleop(path):  # bounded in a child first: a file from elsewhere can expand without end
            _prepare_models(f, assets)
            check_compiles(xml, where)
        scene = Scene.from_xml(xml)
    except CompileBoundError as exc:
        raise DataError(str(exc)) from exc
    except ET.ParseError as exc:
        raise DataError(f"{where} model_file is not XML ({exc})") from exc
    except SceneError as exc:
        raise DataError(f"{where} model_file does not compile: {exc}") from exc
    model = scene.model
    try:
        states = group["states"][()]
        actions = group["actions"][()]
        physics = group["physics_state"][()] if "physics_state" in group else None
    except OSError as exc:
        raise DataError(f"{where}: unreadable data ({str(exc).splitlines()[0]})") from exc
    for key, values in (("states", states), ("actions", actions), ("physics_state", physics)):
        if values is not None and values.dtype.kind not in "fiu":
            raise DataError(f"{where}/{key} holds {values.dtype} values, not numbers")
    if states.shape[1] != 1 + model.nq + model.nv:
        raise DataError(
            f"{where}/states has width {states.shape[1]} but its model_file needs 1+nq+nv = {1 + model.nq + model.nv}"
        )
    flags = ROBOSUITE_STATE
    if physics is not None:
        flags = state_flags(group["physics_state"].attrs.get("flags", []), where + "/physics_state")
        size = mujoco.mj_stateSize(model, flags)
        if physics.shape[1] != size:
            raise DataError(f"{where}/physics_state has width {physics.shape[1]} but its model_file needs {size}")
    try:
        params = json.loads(params_text) if params_text is not None else None
    except (json.JSONDecodeError, RecursionError) as exc:
        raise DataError(f"{where} task_params is not JSON") from exc
    return Demo(name, model_file, states, actions, physics, flags, params, scene)


def _prepare_models(f: h5py.File, assets: Path | None) -> None:
    """Every demo's model_file of ``f`` tried in one bounded child (once per file and process), not one child per demo."""
    key = (f.filename, os.stat(f.filename).st_mtime_ns)
    if key in _prepared:
        return
    _prepared.add(key)
    xmls = []
    for name in f[DATA]:
        try:
            xmls.append(relocate_assets(attr_text(f[DATA][name].attrs["model_file"]), assets, name))
        except Exception:  # noqa: BLE001 - a demo that cannot even be read is reported when its turn comes
            continue
    prepare(xmls)


_prepared: set[tuple[str, int]] = set()


def _written_by_mjteleop(path: str) -> bool:
    """The writer stamp of :func:`mjteleop.data.check.mark_checked`: this version was written and verified here."""
    from mjteleop.data.check import is_checked  # check.py builds on this module

    return is_checked(path)


def model_checksum(model_file: str, task_params: str) -> str:
    """SHA-256 of a demo's model_file and task_params: a flipped byte there may still compile and parse."""
    return hashlib.sha256(f"{model_file}\0{task_params}".encode(errors="surrogateescape")).hexdigest()


def attr_text(value: Any) -> str:
    """An HDF5 string attribute as str (h5py returns str or bytes depending on how it was written)."""
    return value.decode() if isinstance(value, bytes) else str(value)


def read_json_attr(f: h5py.File, key: str) -> dict[str, Any]:
    """A JSON attribute of /data, e.g. env_info or env_args."""
    try:
        return json.loads(attr_text(f[DATA].attrs[key]))
    except KeyError as exc:
        raise DataError(f"{f.filename}: {DATA} has no {key} attribute") from exc
    except json.JSONDecodeError as exc:
        raise DataError(f"{f.filename}: {DATA} attribute {key} is not JSON ({exc.msg})") from exc


def image_convention(f: h5py.File) -> str:
    """How the file's images are stored: "upright" (also for files that do not say) or "opengl"."""
    return attr_text(f[DATA].attrs.get(IMAGE_CONVENTION_ATTR, DEFAULT_IMAGE_CONVENTION))


def read_settings(f: h5py.File) -> dict[str, Any] | None:
    """mjteleop's recording settings (task, robot, control rate, IK, leash), or None for other tools' files.

    Files of mjteleop 0.x before the ``mjteleop`` attribute kept them inside ``env_info``.
    """
    attrs = f[DATA].attrs
    if SETTINGS_ATTR in attrs:
        settings = read_json_attr(f, SETTINGS_ATTR)
    elif "env_info" in attrs:
        info = read_json_attr(f, "env_info")
        settings = info.get(SETTINGS_ATTR) if isinstance(info, dict) else None
    else:
        return None
    if settings is not None:
        if not isinstance(settings, dict):
            raise DataError(f"{f.filename}: {DATA} attribute {SETTINGS_ATTR} is not a JSON object")
        control_freq(settings.get("control_freq"), f"{f.filename}: {DATA} attribute {SETTINGS_ATTR}")
    return settings


def control_freq(value: Any, where: str) -> float:
    """A stored control rate as a float, if it is a finite number of steps per second above 0."""
    if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0:
        return float(value)
    raise DataError(f"{where} has control_freq {json.dumps(value)[:40]}, not a number of steps per second above 0")


def recorded_controller(settings: dict[str, Any] | None) -> str | None:
    """"ik" or "osc": the controller that made a file's actions, from its mjteleop settings (None: not mjteleop's).

    Files from before the OSC controller existed were all made by the IK.
    """
    if settings is None:
        return None
    controller = settings.get("controller")
    if isinstance(controller, dict) and controller.get("name") in ("ik", "osc"):
        return str(controller["name"])
    return "ik"


# -- writing ----------------------------------------------------------------------------------
@dataclass
class Header:
    """The file-level attributes every demonstration of one file shares."""

    env: str  # robosuite's task name, e.g. "Lift"
    env_info: dict[str, Any]  # robosuite: env_name, robots, controller_configs (what robosuite.make takes)
    env_args: dict[str, Any]  # robomimic: env_name, type, env_kwargs
    settings: dict[str, Any]  # mjteleop: what rebuilds the recording controller (data.attrs["mjteleop"])
    repository_version: str
    image_convention: str = DEFAULT_IMAGE_CONVENTION

    @classmethod
    def read(cls, f: h5py.File) -> Header:
        """The header stored in ``f`` (its settings empty in files of the earlier layout)."""
        data = f[DATA]
        missing = [key for key in (*HEADER_ATTRS, "env_args") if key not in data.attrs]
        if missing:
            raise DataError(f"{f.filename}: {DATA} lacks the attribute(s) {', '.join(missing)}")
        settings = read_json_attr(f, SETTINGS_ATTR) if SETTINGS_ATTR in data.attrs else {}
        return cls(attr_text(data.attrs["env"]), read_json_attr(f, "env_info"), read_json_attr(f, "env_args"), settings,
                   attr_text(data.attrs["repository_version"]), image_convention(f))

    def write(self, f: h5py.File, date: str, time: str) -> None:
        """Create /data with these attributes."""
        data = f.require_group(DATA)
        data.attrs["date"] = date
        data.attrs["time"] = time
        data.attrs["repository_version"] = self.repository_version
        data.attrs["env"] = self.env
        data.attrs["env_info"] = json.dumps(self.env_info)
        data.attrs["env_args"] = json.dumps(self.env_args)
        data.attrs[SETTINGS_ATTR] = json.dumps(self.settings)
        data.attrs[IMAGE_CONVENTION_ATTR] = self.image_convention
        data.attrs["total"] = 0

    def check(self, f: h5py.File, other: str = "this session") -> None:
        """Raise unless demonstrations recorded under this header (by ``other``, named in the
        messages) may be appended to ``f``."""
        path = f.filename
        data = f[DATA]
        missing = [key for key in (*HEADER_ATTRS, "env_args") if key not in data.attrs]
        if missing:
            raise DataError(f"{path}: {DATA} lacks the attribute(s) {', '.join(missing)}")
        if attr_text(data.attrs["env"]) != self.env:
            raise DataError(f"{path} holds {attr_text(data.attrs['env'])} demonstrations, not {self.env}")
        if SETTINGS_ATTR not in data.attrs:
            raise DataError(f"{path} was recorded by an older mjteleop (its settings are in env_info), "
                            "whose model and observations differ")
        stored_convention = image_convention(f)
        if stored_convention != self.image_convention:
            raise DataError(f"{path} stores {stored_convention} images, {other} {self.image_convention} ones")
        stored = {**read_json_attr(f, SETTINGS_ATTR), **read_json_attr(f, "env_info"),
                  **read_json_attr(f, "env_args").get("env_kwargs", {})}
        # as stored: tuples are lists
        wanted = json.loads(json.dumps({**self.settings, **self.env_info, **self.env_args["env_kwargs"]}))
        if "look" not in stored and not wanted.get("camera_names"):  # recorded before looks: fine without images
            stored["look"] = wanted.get("look")
        differing = sorted(k for k in set(stored) | set(wanted) if stored.get(k) != wanted.get(k))
        if differing:
            raise DataError(f"{path} was recorded with other settings ({', '.join(differing)} differ)")


def write_demo(
    f: h5py.File,
    name: str,
    arrays: dict[str, np.ndarray],
    obs: dict[str, np.ndarray],
    next_obs: dict[str, np.ndarray],
    attrs: dict[str, Any],
) -> None:
    """Write one demonstration group; ``arrays`` holds states, actions, physics_state, rewards, dones."""
    group = f[DATA].create_group(name)
    for key, value in attrs.items():
        group.attrs[key] = value
    if "model_file" in attrs:
        group.attrs["model_sha256"] = model_checksum(attrs["model_file"], attrs.get("task_params", ""))
    for key, value in arrays.items():
        group.create_dataset(key, data=value, fletcher32=True)  # a damaged chunk fails to read instead of replaying wrong
    group["physics_state"].attrs["flags"] = list(STATE_FLAG_NAMES)
    for prefix, values in (("obs", obs), ("next_obs", next_obs)):
        sub = group.create_group(prefix)
        for key, value in values.items():
            sub.create_dataset(key, data=value, fletcher32=True)


DATASET_OVERHEAD = 8192  # bytes of HDF5 metadata per dataset beyond its chunks (object header, B-tree node)
CHUNK_OVERHEAD = 64  # bytes of chunk index per chunk


def stored_bytes(value: np.ndarray) -> int:
    """What HDF5 allocates for ``value`` written as :func:`write_demo` writes it, at most.

    fletcher32 makes every dataset chunked (h5py picks the chunk shape), and a partial chunk at the
    end of each axis takes a whole chunk: 30 frames of an 84 px image store 42% more than their
    bytes. The writer reserves this before HDF5 writes, because libhdf5 crashes the process when a
    write fails for want of space.
    """
    value = np.asarray(value)
    if value.size == 0:
        return DATASET_OVERHEAD
    chunks = guess_chunk(value.shape, None, value.dtype.itemsize) if value.ndim else ()
    count = int(np.prod([-(-n // c) for n, c in zip(value.shape, chunks)])) if chunks else 1
    per_chunk = int(np.prod(chunks)) * value.dtype.itemsize if chunks else value.nbytes
    return count * (per_chunk + 4 + CHUNK_OVERHEAD) + DATASET_OVERHEAD  # 4: each chunk's fletcher32 checksum


def update_index(f: h5py.File, added: int = 0) -> None:
    """Refresh robomimic's index after ``added`` samples were written: ``total`` and the masks."""
    data = f[DATA]
    data.attrs["total"] = int(data.attrs.get("total", 0)) + added
    names = sorted(data.keys(), key=lambda n: demo_index(n) or 0)
    mask = f.require_group(MASK)
    valid = [n for n in names if (demo_index(n) or 0) % VALID_EVERY == 0]
    train = [n for n in names if n not in valid]
    for key, members in (("train", train), ("valid", valid)):
        if key in mask:
            del mask[key]
        mask.create_dataset(key, data=np.array(members, dtype="S"))
