"""The standalone GLSL include of a bake: ``micropatterns.glsl`` and ``micropatterns_es300.glsl``.

One file an engine pastes into its own fragment shader, after its ``#version`` line. It is
``shaders/library.glsl`` flattened by :func:`micropatterns.gl.glsl.assemble` (every
``#include`` resolved, no GLSL written here), with what the host normally supplies baked in
from the bake's manifest:

* the defines (``MP_K``, ``MP_RAW_MOMENTS``, ``MP_MIXTURE``, ``MP_AUTO_*``,
  ``MP_MAX_COPIES``, ...) as ``#define`` lines;
* every non-sampler uniform (the field's mean, the tiling's seed word and scale, the colour
  table's σ ladders, the estimator settings) as a ``const`` of the same name, type and
  value that :class:`micropatterns.gl.pattern.GPUPattern` would upload, so the host only binds
  the textures.

The samplers stay uniforms: ``mp_moments`` (``moments.ktx2`` / ``moments_l*.bin``),
``mp_table`` (``colour_table.ktx2`` / ``colour_table.bin``) and ``mp_covariance`` (declared,
never read by these entry points). The header of the generated file documents them, the
sampler settings and the entry points.
"""

from __future__ import annotations

import re

import numpy as np

from ..core.colorfilter import SigmaAxis
from ..core.settings import REALTIME, SETTINGS, EstimatorSettings, override_text
from ..errors import MicropatternsError
from ..gl.glsl import ESTIMATOR_CONSTANTS, MAPPING_CONSTANTS, assemble, manifest_defines
from ..gl.slopes import slope_uniforms
from ..gl.uniforms import pattern_uniforms, table_uniforms

__all__ = ["ENTRY", "INCLUDE_FILES", "DEFAULT_TARGETS", "GLSL_DIALECTS", "include_defines", "include_constants",
           "include_source", "gpu_default_text"]

#: The library file the include is flattened from.
ENTRY = "library.glsl"
#: The shader targets of a bake (``micropatterns bake --targets``) and each one's file: the
#: GLSL ones written here, WGSL and HLSL translated from the ``glsl`` one
#: (:mod:`micropatterns.export.targets`, which needs external tools), Godot's from the
#: ``es300`` one (:mod:`micropatterns.export.godot`, no tool), OSL's and MaterialX's from the
#: ``glsl`` one (:mod:`micropatterns.export.osl`, :mod:`micropatterns.export.mtlx`: glslang's
#: preprocessor).
INCLUDE_FILES = {"glsl": "micropatterns.glsl", "es300": "micropatterns_es300.glsl",
                 "wgsl": "micropatterns.wgsl", "hlsl": "micropatterns.hlsl",
                 "godot": "godot/micropatterns.gdshaderinc", "osl": "osl/micropattern.osl",
                 "mtlx": "mtlx/micropatterns.mtlx"}
#: What a bake writes unless told otherwise: the targets that need no external tool.
DEFAULT_TARGETS = ("glsl", "es300")
#: The GLSL targets and the :func:`micropatterns.gl.glsl.assemble` dialect of each.
GLSL_DIALECTS = {"glsl": "gl330", "es300": "es300"}
#: Samplers the host binds (left as uniforms), and what to bind.
SAMPLERS = {
    "mp_moments": "moments.ktx2 (or moments_l<l>.bin*): every level, REPEAT, LINEAR_MIPMAP_LINEAR / LINEAR",
    "mp_table": "colour_table.ktx2 (or colour_table.bin*): CLAMP_TO_EDGE, LINEAR / LINEAR, no mipmaps",
    "mp_covariance": "covariance.ktx2: declared for the library's debug paths; never read here, may stay unbound",
}
#: The samplers of a bake with a slope pair (manifest ``slopes``), after :data:`SAMPLERS`.
SLOPE_SAMPLERS = {
    "mp_slope_moments": "slope_moments.ktx2 (or slope_moments_l<l>.bin*): the slope pair, every level, as mp_moments",
    "mp_slope_covariance": "slope_covariance.ktx2 (or slope_covariance_l<l>.bin*): its cross term, as mp_moments",
}
#: The file a bake with a slope pair flattens after :data:`ENTRY` (filtered slopes, normal, GGX).
SLOPE_ENTRY = "slopes.glsl"

