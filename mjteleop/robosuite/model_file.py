"""MJCF that MuJoCo 3.3 .. 3.9 (robosuite's MuJoCo) compiles, from what MjSpec.to_xml writes on 4.x.

MuJoCo 4 writes a few attributes that 3.x's schema rejects. Each is rewritten to its 3.x form
when one exists and dropped where it only restates the default; the result compiles on 4.x to
the same dynamics, and mjteleop simulates the model compiled from this very text, so the recorded
``model_file`` is exactly the simulated model.
"""

from __future__ import annotations

import re

# (element, attribute, value) that 4.x writes and 3.x rejects, where 3.x's default means the same.
_DEFAULTS = (
    ("general", "input", "pos"),  # 4.0: what ctrl means to a position actuator; 3.x has no such attribute
    ("texture", "colorspace", "auto"),  # 3.4+: the default; 3.3 rejects the attribute
    ("light", "type", "spot"),  # 3.4+: the default light type
)
# (element, attribute, value) rewritten to the attribute 3.3 knows.
_RENAMED = (("light", "type", "directional", 'directional="true"'),)


def _edit(xml: str, element: str, attribute: str, value: str, replacement: str) -> str:
    tag = re.compile(rf"<{element}\b[^>]*>")
    pattern = re.compile(rf'\s{attribute}="{re.escape(value)}"')
    return tag.sub(lambda m: pattern.sub(replacement, m.group(0)), xml)


def mujoco3_xml(xml: str) -> str:
    """``xml`` with MuJoCo 4's additions rewritten so that MuJoCo 3.3 .. 3.9 compile it too."""
    for element, attribute, value in _DEFAULTS:
        xml = _edit(xml, element, attribute, value, "")
    for element, attribute, value, replacement in _RENAMED:
        xml = _edit(xml, element, attribute, value, " " + replacement)
    return xml
