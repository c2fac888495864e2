"""GPU backend: the GLSL library of ``shaders/`` driven through moderngl.

The shaders mirror the CPU path function for function (each GLSL function names the Python
function it mirrors); this module assembles them, uploads a :class:`~micropatterns.pattern.
Pattern`'s data exactly as the CPU stores it, and renders views of the textured plane.

* :func:`create_context` — a headless OpenGL 3.3 context (EGL).
* :func:`shader_source` — one shader, ``#include`` resolved, for desktop GL 3.30
  (``"gl330"``) or WebGL2 / GLES 3.00 (``"es300"``): the same source with a different
  prelude.
* :class:`GPUPattern` — the pattern's textures and uniforms: the moment pyramid uploaded level
  by level (never ``glGenerateMipmap``: the levels are the project's own, deblurred means and
  exact block variances), the colour-table atlas, the tiling and table uniforms.
* :class:`GPURenderer` — ``render(view, mode)`` into an RGBA32F target, read back as
  ``(H, W, 3)`` float32 linear RGB, rows top to bottom; ``time_frames`` for timings.

Storage formats (``moment_dtype``): ``"f4"`` (RGBA32F, the reference), ``"f2"`` (RGBA16F),
``"u1"`` (RGBA8, values stored as ``(x − bias) / scale`` per channel and mapped back in the
shader after filtering, like the authors' demo). ``table_dtype``: ``"f2"`` (RGBA16F, default)
or ``"f4"``. :attr:`GPUPattern.nbytes` gives the GPU memory of every texture.
"""

from __future__ import annotations

import ctypes
import re
import time
from pathlib import Path

import numpy as np

from .errors import MicropatternsError
from .estimate import AUTO_CELL_TEXELS, AUTO_MIN_PROBES, CAPPED_PROBE_WIDTHS, MAX_PROBES_PER_PIXEL
from .correlated import DEFAULT_NODES as CORR_NODES, DEFAULT_RULE as CORR_RULE, check_filter, node_rule
from .field import check_probes
from .noise import seed_mix
from .render import SKY, mode_id

SHADER_DIR = Path(__file__).with_name("shaders")
#: Most σ copies per table axis (the size of the shader's per-axis uniform arrays).
MAX_COPIES = 32
#: The reference splits its strata into passes of at most this many samples per pixel.
REFERENCE_PASS = 64
#: At most this many samples per pixel in the GPU reference (32 × 32 strata).
MAX_REFERENCE_SPP = 1024
MOMENT_DTYPES = ("f4", "f2", "u1")
TABLE_DTYPES = ("f2", "f4")

PRELUDES = {
    "gl330": "#version 330 core\n",
    "es300": "#version 300 es\nprecision highp float;\nprecision highp int;\nprecision highp sampler2D;\n",
}

#: Defines every shader is assembled with; the estimator constants come from estimate.py,
#: so Python and GLSL share one source of truth.
LIBRARY_DEFINES = {
    "MP_AUTO_MIN_PROBES": int(AUTO_MIN_PROBES),
    "MP_AUTO_CELL_TEXELS": float(AUTO_CELL_TEXELS),
    "MP_MAX_PROBES_PER_PIXEL": int(MAX_PROBES_PER_PIXEL),
    "MP_CAPPED_PROBE_WIDTHS": float(CAPPED_PROBE_WIDTHS),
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
    "MP_SCREEN_DERIVATIVES": 0,
}



def pattern_defines(k: int, *, raw: bool = False, affine: bool = False) -> dict:
    """A pattern's compile-time switches: ``MP_K`` (noise channels), ``MP_RAW_MOMENTS`` (a
    raw-form pyramid, ``(E, M)`` rather than centred ``(E, V)``) and ``MP_MOMENT_AFFINE``
    (8-bit storage with a scale and bias). The one place they are built, for
    :class:`GPUPattern`, :class:`gabor.GaborGPU`, the viewer's page and a bake's include."""
    return {"MP_K": int(k), "MP_RAW_MOMENTS": int(bool(raw)), "MP_MOMENT_AFFINE": int(bool(affine))}


def manifest_defines(manifest: dict) -> dict:
    """:func:`pattern_defines` of a bake: its float16 / float32 textures hold the values as
    they are (no affine storage)."""
    return pattern_defines(int(manifest["channels"]), raw=manifest["noise"]["moment_form"] == "raw")