#: The header's lines on the slope pair's entry points (bakes with a slope pair).
SLOPE_ENTRY_LINES = (
    "SLOPE PAIR (filtered normals and roughness for the engine's GGX; docs/shading.md):",
    "void mp_filtered_slopes(vec2 uv, vec2 dx, vec2 dy, out vec2 mean, out vec3 cov)",
    "                                                   mean slope, covariance (sxx, syy, sxy) over the footprint",
    "vec3 mp_filtered_normal(vec2 uv, vec2 dx, vec2 dy) tangent-space normal of the mean slope",
    "float mp_filtered_roughness(vec2 uv, vec2 dx, vec2 dy, float base_roughness)",
    "                                                   MeshStandardMaterial roughness (isotropic fold)",
    "vec4 mp_ggx_anisotropic(vec3 cov, float base_roughness)  (alpha_t, alpha_b, cos, sin of the t axis)",
    "float mp_ggx_isotropic(vec3 cov, float base_roughness)   one GGX alpha; mp_engine_roughness(a) = sqrt(a)",
    "vec3 mp_three_anisotropy(vec4 aniso)               MeshPhysicalMaterial (roughness, anisotropy, rotation)",
)

_UNIFORM = re.compile(r"^(\s*)uniform\s+(\w+)\s+(\w+)\s*(\[[^\]]*\])?\s*;(.*)$")
_DEFINE = re.compile(r"^#define\s+(\w+)\s")


def samplers(manifest: dict) -> dict:
    """The samplers of a bake's include (name -> what to bind): :data:`SAMPLERS`, and
    :data:`SLOPE_SAMPLERS` when the bake has a slope pair."""
    return {**SAMPLERS, **SLOPE_SAMPLERS} if "slopes" in manifest else SAMPLERS


def _float(x) -> str:
    """A GLSL float literal that parses to the float32 the host would upload."""
    f = float(np.float32(x))
    if not np.isfinite(f):
        raise MicropatternsError(f"the bake holds a non-finite table value {f}: bake again")
    r = repr(f)
    return r if ("." in r or "e" in r) else r + ".0"


def _literal(gtype: str, value) -> str:
    if gtype == "float":
        return _float(value)
    if gtype == "int":
        return str(int(value))
    if gtype == "uint":
        return f"{int(value) & 0xFFFFFFFF}u"
    m = re.fullmatch(r"vec([234])", gtype)
    if m:
        v = [_float(x) for x in np.ravel(np.asarray(value, dtype=np.float64))]
        if len(v) != int(m.group(1)):
            raise MicropatternsError(f"a {gtype} constant got {len(v)} values")
        return f"{gtype}({', '.join(v)})"
    raise MicropatternsError(f"the include generator cannot write a {gtype} constant")


def _constant(gtype: str, value, array: bool) -> str:
    if not array:
        return _literal(gtype, value)
    rows = np.asarray(value)
    rows = rows.reshape(rows.shape[0], -1) if rows.ndim > 1 else rows
    return f"{gtype}[](" + ", ".join(_literal(gtype, r) for r in rows) + ")"


def _copies(manifest) -> int:
    return max(len(ax["sigmas"]) for ax in manifest["colour_table"]["axes"])


def _correlated(manifest) -> bool:
    return manifest["colour_table"].get("filter") == "correlated" and int(manifest["channels"]) == 2


