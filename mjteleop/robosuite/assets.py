"""Where an installed robosuite keeps its asset files (meshes, textures, MJCF), found without importing robosuite."""

from __future__ import annotations

import importlib.util
from pathlib import Path


def installed_robosuite_assets() -> Path | None:
    """``robosuite/models/assets`` of an installed robosuite, or None (robosuite is never imported)."""
    try:
        spec = importlib.util.find_spec("robosuite")
    except (ImportError, ValueError):
        return None
    if spec is None or spec.origin is None:
        return None
    folder = Path(spec.origin).parent / "models" / "assets"
    return folder if folder.is_dir() else None
