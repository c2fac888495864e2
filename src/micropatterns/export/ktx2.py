"""The KTX 2.0 container, byte-for-byte deterministic."""

from __future__ import annotations

import math
import struct

import numpy as np

from .. import __version__
from ..errors import MicropatternsError

DTYPES = ("float16", "float32")

#: (dtype, channels) -> (VkFormat number, name).
VK_FORMATS = {
    ("float32", 4): (109, "VK_FORMAT_R32G32B32A32_SFLOAT"),
    ("float16", 4): (97, "VK_FORMAT_R16G16B16A16_SFLOAT"),
    ("float32", 1): (100, "VK_FORMAT_R32_SFLOAT"),
    ("float16", 1): (76, "VK_FORMAT_R16_SFLOAT"),
}
_LE = {"float16": "<f2", "float32": "<f4"}

_KTX2_ID = b"\xabKTX 20\xbb\r\n\x1a\n"
# Khronos data format descriptor constants (khr_df.h).
_DF_MODEL_RGBSDA = 1
_DF_PRIMARIES_UNSPECIFIED = 0
_DF_PRIMARIES_BT709 = 1
_DF_TRANSFER_LINEAR = 1
_DF_VERSION = 2
_DF_SAMPLE_FLOAT = 0x80
_DF_SAMPLE_SIGNED = 0x40
_DF_CHANNEL_ALPHA = 15
_F32_MINUS_ONE = 0xBF800000
_F32_ONE = 0x3F800000


def _check_dtype(dtype: str) -> str:
    if dtype not in DTYPES:
        raise MicropatternsError(f"bake dtype {dtype!r} is unknown: use float16 or float32")
    return dtype


def _encode(name: str, a: np.ndarray, dtype: str) -> bytes:
    """Little-endian, C-order bytes of ``a`` in ``dtype``; float16 overflow is an error."""
    with np.errstate(over="ignore", invalid="ignore"):
        e = np.ascontiguousarray(a, dtype=_LE[dtype])
    if not np.all(np.isfinite(e)):
        # The fix depends on the storage already in use: float32 is the widest a bake has.
        fix = ("bake with --dtype float32" if dtype == "float16" else
               "rescale the noise examples to a smaller range, or let them be Gaussianised (drop --no-gaussianize)")
        with np.errstate(invalid="ignore"):
            top = float(np.nanmax(np.abs(a))) if np.any(~np.isnan(a)) else float("nan")
        raise MicropatternsError(f"{name} holds values beyond the {dtype} range (|x| up to {top:.6g}): {fix}")
    return e.tobytes()


def _version() -> str:
    return str(__version__)


# ------------------------------------------------------------------------------ KTX2

def _align(n: int, a: int) -> int:
    return (n + a - 1) // a * a


def _dfd(channels: int, channel_bytes: int, primaries: int) -> bytes:
    """Basic data format descriptor of an unpacked little-endian SFLOAT format."""
    block_size = 24 + 16 * channels
    words = [
        0,  # vendorId KHRONOS (0) | descriptorType BASICFORMAT (0) << 17
        _DF_VERSION | (block_size << 16),
        _DF_MODEL_RGBSDA | (primaries << 8) | (_DF_TRANSFER_LINEAR << 16),  # flags 0: straight alpha
        0,  # texel block 1x1x1x1 (stored as dimension - 1)
        channels * channel_bytes,  # bytesPlane0; planes 1..3 = 0
        0,  # bytesPlane4..7
    ]
    for i in range(channels):
        cid = i if i < 3 else _DF_CHANNEL_ALPHA
        ctype = cid | _DF_SAMPLE_FLOAT | _DF_SAMPLE_SIGNED
        bits = 8 * channel_bytes
        words += [(i * bits) | ((bits - 1) << 16) | (ctype << 24), 0, _F32_MINUS_ONE, _F32_ONE]
    body = struct.pack(f"<{len(words)}I", *words)
    return struct.pack("<I", 4 + len(body)) + body


