"""What a bake holds and how its texels are stored: :class:`BakeSettings` and the encodings.

A bake's textures are stored in one of three texel encodings:

* ``float32`` / ``float16`` — little-endian IEEE floats, as uploaded (``R/RGBA32F``,
  ``R/RGBA16F``). ``float16`` may be rounded to fewer mantissa bits (``mantissa_bits``):
  still float16 to every reader, but the dropped bits are zero, which the compression below
  squeezes out (the ``--web`` bake's moments).
* ``srgb8`` — the colour table only: 8-bit sRGB-encoded RGB with alpha 255, uploaded as
  ``SRGB8_ALPHA8`` (``VK_FORMAT_R8G8B8A8_SRGB``): the GPU decodes to linear RGB before it
  filters, so the shader reads linear colours as from a float table, at 4 bytes a texel
  instead of 8.

and one compression per file:

* ``none`` — the texels as they are.
* ``zstd`` (KTX2 files only) — one Zstandard frame (RFC 8878) per level: KTX2
  supercompression scheme 2, the one three's ``KTX2Loader`` and libktx decode (three has no
  zlib, scheme 3).
* ``zlib`` — one zlib stream (RFC 1950) of the texels: what browsers inflate natively
  (``DecompressionStream("deflate")``). KTX2 files of older bakes used it (scheme 3): they
  are still read.
* ``shuffle-zlib`` (``.bin`` files only) — the texel bytes regrouped into byte planes
  (plane ``p`` = byte ``b`` of channel ``c``, ``p = b * channels + c``, each plane holding
  that byte of every texel in file order), then zlib. The exponent bytes of floats repeat
  far more than the mantissa bytes, so planes compress about a third better.

The ``.bin`` files stay zlib: browsers have no native Zstandard decoder, and deflate already
takes the zero variances of level 0 and the smooth table to almost nothing (measured:
docs/engine.md).
"""

from __future__ import annotations

import hashlib
import zlib
from dataclasses import dataclass, replace

import numpy as np
import zstandard

from ..core.colorfilter import DEFAULT_FIRST, DEFAULT_KEEP
from ..core.colormap import linear_to_srgb, srgb_to_linear
from ..errors import MicropatternsError

#: Texel encodings -> bytes per channel.
TEXELS = {"float32": 4, "float16": 2, "srgb8": 1}
#: Storage of the moment (and covariance) pyramids.
MOMENT_TEXELS = ("float16", "float32")
#: Storage of the colour table.
TABLE_TEXELS = ("srgb8", "float16", "float32")
#: Compressions of a file, and where each is allowed.
COMPRESSIONS = ("none", "zlib", "shuffle-zlib", "zstd")
#: Files a bake can hold its textures in: KTX2 (engines with a KTX loader), one .bin file per
#: level (WebGL, the viewer) and DDS with a DX10 header (Unity, Unreal).
FORMATS = ("ktx2", "bin", "dds")
#: When a bake holds the covariance pyramid.
COVARIANCE = ("auto", "always")
#: zlib level: 6 (zlib's default); 9 takes seconds on level 0's zero variances for < 1 % less.
ZLIB_LEVEL = 6
#: Zstandard level: 9. On camo's KTX2 textures (1024² examples) 7.39 MB in 2.5 s, against zlib
#: level 6's 8.01 MB in 3.9 s; level 19 saves 0.25 MB more for 38 s.
ZSTD_LEVEL = 9


#: The ranges of ``table_first`` (σ of the first blurred copy, map texels) and ``table_keep``
#: (texels kept per σ): a first σ of 1e-300 made a ladder of a thousand full-size copies
#: (4.4 GB); past these the table gains nothing a σ ladder can show.
TABLE_FIRST_RANGE = (0.25, 64.0)
TABLE_KEEP_RANGE = (0.5, 16.0)