NO_CONTEXT = ("no GL context available (EGL): install libegl1 libegl-mesa0 libgl1-mesa-dri, "
              "or run where a GPU driver is present")

#: Uniforms of ``view.uniforms()`` whose GLSL name differs: ``mp_view_footprint`` is also the
#: name of the scene function, so the shader's uniform is ``mp_view_footprint_texels``.
VIEW_UNIFORM_NAMES = {"mp_view_footprint": "mp_view_footprint_texels"}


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


def _read_shader(name: str) -> str:
    path = SHADER_DIR / name
    if not path.is_file() or Path(name).name != name:
        raise MicropatternsError(f"unknown shader {name!r}: the library has {', '.join(shader_names())}")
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
                    add(_read_shader(inc), inc)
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
    return assemble(_read_shader(name), name, target, defines)[0]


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


def build_program(ctx, fragment: str = "plane.frag", vertex: str = "quad.vert", *, target: str = "gl330",
                  defines=None, fragment_source: str | None = None, name: str | None = None):
    """Compile and link ``vertex`` + ``fragment`` (library names, or ``fragment_source`` text
    with includes) for ``target`` (``"gl330"``; ``"es300"`` where the driver also takes
    GLSL ES 3.00, as Mesa's desktop contexts do).

    Raises
    ------
    MicropatternsError
        One line: the shader, the stage and the first compiler (or linker) error line.
    """
    vs, vorig = assemble(_read_shader(vertex), vertex, target, defines)
    if fragment_source is None:
        fs, forig = assemble(_read_shader(fragment), fragment, target, defines)
        fname = fragment
    else:
        fname = name or "<fragment>"
        fs, forig = assemble(fragment_source, fname, target, defines)
    try:
        return ctx.program(vertex_shader=vs, fragment_shader=fs)
    except Exception as e:  # moderngl.Error
        log = str(e)
        if "GLSL Compiler failed" in log and "vertex_shader" in log.split("===", 1)[0]:
            stage, origins, shown = "vertex", vorig, vertex
        elif "GLSL Linker failed" in log:
            stage, origins, shown = "link", None, f"{vertex} + {fname}"
        else:
            stage, origins, shown = "fragment", forig, fname
        raise MicropatternsError(
            f"shader {shown} failed to {'link' if stage == 'link' else 'compile'} "
            f"({stage}): {first_error(log, origins)}"
        ) from None


# ------------------------------------------------------------------------------ context

_default_ctx = None


def create_context():
    """A headless moderngl context (EGL, OpenGL ≥ 3.3).

    Raises
    ------
    MicropatternsError
        No EGL/GL driver (or moderngl) available.
    """
    try:
        import moderngl
    except ImportError:
        raise MicropatternsError(NO_CONTEXT + " (and pip install moderngl)") from None
    try:
        return moderngl.create_standalone_context(backend="egl", require=330)
    except Exception:
        raise MicropatternsError(NO_CONTEXT) from None


def default_context():
    """One shared context per process (:func:`create_context` on first use)."""
    global _default_ctx
    if _default_ctx is None:
        _default_ctx = create_context()
    return _default_ctx


