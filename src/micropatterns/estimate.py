"""Estimators of the statistics of the noise over texels and arbitrary footprints (METHOD §4).

Over one texel P of level l centred on P̄ (seed eq. 51, 54, 58):

    N̄_l(P)   = ē + Σ_i w_i(P̄) (E_{l,i}(P) − ē)
    σ̄²_l(P)  = Σ_i w_i(P̄)² V_{l,i}(P)
    cov_l(P) = Σ_i w_i(P̄)² C_{l,i}(P)

and over a footprint 𝒫 covered by probes P with weights ω_P summing to 1 (eq. 52, 55, 56):

    μ̂ = Σ_P ω_P N̄(P),     Σ̂ = Σ_P ω_P (N̄(P) N̄(P)ᵀ + Σ̄(P)) − μ̂ μ̂ᵀ

Footprints are pixels: the parallelogram ``uv + s·dx + t·dy``, ``s, t ∈ [−½, ½]``, with
``dx = ∂uv/∂x`` and ``dy = ∂uv/∂y`` in example periods per pixel. The probes are a regular
grid over that parallelogram (see :func:`probe_layout`): ``probes`` per side along the short
edge, ``probes · aniso`` along the long edge, each probe a trilinear fetch at the level of
its cell, so ``probes=1`` on a square footprint is the seed's method exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .moments import MomentPyramid, channel_pairs
from .noise import tile_positions
from .texture import fetch_trilinear

DEFAULT_PROBES = 2
DEFAULT_MAX_ANISO = 16


@dataclass(frozen=True)
class Geometry:
    """What the estimators need to know of the tiling: its seed and tile scale."""

    seed: int = 0
    tile_scale: float = 1.0


def texel_estimate(pyr: MomentPyramid, geom: Geometry, uv: np.ndarray, lod):
    """Mean and covariance of the noise over the level-``lod`` texel centred at ``uv``.

    Parameters
    ----------
    pyr : MomentPyramid
    geom : Geometry
    uv : (..., 2) float
        Texel centre in example periods.
    lod : float or (...) float
        Level (fractional levels blend the two bracketing ones, as trilinear filtering does).

    Returns
    -------
    mean : (..., k) float64
    cov : (..., k, k) float64
    """
    w, pos = tile_positions(uv, geom.seed, geom.tile_scale)  # (..., 3), (..., 3, 2)
    lod = np.asarray(lod, dtype=np.float64)
    tex = fetch_trilinear(pyr.chain, pos, lod[..., None] if lod.ndim else lod)
    e, v, c = pyr.split(tex.astype(np.float64))
    w2 = w * w
    mean = pyr.mean + np.einsum("...i,...ik->...k", w, e)
    var = np.einsum("...i,...ik->...k", w2, v)
    k = pyr.k
    cov = np.zeros(mean.shape + (k,), dtype=np.float64)
    idx = np.arange(k)
    cov[..., idx, idx] = var
    if k > 1:
        cross = np.einsum("...i,...ip->...p", w2, c)
        for j, (a, b) in enumerate(channel_pairs(k)):
            cov[..., a, b] = cross[..., j]
            cov[..., b, a] = cross[..., j]
    return mean, cov


def probe_layout(dx: np.ndarray, dy: np.ndarray, side: int, probes: int, max_aniso: int):
    """How many probes a footprint gets along ``dx`` and ``dy``, and at which level.

    The parallelogram's width across its long edge ``h = |det J| / max(|dx|, |dy|)`` sets
    the cell size; the long edge gets ``aniso = ceil(long / h)`` (at most ``max_aniso``)
    times more probes. A capped footprint uses coarser cells ``long / max_aniso`` rather
    than aliasing. Each cell is ``probes``-times finer than that: level
    ``log2(cell · W / probes)``.

    Parameters
    ----------
    dx, dy : (..., 2) float
        Footprint edges in example periods.
    side : int
        Example side W in texels.
    probes, max_aniso : int

    Returns
    -------
    ns, nt : (...) int64
        Probes along dx and along dy.
    lod : (...) float64
        Level of every probe, clamped at 0 below (the top clamp is the fetch's).
    """
    ex = np.hypot(dx[..., 0], dx[..., 1]) * side
    ey = np.hypot(dy[..., 0], dy[..., 1]) * side
    area = np.abs(dx[..., 0] * dy[..., 1] - dx[..., 1] * dy[..., 0]) * side * side
    long = np.maximum(ex, ey)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = np.where(long > 0, area / long, 0.0)
        ratio = np.where(h > 0, long / h, np.where(long > 0, np.inf, 1.0))
    # The small tolerance keeps a square footprint at one probe per side despite rounding.
    aniso = np.clip(np.ceil(np.minimum(ratio, 1e6) - 1e-6), 1, max_aniso).astype(np.int64)
    cell = np.maximum(h, long / aniso)
    with np.errstate(divide="ignore"):
        lod = np.log2(np.maximum(cell / probes, 1e-30))
    lod = np.maximum(lod, 0.0)
    x_long = ex >= ey
    ns = np.where(x_long, aniso * probes, probes)
    nt = np.where(x_long, probes, aniso * probes)
    return ns, nt, lod


def _grid_estimate(pyr, geom, uv, dx, dy, ns: int, nt: int, lod):
    """Footprint estimate with an ``ns × nt`` probe grid, same for every point of the batch."""
    s = (np.arange(ns) + 0.5) / ns - 0.5
    t = (np.arange(nt) + 0.5) / nt - 0.5
    ss, tt = np.meshgrid(s, t, indexing="ij")
    ss, tt = ss.ravel(), tt.ravel()  # (P,)
    pos = uv[..., None, :] + ss[:, None] * dx[..., None, :] + tt[:, None] * dy[..., None, :]
    m, c = texel_estimate(pyr, geom, pos, np.asarray(lod)[..., None])
    mean = m.mean(axis=-2)
    second = (c + m[..., :, None] * m[..., None, :]).mean(axis=-3)
    cov = second - mean[..., :, None] * mean[..., None, :]
    k = pyr.k
    idx = np.arange(k)
    cov[..., idx, idx] = np.maximum(cov[..., idx, idx], 0.0)
    return mean, cov


def footprint_estimate(
    pyr: MomentPyramid,
    geom: Geometry,
    uv: np.ndarray,
    dx: np.ndarray,
    dy: np.ndarray,
    *,
    probes: int = DEFAULT_PROBES,
    max_aniso: int = DEFAULT_MAX_ANISO,
):
    """Estimated mean and covariance of the noise over each pixel footprint.

    Parameters
    ----------
    pyr : MomentPyramid
    geom : Geometry
    uv, dx, dy : (..., 2) float
        Pixel centres and footprint edges, in example periods (broadcast together).
    probes : int
        Sub-probes per side (``1`` = the seed's estimator).
    max_aniso : int
        Cap on the probe count ratio along the long edge.

    Returns
    -------
    mean : (..., k) float64
    cov : (..., k, k) float64, symmetric, non-negative diagonal
    """
    uv, dx, dy = np.broadcast_arrays(
        np.asarray(uv, np.float64), np.asarray(dx, np.float64), np.asarray(dy, np.float64)
    )
    shape = uv.shape[:-1]
    uv, dx, dy = (a.reshape(-1, 2) for a in (uv, dx, dy))
    ns, nt, lod = probe_layout(dx, dy, pyr.side, int(probes), int(max_aniso))
    k = pyr.k
    mean = np.empty((uv.shape[0], k))
    cov = np.empty((uv.shape[0], k, k))
    # Points are grouped by probe grid so each group is one vectorised pass.
    keys = ns * 4096 + nt
    for key in np.unique(keys):
        sel = np.nonzero(keys == key)[0]
        a, b = int(key // 4096), int(key % 4096)
        for chunk in np.array_split(sel, max(1, len(sel) * a * b // 262144)):
            m, c = _grid_estimate(pyr, geom, uv[chunk], dx[chunk], dy[chunk], a, b, lod[chunk])
            mean[chunk] = m
            cov[chunk] = c
    return mean.reshape(shape + (k,)), cov.reshape(shape + (k, k))