@dataclass(frozen=True)
class BakeSettings:
    """What a bake holds, validated.

    Parameters
    ----------
    formats : tuple of {"ktx2", "bin", "dds"}
        The files of the textures: KTX2 (engines), one ``.bin`` file per level (WebGL, the
        example page, the three.js module, the viewer) and/or DDS (Unity, Unreal).
    moments : {"float16", "float32"}
        Storage of the moment and covariance pyramids.
    mantissa_bits : int
        Mantissa bits kept of float16 moments and covariance (1 to 10; 10 = lossless float16;
        a float16 table keeps all 10).
    table : {"srgb8", "float16", "float32"}
        Storage of the colour table.
    table_first, table_keep : float or None
        Rebuild the table with this first σ (in map texels) and ``keep``
        (:meth:`ColorTable.build`: a first σ of 1 instead of ½ drops one full-size copy per
        axis; copies blurred by σ keep about keep texels per σ); None for both: the pattern's
        own table (one None: that one's default).
    compress : bool
        Zstandard for KTX2 levels, byte planes + zlib for ``.bin`` files.
    covariance : {"auto", "always"}
        ``auto``: the covariance pyramid only when the colour filter is ``correlated`` (the
        only reader); ``always``: whenever there are two noises (the viewer toggles filters).
    gpu_build : bool
        Write the examples and the folded map instead of the pyramids and the table, which the
        pages build on the GPU (:mod:`micropatterns.export.gpu_inputs`); ``.bin`` files only.
    """

    formats: tuple = ("bin",)
    moments: str = "float16"
    mantissa_bits: int = 10
    table: str = "float16"
    table_first: float | None = 2.0
    table_keep: float | None = None
    compress: bool = True
    covariance: str = "auto"
    gpu_build: bool = False

    def __post_init__(self):
        formats = tuple(dict.fromkeys(self.formats))
        if not formats or any(f not in FORMATS for f in formats):
            raise MicropatternsError(f"bake formats {','.join(map(str, self.formats)) or '(none)'}: "
                                     f"use a comma-separated list of {', '.join(FORMATS)}")
        object.__setattr__(self, "formats", tuple(f for f in FORMATS if f in formats))
        if self.moments not in MOMENT_TEXELS:
            raise MicropatternsError(f"bake dtype {self.moments!r} is unknown: use float16 or float32")
        if self.table not in TABLE_TEXELS:
            raise MicropatternsError(f"colour table storage {self.table!r} is unknown: use {', '.join(TABLE_TEXELS)}")
        if not (isinstance(self.mantissa_bits, int) and 1 <= self.mantissa_bits <= 10):
            raise MicropatternsError(f"mantissa bits {self.mantissa_bits!r}: use an integer from 1 to 10")
        if self.mantissa_bits != 10 and self.moments != "float16":
            raise MicropatternsError("fewer mantissa bits apply to float16 moments only: drop them or use float16")
        for what, v, (lo, hi) in (("first sigma", self.table_first, TABLE_FIRST_RANGE),
                                  ("keep", self.table_keep, TABLE_KEEP_RANGE)):
            if v is not None and not (isinstance(v, (int, float)) and not isinstance(v, bool)
                                      and np.isfinite(v) and lo <= v <= hi):
                raise MicropatternsError(f"table {what} {v!r}: use a number from {lo:g} to {hi:g}")
        if self.covariance not in COVARIANCE:
            raise MicropatternsError(f"covariance {self.covariance!r}: use auto or always")
        if self.gpu_build and self.formats != ("bin",):
            other = ",".join(f for f in self.formats if f != "bin") or "bin"
            raise MicropatternsError(f"a GPU-build bake is for web pages and stores .bin files only: "
                                     f"drop --formats {other} (or --gpu-build)")

    def with_(self, **kw) -> "BakeSettings":
        return replace(self, **kw)

    def with_dtype(self, dtype: str) -> "BakeSettings":
        """These settings with every float texture in ``dtype`` (the pyramids, and the table
        unless it is sRGB8); float32 keeps every mantissa bit."""
        if dtype not in MOMENT_TEXELS:
            raise MicropatternsError(f"bake dtype {dtype!r} is unknown: use float16 or float32")
        return self.with_(moments=dtype, table=self.table if self.table == "srgb8" else dtype,
                          mantissa_bits=self.mantissa_bits if dtype == "float16" else 10)

    def own_table(self) -> bool:
        """Whether the bake stores the pattern's own table (else one rebuilt smaller)."""
        return self.table_first is None and self.table_keep is None

    def build_table(self, pattern):
        """The table this bake stores for ``pattern``."""
        if self.own_table():
            return pattern.table
        return pattern.build_table(pattern.table_ratio,
                                   DEFAULT_KEEP if self.table_keep is None else float(self.table_keep),
                                   DEFAULT_FIRST if self.table_first is None else float(self.table_first))

    def compression(self, fmt: str) -> str:
        """The compression of files of format ``fmt``."""
        if not self.compress or fmt == "dds":   # DDS has no supercompression: engines import it raw
            return "none"
        return "zstd" if fmt == "ktx2" else "shuffle-zlib"

    def record(self) -> dict:
        """The manifest's ``encodings`` block."""
        return {"formats": list(self.formats), "moments": self.moments, "mantissa_bits": self.mantissa_bits,
                "table": self.table, "table_first": self.table_first, "table_keep": self.table_keep,
                "compression": {f: self.compression(f) for f in self.formats}, "covariance": self.covariance,
                # Only where set: every other bake's manifest stays as it was.
                **({"gpu_build": True} if self.gpu_build else {})}


