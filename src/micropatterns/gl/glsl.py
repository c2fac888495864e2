"""GLSL assembly: the shader library's files, its preludes (330, ES 3.00) and its defines, written in one place."""

from __future__ import annotations

import functools
import re
from pathlib import Path

import numpy as np

from ..core.correlated import DEFAULT_NODES as CORR_NODES
from ..core.estimate import (
    AUTO_CELL_TEXELS,
    AUTO_MIN_PROBES,
    CAPPED_PROBE_WIDTHS,
    MAX_PROBES_PER_PIXEL,
    SHEAR_EDGE_RATIO,
    SHEARED_PROBES,
    SPLIT_CELL_TEXELS,
    SPLIT_MAX_PROBES,
)
from ..core.mapping import RAY_EDGE_ON, TRIPLANAR_SHARPNESS, TRIPLANAR_SKIP
from ..errors import MicropatternsError

SHADER_DIR = Path(__file__).with_name("shaders")
#: Most σ copies per table axis (the size of the shader's per-axis uniform arrays).
MAX_COPIES = 32

PRELUDES = {
    "gl330": "#version 330 core\n",
    "es300": "#version 300 es\nprecision highp float;\nprecision highp int;\nprecision highp sampler2D;\n",
}

#: The estimator's constants (estimate.py): a bake manifest's ``estimator`` key -> the define
#: and its value. The one table the library's defines, a bake's manifest and its include
#: (which reads them back from the manifest) are written from.
ESTIMATOR_CONSTANTS = {
    "auto_min_probes": ("MP_AUTO_MIN_PROBES", int(AUTO_MIN_PROBES)),
    "auto_cell_texels": ("MP_AUTO_CELL_TEXELS", float(AUTO_CELL_TEXELS)),
    "max_probes_per_pixel": ("MP_MAX_PROBES_PER_PIXEL", int(MAX_PROBES_PER_PIXEL)),
    "capped_probe_widths": ("MP_CAPPED_PROBE_WIDTHS", float(CAPPED_PROBE_WIDTHS)),
    "split_cell_texels": ("MP_SPLIT_CELL_TEXELS", float(SPLIT_CELL_TEXELS)),
    "split_max_probes": ("MP_SPLIT_MAX_PROBES", int(SPLIT_MAX_PROBES)),
    "shear_edge_ratio": ("MP_SHEAR_EDGE_RATIO", float(SHEAR_EDGE_RATIO)),
    "sheared_probes": ("MP_SHEARED_PROBES", int(SHEARED_PROBES)),
}

#: The mappings' constants (core/mapping.py): a bake manifest's ``mapping`` key -> the define
#: and its value; the one table mapping.glsl's defines and a bake's manifest and include are
#: written from, as :data:`ESTIMATOR_CONSTANTS`.
MAPPING_CONSTANTS = {
    "ray_edge_on": ("MP_RAY_EDGE_ON", float(RAY_EDGE_ON)),
    "triplanar_sharpness": ("MP_TRIPLANAR_SHARPNESS", float(TRIPLANAR_SHARPNESS)),
    "triplanar_skip": ("MP_TRIPLANAR_SKIP", float(TRIPLANAR_SKIP)),
}

#: Defines every shader is assembled with; the estimator and mapping constants come from
#: estimate.py and mapping.py, so Python and GLSL share one source of truth.
LIBRARY_DEFINES = {
    **dict(ESTIMATOR_CONSTANTS.values()),
    **dict(MAPPING_CONSTANTS.values()),
    "MP_CORR_NODES": int(CORR_NODES),
    "MP_MAX_COPIES": MAX_COPIES,
}
#: Defaults of the per-program switches (see the shaders' headers).
DEFAULT_DEFINES = {
    "MP_K": 2,
    "MP_MODE": 2,
    "MP_MIXTURE": 1,
    "MP_RAW_MOMENTS": 0,
    "MP_MOMENT_AFFINE": 0,
    "MP_COVARIANCE": 0,
    "MP_CORRELATED": 0,
    # MP_GRADIENT is not here: pattern.glsl defaults it to 0, and a bake's include lets its
    # header (or the user) set it; a default here would redefine it.
    "MP_SCREEN_DERIVATIVES": 0,
}



def pattern_defines(k: int, *, raw: bool = False, affine: bool = False) -> dict:
    """A pattern's compile-time switches: ``MP_K`` (noise channels), ``MP_RAW_MOMENTS`` (a
    raw-form pyramid, ``(E, M)`` rather than centred ``(E, V)``) and ``MP_MOMENT_AFFINE``
    (8-bit storage with a scale and bias). The one place they are built, for
    :class:`GPUPattern`, :class:`gl.gabor.GaborGPU`, the viewer's page and a bake's include."""
    return {"MP_K": int(k), "MP_RAW_MOMENTS": int(bool(raw)), "MP_MOMENT_AFFINE": int(bool(affine))}


