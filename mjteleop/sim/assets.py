"""Where the bundled MJCF files are, in a checkout and in an installed wheel."""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent.parent


def models_dir() -> Path:
    """The folder holding panda.xml, lift.xml and stack.xml (wheel: inside the package)."""
    for candidate in (_PACKAGE / "models", _PACKAGE.parent / "models"):
        if (candidate / "panda.xml").is_file():
            return candidate
    raise FileNotFoundError(f"mjteleop's models folder is missing next to {_PACKAGE}")


def model_path(name: str) -> Path:
    """Absolute path of a bundled model, e.g. ``model_path("lift")``."""
    return models_dir() / f"{name}.xml"