class _RawGL:
    """The few GL entry points moderngl does not expose (per-level texture allocation)."""

    TEXTURE_2D = 0x0DE1
    TEXTURE_BASE_LEVEL = 0x813C
    TEXTURE_MAX_LEVEL = 0x813D
    UNPACK_ALIGNMENT = 0x0CF5
    FORMATS = {1: 0x1903, 2: 0x8227, 4: 0x1908}  # RED, RG, RGBA
    INTERNAL = {
        "f4": ({1: 0x822E, 2: 0x8230, 4: 0x8814}, 0x1406),   # R/RG/RGBA32F, FLOAT
        "f2": ({1: 0x822D, 2: 0x822F, 4: 0x881A}, 0x140B),   # R/RG/RGBA16F, HALF_FLOAT
        "u1": ({1: 0x8229, 2: 0x822B, 4: 0x8058}, 0x1401),   # R8/RG8/RGBA8, UNSIGNED_BYTE
    }
    _instance = None

    def __init__(self):
        self._lib = None
        for name in ("libGL.so.1", "libOpenGL.so.0", "libGL.so"):
            try:
                self._lib = ctypes.CDLL(name)
                break
            except OSError:
                continue
        self._egl_proc = None
        if self._lib is None:
            try:
                egl = ctypes.CDLL("libEGL.so.1")
                egl.eglGetProcAddress.restype = ctypes.c_void_p
                egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
                self._egl_proc = egl.eglGetProcAddress
            except OSError:
                raise MicropatternsError(NO_CONTEXT) from None
        u, i, p = ctypes.c_uint, ctypes.c_int, ctypes.c_void_p
        self.glTexImage2D = self._fn("glTexImage2D", [u, i, i, i, i, i, u, u, p])
        self.glTexParameteri = self._fn("glTexParameteri", [u, u, i])
        self.glPixelStorei = self._fn("glPixelStorei", [u, i])
        self.glGetError = self._fn("glGetError", [], u)

    def _fn(self, name, argtypes, restype=None):
        if self._lib is not None:
            f = getattr(self._lib, name)
        else:
            addr = self._egl_proc(name.encode())
            if not addr:
                raise MicropatternsError(f"GL entry point {name} is missing: " + NO_CONTEXT)
            f = ctypes.CFUNCTYPE(restype, *argtypes)(addr)
        f.argtypes = argtypes
        f.restype = restype
        return f

    @classmethod
    def get(cls) -> "_RawGL":
        if cls._instance is None:
            cls._instance = _RawGL()
        return cls._instance


_MGL_DTYPE = {"f4": "f4", "f2": "f2", "u1": "f1"}


def _encode(a: np.ndarray, dtype: str, scale=None, bias=None) -> np.ndarray:
    """Texel data in the storage format: float32, float16, or unorm8 of (a − bias) / scale."""
    if dtype == "f4":
        return np.ascontiguousarray(a, dtype=np.float32)
    if dtype == "f2":
        return np.ascontiguousarray(a, dtype=np.float16)
    q = np.rint(np.clip((a - bias) / scale, 0.0, 1.0) * 255.0)
    return np.ascontiguousarray(q, dtype=np.uint8)


def upload_mip_chain(ctx, levels, dtype: str = "f4", scale=None, bias=None):
    """A REPEAT, LINEAR_MIPMAP_LINEAR texture whose level l is ``levels[l]`` (``(s, s, c)``,
    c in 1, 2, 4), uploaded level by level (no mipmap generation). Returns the texture and
    its GPU size in bytes."""
    import moderngl

    comps = levels[0].shape[-1]
    side = levels[0].shape[0]
    base = _encode(levels[0], dtype, scale, bias)
    tex = ctx.texture((side, side), comps, base.tobytes(), dtype=_MGL_DTYPE[dtype])
    gl = _RawGL.get()
    internal, gltype = _RawGL.INTERNAL[dtype]
    tex.use(0)
    for _ in range(16):              # drain errors left by earlier calls: report only ours
        if not gl.glGetError():
            break
    gl.glPixelStorei(_RawGL.UNPACK_ALIGNMENT, 1)
    nbytes = base.nbytes
    for lv, a in enumerate(levels[1:], 1):
        s = a.shape[0]
        d = _encode(a, dtype, scale, bias)
        gl.glTexImage2D(_RawGL.TEXTURE_2D, lv, internal[comps], s, s, 0, _RawGL.FORMATS[comps], gltype,
                        d.ctypes.data_as(ctypes.c_void_p))
        nbytes += d.nbytes
    gl.glTexParameteri(_RawGL.TEXTURE_2D, _RawGL.TEXTURE_BASE_LEVEL, 0)
    gl.glTexParameteri(_RawGL.TEXTURE_2D, _RawGL.TEXTURE_MAX_LEVEL, len(levels) - 1)
    err = gl.glGetError()
    if err:
        raise MicropatternsError(f"uploading a {side}x{side} mip chain failed with GL error 0x{err:04x}")
    tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
    tex.repeat_x = True
    tex.repeat_y = True
    return tex, int(nbytes)