def manifest_defines(manifest: dict) -> dict:
    """:func:`pattern_defines` of a bake: its float16 / float32 textures hold the values as
    they are (no affine storage)."""
    return pattern_defines(int(manifest["channels"]), raw=manifest["noise"]["moment_form"] == "raw")


# ------------------------------------------------------------------------------ sources

_INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"\s*$')


def _format_define(value) -> str:
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return repr(float(value))
    return str(value)


def read_shader(name: str) -> str:
    """The text of one file of the shader library, by its bare name (``"scene.glsl"``)."""
    path = SHADER_DIR / name
    if not path.is_file() or Path(name).name != name:
        raise MicropatternsError(f"unknown shader {name!r}: the library has {', '.join(shader_names())}")
    st = path.stat()
    return _shader_text(path, st.st_mtime_ns, st.st_size)


@functools.lru_cache(maxsize=128)
def _shader_text(path: Path, mtime_ns: int, size: int) -> str:
    """A library file's text, read once per version of it (a bake's two includes read 28
    files: a sixth of their time in a noise edit's re-bake); an edited file is read again."""
    return path.read_text(encoding="utf-8")


def shader_names() -> list[str]:
    """Every file of the shader library (``*.glsl``, ``*.frag``, ``*.vert``)."""
    return sorted(p.name for p in SHADER_DIR.iterdir() if p.suffix in (".glsl", ".frag", ".vert"))


def assemble(source: str, name: str = "<string>", target: str = "gl330", defines=None):
    """Prelude + defines + ``source`` with every ``#include "x.glsl"`` replaced by the
    library file (each file once, depth first).

    Returns
    -------
    text : str
        The complete shader.
    origins : list of (file, line)
        Where each line of ``text`` comes from (line i + 1 of text is ``origins[i]``).
    """
    if target not in PRELUDES:
        raise MicropatternsError(f"unknown shader target {target!r}: use gl330 or es300")
    defs = dict(LIBRARY_DEFINES)
    defs.update(DEFAULT_DEFINES)
    defs.update(defines or {})
    lines: list[str] = []
    origins: list[tuple[str, int]] = []
    for ln in PRELUDES[target].splitlines():
        lines.append(ln)
        origins.append(("<prelude>", len(origins) + 1))
    for k, v in defs.items():
        lines.append(f"#define {k} {_format_define(v)}")
        origins.append(("<defines>", len(origins) + 1))
    seen: set[str] = set()

    def add(text: str, fname: str):
        for i, ln in enumerate(text.splitlines(), 1):
            m = _INCLUDE.match(ln)
            if m:
                inc = m.group(1)
                if inc not in seen:
                    seen.add(inc)
                    add(read_shader(inc), inc)
                continue
            if ln.lstrip().startswith("#version"):
                raise MicropatternsError(f"shader {fname} line {i} has #version: the prelude adds it")
            lines.append(ln)
            origins.append((fname, i))

    seen.add(name)
    add(source, name)
    return "\n".join(lines) + "\n", origins


def shader_source(name: str, target: str = "gl330", defines=None) -> str:
    """Library shader ``name`` (e.g. ``"plane.frag"``) assembled for ``target``
    (``"gl330"``: ``#version 330 core``; ``"es300"``: ``#version 300 es`` + highp
    precision, for WebGL2), with :data:`LIBRARY_DEFINES`, :data:`DEFAULT_DEFINES` and
    ``defines`` (which win) as ``#define`` lines."""
    return assemble(read_shader(name), name, target, defines)[0]


_LINE_PATTERNS = (
    re.compile(r"^\s*(?:ERROR:\s*)?\d+:(\d+)[(:]"),   # Mesa "0:12(5): error", glslang "ERROR: 0:12:"
    re.compile(r"^\s*\d+\((\d+)\)\s*:"),             # NVIDIA "0(12) : error C...."
)


def first_error(log: str, origins=None) -> str:
    """The first error line of a compiler/linker log, its line number mapped back to the
    library file it came from (``file:line: message``)."""
    lines = [ln.strip() for ln in str(log).splitlines() if ln.strip()]
    errs = [ln for ln in lines if "error" in ln.lower() and not set(ln) <= set("=")]
    # moderngl's log starts with "GLSL Compiler failed"; prefer a line the compiler wrote.
    errs = [ln for ln in errs if not ln.lower().startswith("glsl")] or errs or lines or ["unknown error"]
    line = errs[0]
    if origins:
        for pat in _LINE_PATTERNS:
            m = pat.match(line)
            if m:
                n = int(m.group(1))
                if 1 <= n <= len(origins):
                    f, fl = origins[n - 1]
                    line = f"{f}:{fl}: {line}"
                break
    return line
