"""Engine files a bake writes beside its translated includes, derived from them.

* with ``wgsl``: ``micropatterns_params.wgsl``, the WGSL include with its resources as
  function parameters (:mod:`micropatterns.export.resource_params`; the three.js module's
  WebGPURenderer path reads it);
* with ``hlsl``: ``unity/MicropatternNode.hlsl``, a Unity Shader Graph Custom Function node
  file that includes ``../micropatterns.hlsl`` with Unity's sampler names, and
  ``unreal/Micropattern.ush``, the HLSL include with its resources as parameters and the
  functions an Unreal material Custom node calls (package data ``engine_templates/``).

The manifest's ``shaders`` block names each under its key of :data:`ENGINE_FILES`.
"""

from __future__ import annotations

from pathlib import Path

from .include import INCLUDE_FILES, SAMPLERS, SLOPE_SAMPLERS
from .resource_params import PARAMS_FILES, params_include

__all__ = ["ENGINE_FILES", "engine_shaders", "engine_files", "unity_node", "unreal_file"]

#: manifest key -> (the target it is derived from, its file in the bake).
ENGINE_FILES = {
    "wgsl_params": ("wgsl", PARAMS_FILES["wgsl"]),
    "unity": ("hlsl", "unity/MicropatternNode.hlsl"),
    "unreal": ("hlsl", "unreal/Micropattern.ush"),
}
_TEMPLATES = Path(__file__).with_name("engine_templates")


def engine_shaders(targets) -> dict:
    """``{manifest key: file}`` of the engine files written with ``targets``."""
    return {key: fname for key, (target, fname) in ENGINE_FILES.items() if target in targets}


def unity_node(slopes: bool = False) -> str:
    """The Unity Custom Function node file (the same for every bake of the same samplers: it
    includes the bake's HLSL); ``slopes``: the bake has a slope pair, whose samplers it names too."""
    names = {**SAMPLERS, **SLOPE_SAMPLERS} if slopes else SAMPLERS
    defines = "\n".join(f"#define {name}_s sampler{name}_t" for name in names)
    text = (_TEMPLATES / "MicropatternNode.hlsl").read_text(encoding="utf-8")
    return text.replace("@SAMPLER_DEFINES@", defines).replace("@INCLUDE@", INCLUDE_FILES["hlsl"])


def unreal_file(hlsl: str) -> str:
    """The Unreal file of a bake whose ``micropatterns.hlsl`` is ``hlsl``."""
    fname = INCLUDE_FILES["hlsl"]
    text = (_TEMPLATES / "Micropattern.ush").read_text(encoding="utf-8")
    return text.replace("@INCLUDE@", fname).replace("@PARAMS_INCLUDE@", params_include(hlsl, fname, "hlsl").rstrip("\n"))


def engine_files(includes: dict) -> dict:
    """``{file: text}`` of the engine files derived from ``includes`` (``{file: text}`` of the
    translated includes written, as :func:`micropatterns.export.targets.target_files` makes)."""
    out = {}
    wgsl = INCLUDE_FILES["wgsl"]
    if wgsl in includes:
        out[PARAMS_FILES["wgsl"]] = params_include(includes[wgsl], wgsl, "wgsl")
    hlsl = INCLUDE_FILES["hlsl"]
    if hlsl in includes:
        out[ENGINE_FILES["unity"][1]] = unity_node("mp_slope_moments_t" in includes[hlsl])
        out[ENGINE_FILES["unreal"][1]] = unreal_file(includes[hlsl])
    return out
