"""CPU stand-ins for the GPU's texture units.

The renderer samples textures in hardware; the reference path has to reproduce exactly the
same filtering, so these functions follow the OpenGL conventions: texel centres at
``(i + 0.5) / side``, bilinear weights from ``uv * side - 0.5``, ``REPEAT`` wrapping for
the noise pyramids and ``CLAMP_TO_EDGE`` for colour tables, and trilinear filtering as the
linear blend of the two bracketing levels.

A mip chain is stored flat, all levels one after the other, so that a batch of points at
different levels is fetched with one gather (the GPU does the same in its texture cache).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MipChain:
    """All levels of a square, power-of-two, wrapped texture in one flat array.

    Attributes
    ----------
    data : (T, C) float32
        Texels of every level, level 0 first, each level row-major (``y * side + x``).
    offset : (L + 1,) int64
        Index of the first texel of each level in ``data``.
    side : (L + 1,) int64
        Side of each level in texels: ``W >> l``.
    """

    data: np.ndarray
    offset: np.ndarray
    side: np.ndarray

    @property
    def levels(self) -> int:
        return len(self.side)

    @property
    def channels(self) -> int:
        return self.data.shape[1]

    def level(self, l: int) -> np.ndarray:
        """Level ``l`` as an ``(side, side, C)`` view."""
        s = int(self.side[l])
        o = int(self.offset[l])
        return self.data[o : o + s * s].reshape(s, s, -1)

    @classmethod
    def from_levels(cls, levels: list[np.ndarray]) -> "MipChain":
        """Pack ``[(W, W, C), (W/2, W/2, C), ...]`` into one chain."""
        sides = np.array([lv.shape[0] for lv in levels], dtype=np.int64)
        sizes = sides * sides
        offset = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
        # Filled level by level: a concatenation then a cast held the levels three times.
        data = np.empty((int(sizes.sum()), levels[0].shape[-1]), np.float32)
        for lv, o, n in zip(levels, offset, sizes):
            data[o:o + n] = lv.reshape(-1, lv.shape[-1])
        return cls(data, offset, sides)


def bilinear_taps(coord: np.ndarray, side, wrap: bool):
    """Integer texel indices and weights of a 1D linear fetch.

    Parameters
    ----------
    coord : (...) float
        Texture coordinate, 1 = one period (wrap) or the whole texture (clamp).
    side : int or (...) int
        Texels along this axis.
    wrap : bool
        ``REPEAT`` when true, ``CLAMP_TO_EDGE`` otherwise.

    Returns
    -------
    i0, i1 : (...) int64
        The two texels.
    f : (...) float
        Weight of ``i1`` (``1 - f`` goes to ``i0``).
    """
    x = coord * side - 0.5
    if not wrap:
        x = np.clip(x, 0.0, np.asarray(side) - 1.0)
    fl = np.floor(x)
    f = x - fl
    i0 = fl.astype(np.int64)
    if wrap:
        # side is a power of two, so the bit mask is the mod for negative indices too.
        mask = np.asarray(side) - 1
        i1 = (i0 + 1) & mask
        i0 = i0 & mask
    else:
        i1 = np.minimum(i0 + 1, np.asarray(side) - 1)
    return i0, i1, f


def fetch_bilinear(chain: MipChain, uv: np.ndarray, level) -> np.ndarray:
    """Bilinear, wrapped fetch of ``chain`` at integer ``level``.

    Parameters
    ----------
    uv : (..., 2) float
        Coordinates in texture periods.
    level : int or (...) int
        Mip level, already clamped to ``[0, L]``.

    Returns
    -------
    (..., C) float32
    """
    side = chain.side[level]
    off = chain.offset[level]
    x0, x1, fx = bilinear_taps(uv[..., 0], side, wrap=True)
    y0, y1, fy = bilinear_taps(uv[..., 1], side, wrap=True)
    row0 = off + y0 * side
    row1 = off + y1 * side
    d = chain.data
    fx = fx.astype(np.float32)[..., None]
    fy = fy.astype(np.float32)[..., None]
    # np.take is several times faster than fancy indexing for row gathers.
    t00, t01 = np.take(d, row0 + x0, axis=0), np.take(d, row0 + x1, axis=0)
    t10, t11 = np.take(d, row1 + x0, axis=0), np.take(d, row1 + x1, axis=0)
    top = t00 + (t01 - t00) * fx
    bot = t10 + (t11 - t10) * fx
    return top + (bot - top) * fy


def fetch_trilinear(chain: MipChain, uv: np.ndarray, lod) -> np.ndarray:
    """Trilinear fetch: linear blend between levels ``floor(lod)`` and ``floor(lod) + 1``.

    ``lod`` (scalar or ``(...)``) is clamped to ``[0, L]``; an integer lod costs one
    bilinear fetch, as it does on the GPU.
    """
    top = chain.levels - 1
    lod = np.clip(np.asarray(lod, dtype=np.float64), 0.0, top)
    l0 = np.floor(lod).astype(np.int64)
    t = lod - l0
    if not np.any(t > 0):
        return fetch_bilinear(chain, uv, l0)
    l1 = np.minimum(l0 + 1, top)
    a = fetch_bilinear(chain, uv, l0)
    b = fetch_bilinear(chain, uv, l1)
    t = np.broadcast_to(t, uv.shape[:-1]).astype(np.float32)[..., None]
    return a + (b - a) * t
