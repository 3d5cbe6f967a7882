"""A compiled scene together with the spec that writes each episode's self-contained MJCF."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco

from mjteleop.errors import MjteleopError
from mjteleop.robosuite.model_file import mujoco3_xml


class SceneError(MjteleopError):
    """A scene file is missing or does not compile."""


@dataclass
class Scene:
    """MjSpec, MjModel and MjData of one scene.

    The model is compiled from the spec's own XML (a round trip through ``spec.to_xml()``, written
    so that MuJoCo 3.3 .. 3.9 compile it too), so ``to_xml()`` of this scene compiles to exactly the
    model that is simulated: that is what makes replay from a stored ``model_file`` bit-exact.
    """

    spec: mujoco.MjSpec
    model: mujoco.MjModel
    data: mujoco.MjData

    @classmethod
    def from_spec(cls, spec: mujoco.MjSpec) -> Scene:
        """Compile ``spec`` through its canonical XML."""
        try:
            canonical = mujoco.MjSpec.from_string(mujoco3_xml(spec.to_xml()))
            model = canonical.compile()
        except ValueError as exc:
            raise SceneError(str(exc).splitlines()[0]) from exc
        return cls(canonical, model, mujoco.MjData(model))

    @classmethod
    def from_file(cls, path: str | Path) -> Scene:
        """Load an MJCF file; raises :class:`SceneError` with MuJoCo's first error line."""
        try:
            spec = mujoco.MjSpec.from_file(str(path))
        except ValueError as exc:
            raise SceneError(f"{path}: {str(exc).splitlines()[0]}") from exc
        return cls.from_spec(spec)

    @classmethod
    def from_xml(cls, xml: str) -> Scene:
        """Load a scene from an MJCF string (e.g. a recorded ``model_file``)."""
        try:
            spec = mujoco.MjSpec.from_string(xml)
        except ValueError as exc:
            raise SceneError(str(exc).splitlines()[0]) from exc
        return cls.from_spec(spec)

    def to_xml(self) -> str:
        """The whole scene as one self-contained MJCF string (MuJoCo 3.3 and later compile it)."""
        return mujoco3_xml(self.spec.to_xml())
