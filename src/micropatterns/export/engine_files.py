"""Engine files a bake writes beside its translated includes, derived from them.

* with ``wgsl``: ``micropatterns_params.wgsl``, the WGSL include with its resources as
  function parameters (:mod:`micropatterns.export.wgsl_params`; the three.js module's
  WebGPURenderer path reads it);
* with ``hlsl``: ``unity/MicropatternNode.hlsl``, a Unity Shader Graph Custom Function node
  file (package data ``engine_templates/MicropatternNode.hlsl``) that includes
  ``../micropatterns.hlsl`` with Unity's sampler names.

The manifest's ``shaders`` block names each under its key of :data:`ENGINE_FILES`.
"""

from __future__ import annotations

from pathlib import Path

from .include import INCLUDE_FILES, SAMPLERS
from .wgsl_params import PARAMS_FILE, wgsl_params

__all__ = ["ENGINE_FILES", "engine_shaders", "engine_files", "unity_node"]

#: manifest key -> (the target it is derived from, its file in the bake).
ENGINE_FILES = {
    "wgsl_params": ("wgsl", PARAMS_FILE),
    "unity": ("hlsl", "unity/MicropatternNode.hlsl"),
}
_TEMPLATES = Path(__file__).with_name("engine_templates")


def engine_shaders(targets) -> dict:
    """``{manifest key: file}`` of the engine files written with ``targets``."""
    return {key: fname for key, (target, fname) in ENGINE_FILES.items() if target in targets}


def unity_node() -> str:
    """The Unity Custom Function node file (the same for every bake: it includes the bake's HLSL)."""
    defines = "\n".join(f"#define {name}_s sampler{name}_t" for name in SAMPLERS)
    text = (_TEMPLATES / "MicropatternNode.hlsl").read_text(encoding="utf-8")
    return text.replace("@SAMPLER_DEFINES@", defines).replace("@INCLUDE@", INCLUDE_FILES["hlsl"])


def engine_files(includes: dict) -> dict:
    """``{file: text}`` of the engine files derived from ``includes`` (``{file: text}`` of the
    translated includes written, as :func:`micropatterns.export.targets.target_files` makes)."""
    out = {}
    wgsl = INCLUDE_FILES["wgsl"]
    if wgsl in includes:
        out[PARAMS_FILE] = wgsl_params(includes[wgsl], wgsl)
    if INCLUDE_FILES["hlsl"] in includes:
        out[ENGINE_FILES["unity"][1]] = unity_node()
    return out
