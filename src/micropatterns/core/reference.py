"""Ground truth (METHOD §8): dense stratified supersampling of the unfiltered pattern.

Each pixel footprint ``uv + s·dx + t·dy``, ``s, t ∈ [−½, ½]`` (a box pixel filter), is cut
into ``n × n`` strata with one jittered sample each; the samples are the unfiltered noise
(bilinear level-0 fetches of the tiles) through the colour map, averaged in linear RGB.
The same samples give the "exact" moments μ, Σ of the noise over the footprint.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import MicropatternsError
from .field import footprints
from .noise import check_seed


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


def strata(dx: np.ndarray, dy: np.ndarray, side: int, spp: int | None = None) -> int:
    """``n`` of the ``n × n`` strata that ``spp`` samples per pixel round to (default
    :func:`default_spp`); at most 256."""
    if spp is None:
        spp = default_spp(dx, dy, side)
    if isinstance(spp, bool) or not isinstance(spp, (int, np.integer)) or spp < 1:
        raise MicropatternsError(f"spp={spp!r}: give a positive integer number of samples per pixel")
    n = max(1, int(round(np.sqrt(spp))))
    if spp > 65536 or n > 256:  # the bound as documented, not after rounding (65537 passed)
        raise MicropatternsError(f"spp {spp} is too many: at most 65536 samples per pixel")
    return n


def footprint_samples(field, uv, dx, dy, spp: int | None = None, *, seed: int = 0,
                      chunk_samples: int = 1 << 21):
    """The field over each footprint ``uv + s·dx + t·dy``, ``s, t`` in ``[−½, ½]``, at
    :func:`stratified` jittered positions, in chunks of about ``chunk_samples`` samples: the one
    sampling loop of every supersampled reference (colours here, radiance in
    :func:`micropatterns.shading.cpu.reference_radiance`).

    Parameters
    ----------
    field : NoiseField
    uv, dx, dy : (n, 2) float
        Flat pixel centres and footprint edges, example periods.
    spp : int, optional
        Samples per pixel (rounded to a square); default :func:`default_spp`.
    seed : int
        Jitter seed (deterministic for a seed).

    Yields
    ------
    a, b : int
        The chunk's pixel range ``[a, b)``.
    v : (b - a, n², k) float
        The field's values at the chunk's samples.
    """
    n = strata(dx, dy, field.side, spp)
    rng = np.random.default_rng(check_seed(seed))
    step = max(1, chunk_samples // (n * n))
    for a in range(0, uv.shape[0], step):
        b = min(uv.shape[0], a + step)
        st = stratified(n, b - a, rng)
        pos = uv[a:b, None, :] + st[..., :1] * dx[a:b, None, :] + st[..., 1:] * dy[a:b, None, :]
        yield a, b, field.sample(pos)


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

    uv, dx, dy, shape = footprints(uv, dx, dy)
    field = pattern.field
    k = field.k
    npix = uv.shape[0]
    colour = np.empty((npix, 3))
    mean = np.empty((npix, k))
    cov = np.empty((npix, k, k))
    count = strata(dx, dy, field.side, spp) ** 2  # passed on: the default spp is computed once
    for a, b, v in footprint_samples(field, uv, dx, dy, count, seed=seed, chunk_samples=chunk_samples):
        colour[a:b] = pattern.colour(v).mean(axis=1)
        mu = v.mean(axis=1)
        d = v - mu[:, None, :]
        mean[a:b] = mu
        cov[a:b] = np.einsum("msi,msj->mij", d, d) / count
        if progress is not None:
            progress(b - a)
    return Supersampled(colour.reshape(shape + (3,)), mean.reshape(shape + (k,)),
                        cov.reshape(shape + (k, k)), count)