#: The default bake: .bin files, float16 moments, a float16 table whose first blurred copy has
#: σ = 2 map texels (two full-size copies per axis instead of four), compressed.
DEFAULT = BakeSettings()
#: ``--web``: the smallest download: float16 moments rounded to 6 mantissa bits (an sRGB8 table
#: would save 0.1 MB more of the download for a larger error than the rounding's).
WEB = BakeSettings(mantissa_bits=6)
#: ``--full``: everything, lossless as the pattern holds it (the bake of version 4).
#: Its files are KTX2 and .bin: a DDS file holds the KTX2 one's texels for the engines without a
#: KTX loader (``--formats ktx2,bin,dds`` adds it).
FULL = BakeSettings(formats=("ktx2", "bin"), table="float16", table_first=None, compress=False, covariance="always")


# ------------------------------------------------------------------------------ texels

def sha256_hex(data: bytes) -> str:
    """The digest of a file's (or stored texels') bytes as the manifest records it (and load
    checks it)."""
    return hashlib.sha256(data).hexdigest()


#: What a GPU decodes each sRGB8 value to (the sRGB EOTF, float32).
SRGB8_DECODE = srgb_to_linear(np.arange(256) / 255.0).astype(np.float32)


def _finite(e: np.ndarray) -> bool:
    """Whether every value of ``e`` (contiguous float16 or float32) is finite; float16 by its
    bits, an exponent field below all ones (``np.isfinite`` on float16 took 6 ms a million
    values here, the bits' maximum 0.2 ms: a tenth of a 512² noise edit's re-bake)."""
    if e.dtype.itemsize == 2:
        return e.size == 0 or int((e.view("<u2") & 0x7FFF).max()) < 0x7C00
    return bool(np.all(np.isfinite(e)))


def encode_texels(name: str, a: np.ndarray, texel: str, mantissa_bits: int = 10) -> np.ndarray:
    """``a`` (float32, ``(h, w, c)``) in the storage of ``texel``, C order, little-endian.

    Raises
    ------
    MicropatternsError
        Values beyond the float16 range (or non-finite ones).
    """
    if texel == "srgb8":
        if not np.all(np.isfinite(a)):
            raise MicropatternsError(f"{name} holds non-finite colours: bake again")
        rgb = np.rint(linear_to_srgb(a[..., :3]) * 255.0).astype(np.uint8)
        return np.ascontiguousarray(np.concatenate([rgb, np.full(rgb.shape[:-1] + (1,), 255, np.uint8)], axis=-1))
    le = {"float16": "<f2", "float32": "<f4"}[texel]
    with np.errstate(over="ignore", invalid="ignore"):
        e = np.ascontiguousarray(a, dtype=le)
    if not _finite(e):
        fix = ("bake with --dtype float32" if texel == "float16" else
               "rescale the noise examples to a smaller range, or let them be Gaussianised (drop --no-gaussianize)")
        with np.errstate(invalid="ignore"):
            top = float(np.nanmax(np.abs(a))) if np.any(~np.isnan(a)) else float("nan")
        raise MicropatternsError(f"{name} holds values beyond the {texel} range (|x| up to {top:.6g}): {fix}")
    if texel == "float16" and mantissa_bits < 10:
        # Round to nearest on the bit pattern: a carry into the exponent is the next float up.
        drop = 10 - mantissa_bits
        bits = e.view("<u2").astype(np.uint32)
        bits = ((bits + (1 << (drop - 1))) >> drop) << drop
        mag = bits & 0x7FFF
        bits = np.where(mag >= 0x7C00, (bits & 0x8000) | 0x7BFF >> drop << drop, bits)  # never round to inf
        e = bits.astype("<u2").view("<f2")
    return e


