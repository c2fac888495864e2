"""Ground truth (METHOD §8): dense stratified supersampling of the unfiltered pattern.

Each pixel footprint ``uv + s·dx + t·dy``, ``s, t ∈ [−½, ½]`` (a box pixel filter), is cut
into ``n × n`` strata with one jittered sample each; the samples are the unfiltered noise
(bilinear level-0 fetches of the tiles) through the colour map, averaged in linear RGB.
The same samples give the "exact" moments μ, Σ of the noise over the footprint.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import MicropatternsError


@dataclass(frozen=True)
class Supersampled:
    """Per pixel: average colour ``(..., 3)``, and noise mean ``(..., k)`` and covariance
    ``(..., k, k)`` over the footprint, from the same samples."""

    colour: np.ndarray
    mean: np.ndarray
    cov: np.ndarray
    spp: int


def default_spp(dx: np.ndarray, dy: np.ndarray, side: int) -> int:
    """Samples per pixel for a footprint: ``n²`` with ``n = clip(⌈4·√(area in texels)⌉, 8, 64)``.

    Eight strata per side resolve the colour-map edges crossing a one-texel footprint; four
    per texel side beyond that resolve the noise itself (bilinear within a texel).
    """
    area = np.abs(dx[..., 0] * dy[..., 1] - dx[..., 1] * dy[..., 0]) * side * side
    n = int(np.clip(np.ceil(4.0 * np.sqrt(np.max(area, initial=0.0))), 8, 64))
    return n * n


def stratified(n: int, count: int, rng: np.random.Generator) -> np.ndarray:
    """Jittered ``n × n`` stratified offsets in ``[−½, ½]²`` for ``count`` pixels: ``(count, n², 2)``."""
    i = (np.arange(n * n) % n).astype(np.float64)
    j = (np.arange(n * n) // n).astype(np.float64)
    cell = np.stack([i, j], -1)[None]
    return (cell + rng.random((count, n * n, 2))) / n - 0.5


def supersample(pattern, uv, dx, dy, spp: int | None = None, *, seed: int = 0,
                chunk_samples: int = 1 << 21, progress=None) -> Supersampled:
    """Reference colour and exact moments over each footprint.

    Parameters
    ----------
    pattern : Pattern
    uv, dx, dy : (..., 2) float
        Pixel centres and footprint edges, example periods (broadcast together).
    spp : int, optional
        Samples per pixel (rounded to a square); default :func:`default_spp`.
    seed : int
        Jitter seed (results are deterministic for a seed).
    progress : callable, optional
        Called with the number of pixels done after each chunk.
    """
    from .field import footprints

    uv, dx, dy, shape = footprints(uv, dx, dy)
    field = pattern.field
    if spp is None:
        spp = default_spp(dx, dy, field.side)
    n = max(1, int(round(np.sqrt(spp))))
    if n > 256:
        raise MicropatternsError(f"spp {spp} is too many: at most 65536 samples per pixel")
    k = field.k
    npix = uv.shape[0]
    colour = np.empty((npix, 3))
    mean = np.empty((npix, k))
    cov = np.empty((npix, k, k))
    rng = np.random.default_rng(seed)
    step = max(1, chunk_samples // (n * n))
    for a in range(0, npix, step):
        b = min(npix, a + step)
        st = stratified(n, b - a, rng)
        pos = uv[a:b, None, :] + st[..., :1] * dx[a:b, None, :] + st[..., 1:] * dy[a:b, None, :]
        v = field.sample(pos)  # (m, n², k)
        colour[a:b] = pattern.colour(v).mean(axis=1)
        mu = v.mean(axis=1)
        d = v - mu[:, None, :]
        mean[a:b] = mu
        cov[a:b] = np.einsum("msi,msj->mij", d, d) / (n * n)
        if progress is not None:
            progress(b - a)
    return Supersampled(colour.reshape(shape + (3,)), mean.reshape(shape + (k,)),
                        cov.reshape(shape + (k, k)), n * n)
