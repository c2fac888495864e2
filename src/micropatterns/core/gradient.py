"""The gradient floor of the real-time estimator: the spread of a locally linear field over
each probe's cell, from the change of the noise between neighbouring pixels — on a GPU the
screen derivatives ``dFdx``/``dFdy``, which cost no texture fetch.

Over a footprint of a texel or two the field is nearly linear,
``N(uv + s·dx + t·dy) ≈ μ + s·g_x + t·g_y``, with ``g_x`` the change of the noise one pixel
right and ``g_y`` one pixel down. Over the cell of one probe of an ``ns × nt`` grid,
``s`` and ``t`` are uniform on widths ``1/ns`` and ``1/nt``, so

    G = (g_x g_xᵀ / ns² + g_y g_yᵀ / nt²) / 12

The pyramid has no variance at level 0 (``V_0 = 0``) and too little just above it: a probe at
level 0–1 reads nearly ``C(μ)`` where its footprint straddles a colour edge. Each probe's
covariance P becomes :func:`floor_covariance` ``(P, G)``: variances ``max(P_ii, G_ii)``, and
``P_12 + G_12`` clamped to the Cauchy–Schwarz bound, so it stays positive semi-definite.

What is differenced: the mean of the footprint's first probe (probe (0, 0) of its grid), which
the GPU has before its loop over the probes, so the floor costs no fetch and no second pass;
between two pixels with the same grid it is the field's change over one pixel at the probes'
level. A GPU differences a value between the two pixels of a 2 × 2 quad; llvmpipe takes fine
derivatives, ``dFdx(v)(x, y) = v(x | 1, y) − v(x & ~1, y)`` in window coordinates (origin
bottom left). :func:`quad_derivatives` mirrors that on an image of pixels: along an axis where
the pixel or its quad partner has no footprint (sky, outside the viewport), or the two grids
differ, the derivative is 0. Points that are not an image (the Python API on scattered points)
use forward differences instead: :func:`point_derivatives`.

Measured (``micropatterns bench --backend gpu`` cameras, camo preset, 1024² frames, colour
RMSE against 1024 spp, one probe per cell at aniso 4): see ``docs/realtime.md``. Keeping all
the probes for a second pass after the derivatives of their collapsed mean (the first design)
cost +1.2–2.3× unfiltered on llvmpipe, an extra centre probe +0.5×; the first probe's mean
costs +0.04×.
"""

from __future__ import annotations

import numpy as np


def cell_covariance(gx: np.ndarray, gy: np.ndarray, ns, nt) -> np.ndarray:
    """G of every probe cell: ``(gx gxᵀ / ns² + gy gyᵀ / nt²) / 12``.

    Parameters
    ----------
    gx, gy : (m, k) float
        Change of the noise one pixel right and one pixel down (:func:`quad_derivatives`).
    ns, nt : (m,) int
        Probes along dx and dy.

    Returns
    -------
    (m, k, k) float64
    """
    ax = np.asarray(gx, np.float64) / np.asarray(ns, np.float64)[:, None]
    ay = np.asarray(gy, np.float64) / np.asarray(nt, np.float64)[:, None]
    return (ax[:, :, None] * ax[:, None, :] + ay[:, :, None] * ay[:, None, :]) / 12.0


def floor_covariance(covs: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Probe covariances floored by the cell covariance ``g``.

    Parameters
    ----------
    covs : (m, P, k, k) float
        The probes' pyramid covariances.
    g : (m, k, k) float
        :func:`cell_covariance` of each footprint (the same for all its probes).

    Returns
    -------
    (m, P, k, k) float64
        Variances ``max(P_ii, G_ii)``; for k = 2 the covariance ``P_12 + G_12``, clamped to
        ``±sqrt(var_1 var_2)``.
    """
    out = np.array(covs, dtype=np.float64)
    k = out.shape[-1]
    idx = np.arange(k)
    var = np.maximum(out[..., idx, idx], g[:, None, idx, idx])
    out[..., idx, idx] = var
    if k == 2:
        bound = np.sqrt(var[..., 0] * var[..., 1])
        c = np.clip(out[..., 0, 1] + g[:, None, 0, 1], -bound, bound)
        out[..., 0, 1] = c
        out[..., 1, 0] = c
    return out


def quad_derivatives(mean: np.ndarray, grid: np.ndarray):
    """``dFdx`` and ``dFdy`` of an image of first-probe means, as a GPU's 2 × 2 quads take them.

    Parameters
    ----------
    mean : (H, W, k) float
        Mean of every pixel's first probe, rows top to bottom (as renders are read back).
    grid : (H, W) int
        A key of every pixel's probe grid (equal keys, equal grids); negative where the
        pixel has no footprint. Quad partners outside the image have none.

    Returns
    -------
    gx, gy : (H, W, k) float64
        Change of the mean across the quad, right and vertically (the sign is immaterial to
        G); 0 where the pixel has no footprint or its partner another grid or none.
    """
    mean = np.asarray(mean, np.float64)
    grid = np.asarray(grid, np.int64)
    h, w = grid.shape
    # Window y = H − 1 − row; the partner of window y is y ^ 1.
    partners = ((np.arange(w) ^ 1, 1, w), ((h - 1) - (((h - 1) - np.arange(h)) ^ 1), 0, h))
    out = []
    for partner, axis, n in partners:
        inside = (partner >= 0) & (partner < n)
        p = np.clip(partner, 0, n - 1)
        other = np.where(inside[None, :] if axis == 1 else inside[:, None], np.take(grid, p, axis=axis), -1)
        same = (grid >= 0) & (other == grid)
        # v(partner) − v(self) up to sign: the GPU's (odd − even) is this or its negative.
        out.append(np.where(same[..., None], np.take(mean, p, axis=axis) - mean, 0.0))
    return out[0], out[1]


def point_derivatives(mean: np.ndarray, mean_right: np.ndarray, mean_down: np.ndarray,
                      grid: np.ndarray, grid_right: np.ndarray, grid_down: np.ndarray):
    """Forward differences for points that are not an image: ``(m_right − m, m_down − m)``
    of first-probe means, 0 along an axis where the two grids differ. Arrays ``(n, k)`` and
    ``(n,)`` (grid keys as in :func:`quad_derivatives`)."""
    gx = np.where((grid == grid_right)[:, None], mean_right - mean, 0.0)
    gy = np.where((grid == grid_down)[:, None], mean_down - mean, 0.0)
    return gx, gy
