"""The footprint statistics of Gabor noise in closed form: the filtered kernel, the mean's moments and the quadrant mixture."""

from __future__ import annotations

import numpy as np

from ..core.batch import map_points
from ..core.field import footprints
from .gabor import GaborNoise, impulse_sum

# ----------------------------------------------------------------------- closed forms

def _inv2(a: np.ndarray):
    """Inverse and determinant of 2×2 matrices ``(..., 2, 2)``."""
    det = a[..., 0, 0] * a[..., 1, 1] - a[..., 0, 1] * a[..., 1, 0]
    inv = np.stack([np.stack([a[..., 1, 1], -a[..., 0, 1]], -1),
                    np.stack([-a[..., 1, 0], a[..., 0, 0]], -1)], -2) / det[..., None, None]
    return inv, det


def _quad(a: np.ndarray, m: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``aᵀ M b`` for ``(..., 2)``, ``(..., 2, 2)``, ``(..., 2)``."""
    return np.einsum("...i,...ij,...j->...", a, m, b)


def footprint_covariance(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """Σ_F = (dx dxᵀ + dy dyᵀ) / 12: the Gaussian of the pixel parallelogram, ``(..., 2, 2)``."""
    dx, dy = np.asarray(dx, np.float64), np.asarray(dy, np.float64)
    return (dx[..., :, None] * dx[..., None, :] + dy[..., :, None] * dy[..., None, :]) / 12.0


def filtered_kernel(f: np.ndarray, g, cov: np.ndarray):
    """The kernel ``exp(−|y|²/(2g)) e^{2πi f·y}`` convolved with the Gaussian N(0, cov).

    Lagae et al. 2009, eq. 10 in the space domain: the result is again a Gabor kernel,
    ``exp(la − ½ yᵀ P⁻¹ y) · e^{2πi m·y}`` with ``P = g I + cov``, ``m = g P⁻¹ f`` and
    ``la = log(g / √det P) − 2π² g fᵀ P⁻¹ cov f`` (cov may be singular: 0 gives the kernel).

    Parameters
    ----------
    f : (..., 2) float
        Frequency vectors, cycles per unit.
    g : float or (...,) float
        Envelope variance, units².
    cov : (..., 2, 2) float
        Footprint covariance, units².

    Returns
    -------
    la : (...,) float64
        Log amplitude.
    precision : (..., 2, 2) float64
        P⁻¹.
    m : (..., 2) float64
        Carrier frequency.
    """
    f = np.asarray(f, np.float64)
    g = np.asarray(g, np.float64)
    p = g[..., None, None] * np.eye(2) + cov
    pinv, det = _inv2(p)
    m = g[..., None] * np.einsum("...ij,...j->...i", pinv, f)
    c = g * _quad(f, np.einsum("...ij,...jk->...ik", pinv, cov), f)
    return np.log(g) - 0.5 * np.log(det) - 2.0 * np.pi ** 2 * c, pinv, m


def mean_statistics(noise: GaborNoise, uv: np.ndarray, cov_f: np.ndarray):
    """Per pixel constants of the covariance model (module docstring), from Σ_F only.

    Parameters
    ----------
    uv : (n, 2)
        Pixel centres (the orientation field is read there).
    cov_f : (n, 2, 2)
        Σ_F, periods².

    Returns
    -------
    la_v : (n,) float64
        log(v / 2), v = E|μ|² (the footprint mean's variance, Re and Im together).
    r1, r2 : (n,) float64
        E_F|C|² / v and E_F C² / v.
    """
    f = noise.frequency_at(uv)
    g2 = np.full(uv.shape[0], 2.0 * noise.envelope_var)   # ρ(y): envelope variance 2g
    la_v, _, _ = filtered_kernel(f, g2, 2.0 * cov_f)       # v = 2 (ρ * φ_{2Σ})(0)
    la_c, prec, m = filtered_kernel(f, g2, cov_f)          # C(y) = 2 (ρ * φ_Σ)(y)
    # E_{y ~ N(0, Σ)} exp(−yᵀAy + i tᵀy) = det(I + 2ΣA)^{-1/2} exp(−½ tᵀ (I + 2ΣA)⁻¹ Σ t)
    b = np.eye(2) + 2.0 * np.einsum("...ij,...jk->...ik", cov_f, prec)
    binv, det_b = _inv2(b)
    t = 4.0 * np.pi * m
    r1 = 2.0 * np.exp(2.0 * la_c - la_v) / np.sqrt(det_b)
    r2 = r1 * np.exp(-0.5 * _quad(t, np.einsum("...ij,...jk->...ik", binv, cov_f), t))
    return la_v, r1, r2


def _normalised_mean(noise: GaborNoise, uv, cov_f, la_v):
    """z = μ / √v by the impulse sum of the filtered kernel: ``(n,)`` complex."""
    g = noise.envelope_var
    n = uv.shape[0]

    def kernel(d, f):
        la, prec, m = filtered_kernel(f, np.full(n, g), cov_f)
        env = np.exp(la - 0.5 * la_v - 0.5 * _quad(d, prec, d))
        return env, 2.0 * np.pi * np.sum(m * d, axis=-1)

    return impulse_sum(noise, uv, kernel) / np.sqrt(2.0)


def _moments_flat(noise: GaborNoise, uv, dx, dy):
    cov_f = footprint_covariance(dx, dy)
    la_v, r1, r2 = mean_statistics(noise, uv, cov_f)
    return moments_of_mean(_normalised_mean(noise, uv, cov_f, la_v), la_v, r1, r2)


def moments_of_mean(z, la_v, r1, r2):
    """Mean ``(..., 2)`` and covariance ``(..., 2, 2)`` from the normalised mean z ``(...)``
    complex and the constants of :func:`mean_statistics` (broadcast against z)."""
    mu = np.sqrt(2.0) * np.exp(0.5 * la_v) * z
    e_abs = np.maximum(2.0 - r1 + r1 * np.abs(z) ** 2, np.abs(mu) ** 2)   # E_F |N|²
    e_sq = r2 * z * z                                                      # E_F N²
    mean = np.stack([mu.real, mu.imag], -1)
    second = 0.5 * np.stack([np.stack([e_abs + e_sq.real, e_sq.imag], -1),
                             np.stack([e_sq.imag, e_abs - e_sq.real], -1)], -2)
    cov = second - mean[..., :, None] * mean[..., None, :]
    v = np.maximum(np.diagonal(cov, axis1=-2, axis2=-1), 0.0)
    lim = np.sqrt(v[..., 0] * v[..., 1])
    c = np.clip(cov[..., 0, 1], -lim, lim)
    cov = np.stack([np.stack([v[..., 0], c], -1), np.stack([c, v[..., 1]], -1)], -2)
    return mean, cov


def footprint_moments(noise: GaborNoise, uv, dx, dy):
    """Mean ``(..., 2)`` and covariance ``(..., 2, 2)`` of (Re N, Im N) over each footprint.

    Parameters
    ----------
    uv, dx, dy : (..., 2) float
        Pixel centres and parallelogram edges, periods (broadcast together).

    Returns
    -------
    mean : (..., 2) float64
        The exact mean under the Gaussian footprint Σ_F (:func:`footprint_covariance`).
    cov : (..., 2, 2) float64
        The Gaussian-process prediction given that mean (module docstring), positive
        semi-definite.
    """

    uv, dx, dy, shape = footprints(uv, dx, dy)
    mean, cov = map_points(lambda a, b, c: _moments_flat(noise, a, b, c), uv, dx, dy)
    return mean.reshape(shape + (2,)), cov.reshape(shape + (2, 2))


#: Offsets of the mixture's sub-footprints, in units of (dx, dy): the four quadrants.
QUADRANTS = np.array([[-0.25, -0.25], [0.25, -0.25], [-0.25, 0.25], [0.25, 0.25]])


def _mixture_flat(noise: GaborNoise, uv, dx, dy):
    cov_s = footprint_covariance(0.5 * dx, 0.5 * dy)
    la_v, r1, r2 = mean_statistics(noise, uv, cov_s)
    g = noise.envelope_var
    n = uv.shape[0]
    delta = QUADRANTS[:, 0, None, None] * dx + QUADRANTS[:, 1, None, None] * dy     # (4, n, 2)
    delta = delta.transpose(1, 0, 2)                                                # (n, 4, 2)

    def kernel(d, f):
        la, prec, m = filtered_kernel(f, np.full(n, g), cov_s)
        dk = d[:, None, :] + delta
        q = np.einsum("nki,nij,nkj->nk", dk, prec, dk)
        env = np.exp((la - 0.5 * la_v)[:, None] - 0.5 * q)
        env = np.where(np.sum(dk * dk, axis=-1) < rr, env, 0.0)   # each quadrant's own window
        return env, 2.0 * np.pi * np.einsum("ni,nki->nk", m, dk)

    rr = noise.radius ** 2
    z = impulse_sum(noise, uv, kernel, window=False) / np.sqrt(2.0)               # (n, 4)
    return moments_of_mean(z, la_v[:, None], r1[:, None], r2[:, None])


def footprint_mixture(noise: GaborNoise, uv, dx, dy):
    """The moments of the four quadrant sub-footprints of each footprint, from one pass
    over the impulses: the pixel is their Gaussian mixture (like the probes of the
    example route, :meth:`Pattern.filtered`).

    Quadrant k is centred at ``uv + QUADRANTS[k] · (dx, dy)`` with edges ``dx/2, dy/2``;
    each takes the impulses within R of its own centre among those of the 3 × 3 cells
    around the pixel centre (the same as :func:`footprint_moments` of the quadrant but
    for impulses beyond those cells, at most |δ| inside the cutoff radius).

    Returns
    -------
    mean : (..., 4, 2) float64
    cov : (..., 4, 2, 2) float64
        As :func:`footprint_moments` per quadrant.
    """

    uv, dx, dy, shape = footprints(uv, dx, dy)
    mean, cov = map_points(lambda a, b, c: _mixture_flat(noise, a, b, c), uv, dx, dy)
    return mean.reshape(shape + (4, 2)), cov.reshape(shape + (4, 2, 2))