def _kvd(pairs: dict) -> bytes:
    """Key/value data, sorted by key bytes, each entry padded to 4 bytes."""
    out = bytearray()
    for key in sorted(pairs, key=lambda s: s.encode("utf-8")):
        value = pairs[key]
        v = value.encode("utf-8") + b"\x00" if isinstance(value, str) else bytes(value)
        kv = key.encode("utf-8") + b"\x00" + v
        out += struct.pack("<I", len(kv)) + kv + b"\x00" * (_align(len(kv), 4) - len(kv))
    return bytes(out)


def encode_ktx2(levels, dtype: str, *, colour: bool = False, metadata: dict | None = None) -> bytes:
    """A KTX 2.0 file holding one 2D texture with the given mip levels.

    Parameters
    ----------
    levels : list of (h, w, c) arrays
        Level 0 first, each level half the previous one (rounded down, at least 1);
        c = 1 or 4.
    dtype : {"float16", "float32"}
        ``VK_FORMAT_R16_SFLOAT``/``R16G16B16A16_SFLOAT`` or the 32-bit ones.
    colour : bool
        BT.709 primaries in the descriptor (linear RGB colours); otherwise unspecified
        (non-colour data). The transfer function is linear either way.
    metadata : dict of str -> str, optional
        Extra key/value pairs (keys must not start with ``KTX``/``ktx``).

    Returns
    -------
    bytes
        Identifier, header, level index, DFD, KVD (``KTXorientation`` ``ru``,
        ``KTXwriter`` and ``metadata``), then the level data from the smallest level to
        level 0, each aligned to lcm(texel size, 4). No supercompression.
    """
    _check_dtype(dtype)
    if not levels:
        raise MicropatternsError("a KTX2 texture needs at least one level")
    arrays = [np.asarray(a) for a in levels]
    h0, w0 = arrays[0].shape[:2]
    c = arrays[0].shape[-1] if arrays[0].ndim == 3 else 1
    if (dtype, c) not in VK_FORMATS:
        raise MicropatternsError(f"KTX2 textures of {c} channels are not written: use 1 or 4")
    vk, _ = VK_FORMATS[(dtype, c)]
    nbytes = 2 if dtype == "float16" else 4
    for lv, a in enumerate(arrays):
        want = (max(1, h0 >> lv), max(1, w0 >> lv), c)
        if a.reshape(a.shape[:2] + (-1,)).shape != want:
            raise MicropatternsError(f"KTX2 level {lv} has shape {a.shape}: expected {want}")
    kv = {"KTXorientation": "ru", "KTXwriter": f"micropatterns {_version()}"}
    for key, value in (metadata or {}).items():
        if key[:3].lower() == "ktx":
            raise MicropatternsError(f"KTX2 metadata key {key!r} is reserved: choose another name")
        kv[key] = value
    dfd = _dfd(c, nbytes, _DF_PRIMARIES_BT709 if colour else _DF_PRIMARIES_UNSPECIFIED)
    kvd = _kvd(kv)
    n = len(arrays)
    dfd_offset = len(_KTX2_ID) + 68 + 24 * n
    kvd_offset = dfd_offset + len(dfd)
    align = c * nbytes * 4 // math.gcd(c * nbytes, 4)
    pos = kvd_offset + len(kvd)
    data = [_encode(f"KTX2 level {lv}", a, dtype) for lv, a in enumerate(arrays)]
    offsets = [0] * n
    body = bytearray()
    for lv in range(n - 1, -1, -1):  # smallest level first in the file
        pad = _align(pos, align) - pos
        body += b"\x00" * pad
        pos += pad
        offsets[lv] = pos
        body += data[lv]
        pos += len(data[lv])
    header = struct.pack("<9I", vk, nbytes, w0, h0, 0, 0, 1, n, 0)
    index = struct.pack("<4I2Q", dfd_offset, len(dfd), kvd_offset, len(kvd), 0, 0)
    level_index = b"".join(struct.pack("<3Q", offsets[lv], len(data[lv]), len(data[lv])) for lv in range(n))
    return _KTX2_ID + header + index + level_index + dfd + kvd + bytes(body)