def include_defines(manifest: dict) -> dict:
    """The compile-time switches of a bake's include (``#define`` name -> value): the
    pattern's (k, moment form, colour filter) and the estimator's constants."""
    correlated = int(_correlated(manifest))
    return {
        **manifest_defines(manifest),
        "MP_MIXTURE": 1,
        # The full-covariance colour filter reads the covariance pyramid; the diagonal one not.
        "MP_COVARIANCE": correlated,
        "MP_CORRELATED": correlated,
        "MP_MAX_COPIES": _copies(manifest),
        # The bake's values (not this micropatterns'), typed as the library's.
        **{define: type(value)(manifest["estimator"][key])
           for key, (define, value) in ESTIMATOR_CONSTANTS.items()},
        # Bakes written before the mappings existed carry no ``mapping`` key: this
        # micropatterns' values, which their include never used.
        **{define: type(value)(manifest.get("mapping", {}).get(key, value))
           for key, (define, value) in MAPPING_CONSTANTS.items()},
    }


def include_constants(manifest: dict) -> dict:
    """Every non-sampler uniform of :data:`ENTRY` and its value for the bake ``manifest``:
    what :class:`micropatterns.gl.pattern.GPUPattern` uploads for the same pattern (float32 moments,
    no affine storage). ``mp_probes``, ``mp_max_aniso`` and ``mp_split`` are the names of the
    ``MP_PROBES`` / ``MP_MAX_ANISO`` / ``MP_SPLIT`` defines, which a user may set before the include."""

    ct = manifest["colour_table"]
    axes = [SigmaAxis.from_dict(ax) for ax in ct["axes"]]
    # Arrays sized to this table (MP_MAX_COPIES of include_defines), not to the renderer's cap.
    table = table_uniforms(axes, tuple(ct["atlas_size"]), max_copies=_copies(manifest))
    # The uniforms GPUPattern uploads for the same pattern, from the one function that writes
    # them; the include binds its own samplers (SAMPLERS).
    out = {k: v for k, v in pattern_uniforms(manifest["noise"]["mean"], int(manifest["example_side"]),
                                             float(manifest["tiling"]["tile_scale"]),
                                             int(manifest["tiling"]["seed"])).items()
           if k not in ("mp_moments", "mp_covariance", "mp_table")}
    out.update({s.uniform: s.override for s in SETTINGS if s.uniform and s.override})
    out.update(table)
    if "slopes" in manifest:
        out.update(slope_uniforms(manifest["slopes"]["mean"]))
    return out


def gpu_default_text() -> str:
    """The include header's statement of micropatterns' GPU default quality setting, as
    ``#define`` overrides: written from :data:`micropatterns.core.settings.REALTIME`, so it
    cannot drift from what ``render`` and the viewer use."""

    return override_text(REALTIME.overrides())


def bake_overrides(manifest: dict) -> dict:
    """The include's ``#define`` overrides (name -> int) with the values the bake recorded."""
    return EstimatorSettings.from_manifest(manifest["estimator"]).overrides()


def _override_block(manifest: dict) -> list[str]:
    """The include's ``#ifndef`` block: each override defaults to the bake's value; one that
    needs screen derivatives is 0 under ``MP_NO_DERIVATIVES``."""
    values = bake_overrides(manifest)
    lines = []
    for s in SETTINGS:
        if not s.override:
            continue
        define = f"#define {s.override} {values[s.override]}"
        body = ["#ifdef MP_NO_DERIVATIVES", f"#define {s.override} 0", "#else", define, "#endif"] \
            if s.needs_derivatives else [define]
        lines += [f"#ifndef {s.override}", *body, "#endif"]
    return lines