def _affine(levels):
    """Per-channel (scale, bias) mapping every level's values onto [0, 1]."""
    allv = np.concatenate([lv.reshape(-1, lv.shape[-1]) for lv in levels])
    lo = allv.min(axis=0).astype(np.float64)
    hi = allv.max(axis=0).astype(np.float64)
    scale = np.where(hi > lo, hi - lo, 1.0)
    return scale, lo


def _vec(a, n: int, fill: float = 0.0) -> tuple:
    a = [float(x) for x in np.ravel(a)]
    return tuple(a + [fill] * (n - len(a)))


def table_uniforms(axes, atlas_size, max_copies: int = MAX_COPIES) -> dict:
    """The colour-table uniforms of ``shaders/colortable.glsl``.

    Parameters
    ----------
    axes : sequence of 1 or 2 objects with ``lo``, ``hi``, ``sigmas``, ``sizes``,
        ``offsets``, ``ratio``
        :attr:`ColorTable.axes` (or the same fields read back from a bake's manifest); a
        1D table's single axis also fills the second slot.
    atlas_size : (int, int)
        Atlas width and height in texels.
    max_copies : int
        The program's ``MP_MAX_COPIES`` (copies per axis the arrays hold).

    Returns
    -------
    dict
        ``mp_table_texel`` (2,), ``mp_table_axis`` (2, 4) float32, ``mp_table_ladder``
        (2, 2) float32, ``mp_table_copy`` (2 · max_copies, 4) float32.
    """
    axes = list(axes)
    axes = axes + [axes[0]] * (2 - len(axes))
    copies = np.zeros((2, max_copies, 4), np.float32)
    axis_info = np.zeros((2, 4), np.float32)
    ladder = np.zeros((2, 2), np.float32)
    for a, ax in enumerate(axes):
        n = len(ax.sigmas)
        if n > max_copies:
            raise MicropatternsError(
                f"colour table axis {a} has {n} sigma copies: the GPU backend takes at most {max_copies}; "
                "use a larger ratio"
            )
        s = np.asarray(ax.sigmas, np.float64)
        # The shader rebuilds the ladder from sigmas[1] and the ratio: it must be geometric.
        if n < 3 or s[0] != 0 or not np.allclose(s[2:], s[1] * float(ax.ratio) ** np.arange(1, n - 1), rtol=1e-9):
            raise MicropatternsError(f"colour table axis {a}: sigmas are not 0 then geometric with ratio {ax.ratio}")
        sizes, offsets = np.asarray(ax.sizes), np.asarray(ax.offsets)
        copies[a, :n, 0] = offsets
        copies[a, :n, 1] = sizes
        copies[a, : n - 1, 2] = offsets[1:]
        copies[a, : n - 1, 3] = sizes[1:]
        axis_info[a] = (ax.lo, 1.0 / (ax.hi - ax.lo), s[1] ** 2, 0.5 / np.log2(ax.ratio))
        ladder[a] = (1.0 / (float(ax.ratio) ** 2 - 1.0), n - 2)
    nx, ny = atlas_size
    return {
        "mp_table_texel": (1.0 / nx, 1.0 / ny),
        "mp_table_axis": axis_info,
        "mp_table_ladder": ladder,
        "mp_table_copy": copies.reshape(-1, 4),
    }


def upload_color_table(ctx, table, table_dtype: str = "f2"):
    """The :class:`ColorTable` atlas as stored on the CPU, as an RGBA texture (alpha 1),
    CLAMP_TO_EDGE, LINEAR; returns the texture, its GPU bytes and its
    :func:`table_uniforms`."""
    import moderngl

    atlas = table.atlas if table.ndim == 2 else table.atlas[None]   # (Ny, Nx, 3)
    ny, nx = atlas.shape[:2]
    rgba = np.concatenate([atlas, np.ones((ny, nx, 1), atlas.dtype)], axis=-1)
    data = _encode(rgba, table_dtype)
    tex = ctx.texture((nx, ny), 4, data.tobytes(), dtype=_MGL_DTYPE[table_dtype])
    tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
    tex.repeat_x = False
    tex.repeat_y = False
    return tex, int(data.nbytes), table_uniforms(table.axes, (nx, ny))


