"""A demonstration file at a glance: one table row per demo, read from attributes only."""

from __future__ import annotations

from pathlib import Path

import h5py

from mjteleop.data.layout import (
    DATA,
    DataError,
    attr_text,
    demo_names,
    open_file,
    read_json_attr,
    read_settings,
    recorded_controller,
)

COLUMNS = ("demo", "steps", "success", "duration", "task", "device", "seed", "mujoco", "mjteleop")


def info_table(path: str | Path) -> str:
    """The file's summary line and a table of its demonstrations (robosuite files too)."""
    with open_file(path) as f:
        names = demo_names(f)
        data = f[DATA]
        task = attr_text(data.attrs.get("env", "?"))
        try:
            control_freq = float(read_json_attr(f, "env_args")["env_kwargs"]["control_freq"])
        except (DataError, KeyError, TypeError, ValueError):  # robosuite files have no env_args
            control_freq = 0.0
        rows = []
        for name in names:
            attrs = data[name].attrs
            steps = data[name]["actions"].shape[0]
            success = attrs.get("success")
            rows.append((
                name,
                str(steps),
                "-" if success is None else ("yes" if success else "no"),
                f"{steps / control_freq:.2f} s" if control_freq else "-",
                task,
                attr_text(attrs.get("device", "-")),
                attr_text(attrs.get("seed", "-")),
                attr_text(attrs.get("mujoco_version", "-")),
                attr_text(attrs.get("mjteleop_version", "-")),
            ))
        total = sum(int(row[1]) for row in rows)
        recorded = [row for row in rows if row[2] != "-"]
        successes = f"{sum(row[2] == 'yes' for row in recorded)} successful" if recorded else "success not recorded"
        if recorded and len(recorded) < len(rows):
            successes += f" of {len(recorded)} with a success flag"
        created = f"{attr_text(data.attrs.get('date', '?'))} {attr_text(data.attrs.get('time', ''))}".strip()
        version = attr_text(data.attrs.get("repository_version", "?"))
        made_by, look = _controller(f), _look(f)
        summary = (
            f"{path}: {len(rows)} demos ({successes}), {total} steps, task {task}, "
            f"created {created} by version {version}, actions by controller {made_by or 'not recorded'}{look}"
        )
    widths = [max([len(column), *(len(row[i]) for row in rows)]) for i, column in enumerate(COLUMNS)]
    lines = [summary, "  ".join(c.ljust(w) for c, w in zip(COLUMNS, widths, strict=True)).rstrip()]
    lines += ["  ".join(v.ljust(w) for v, w in zip(row, widths, strict=True)).rstrip() for row in rows]
    return "\n".join(lines)


def _controller(f: h5py.File) -> str | None:
    """Which controller made the file's actions ("ik", "osc"); None when not recorded or the header is unreadable
    (plain info still prints the table; --check names the problem)."""
    try:
        return recorded_controller(read_settings(f)) if DATA in f else None
    except DataError:
        return None


def _look(f: h5py.File) -> str:
    """", images in the builtin look" (mjteleop.sim.looks) when the file has images and its settings say which look made them."""
    try:
        settings = read_settings(f) or {}
        env_args = read_json_attr(f, "env_args") if DATA in f else {}
    except DataError:
        return ""
    kwargs = env_args.get("env_kwargs") if isinstance(env_args, dict) else None
    cameras = kwargs.get("camera_names") if isinstance(kwargs, dict) else None
    return f", images in the {settings['look']} look" if settings.get("look") and cameras else ""