def _header(manifest: dict, target: str, defines: dict) -> list[str]:
    est = manifest["estimator"]
    k = int(manifest["channels"])
    # Named without its '#': engines scan a shader's text for the directive, comments included
    # (Babylon.js skips its GLSL ES 3.00 conversion where it finds "#version 3").
    version = "330 core" if target == "glsl" else "300 es"
    table = manifest.get("files", {}).get("colour_table", {}).get("dtype", manifest["dtype"])
    storage = ("an sRGB texture (SRGB8_ALPHA8, VK_FORMAT_R8G8B8A8_SRGB): the GPU decodes it to linear before "
               "it filters; do not decode it here" if table == "srgb8" else f"{table} linear RGB")
    cov_line = ("covariance.ktx2 (or covariance_l<l>.bin*): BIND IT, the correlated colour filter reads it; "
                "as mp_moments" if _correlated(manifest) else SAMPLERS["mp_covariance"])
    slope_samplers = "".join(f"//   uniform sampler2D {n};  {what}\n" for n, what in SLOPE_SAMPLERS.items()) \
        if "slopes" in manifest else ""
    slope_entries = "".join(f"//   {line}\n" for line in SLOPE_ENTRY_LINES) if "slopes" in manifest else ""
    lines = f"""\
// {INCLUDE_FILES[target]} — micropatterns filtered pattern, standalone {'GLSL 3.30' if target == 'glsl' else 'GLSL ES 3.00 (WebGL2)'} include.
// Generated by micropatterns (micropatterns.export.include) from gl/shaders/{ENTRY} for this bake; do not edit.
//
// Pattern: {k} noise(s) of {manifest['example_side']}x{manifest['example_side']} texels, colour map {manifest['colormap']['name']!r},
// tiling hash {manifest['tiling']['hash']} seed {manifest['tiling']['seed']}, tile scale {manifest['tiling']['tile_scale']}, {manifest['dtype']} textures.
//
// USE: put your own version directive ({version}) first, then (optionally) the overrides below, then this
// file, then your shader. Colours are LINEAR RGB: encode for display (mp_linear_to_srgb) unless
// your framebuffer is sRGB.
//
// SAMPLERS (the only uniforms; bind each to a texture unit):
//   uniform sampler2D mp_moments;     {SAMPLERS['mp_moments']}
//                                     RGBA {'(E1, E2, V1, V2)' if k == 2 else '(E, V, 0, 0)'}; upload each stored level, never generate mipmaps.
//   uniform sampler2D mp_table;       {SAMPLERS['mp_table']}
//                                     {storage}.
//   uniform sampler2D mp_covariance;  {cov_line}
{slope_samplers}// Rows are uploaded in file order (row 0 = v low), no flip. The .bin files may be compressed: the
// manifest's files entries say how (encodings; micropatterns.export.encodings).
//
// ENTRY POINTS (uv in example periods: [0, 1) spans one example; a pixel covers
// uv + s*dx + t*dy, s, t in [-1/2, 1/2]):
//   vec3 mp_filtered(vec2 uv)                          filtered, footprint from dFdx/dFdy (fragment only)
//   vec3 mp_filtered_grad(vec2 uv, vec2 dx, vec2 dy)   filtered over an explicit footprint
//   vec3 mp_naive(vec2 uv) / mp_naive_grad(uv, dx, dy) the naive MIP C(mean), for comparison
//   vec3 mp_unfiltered(vec2 uv)                        one point sample C(N(uv)) (aliases)
//   vec3 mp_linear_to_srgb(vec3 c)                     sRGB encoding of a linear colour
//   vec3 mp_filtered_triplanar(p, dpx, dpy, n, scale)  triplanar, world p (z-up) and its change per pixel
//   vec3 mp_naive_triplanar(p, dpx, dpy, n, scale)     (mapping.glsl: mp_ray_plane, mp_uv_delta for meshes)
{slope_entries}//
// OVERRIDES (#define before this file):
//   MP_PROBES n       probes per footprint side; 0 = automatic (up to {est['max_probes_per_pixel']} per pixel), 1 = one probe
//                     per cell (with MP_MAX_ANISO 1, on unsheared footprints: the paper's estimator); default here: {est['probes']}, the bake's setting
//   MP_MAX_ANISO n    cap on the cells along a long footprint; default here: {est['max_aniso']}, the bake's setting
//   MP_SPLIT n        2 x 2 probes for near-square cells over {est['split_cell_texels']:g} texels (within {est['split_max_probes']} probes per pixel) when 2;
//                     1 = off; default here: {est['split']}, the bake's setting
//                     (every setting: a footprint sheared past |dx|*|dy| > {est['shear_edge_ratio']:g}*|det| gets at least
//                     {est['sheared_probes']} probes per side of each cell)
//   MP_GRADIENT 0|1   floor each probe's covariance by the noise's change between neighbouring pixels (dFdx/dFdy:
//                     call mp_filtered in uniform control flow, for every pixel); default here: {int(est['gradient'])}
//   MP_NO_DERIVATIVES leave out the dFdx/dFdy overloads and the gradient floor (vertex or compute stages)
// micropatterns' GPU default (micropatterns render, the viewer): {gpu_default_text()}
//
// BAKED IN: {', '.join(f'{n} {v}' for n, v in defines.items())};
// the table's sigma ladders, the field mean and the tiling as constants (names as the uniforms of
// micropatterns.gl, so the library's comments below apply).
"""
    return lines.splitlines() + [""] + _override_block(manifest)