def pattern_uniforms(mean, side: int, tile_scale: float, seed: int) -> dict:
    """The uniforms of a pattern that need no GPU: the field and its tiling, the correlated
    filter's rule, the sampler units, and the identity storage transform of float moment
    textures (:class:`GPUPattern` overrides it for RGBA8). The colour table's come from
    :func:`table_uniforms`.

    Parameters
    ----------
    mean : (k,) float
        The field's mean (:attr:`MomentPyramid.mean`), k = 1 or 2.
    side : int
        Example side in texels.
    tile_scale : float
    seed : int
        The tiling seed (hashed by :func:`seed_mix`).
    """
    return {
        "mp_moment_scale": (1.0, 1.0, 1.0, 1.0),
        "mp_moment_bias": (0.0, 0.0, 0.0, 0.0),
        "mp_cov_scale_bias": (1.0, 0.0),
        "mp_field_mean": _vec(mean, 2),
        "mp_side": float(side),
        "mp_tile_scale": float(tile_scale),
        "mp_seed_mix": seed_mix(seed),
        # (z_i, w_i) of the correlated filter's rule (programs built with MP_CORRELATED).
        "mp_corr_node": np.stack(node_rule(CORR_NODES, CORR_RULE), -1).astype(np.float32),
        "mp_moments": 0,
        "mp_covariance": 1,
        "mp_table": 2,
    }


class GPUPattern:
    """A :class:`Pattern`'s data on the GPU.

    Parameters
    ----------
    pattern : Pattern
        k = 1 (1D colour map) or k = 2 (2D) noises.
    ctx : moderngl.Context, optional
        Default: :func:`default_context`.
    moment_dtype : {"f4", "f2", "u1"}
        Storage of the moment pyramid (and the covariance pyramid).
    table_dtype : {"f2", "f4"}
        Storage of the colour-table atlas.

    Attributes
    ----------
    moments : moderngl.Texture
        k = 2: RGBA (E1, E2, V1, V2); k = 1: RG (E, V) — centred examples, or the raw
        (E, M) of a raw-form pyramid; all levels of :attr:`MomentPyramid.chain`.
    covariance : moderngl.Texture or None
        k = 2: R (C12), same levels; read only by programs built with MP_COVARIANCE.
    table : moderngl.Texture
        The :class:`ColorTable` atlas as stored on the CPU, RGBA (alpha 1), CLAMP, LINEAR.
    nbytes : dict
        GPU bytes of ``moments``, ``covariance`` and ``table`` (texel data as stored).
    uniforms : dict
        Every uniform the library reads from the pattern.
    defines : dict
        The pattern's compile-time switches (``MP_K``, ``MP_RAW_MOMENTS``, ``MP_MOMENT_AFFINE``).
    """

    #: Colour filters its programs implement (correlated: shaders/correlated.glsl).
    colour_filters = ("diagonal", "correlated")

    def __init__(self, pattern, ctx=None, *, moment_dtype: str = "f4", table_dtype: str = "f2"):
        import moderngl

        if moment_dtype not in MOMENT_DTYPES:
            raise MicropatternsError(f"moment_dtype {moment_dtype!r} is unknown: use f4, f2 or u1")
        if table_dtype not in TABLE_DTYPES:
            raise MicropatternsError(f"table_dtype {table_dtype!r} is unknown: use f2 or f4")
        self.pattern = pattern
        self.ctx = ctx if ctx is not None else default_context()
        self.moment_dtype = moment_dtype
        self.table_dtype = table_dtype
        field = pattern.field
        pyr = field.pyramid
        k = pyr.k
        if k not in (1, 2):
            raise MicropatternsError(f"the GPU backend renders 1 or 2 noises, not {k}")
        self.k = k
        chain = pyr.chain
        levels = [chain.level(lv) for lv in range(chain.levels)]
        main = [lv[..., : 2 * k] for lv in levels]                 # (E.., V..)
        uniforms = pattern_uniforms(pyr.mean, pyr.side, field.tile_scale, field.seed)
        if moment_dtype == "u1":
            scale, bias = _affine(main)
        else:
            scale, bias = np.ones(2 * k), np.zeros(2 * k)
        self.moments, nb_m = upload_mip_chain(self.ctx, main, moment_dtype, scale, bias)
        if k == 2:
            uniforms["mp_moment_scale"] = _vec(scale, 4, 1.0)
            uniforms["mp_moment_bias"] = _vec(bias, 4, 0.0)
        else:
            uniforms["mp_moment_scale"] = (float(scale[0]), float(scale[1]), 1.0, 1.0)
            uniforms["mp_moment_bias"] = (float(bias[0]), float(bias[1]), 0.0, 0.0)
        self.covariance = None
        nb_c = 0
        uniforms["mp_cov_scale_bias"] = (1.0, 0.0)
        if k == 2:
            cov = [lv[..., 2 * k : 2 * k + 1] for lv in levels]
            cs, cb = _affine(cov) if moment_dtype == "u1" else (np.ones(1), np.zeros(1))
            self.covariance, nb_c = upload_mip_chain(self.ctx, cov, moment_dtype, cs, cb)
            uniforms["mp_cov_scale_bias"] = (float(cs[0]), float(cb[0]))
        self.table, nb_t, tu = upload_color_table(self.ctx, pattern.table, table_dtype)
        uniforms.update(tu)
        self.uniforms = uniforms
        self.nbytes = {"moments": nb_m, "covariance": nb_c, "table": nb_t}
        self.defines = pattern_defines(k, raw=pyr.form == "raw", affine=moment_dtype == "u1")

    def bind(self, program) -> None:
        """Set the pattern's uniforms present in ``program`` and bind its textures."""
        set_uniforms(program, self.uniforms)
        self.moments.use(0)
        if self.covariance is not None:
            self.covariance.use(1)
        self.table.use(2)

    def release(self) -> None:
        for t in (self.moments, self.covariance, self.table):
            if t is not None:
                t.release()


