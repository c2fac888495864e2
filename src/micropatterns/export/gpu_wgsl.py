"""The GPU build's passes in WGSL, derived from their GLSL ES files at bake time.

The passes of the GPU build (package data ``gpu_build/``: ``gpu-<pass>.frag``, the full-screen
triangle ``gpu-fullscreen.vert`` and the ``gpu-*.glsl`` parts they ``#include``) are written once,
in GLSL ES 3.00; WebGL2 compiles them as they are (the generated ``gpu-sources.js``:
:mod:`micropatterns.export.gpu_sources`) and WebGPU draws their
WGSL, translated here as :mod:`micropatterns.export.targets` translates the library, never
written by hand:

1. the includes are put in place (:func:`~micropatterns.export.gpu_sources.pass_source`, the
   text WebGL2 compiles) and the pass becomes
   Vulkan GLSL: ``#version 450``, each ``uniform sampler2D X`` a ``texture2D X_t`` at binding
   ``i`` (``#define X sampler2D(X_t, ...)`` with one throwaway sampler keeps ``texelFetch`` and
   ``textureSize`` as they are), the ``uniform int`` values one uniform block after the
   textures, ``gl_VertexID`` Vulkan's ``gl_VertexIndex``;
2. ``glslangValidator -E`` resolves the preprocessor (the Laplacian is a macro);
3. ``naga`` translates it to WGSL; the throwaway sampler (``texelFetch`` is ``textureLoad``,
   which takes none) is cut, so every binding left is one the runner binds.

A WebGPU runner draws them as render passes into rgba32float / r32float targets, as WebGL2
does: WebGL2 has no compute stage, and the passes have one source. :func:`wgsl_passes` gives
each pass's WGSL with what its runner binds; :data:`WGSL_FILE` is the file a ``--gpu-build``
bake with the wgsl target holds them in.
"""

from __future__ import annotations

import json
import re
import tempfile
from pathlib import Path

from ..errors import MicropatternsError
from .gpu_sources import PASSES, VERTEX, pass_source
from .target_text import items, join_items
from .targets import naga_wgsl, tool_versions

__all__ = ["PASSES", "WEBGPU_MODULE", "WGSL_FILE", "pass_source", "vulkan_pass", "wgsl_passes", "wgsl_file"]

#: The bake's file of the passes' WGSL (beside ``manifest.json``).
WGSL_FILE = "gpu-build-wgsl.json"
#: The WebGPU build's entry module (package data ``gpu_build/``, beside ``gpu-build.js``).
WEBGPU_MODULE = "gpu-build-webgpu.js"

_TEXTURE = re.compile(r"^uniform sampler2D (\w+);$")
_INT = re.compile(r"^uniform int (\w+);$")
#: The throwaway sampler of ``sampler2D(X_t, ...)`` (cut from the WGSL).
_SAMPLER = "mp_build_sampler"


def vulkan_pass(source: str) -> tuple[str, list[str], list[str]]:
    """A pass's GLSL ES (:func:`pass_source`) as Vulkan GLSL for the translators, with its
    textures (binding order: ``0 .. n - 1``) and its integer uniforms (the block at binding
    ``n``, in member order)."""
    lines = source.splitlines()
    if not lines or lines[0] != "#version 300 es":
        raise MicropatternsError("a GPU build pass must start with #version 300 es (gpu-head.glsl)")
    textures = [m.group(1) for ln in lines if (m := _TEXTURE.match(ln))]
    ints = [m.group(1) for ln in lines if (m := _INT.match(ln))]
    out = ["#version 450"]
    block_done = False
    for ln in lines[1:]:
        if ln.startswith("precision "):
            continue   # GLSL 4.50's floats and ints are 32-bit already
        if m := _TEXTURE.match(ln):
            name = m.group(1)
            out += [f"layout(set = 0, binding = {textures.index(name)}) uniform texture2D {name}_t;",
                    f"#define {name} sampler2D({name}_t, {_SAMPLER})"]
            continue
        if _INT.match(ln):
            if not block_done:   # every uniform int in one block, where the first was declared
                members = " ".join(f"int {n};" for n in ints)
                out.append(f"layout(set = 0, binding = {len(textures)}) uniform Ints {{ {members} }};")
                block_done = True
            continue
        out.append(ln.replace("gl_VertexID", "gl_VertexIndex"))
    if textures:
        out.insert(1, f"layout(set = 0, binding = {len(textures) + 1}) uniform sampler {_SAMPLER};")
    return "\n".join(out) + "\n", textures, ints


def _translate(tmp: Path, vulkan: tuple[str, list[str], list[str]], stage: str) -> str:
    """The WGSL of a pass's :func:`vulkan_pass` ``(glsl, textures, ints)``."""
    glsl, textures, _ = vulkan
    kept = [it for it in items(naga_wgsl(tmp, glsl, stage, "translating a GPU build pass to WGSL"))
            if it.name != _SAMPLER]
    text = join_items(kept)
    entry = "@fragment" if stage == "frag" else "@vertex"
    lost = [f"texture {t} at binding {i}" for i, t in enumerate(textures)
            if not re.search(rf"@binding\({i}\)\s*\nvar {t}_t: texture_2d<f32>;", text)]
    if not re.search(rf"^{entry} \nfn main\(", text, re.M):
        lost.append(f"the {entry} entry point main")
    if lost or _SAMPLER in text:
        raise MicropatternsError(f"naga's WGSL of a GPU build pass lacks {'; '.join(lost) or 'no sampler'}: "
                                 "the tools' output changed, update micropatterns.export.gpu_wgsl")
    return text


def wgsl_passes() -> dict:
    """Every pass's WGSL (:data:`PASSES`) and the full-screen triangle's, translated now.

    Returns
    -------
    dict
        ``{"tools": {tool: version}, "vertex": WGSL, "passes": {name: {"wgsl", "textures",
        "ints", "targets"}}}``: ``textures`` bound at ``0 .. n - 1`` in that order, ``ints``
        the members (i32, in order) of the uniform block at binding ``n`` (none: no block),
        ``targets`` the colour outputs.

    Raises
    ------
    MicropatternsError
        glslangValidator or naga is missing, is another naga than the bake expects, or failed.
    """
    tools = tool_versions("wgsl")
    passes = {}
    with tempfile.TemporaryDirectory(prefix="micropatterns-gpu-wgsl-") as tmp:
        vertex = _translate(Path(tmp), vulkan_pass(pass_source(VERTEX, "vert")), "vert")
        for name in PASSES:
            vulkan = vulkan_pass(pass_source(name))
            _, textures, ints = vulkan
            wgsl = _translate(Path(tmp), vulkan, "frag")
            outputs = len(re.findall(r"^\s+@location\(\d+\) \w+: vec4<f32>,$", wgsl, re.M))
            passes[name] = {"wgsl": wgsl, "textures": textures, "ints": ints, "targets": outputs}
    return {"tools": tools, "vertex": vertex, "passes": passes}


def wgsl_file() -> bytes:
    """:data:`WGSL_FILE`'s bytes: :func:`wgsl_passes` as JSON."""
    return (json.dumps(wgsl_passes(), indent=1, sort_keys=True) + "\n").encode("utf-8")
