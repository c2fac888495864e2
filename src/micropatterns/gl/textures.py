"""Texture uploads: the moment MIP chains and the colour table."""

from __future__ import annotations

import ctypes

import numpy as np

from ..errors import MicropatternsError
from .context import NO_CONTEXT, import_moderngl
from .uniforms import table_uniforms

MOMENT_DTYPES = ("f4", "f2", "u1")
TABLE_DTYPES = ("f2", "f4")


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
    moderngl = import_moderngl()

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


def upload_color_table(ctx, table, table_dtype: str = "f2"):
    """The :class:`ColorTable` atlas as stored on the CPU, as an RGBA texture (alpha 1),
    CLAMP_TO_EDGE, LINEAR; returns the texture, its GPU bytes and its
    :func:`table_uniforms`."""
    moderngl = import_moderngl()

    atlas = table.atlas if table.ndim == 2 else table.atlas[None]   # (Ny, Nx, 3)
    ny, nx = atlas.shape[:2]
    rgba = np.concatenate([atlas, np.ones((ny, nx, 1), atlas.dtype)], axis=-1)
    data = _encode(rgba, table_dtype)
    tex = ctx.texture((nx, ny), 4, data.tobytes(), dtype=_MGL_DTYPE[table_dtype])
    tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
    tex.repeat_x = False
    tex.repeat_y = False
    return tex, int(data.nbytes), table_uniforms(table.axes, (nx, ny))
