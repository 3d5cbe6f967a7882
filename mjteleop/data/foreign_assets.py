"""Finds the mesh and texture files of a ``model_file`` recorded on another machine (robosuite's files).

robosuite writes absolute asset paths into every ``model_file`` (``.../site-packages/robosuite/models/
assets/robots/panda/meshes/link0.stl``). Where such a path does not exist here, the file is looked up
by the tail of its path under an assets folder: the one given (``--assets DIR``) or, without one, the
``models/assets`` folder of a robosuite installed in this Python (found without importing it).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path, PurePosixPath

from mjteleop.errors import MjteleopError
from mjteleop.robosuite.assets import installed_robosuite_assets

ASSET_TAGS = ("mesh", "texture", "hfield", "skin")


class MissingAssetError(MjteleopError):
    """A model_file names an asset file that exists neither at its path nor under the assets folder."""


def relocate_assets(xml: str, assets: Path | None, where: str) -> str:
    """``xml`` with every absolute asset path that does not exist replaced by the same file under ``assets``
    (None: an installed robosuite's assets); unchanged when every path exists."""
    root = ET.fromstring(xml)
    missing = [
        element
        for element in root.iter()
        if element.tag in ASSET_TAGS and _is_missing(element.get("file"))
    ]
    if not missing:
        return xml
    folder = assets if assets is not None else installed_robosuite_assets()
    if assets is not None and not assets.is_dir():
        raise MissingAssetError(f"--assets {assets}: not a folder")
    for element in missing:
        path = element.get("file", "")
        found = _find_under(folder, PurePosixPath(path)) if folder is not None else None
        if found is None:
            hint = f"not under {folder} either" if folder is not None else "pass --assets DIR (robosuite's models/assets folder)"
            raise MissingAssetError(f"{where}: model_file asset {path} does not exist; {hint}")
        element.set("file", str(found))
    return ET.tostring(root, encoding="unicode")


def _is_missing(path: str | None) -> bool:
    return path is not None and PurePosixPath(path).is_absolute() and not Path(path).exists()


def _find_under(folder: Path, path: PurePosixPath) -> Path | None:
    """The longest tail of ``path`` that names a file under ``folder``."""
    parts = path.parts[1:]
    for start in range(len(parts)):
        candidate = folder.joinpath(*parts[start:])
        if candidate.is_file():
            return candidate
    return None
