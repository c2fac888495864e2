"""Estimators of the statistics of the noise over texels and arbitrary footprints (METHOD §4).

Over one texel P of level l centred on P̄ (the paper's supplement, eq. 51, 54, 58):

    N̄_l(P)   = ē + Σ_i w_i(P̄) (E_{l,i}(P) − ē)
    σ̄²_l(P)  = Σ_i w_i(P̄)² V_{l,i}(P)
    cov_l(P) = Σ_i w_i(P̄)² C_{l,i}(P)

and over a footprint 𝒫 covered by probes P with weights ω_P summing to 1 (eq. 52, 55, 56):

    μ̂ = Σ_P ω_P N̄(P),     Σ̂ = Σ_P ω_P (N̄(P) N̄(P)ᵀ + Σ̄(P)) − μ̂ μ̂ᵀ

Footprints are pixels: the parallelogram ``uv + s·dx + t·dy``, ``s, t ∈ [−½, ½]``, with
``dx = ∂uv/∂x`` and ``dy = ∂uv/∂y`` in example periods per pixel. The probes are a regular
grid over that parallelogram (see :func:`probe_layout`): ``probes`` per side along the short
edge, ``probes · aniso`` along the long edge, each probe a trilinear fetch at the level of
its cell, so ``probes=1`` on a square footprint is the paper's method exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .moments import MomentPyramid, channel_pairs
from .noise import tile_positions
from .texture import fetch_trilinear

AUTO_PROBES = 0  # probes = 0: chosen per footprint (see probe_layout)
DEFAULT_MAX_ANISO = 16
AUTO_MIN_PROBES = 2
AUTO_CELL_TEXELS = 4.0
MAX_PROBES_PER_PIXEL = 256
#: A footprint whose anisotropy exceeds ``max_aniso`` gets probes at most this many times
#: as wide as the footprint itself (see :func:`probe_layout`).
CAPPED_PROBE_WIDTHS = 2.0
#: ``split``: a cell wider than this many texels per probe is cut into ``split × split``
#: finer probes, when the pixel's probes stay within :data:`SPLIT_MAX_PROBES` (see
#: :func:`probe_layout`).
SPLIT_CELL_TEXELS = 2.0
SPLIT_MAX_PROBES = 4
#: A footprint whose edges meet at an angle of sine below ``1 / SHEAR_EDGE_RATIO`` (its short
#: edge more than this many times its width across the long edge) gets at least
#: :data:`SHEARED_PROBES` × :data:`SHEARED_PROBES` probes per cell (see :func:`probe_layout`).
SHEAR_EDGE_RATIO = 1.5
SHEARED_PROBES = 2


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


def probe_layout(dx: np.ndarray, dy: np.ndarray, side: int, settings):
    """How many probes a footprint gets along ``dx`` and ``dy``, and at which level.

    The parallelogram's width across its long edge ``h = |det J| / max(|dx|, |dy|)`` sets
    the cell size; the long edge gets ``aniso = ceil(long / h)`` (at most ``max_aniso``)
    times more probes. Each cell is cut into ``K × K`` probes at level
    ``log2(cell · W / K)``.

    A capped footprint (``ratio > max_aniso``) has longer cells ``long / max_aniso``, but
    its probes are at most ``CAPPED_PROBE_WIDTHS · h`` wide: square probes as long as the
    cells would blur the pattern across the footprint, and measured on the grazing camera
    (camo preset, probes 1, ``max_aniso`` 1–4), leaving gaps between narrower probes along
    the long edge gives 15–20 % less colour error than covering it with wide ones.

    ``K = probes`` when ``probes ≥ 1``. ``probes = 0`` (:data:`AUTO_PROBES`, the default) chooses K per pixel:
    at least 2, and enough that no probe covers more than ``AUTO_CELL_TEXELS`` texels,
    because one Gaussian per probe stops describing the noise beyond that (measured in
    ``docs/architecture.md``); the total stays within ``MAX_PROBES_PER_PIXEL``.

    ``split > 1`` (fixed ``probes`` only; the real-time default has ``split = 2``): a cell
    wider than ``SPLIT_CELL_TEXELS · K`` texels gets ``K · split`` probes per side instead,
    as long as the pixel's ``aniso · (K · split)²`` probes stay within
    ``SPLIT_MAX_PROBES``. A near-square footprint of a few texels or more is then a mixture
    of 2 × 2 Gaussians instead of one, which one probe cannot be (measured on the camouflage
    pair, 512² regions: 0.30–0.42× the sRGB error of one probe at footprints 4–32), while the
    sub-texel and the elongated footprints of a perspective view — nearly all its pixels —
    keep one probe per cell and their cost.

    A sheared footprint, ``|dx| · |dy| > SHEAR_EDGE_RATIO · |det J|`` (its short edge more than
    ``SHEAR_EDGE_RATIO · h``: the silhouette of a curved mesh), gets at least
    ``SHEARED_PROBES`` per side of a cell. Its cells are as sheared as it is and reach along
    the short edge beyond one probe, which sits near level 0 and misses the noise there; more
    variance for that one probe (its level from the cell's covariance, or the pyramid's
    expected within-variance of the cell added) makes the error worse, not better. Measured
    (CPU, UV sphere, camo at 128², 128 px, edge-on against head-on error): 6.9× → 3.6× at
    coverage 1 and 3.6× → 1.7× at 1/4 for 1.5× and 1.6× the image's probes (the mesh bench's
    world and triplanar views: 1.5–1.8× their fetches); the plane's footprints stay under 1.15
    (the cameras of ``docs/realtime.md``), so their layout and cost do not change
    (``docs/engine.md``, "Accuracy").

    Parameters
    ----------
    dx, dy : (..., 2) float
        Footprint edges in example periods.
    side : int
        Example side W in texels.
    settings : EstimatorSettings
        ``probes``, ``max_aniso`` and ``split`` (1, no split, to 4) of
        :class:`micropatterns.core.settings.EstimatorSettings`, validated.

    Returns
    -------
    ns, nt : (...) int64
        Probes along dx and along dy.
    lod : (...) float64
        Level of every probe, clamped at 0 below (the top clamp is the fetch's).
    """
    probes, max_aniso, split = settings.probes, settings.max_aniso, settings.split
    ex = np.hypot(dx[..., 0], dx[..., 1]) * side
    ey = np.hypot(dy[..., 0], dy[..., 1]) * side
    area = np.abs(dx[..., 0] * dy[..., 1] - dx[..., 1] * dy[..., 0]) * side * side
    long = np.maximum(ex, ey)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        h = np.where(long > 0, area / long, 0.0)
        ratio = np.where(h > 0, long / h, np.where(long > 0, np.inf, 1.0))
    # The small tolerance keeps a square footprint at one probe per side despite rounding.
    aniso = np.clip(np.ceil(np.minimum(ratio, 1e6) - 1e-6), 1, max_aniso).astype(np.int64)
    cell = np.maximum(h, long / aniso)
    if probes >= 1:
        k = np.full(cell.shape, int(probes), dtype=np.int64)
    else:
        k = np.maximum(AUTO_MIN_PROBES, np.ceil(cell / AUTO_CELL_TEXELS - 1e-6)).astype(np.int64)
        k = np.minimum(k, np.floor(np.sqrt(MAX_PROBES_PER_PIXEL / aniso)).astype(np.int64))
        k = np.maximum(k, 1)
    if split > 1 and probes >= 1:
        finer = int(probes) * int(split)
        k = np.where((cell > SPLIT_CELL_TEXELS * probes) & (aniso * finer * finer <= SPLIT_MAX_PROBES), finer, k)
    k = np.where(ex * ey > SHEAR_EDGE_RATIO * area, np.maximum(k, SHEARED_PROBES), k)
    width = np.where(h > 0, np.minimum(cell, CAPPED_PROBE_WIDTHS * h), cell)
    with np.errstate(divide="ignore"):
        lod = np.log2(np.maximum(width / k, 1e-30))
    lod = np.maximum(lod, 0.0)
    x_long = ex >= ey
    ns = np.where(x_long, aniso * k, k)
    nt = np.where(x_long, k, aniso * k)
    return ns, nt, lod


def collapse(means: np.ndarray, covs: np.ndarray):
    """Eq. 52, 55, 56: one mean and covariance from equally weighted probes.

    ``means (..., P, k)``, ``covs (..., P, k, k)`` -> ``(..., k)``, ``(..., k, k)``.
    """
    mean = means.mean(axis=-2)
    second = (covs + means[..., :, None] * means[..., None, :]).mean(axis=-3)
    cov = second - mean[..., :, None] * mean[..., None, :]
    k = means.shape[-1]
    idx = np.arange(k)
    cov[..., idx, idx] = np.maximum(cov[..., idx, idx], 0.0)
    return mean, cov


def probe_grid(ns: int, nt: int) -> np.ndarray:
    """Probe positions ``(ns·nt, 2)`` in footprint coordinates (s, t) ∈ [−½, ½]², cell centres."""
    s = (np.arange(ns) + 0.5) / ns - 0.5
    t = (np.arange(nt) + 0.5) / nt - 0.5
    ss, tt = np.meshgrid(s, t, indexing="ij")
    return np.stack([ss.ravel(), tt.ravel()], -1)


def grid_covariance(means: np.ndarray, ns: int, nt: int) -> np.ndarray:
    """Covariance of a locally linear field over each probe's cell, from the probe grid.

    A probe whose cell is at most one texel is fetched at level 0, where the pyramid holds
    no variance (V_0 = C_0 = 0): the probe is a point sample although the noise varies
    across its cell. Within a texel the noise is bilinear, nearly linear, so over a cell
    with edges e_s, e_t it is N(p) + G·d with d uniform on the cell, of covariance
    (G e_s)(G e_s)ᵀ/12 + (G e_t)(G e_t)ᵀ/12. G e_s is the change of N from one probe to the
    next along s — which the grid already has: central differences of neighbouring probe
    means (one-sided at the edges), no extra fetch. Over a linear field the mixture of
    these cells then has exactly the footprint's covariance. The result is strongly
    correlated (the two noises move together along the gradient), which only the
    correlated colour filter can use.

    Parameters
    ----------
    means : (m, ns·nt, k) float
        Probe means in :func:`probe_grid` order (s major).
    ns, nt : int
        Probes along s (dx) and t (dy); an axis with one probe contributes nothing.

    Returns
    -------
    (m, ns·nt, k, k) float64
    """
    m, p, k = means.shape
    g = np.asarray(means, dtype=np.float64).reshape(m, ns, nt, k)
    out = np.zeros((m, ns, nt, k, k))
    for axis, n in ((1, ns), (2, nt)):
        if n > 1:
            d = np.gradient(g, axis=axis)
            out += d[..., :, None] * d[..., None, :] / 12.0
    return out.reshape(m, p, k, k)


def grid_corrected_covariance(covs: np.ndarray, grid: np.ndarray, lod) -> np.ndarray:
    """Probe covariances with the correlation of the probe grid: ``G + diag(max(P' − G, 0))``.

    ``P' = P + clip(1 − lod, 0, 1)·G`` is the pyramid's estimate (eq. 54, 58) with the
    sub-texel cell covariance faded in below level 1, where the pyramid has no variance yet.
    ``G`` (:func:`grid_covariance`) comes from differences of neighbouring *blended* probe
    means, so unlike eq. 58 — a sum of per-tile covariances that drops the cross-tile terms
    ``w_i w_j cov(T_i, T_j)`` — it holds the whole field's local linear variation, with its
    correlation. The pyramid still knows the variation below the cell scale, which a linear
    model misses: each variance is the larger of the two, the excess uncorrelated.

    Measured (``docs/correlated.md``, approx_approx with the correlated filter, 512² regions,
    footprints 4–128): 0.71–0.83× the diagonal error on the camouflage pair where the
    pyramid's own Σ̂12 gave 0.84–0.89×, and no regression on the phasor pair (0.99–1.01×,
    against up to 1.08×). Over a linear field at level 0 it is exactly ``G`` (``P = 0``).

    Parameters
    ----------
    covs : (m, P, k, k) float
        Pyramid probe covariances.
    grid : (m, P, k, k) float
        :func:`grid_covariance` of the same probes.
    lod : (m,) float
        Probe level of each footprint.

    Returns
    -------
    (m, P, k, k) float64, symmetric positive semi-definite where ``grid`` is
    """
    # Only the diagonal of P' is used: form just that.
    idx = np.arange(grid.shape[-1])
    fade = np.clip(1.0 - np.asarray(lod, dtype=np.float64), 0.0, 1.0)[:, None, None]
    g = grid[..., idx, idx]
    out = np.array(grid, dtype=np.float64)
    out[..., idx, idx] = np.maximum(covs[..., idx, idx] + fade * g, g)
    return out


def probe_estimates(pyr, geom, uv, dx, dy, ns: int, nt: int, lod):
    """Texel estimates of every probe of an ``ns × nt`` grid (same grid for the whole batch).

    Returns ``means (n, P, k)`` and ``covs (n, P, k, k)`` with ``P = ns·nt``.
    """
    st = probe_grid(ns, nt)
    pos = uv[..., None, :] + st[:, :1] * dx[..., None, :] + st[:, 1:] * dy[..., None, :]
    return texel_estimate(pyr, geom, pos, np.asarray(lod)[..., None])


def over_footprints(pyr, geom, uv, dx, dy, reduce, settings, *, extra: tuple = ()):
    """Run ``reduce(means, covs, *extra)`` on the probe estimates of every footprint.

    ``uv, dx, dy`` are ``(n, 2)``. Points are grouped by probe grid so that each group is one
    vectorised pass; ``reduce`` maps ``(m, P, k)``, ``(m, P, k, k)`` to an array or a tuple of
    arrays with leading axis m, and the results are reassembled in input order. ``extra``
    are per-point arrays ``(n, ...)`` handed to ``reduce`` cut like the points (e.g. the
    view direction of each pixel).

    ``settings`` (:class:`~micropatterns.core.settings.EstimatorSettings`) lay the probes
    out (:func:`probe_layout`); its ``subtexel`` gives every probe of a grid of two or more the covariance of
    :func:`grid_corrected_covariance`: the probe grid's local linear covariance (sub-texel
    at level 0, cross-tile above) with the pyramid's variances as a floor. Off by default.
    """
    if uv.shape[0] == 0:
        # Run on one dummy footprint to learn the output shapes, then keep none of it.
        res = over_footprints(pyr, geom, np.zeros((1, 2)), np.zeros((1, 2)), np.zeros((1, 2)),
                              reduce, settings, extra=tuple(np.zeros((1,) + np.shape(e)[1:]) for e in extra))
        return tuple(r[:0] for r in res) if isinstance(res, tuple) else res[:0]
    ns, nt, lod = probe_layout(dx, dy, pyr.side, settings)
    # nt < 2^16 always (probes ≤ 64, aniso ≤ 64), so the key is collision-free; a batch of
    # one grid (the common case) skips the sort.
    keys = ns * 65536 + nt
    uniq = keys[:1] if np.all(keys == keys[0]) else np.unique(keys)
    out = None
    for key in uniq:
        sel = np.arange(len(keys)) if len(uniq) == 1 else np.nonzero(keys == key)[0]
        a, b = int(key) // 65536, int(key) % 65536
        for chunk in np.array_split(sel, max(1, len(sel) * a * b // 262144)):
            means, covs = probe_estimates(pyr, geom, uv[chunk], dx[chunk], dy[chunk], a, b, lod[chunk])
            if settings.subtexel and a * b > 1:
                covs = grid_corrected_covariance(covs, grid_covariance(means, a, b), lod[chunk])
            res = reduce(means, covs, *(e[chunk] for e in extra))
            res = res if isinstance(res, tuple) else (res,)
            if out is None:
                out = tuple(np.empty((uv.shape[0],) + r.shape[1:], r.dtype) for r in res)
            for o, r in zip(out, res):
                o[chunk] = r
    return out if len(out) > 1 else out[0]


def footprint_estimate(
    pyr: MomentPyramid,
    geom: Geometry,
    uv: np.ndarray,
    dx: np.ndarray,
    dy: np.ndarray,
    settings,
):
    """Estimated mean and covariance of the noise over each pixel footprint.

    Parameters
    ----------
    pyr : MomentPyramid
    geom : Geometry
    uv, dx, dy : (..., 2) float
        Pixel centres and footprint edges, in example periods (broadcast together).
    settings : EstimatorSettings
        ``probes`` (``1`` = the paper's estimator, ``0`` = automatic), ``max_aniso``, ``split``
        (:func:`probe_layout`) and ``subtexel`` (:func:`grid_corrected_covariance`).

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
    mean, cov = over_footprints(pyr, geom, uv, dx, dy, collapse, settings)
    k = pyr.k
    return mean.reshape(shape + (k,)), cov.reshape(shape + (k, k))