def mip_chain(container: str, levels, texel: str, formats: dict) -> tuple[list, int]:
    """``levels`` (level 0 first, each half the previous one, rounded down, at least 1) as
    arrays, checked for a texture file of ``container`` (``KTX2``, ``DDS``) whose ``formats``
    are keyed by (texel encoding, channels); and the channels.

    Raises
    ------
    MicropatternsError
        An unknown encoding, no level, a channel count or a level shape the file cannot hold.
    """
    if texel not in TEXELS:
        raise MicropatternsError(f"{container} texel encoding {texel!r} is unknown: use {', '.join(TEXELS)}")
    if not levels:
        raise MicropatternsError(f"a {container} texture needs at least one level")
    arrays = [np.asarray(a) for a in levels]
    h0, w0 = arrays[0].shape[:2]
    c = arrays[0].shape[-1] if arrays[0].ndim == 3 else 1
    if (texel, c) not in formats:
        raise MicropatternsError(f"{container} textures of {c} channels are not written: use 1 or 4")
    for lv, a in enumerate(arrays):
        want = (max(1, h0 >> lv), max(1, w0 >> lv), c)
        if a.reshape(a.shape[:2] + (-1,)).shape != want:
            raise MicropatternsError(f"{container} level {lv} has shape {a.shape}: expected {want}")
    return arrays, c


def decode_texels(raw: bytes, texel: str, shape) -> np.ndarray:
    """Float32 texels of ``shape`` from stored bytes (sRGB8: linear RGB, alpha 1)."""
    if texel == "srgb8":
        return SRGB8_DECODE[np.frombuffer(raw, np.uint8).reshape(shape)].copy()
    le = {"float16": "<f2", "float32": "<f4"}[texel]
    return np.frombuffer(raw, le).reshape(shape).astype(np.float32)


def stored_size(shape, texel: str) -> int:
    """Bytes of ``shape`` texels as stored (and as uploaded)."""
    return int(np.prod(shape)) * TEXELS[texel]


# ------------------------------------------------------------------------------ compression

def compress(raw: bytes, scheme: str, item: int = 1, channels: int = 1) -> bytes:
    """``raw`` compressed with ``scheme`` (``item`` bytes per channel, ``channels`` per texel)."""
    if scheme == "none":
        return bytes(raw)
    if scheme == "shuffle-zlib":
        raw = np.frombuffer(raw, np.uint8).reshape(-1, channels, item).transpose(2, 1, 0).tobytes()
    elif scheme == "zstd":
        # One thread and the frame's content size written: the same bytes on every machine.
        return zstandard.ZstdCompressor(level=ZSTD_LEVEL, write_content_size=True, threads=0).compress(raw)
    elif scheme != "zlib":
        raise MicropatternsError(f"compression {scheme!r} is unknown: use {', '.join(COMPRESSIONS)}")
    return zlib.compress(raw, ZLIB_LEVEL)


def decompress(data: bytes, scheme: str, item: int = 1, channels: int = 1, size: int | None = None) -> bytes:
    """The stored texel bytes of ``data`` (inverse of :func:`compress`).

    Raises
    ------
    MicropatternsError
        An unknown scheme, a corrupt stream, or (``size`` given) a stream of another length.
    """
    if scheme == "none":
        out = bytes(data)
    elif scheme in ("zlib", "shuffle-zlib"):
        try:
            out = zlib.decompress(data)
        except zlib.error as e:
            raise MicropatternsError(f"a {scheme} stream is corrupt ({e}): bake again") from None
        if scheme == "shuffle-zlib" and len(out) % (item * channels) == 0:
            out = np.frombuffer(out, np.uint8).reshape(item, channels, -1).transpose(2, 1, 0).tobytes()
    elif scheme == "zstd":
        try:
            # max_output_size bounds a frame without a content size (written by another tool).
            out = zstandard.ZstdDecompressor().decompress(data, max_output_size=size or 0)
        except zstandard.ZstdError as e:
            raise MicropatternsError(f"a zstd stream is corrupt ({e}): bake again") from None
    else:
        raise MicropatternsError(f"compression {scheme!r} is unknown: use {', '.join(COMPRESSIONS)}")
    if size is not None and len(out) != size:
        raise MicropatternsError(f"a {scheme} stream holds {len(out)} bytes, expected {size}: bake again")
    return out