def set_uniforms(program, values: dict) -> None:
    """Write ``values`` into the uniforms of ``program`` that exist (the compiler drops the
    unused ones); arrays as numpy arrays, scalars and tuples as they are."""
    for name, v in values.items():
        u = program.get(name, None)
        if u is None:
            continue
        if isinstance(v, np.ndarray):
            # The compiler may shorten an array to the elements the program can reach.
            dt = np.int32 if v.dtype.kind in "iu" else np.float32
            a = np.ascontiguousarray(v, dtype=dt).reshape(-1, u.dimension)[: max(1, u.array_length)]
            u.write(a.tobytes())
        else:
            u.value = v


def view_uniforms(view) -> dict:
    """``view.uniforms()`` under the names ``shaders/scene.glsl`` declares."""
    return {VIEW_UNIFORM_NAMES.get(k, k): v for k, v in view.uniforms().items()}


class GPURenderer:
    """Renders views of a :class:`GPUPattern` (see :mod:`micropatterns.render` for the
    conventions: linear RGB, rows top to bottom, sky = :data:`micropatterns.render.SKY`)."""

    def __init__(self, gpu_pattern: GPUPattern, *, target: str = "gl330"):
        if target not in PRELUDES:
            raise MicropatternsError(f"unknown shader target {target!r}: use gl330 or es300")
        self.gpu = gpu_pattern
        self.ctx = gpu_pattern.ctx
        self.target = target
        self._programs: dict = {}
        self._fbo = None
        self._fbo_size = None

    def release(self) -> None:
        """Free the programs, the render target and the pattern's textures."""
        for prog, vao in self._programs.values():
            vao.release()
            prog.release()
        self._programs.clear()
        if self._fbo is not None:
            for t in self._fbo.color_attachments:
                t.release()
            self._fbo.release()
            self._fbo = self._fbo_size = None
        self.gpu.release()

    @property
    def renderer(self) -> str:
        """GL_RENDERER of the context (e.g. ``llvmpipe (LLVM 15.0.6, 256 bits)``)."""
        return str(self.ctx.info["GL_RENDERER"])

    # ---------------------------------------------------------------- programs
    def program(self, mode: int, *, mixture: bool = True, covariance: bool = False,
                screen_derivatives: bool = False, correlated: bool = False):
        """The (cached) program and its empty vertex array for an ``MP_MODE``
        (``correlated``: the full-covariance colour filter, which reads the covariance)."""
        covariance = bool(covariance or correlated)
        key = (int(mode), bool(mixture), covariance, bool(screen_derivatives), bool(correlated))
        if key not in self._programs:
            defines = dict(self.gpu.defines, MP_MODE=int(mode), MP_MIXTURE=int(bool(mixture)),
                           MP_COVARIANCE=int(covariance), MP_CORRELATED=int(bool(correlated)),
                           MP_SCREEN_DERIVATIVES=int(bool(screen_derivatives)))
            # A data object may bring its own fragment stage (gabor.GaborGPU: phasor.frag).
            frag = getattr(self.gpu, "fragment", "plane.frag")
            prog = build_program(self.ctx, frag, "quad.vert", target=self.target, defines=defines)
            self._programs[key] = (prog, self.ctx.vertex_array(prog, []))
        return self._programs[key]

    def _target(self, width: int, height: int):
        if self._fbo_size != (width, height):
            if self._fbo is not None:
                for t in self._fbo.color_attachments:
                    t.release()
                self._fbo.release()
            tex = self.ctx.texture((width, height), 4, dtype="f4")
            self._fbo = self.ctx.framebuffer(color_attachments=[tex])
            self._fbo_size = (width, height)
        return self._fbo

    def _settings(self, probes, max_aniso):
        pat = self.gpu.pattern
        return check_probes(pat.probes if probes is None else probes,
                            pat.max_aniso if max_aniso is None else max_aniso)

    def _frame(self, view, mode: int, *, probes=None, max_aniso=None, mixture=True, spp=256, seed=0,
               covariance=False, screen_derivatives=False, colour_filter=None):
        """Everything for one frame: returns ``draw()`` (renders into the target)."""
        import moderngl

        probes, max_aniso = self._settings(probes, max_aniso)
        if mode not in getattr(self.gpu, "modes", range(6)):
            raise MicropatternsError(
                f"this pattern's GPU program has no {('unfiltered', 'naive', 'filtered', 'reference')[mode] if mode < 4 else mode} "
                "mode: render it with backend='cpu'"
            )
        filters = getattr(self.gpu, "colour_filters", ("diagonal",))
        name = check_filter(getattr(self.gpu.pattern, "colour_filter", "diagonal")
                            if colour_filter is None else colour_filter)
        if mode == 2 and name not in filters:
            raise MicropatternsError(
                f"this pattern's GPU program has no {name} colour filter: "
                f"use {' or '.join(filters)}, or render with backend='cpu'"
            )
        # A 1D map has no cross term: its correlated filter is the diagonal one.
        correlated = mode == 2 and name == "correlated" and self.gpu.k == 2
        prog, vao = self.program(mode, mixture=mixture, covariance=covariance,
                                 screen_derivatives=screen_derivatives, correlated=correlated)
        width, height = int(view.width), int(view.height)
        fbo = self._target(width, height)
        passes = [(0, 0)]
        n = 1
        if mode == 3:
            n = max(1, int(round(np.sqrt(spp))))
            if n * n > MAX_REFERENCE_SPP:
                raise MicropatternsError(
                    f"spp {spp} is too many for the GPU reference: at most {MAX_REFERENCE_SPP} samples per pixel"
                )
            passes = [(a, min(REFERENCE_PASS, n * n - a)) for a in range(0, n * n, REFERENCE_PASS)]
        ctx = self.ctx
        gp = self.gpu

        def draw(tick=None):
            fbo.use()
            ctx.viewport = (0, 0, width, height)
            gp.bind(prog)
            set_uniforms(prog, view_uniforms(view))
            set_uniforms(prog, {"mp_sky": tuple(float(c) for c in SKY), "mp_probes": probes,
                                "mp_max_aniso": max_aniso})
            if mode != 3:
                ctx.disable(moderngl.BLEND)
                vao.render(moderngl.TRIANGLES, vertices=3)
                if tick is not None:
                    ctx.finish()
                    tick(1)
                return
            fbo.clear(0.0, 0.0, 0.0, 0.0)
            ctx.enable(moderngl.BLEND)
            ctx.blend_func = (moderngl.ONE, moderngl.ONE)
            ctx.blend_equation = moderngl.FUNC_ADD
            set_uniforms(prog, {"mp_ref_n": n, "mp_ref_seed": seed_mix(seed)})
            for first, count in passes:
                set_uniforms(prog, {"mp_ref_first": first, "mp_ref_count": count})
                vao.render(moderngl.TRIANGLES, vertices=3)
                if tick is not None:
                    ctx.finish()   # a bar ticks when the pass is drawn, not when it is queued
                    tick(1)
            ctx.disable(moderngl.BLEND)

        draw.passes = len(passes)
        return draw, fbo, width, height

    @staticmethod
    def _read(fbo, width: int, height: int) -> np.ndarray:
        a = np.frombuffer(fbo.read(components=4, dtype="f4"), dtype=np.float32)
        return a.reshape(height, width, 4)[::-1]      # GL rows bottom-up -> image rows top-down

    # ---------------------------------------------------------------- public
    def render(self, view, mode, *, probes: int | None = None, max_aniso: int | None = None,
               mixture: bool = True, spp: int = 256, seed: int = 0,
               screen_derivatives: bool = False, colour_filter: str | None = None,
               progress=None) -> np.ndarray:
        """Render ``view`` (PerspectiveView or SweepView): ``(H, W, 3)`` float32 linear RGB.

        ``mode``: unfiltered, naive, filtered (ours) or reference (or 0–3). ``probes`` and
        ``max_aniso`` default to the pattern's; ``mixture`` picks the filtered variant;
        ``spp`` (≤ 1024, rounded to n²) and ``seed`` drive the reference, which runs in
        passes of ≤ 64 strata summed by additive blending. ``screen_derivatives`` uses
        dFdx/dFdy of uv instead of the view's analytic derivatives (GPU only: what a user's
        own scene would have; not identical to the CPU's footprints). ``colour_filter``
        (``"diagonal"`` or ``"correlated"``) defaults to the pattern's. ``progress`` (a
        :func:`micropatterns.progress.progress` bar) grows by the frame's passes and ticks
        as each is drawn.
        """
        from .progress import add_work

        draw, fbo, w, h = self._frame(view, mode_id(mode), probes=probes, max_aniso=max_aniso,
                                      mixture=mixture, spp=spp, seed=seed,
                                      screen_derivatives=screen_derivatives, colour_filter=colour_filter)
        add_work(progress, draw.passes)
        draw(None if progress is None else progress.update)
        return np.ascontiguousarray(self._read(fbo, w, h)[..., :3])

    def moments(self, view, *, probes: int | None = None, max_aniso: int | None = None,
                covariance: bool = False):
        """Debug path: the estimated footprint moments per pixel (Pattern's
        ``field.moments``): mean ``(H, W, k)``, variance ``(H, W, k)`` and, when
        ``covariance`` (k = 2), the covariance ``(H, W)``. Sky pixels hold garbage."""
        k = self.gpu.k
        draw, fbo, w, h = self._frame(view, 4, probes=probes, max_aniso=max_aniso)
        draw()
        a = self._read(fbo, w, h)
        mean, var = a[..., :k].copy(), a[..., 2:2 + k].copy()
        if not covariance or k < 2:
            return mean, var, None
        draw, fbo, w, h = self._frame(view, 5, probes=probes, max_aniso=max_aniso, covariance=True)
        draw()
        return mean, var, self._read(fbo, w, h)[..., 0].copy()

    def frame_timer(self, view, mode, *, probes: int | None = None, max_aniso: int | None = None,
                    mixture: bool = True, spp: int = 256, seed: int = 0,
                    colour_filter: str | None = None):
        """A function that draws one frame of ``view`` and returns its milliseconds (draw +
        ``ctx.finish()`` + readback: llvmpipe may skip a draw nobody reads). Benchmarks
        interleave the timers of the settings they compare, so that a slow spell of a
        shared machine hits them all alike."""
        draw, fbo, w, h = self._frame(view, mode_id(mode), probes=probes, max_aniso=max_aniso,
                                      mixture=mixture, spp=spp, seed=seed, colour_filter=colour_filter)

        def timed() -> float:
            t0 = time.perf_counter()
            draw()
            self.ctx.finish()
            fbo.read(components=4, dtype="f4")
            return (time.perf_counter() - t0) * 1000.0
        return timed

    def time_frames(self, view, mode, *, frames: int = 20, warmup: int = 3, **kw) -> list[float]:
        """Milliseconds per frame of ``frames`` frames after ``warmup`` untimed ones
        (:meth:`frame_timer`; ``kw`` as there)."""
        timed = self.frame_timer(view, mode, **kw)
        for _ in range(int(warmup)):
            timed()
        return [timed() for _ in range(int(frames))]
