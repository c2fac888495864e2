"""Tiling and blending (METHOD §2): the triangle grid, the vertex hash and the noise itself.

The plane is covered by a triangle grid; every vertex carries a hexagonal tile of the
example translated by a random offset, and at any point exactly three tiles overlap:

    N(u) = ē + Σ_{i=1..3} w_i(u) · (E0(u + o(v_i)) − ē),   w = b / ‖b‖₂

with b the barycentric coordinates of u in its triangle (the variance-preserving blend of
Heitz & Neyret 2018). All channels of a vector field share the same offsets, which is what
keeps their moment pyramids coherent (the paper's supplement §4).

The grid is the usual Heitz–Neyret one: ``uv`` is scaled by ``2√3 · tile_scale`` and skewed
by ``[[1, −1/√3], [0, 2/√3]]``, so triangles are equilateral with edge
``1 / (2√3 · tile_scale)`` example periods (0.289 periods at the default scale).

Offsets come from PCG2D (Jarzynski & Olano 2020) on the integer vertex id, so they are
exact at any distance from the origin (the sin-hash of the public shaders is not). The GLSL
library implements the same functions bit for bit (``shaders/hash.glsl``, ``grid.glsl``,
``tiling.glsl``).
"""

from __future__ import annotations

import numpy as np

from ..errors import MicropatternsError
from .texture import MipChain, fetch_bilinear

SQRT3 = float(np.sqrt(3.0))
GRID_SCALE = 2.0 * SQRT3
_PCG_MUL = np.uint32(1664525)
_PCG_ADD = np.uint32(1013904223)
# Mixes the seed into vertex ids; an odd constant so distinct seeds never collide.
_SEED_MUL = np.uint32(0x9E3779B9)


#: Seeds are 0 to 2³² − 1: the tiling hash keeps 32 bits, and numpy's generators take no
#: negative one.
SEED_MAX = 2**32 - 1


def check_seed(seed, name: str = "seed") -> int:
    """``seed`` as an int in ``[0, SEED_MAX]``, or a :class:`MicropatternsError` naming it."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= int(seed) <= SEED_MAX:
        raise MicropatternsError(f"{name}={seed!r}: give an integer from 0 to {SEED_MAX}")
    return int(seed)


def seed_mix(seed: int) -> int:
    """``uint32(seed) · 0x9E3779B9`` (mod 2³²): the seed word xor-ed into the integer ids of
    :func:`tile_offsets` (vertices) and of the Gabor cells, here, in the shaders' uniforms
    and in a bake's manifest. The one place the seed hash is written."""
    with np.errstate(over="ignore"):
        return int(np.uint32(int(seed) & 0xFFFFFFFF) * _SEED_MUL)


def pcg2d(v: np.ndarray) -> np.ndarray:
    """PCG2D hash: ``(..., 2) uint32 -> (..., 2) uint32`` (wrapping 32-bit arithmetic)."""
    with np.errstate(over="ignore"):
        return _pcg2d(np.asarray(v, dtype=np.uint32))


def _pcg2d(v: np.ndarray) -> np.ndarray:
    x = v[..., 0] * _PCG_MUL + _PCG_ADD
    y = v[..., 1] * _PCG_MUL + _PCG_ADD
    x = x + y * _PCG_MUL
    y = y + x * _PCG_MUL
    x = x ^ (x >> np.uint32(16))
    y = y ^ (y >> np.uint32(16))
    x = x + y * _PCG_MUL
    y = y + x * _PCG_MUL
    x = x ^ (x >> np.uint32(16))
    y = y ^ (y >> np.uint32(16))
    return np.stack([x, y], axis=-1)


def tile_offsets(vertex: np.ndarray, seed: int) -> np.ndarray:
    """Random offset in ``[0, 1)²`` of the tile at each grid vertex.

    Parameters
    ----------
    vertex : (..., 2) int
        Vertex ids in the skewed grid (any sign).
    seed : int
        Field seed; the same seed gives the same tiles.

    Returns
    -------
    (..., 2) float64
        Offsets in example periods. 24 bits of the hash are kept so the value is exact in
        float32 too, as on the GPU.
    """
    with np.errstate(over="ignore"):
        v = np.asarray(vertex).astype(np.int64).astype(np.uint32)
        h = pcg2d(v ^ np.uint32(seed_mix(seed)))
    return (h >> np.uint32(8)).astype(np.float64) * (1.0 / 16777216.0)


def triangle_grid(uv: np.ndarray, tile_scale: float = 1.0):
    """The three tile vertices around each point and their blend weights.

    Parameters
    ----------
    uv : (..., 2) float
        Positions in example periods.
    tile_scale : float
        Grid frequency multiplier; larger means smaller tiles.

    Returns
    -------
    weights : (..., 3) float64
        Variance-preserving weights ``b / ‖b‖₂`` (their squares sum to 1).
    vertices : (..., 3, 2) int64
        Vertex ids of the three tiles.
    """
    p = np.asarray(uv, dtype=np.float64) * (GRID_SCALE * tile_scale)
    sx = p[..., 0] - p[..., 1] / SQRT3
    sy = p[..., 1] * (2.0 / SQRT3)
    bx = np.floor(sx)
    by = np.floor(sy)
    fx = sx - bx
    fy = sy - by
    fz = 1.0 - fx - fy
    lower = fz > 0.0
    b = np.where(
        lower[..., None],
        np.stack([fz, fy, fx], axis=-1),
        np.stack([-fz, 1.0 - fy, 1.0 - fx], axis=-1),
    )
    base = np.stack([bx, by], axis=-1).astype(np.int64)
    lo = np.array([[0, 0], [0, 1], [1, 0]], dtype=np.int64)
    hi = np.array([[1, 1], [1, 0], [0, 1]], dtype=np.int64)
    vertices = base[..., None, :] + np.where(lower[..., None, None], lo, hi)
    weights = b / np.sqrt(np.sum(b * b, axis=-1, keepdims=True))
    return weights, vertices


def tile_positions(uv: np.ndarray, seed: int, tile_scale: float = 1.0):
    """Weights of the three tiles at ``uv`` and where each one reads the example.

    Returns
    -------
    weights : (..., 3) float64
    positions : (..., 3, 2) float64
        ``uv + o(v_i)``, in example periods (to be read with wrapping).
    """
    uv = np.asarray(uv, dtype=np.float64)
    weights, vertices = triangle_grid(uv, tile_scale)
    return weights, uv[..., None, :] + tile_offsets(vertices, seed)


def tiling_and_blending(
    example: MipChain, mean: np.ndarray, uv: np.ndarray, seed: int, tile_scale: float = 1.0
) -> np.ndarray:
    """Evaluate the T&B noise from level 0 of ``example`` (bilinear, wrapped fetches).

    Parameters
    ----------
    example : MipChain
        Centred example values (``E0 − ē``) in its level 0, ``C = k`` channels.
    mean : (k,) float
        ē, added back after blending.
    uv : (..., 2) float
        Positions in example periods.

    Returns
    -------
    (..., k) float64
    """
    weights, pos = tile_positions(uv, seed, tile_scale)
    values = fetch_bilinear(example, pos, 0)  # (..., 3, k)
    return np.asarray(mean) + np.einsum("...i,...ik->...k", weights, values)
