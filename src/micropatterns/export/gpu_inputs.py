"""The inputs of a bake whose textures the page builds on the GPU (``bake --gpu-build``).

Such a bake holds no moment, covariance or colour-table files: the example page, the three.js
module and the viewer build them at load with ``gpu-build.js`` (package data ``gpu_build/``)
from what only Python can make, written here:

* ``example_{a}.bin.zlib`` — example a in field units (Gaussianised: the rank transform is
  folded into the map), quantised to :data:`EXAMPLE_BITS` bits over its own ``[lo, hi]``
  (``x = lo + q (hi − lo) / (2^bits − 1)``), stored as the residual of the gradient predictor
  ``q − (left + up − up-left)`` (neighbours beyond the edges are 0; uint16, wrapping), byte
  planes, then zlib. Band-pass noise is smooth, so the residuals are small: camo's two 1024²
  examples take about 1.1 MB, where float16 would take 2.7 MB (docs/engine.md).
* ``colormap.bin.zlib`` — the folded map's linear RGB as float16, ``(ry, rx, 3)`` (a 1D map
  ``(1, rx, 3)``), byte planes, then zlib.

The bake describes the pattern of those stored values — :func:`gpu_build_pattern`: the
dequantised examples and the float16 map, the rest as given — so its manifest (the field's
mean and spread, the σ ladders) is that pattern's, and ``write_bake`` of it is the reference
the GPU build is tested against (tests/export/test_gpu_build.py).
"""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np

from ..core.colorfilter import DEFAULT_FIRST, DEFAULT_KEEP, ColorTable
from ..core.colormap import Colormap
from ..errors import MicropatternsError
from .encodings import compress, sha256_hex

#: Bits of each quantised example: a step of 1/4095 of its range, about 0.0016 of the noise's
#: standard deviation (the examples' PSNR against float64: about 83 dB).
EXAMPLE_BITS = 12
#: The textures such a bake leaves to the GPU build (never encoded: the manifest's files hold none).
BUILT = ("moments_l", "covariance_l", "colour_table")
#: The GPU build's entry module, written beside the manifest.
MODULE = "gpu-build.js"
#: Its inputs' fetching and decoding, a module of its own (it imports only the .bin reader), so
#: that a page can start them while :data:`MODULE` and its imports load.
INPUTS_MODULE = "gpu-inputs.js"


def quantise(example: np.ndarray, bits: int = EXAMPLE_BITS):
    """``(W, W)`` float -> (uint16 codes, lo, hi): codes ``0 .. 2^bits − 1`` over ``[lo, hi]``."""
    x = np.asarray(example, np.float64)
    lo, hi = float(x.min()), float(x.max())
    top = (1 << bits) - 1
    q = np.zeros(x.shape, np.uint16) if hi == lo else np.rint((x - lo) / (hi - lo) * top).astype(np.uint16)
    return q, lo, hi


def dequantise(q: np.ndarray, lo: float, hi: float, bits: int = EXAMPLE_BITS) -> np.ndarray:
    """The values the codes stand for, float64 (what the page computes, in the same order)."""
    return lo + q.astype(np.float64) * ((hi - lo) / ((1 << bits) - 1))


def residual(q: np.ndarray) -> np.ndarray:
    """The gradient predictor's residual of ``q``, uint16 (wrapping); 0 beyond the edges."""
    p = np.zeros((q.shape[0] + 1, q.shape[1] + 1), np.int64)
    p[1:, 1:] = q
    pred = p[1:, :-1] + p[:-1, 1:] - p[:-1, :-1]
    return ((q.astype(np.int64) - pred) & 0xFFFF).astype("<u2")


def gpu_build_pattern(pattern):
    """The pattern a ``--gpu-build`` bake of ``pattern`` describes — its examples quantised and
    its folded map in float16, as stored; the colour table rebuilt on the pattern's ladder ratio —
    and the examples' codes ``[(q, lo, hi), ...]``."""
    field = pattern.field
    codes = [quantise(e) for e in field.examples]
    ref = copy.copy(pattern)
    ref.field = replace(field, examples=np.stack([dequantise(*c) for c in codes]))
    fcm = pattern.field_cmap
    with np.errstate(over="ignore"):
        texels = fcm.texels.astype(np.float16)
    if not np.all(np.isfinite(texels)):
        raise MicropatternsError(f"colour map {fcm.name!r} holds colours beyond float16: give a map in [0, 1]")
    ref.field_cmap = Colormap(texels.astype(np.float64), fcm.domain, fcm.name, fcm.meta)
    if fcm is pattern.cmap:   # not folded: the map as given is the one the field reads
        ref.cmap = ref.field_cmap
    ref.table = ColorTable.build(ref.field_cmap, 2.0 * ref.field.std, float(pattern.table.axes[0].ratio),
                                 DEFAULT_KEEP, DEFAULT_FIRST)
    return ref, codes


def add_gpu_inputs(ref, codes, manifest: dict, encoded: dict) -> None:
    """Add the GPU build's inputs (``ref``, ``codes``: :func:`gpu_build_pattern`'s) to a bake
    whose ``manifest`` / ``encoded`` hold none of the textures named by :data:`BUILT` (the page
    builds those), recorded as the manifest's ``gpu_build`` block; ``encoded`` gets their bytes
    by the names of :func:`input_entries`."""
    block = {"module": MODULE, "inputs_module": INPUTS_MODULE, "examples": [], "colormap": None,
             "predictor": "gradient: q = r + left + up - up_left (mod 2^16), 0 beyond the edges",
             "values": "x = lo + q * (hi - lo) / (2^bits - 1), field units"}
    for a, (q, lo, hi) in enumerate(codes):
        name = f"example_{a}"
        data = residual(q).tobytes()
        encoded[name] = compress(data, "shuffle-zlib", 2, 1)
        block["examples"].append({"bin": f"{name}.bin.zlib", "shape": [int(q.shape[0]), int(q.shape[1]), 1],
                                  "dtype": "uint16", "compression": "shuffle-zlib", "bits": EXAMPLE_BITS,
                                  "lo": lo, "hi": hi, "sha256": sha256_hex(data), "bytes": len(encoded[name])})
    t = ref.field_cmap.texels.astype("<f2")
    t = t.reshape((1,) * (3 - t.ndim) + t.shape)
    data = np.ascontiguousarray(t).tobytes()
    encoded["colormap"] = compress(data, "shuffle-zlib", 2, 3)
    block["colormap"] = {"bin": "colormap.bin.zlib", "shape": [int(s) for s in t.shape], "dtype": "float16",
                         "compression": "shuffle-zlib", "sha256": sha256_hex(data), "bytes": len(encoded["colormap"])}
    manifest["gpu_build"] = block


def input_entries(manifest: dict) -> dict:
    """The GPU build's input files of a manifest by their names in ``encoded`` (none without
    a ``gpu_build`` block)."""
    block = manifest.get("gpu_build")
    if block is None:
        return {}
    return {**{f"example_{a}": e for a, e in enumerate(block["examples"])}, "colormap": block["colormap"]}
