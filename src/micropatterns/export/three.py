"""The bake's three.js module: ``three/micropatterns-three.js``.

One ES module (package data ``three_module/micropatterns-three.js``) that a three.js page
imports to draw a bake with ``WebGLRenderer``: ``await loadMicroPattern(url, renderer)``
returns the textures (from the ``.bin`` files, with the samplers the include needs), a ready
``ShaderMaterial`` and the GLSL to add the pattern to the user's own shaders. It reads
``manifest.json`` and the GLSL ES include of the bake at load time (for ``WebGPURenderer``:
``micropatterns_params.wgsl``, a TSL node; :mod:`micropatterns.export.resource_params`), so it holds no shader text
and no value of the bake: the only facts written into it are the bake format and version it
reads (:data:`micropatterns.export.bake.FORMAT`, ``VERSION``), so a module and a bake of
different versions refuse each other in one line, and the include's estimator overrides it
accepts (:data:`micropatterns.core.settings.SETTINGS`).
"""

from __future__ import annotations

import json
from pathlib import Path

from ..core.settings import SETTINGS

__all__ = ["THREE_FILE", "three_module"]

#: Where the module lies in a bake (its ``../`` is the bake directory it loads by default).
THREE_FILE = "three/micropatterns-three.js"

_TEMPLATE = Path(__file__).with_name("three_module") / "micropatterns-three.js"


def three_module(fmt: str, version: int, manifest_name: str) -> bytes:
    """The module's text for a bake of format ``fmt``, ``version``, manifest ``manifest_name``.

    Parameters
    ----------
    fmt : str
        The bake format name the module checks in the manifest.
    version : int
        The bake version it reads.
    manifest_name : str
        The manifest's file name in the bake directory.

    Returns
    -------
    bytes
        UTF-8 JavaScript, the same for every bake of this micropatterns (deterministic).
    """
    text = _TEMPLATE.read_text(encoding="utf-8")
    # The override list as the module's own style writes an array of names (single quotes).
    overrides = ", ".join(f"'{s.override}'" for s in SETTINGS if s.override)
    text = text.replace("@OVERRIDES@", f"[{overrides}]")
    # json.dumps writes a JavaScript literal (the string ones in the template hold the quotes).
    for key, value in (("@FORMAT@", fmt), ("@MANIFEST@", manifest_name), ("@VERSION@", int(version))):
        text = text.replace(f'"{key}"' if isinstance(value, str) else key, json.dumps(value))
    return text.encode("utf-8")