def include_source(manifest: dict, target: str = "glsl") -> str:
    """The standalone include of the bake ``manifest`` for ``target``.

    Parameters
    ----------
    manifest : dict
        A bake manifest (:func:`micropatterns.export.bake.bake_arrays` or ``manifest.json``).
    target : {"glsl", "es300"}
        Desktop GLSL 3.30 or GLSL ES 3.00 (WebGL2): the ES file also sets highp precision.
        (WGSL and HLSL: :func:`micropatterns.export.targets.target_source`.)

    Returns
    -------
    str
        The file's text: header, defines, then the library with its non-sampler uniforms as
        constants. No ``#version`` line: the user's shader starts with its own.

    Raises
    ------
    MicropatternsError
        The library declares a uniform the generator has no value for, or a value has no
        uniform (the library and this generator out of step), or ``target`` is unknown.
    """

    if target not in GLSL_DIALECTS:
        raise MicropatternsError(f"unknown GLSL include target {target!r}: use {' or '.join(GLSL_DIALECTS)} "
                                 "(wgsl, hlsl: micropatterns.export.targets.target_source)")
    defines = include_defines(manifest)
    source = f'#include "{ENTRY}"\n' + (f'#include "{SLOPE_ENTRY}"\n' if "slopes" in manifest else "")
    text, origins = assemble(source, "<include>", GLSL_DIALECTS[target], defines)
    consts = include_constants(manifest)
    used: set[str] = set()
    body: list[str] = []
    define_lines: list[str] = []
    for line, (fname, _) in zip(text.splitlines(), origins):
        if fname == "<prelude>":
            if not line.startswith("#version"):
                body.append(line)   # the ES precision statements
            continue
        if fname == "<defines>":
            define_lines.append(line)
            continue
        m = _UNIFORM.match(line)
        if m and not m.group(2).startswith("sampler"):
            indent, gtype, name, array, rest = m.groups()
            if name not in consts:
                raise MicropatternsError(
                    f"shaders/{fname} declares uniform {name}, which a bake does not provide: "
                    "update micropatterns.export.include.include_constants")
            used.add(name)
            value = consts[name]
            lit = value if isinstance(value, str) else _constant(gtype, value, array is not None)
            line = f"{indent}const {gtype} {name}{array or ''} = {lit};{rest}"
        body.append(line)
    unused = sorted(set(consts) - used)
    if unused:
        raise MicropatternsError(f"the library no longer declares {', '.join(unused)}: update "
                                 "micropatterns.export.include.include_constants")
    # Only the switches the flattened library reads (plane.frag's MP_MODE etc. are not in it).
    # A name (\w+) is a whole word of the text exactly when it is one of its maximal \w runs: one
    # pass over the library instead of a search per define.
    words = set(re.findall(r"\w+", "\n".join(body)))
    keep = [d for d in define_lines if _DEFINE.match(d).group(1) in words]
    return "\n".join(_header(manifest, target, defines) + keep + body) + "\n"
