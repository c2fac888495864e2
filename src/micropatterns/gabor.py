"""Complex Gabor noise, procedural, and its footprint moments in closed form (METHOD §6).

The noise is a sparse convolution (Lagae et al. 2009; Tricard et al. 2019 for the complex
pair behind phasor noise)::

    N(x) = s · Σ_i e^{iφ_i} · exp(−π b² |x − x_i|²) · e^{2πi f_i·(x − x_i)},   |x − x_i| < R

* impulses: a jittered grid — the plane is cut into square cells of side R (the kernel
  radius), each holding ``impulses`` points uniform in the cell, with uniform phases φ_i;
  cell (i, j) is seeded by ``noise.pcg2d`` of its integer id xor the seed word, and each
  impulse's 24 + 24 position bits and 8 + 8 phase bits come from one more PCG2D step, so
  the GLSL mirror (``shaders/gabor.glsl``) draws exactly the same impulses;
* kernel: ``b = bandwidth · frequency · √(2π)``, so the power spectrum is the Gaussian lobe
  of :func:`micropatterns.example.gabor_pair` with the same ``frequency`` and
  ``bandwidth``; it is cut where the envelope falls to ``cutoff`` (R = √(ln(1/cutoff)/π)/b);
* orientation: ``ω(x) = orientation + orientation_gradient · x`` taken at the impulse
  (a constant, or a linear field: rings of changing direction), f_i = F (cos ω_i, sin ω_i);
* normalisation: the phases are independent and uniform, so every cross term has zero
  mean and ``E[(Re N)²] = E[(Im N)²] = ½ s² λ ∫_{|y|<R} e^{−2πb²|y|²} dy``, exactly, at
  every x (the cells tile the plane, λ = impulses / R²); ``E[Re N · Im N] = 0``. s is set
  so both are 1.

Units: positions in example periods (uv, as everywhere), ``frequency`` in cycles per
period; a :class:`GaborField` also has a virtual ``side`` (texels per period), so that
footprints are counted in texels as for image examples.

Filtering (derivation and measurements in ``docs/phasor.md``). The pixel footprint is the
Gaussian of the parallelogram's covariance ``Σ_F = (dx dxᵀ + dy dyᵀ)/12``.

* Mean, exact for that Gaussian: a Gabor kernel convolved with a Gaussian is a Gabor
  kernel (Lagae et al. 2009, eq. 10), see :func:`filtered_kernel`; μ is the same impulse
  sum with the filtered kernel.
* Covariance: the Gaussian-process prediction of the footprint's second moments given μ.
  With ``C(y) = E[N(x+y) μ̄]`` and ``v = E|μ|²`` (closed forms of the kernel's
  autocorrelation), ``N(x+y) = (C(y)/v) μ + R_y`` with R_y circular and independent of μ,
  hence ``E_F|N|² = 2 − r₁ + r₁|z|²`` and ``E_F N² = r₂ z²`` with ``z = μ/√v``,
  ``r₁ = E_F|C|²/v``, ``r₂ = E_F C²/v``, and Σ follows from ``Re² = (|N|² + Re N²)/2``,
  ``Im² = (|N|² − Re N²)/2``, ``Re·Im = Im N²/2``, minus μμᵀ. It carries the Re/Im
  correlation inside small footprints (the arc a rotating phase traces) that the
  correlated colour filter then uses.
* Colour: one Gaussian per footprint is a poor model of the arc, so
  :meth:`GaborPattern.filtered` averages S over the four quadrants of the footprint
  (:func:`footprint_mixture`, all four from one pass over the impulses), as the example
  route averages over its probes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .batch import map_points
from .errors import MicropatternsError
from .noise import pcg2d, seed_mix
from .pattern import Pattern

SQRT_2PI = float(np.sqrt(2.0 * np.pi))
#: Most impulses per cell (the GLSL loop bound).
MAX_IMPULSES = 32
_INV24 = 1.0 / 16777216.0
_INV16 = 1.0 / 65536.0


@dataclass(frozen=True)
class GaborNoise:
    """Parameters of a complex Gabor noise.

    Attributes
    ----------
    frequency : float
        F, cycles per period (> 0).
    orientation : float
        ω₀, radians: direction of the frequency vector at the origin.
    orientation_gradient : (2,) float
        ∂ω/∂u, ∂ω/∂v, radians per period: ω(x) = ω₀ + ∇ω·x (zero: constant orientation).
    bandwidth : float
        Relative width of the spectral lobe (as :func:`~micropatterns.example.gabor_pair`):
        the power spectrum has standard deviation ``bandwidth · frequency / √2`` cycles per
        period around the frequency vector.
    impulses : int
        Impulses per cell, 1 … :data:`MAX_IMPULSES` (density λ = impulses / R²).
    seed : int
    cutoff : float
        Kernel truncation: the envelope value at the radius R, in (0, 1).
    """

    frequency: float = 32.0
    orientation: float = 0.5
    orientation_gradient: tuple = (0.0, 0.0)
    bandwidth: float = 0.15
    impulses: int = 4
    seed: int = 0
    cutoff: float = 0.05

    def __post_init__(self):
        grad = tuple(float(g) for g in np.ravel(self.orientation_gradient))
        object.__setattr__(self, "orientation_gradient", grad)
        nums = (self.frequency, self.orientation, self.bandwidth, self.cutoff) + grad
        if len(grad) != 2 or not all(np.isfinite(nums)):
            raise MicropatternsError("Gabor noise parameters must be finite numbers, the orientation gradient two of them")
        if self.frequency <= 0 or self.bandwidth <= 0:
            raise MicropatternsError(
                f"Gabor frequency {self.frequency} and bandwidth {self.bandwidth} must be positive"
            )
        if not 0 < self.cutoff < 1:
            raise MicropatternsError(f"Gabor kernel cutoff {self.cutoff} must be in (0, 1), e.g. 0.05")
        if int(self.impulses) != self.impulses or not 1 <= int(self.impulses) <= MAX_IMPULSES:
            raise MicropatternsError(f"impulses per cell {self.impulses} must be an integer from 1 to {MAX_IMPULSES}")
        object.__setattr__(self, "impulses", int(self.impulses))
        object.__setattr__(self, "seed", int(self.seed))

    @property
    def b(self) -> float:
        """Kernel envelope parameter: exp(−π b² r²), 1 / period."""
        return self.bandwidth * self.frequency * SQRT_2PI

    @property
    def envelope_var(self) -> float:
        """g = 1 / (2π b²): the envelope is exp(−|y|² / (2g)), periods²."""
        return 1.0 / (2.0 * np.pi * self.b ** 2)

    @property
    def radius(self) -> float:
        """R, where the envelope falls to ``cutoff``; also the cell side, periods."""
        return float(np.sqrt(np.log(1.0 / self.cutoff) / np.pi) / self.b)

    @property
    def scale(self) -> float:
        """s: unit variance per component (see the module docstring)."""
        b2r2 = self.b ** 2 * self.radius ** 2
        lam_r2 = self.impulses  # λ R²
        return float(np.sqrt(4.0 * b2r2 / (lam_r2 * (1.0 - np.exp(-2.0 * np.pi * b2r2)))))

    @property
    def seed_word(self) -> np.uint32:
        """:func:`noise.seed_mix` of the seed: xor-ed into the cell ids (as :func:`noise.tile_offsets`)."""
        return np.uint32(seed_mix(self.seed))

    def frequency_at(self, pos: np.ndarray) -> np.ndarray:
        """Frequency vectors f(x) = F (cos ω(x), sin ω(x)): ``(..., 2)`` -> ``(..., 2)`` cycles per period."""
        pos = np.asarray(pos, dtype=np.float64)
        w = self.orientation + pos[..., 0] * self.orientation_gradient[0] + pos[..., 1] * self.orientation_gradient[1]
        return self.frequency * np.stack([np.cos(w), np.sin(w)], -1)


# ------------------------------------------------------------------------------ impulses

def impulses_around(noise: GaborNoise, uv: np.ndarray):
    """The impulses of the 3 × 3 cells around each point (every impulse within R).

    Parameters
    ----------
    uv : (n, 2) float64
        Points, periods.

    Yields
    ------
    d : (n, 2) float64
        ``x − x_i``, periods, computed as ``(local − offset − u_i) · R`` (what the GPU does,
        so float32 keeps its precision far from the origin).
    pos : (n, 2) float64
        The impulse positions x_i, periods.
    phase : (n,) float64
        φ_i / 2π in [0, 1).
    """
    r = noise.radius
    g = uv / r
    cell0 = np.floor(g)
    local = g - cell0
    word = noise.seed_word
    for oy in (-1, 0, 1):
        for ox in (-1, 0, 1):
            off = np.array([ox, oy], dtype=np.float64)
            cell = cell0 + off
            with np.errstate(over="ignore"):
                h = pcg2d(cell.astype(np.int64).astype(np.uint32) ^ word)
            for _ in range(noise.impulses):
                h = pcg2d(h)
                u = (h >> np.uint32(8)).astype(np.float64) * _INV24
                phase = (((h[..., 0] & np.uint32(255)) << np.uint32(8)) | (h[..., 1] & np.uint32(255))) * _INV16
                d = (local - off - u) * r
                yield d, (cell + u) * r, phase


def impulse_sum(noise: GaborNoise, uv: np.ndarray, kernel, window: bool = True) -> np.ndarray:
    """``s · Σ_i e^{2πiφ_i} · env_i · e^{i arg_i}`` over the impulses within R of each point.

    Parameters
    ----------
    uv : (n, 2) float64
    kernel : callable
        ``kernel(d, f) -> (env, arg)``: envelope ``(n,)`` and phase ``(n,)`` (radians) of
        the kernel at offsets d ``(n, 2)`` for impulse frequencies f ``(n, 2)``, or
        ``(n, K)`` each for K kernels at once.
    window : bool
        Drop the impulses farther than R from the point; False: the kernel windows its
        own values (the mixture's kernels, each around its own centre).

    Returns
    -------
    (n,) or (n, K) complex128
    """
    r2 = noise.radius ** 2
    acc = 0.0
    for d, pos, phase in impulses_around(noise, uv):
        env, arg = kernel(d, noise.frequency_at(pos))
        extra = (1,) * (np.ndim(env) - 1)    # a kernel may give several values per point
        inside = (np.sum(d * d, axis=-1) < r2 if window else np.ones(phase.shape, bool)).reshape(phase.shape + extra)
        acc = acc + np.where(inside, env, 0.0) * np.exp(1j * (2.0 * np.pi * phase.reshape(phase.shape + extra) + arg))
    return noise.scale * acc


def _gabor_kernel(noise: GaborNoise):
    pb2 = np.pi * noise.b ** 2

    def kernel(d, f):
        return np.exp(-pb2 * np.sum(d * d, axis=-1)), 2.0 * np.pi * np.sum(f * d, axis=-1)
    return kernel


def gabor_noise(noise: GaborNoise, uv) -> np.ndarray:
    """The noise (Re N, Im N) at ``uv`` ``(..., 2)`` periods -> ``(..., 2)``, unit variance each."""
    uv = np.asarray(uv, dtype=np.float64)
    flat = uv.reshape(-1, 2)
    z = map_points(lambda p: impulse_sum(noise, p, _gabor_kernel(noise)), flat)
    return np.stack([z.real, z.imag], -1).reshape(uv.shape[:-1] + (2,))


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
    from .field import footprints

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
    from .field import footprints

    uv, dx, dy, shape = footprints(uv, dx, dy)
    mean, cov = map_points(lambda a, b, c: _mixture_flat(noise, a, b, c), uv, dx, dy)
    return mean.reshape(shape + (4, 2)), cov.reshape(shape + (4, 2, 2))


# ------------------------------------------------------------------------------ pattern

class GaborField:
    """A procedural (Re, Im) Gabor field with the interface of a
    :class:`~micropatterns.field.NoiseField` that the pattern, the reference and the
    experiments read (``k``, ``side``, ``mean``, ``std``, ``sample``, ``moments``).

    Parameters
    ----------
    noise : GaborNoise
    side : int
        Virtual texels per period: what a footprint of f texels means (f / side periods).
    """

    form = "procedural"

    def __init__(self, noise: GaborNoise, side: int = 1024):
        self.noise = noise
        self.side = int(side)
        self.seed = noise.seed
        self.k = 2
        self.mean = np.zeros(2)
        self.std = np.ones(2)
        self.transforms = [None, None]
        self.gaussianized = False
        self.names = ["gabor-re", "gabor-im"]

    def sample(self, uv) -> np.ndarray:
        """(Re N, Im N) at ``uv`` ``(..., 2)`` periods."""
        from .field import check_uv

        return gabor_noise(self.noise, check_uv("uv", uv))

    def moments(self, uv, duv_dx, duv_dy, **_estimator_settings):
        """:func:`footprint_moments` (the estimator settings of image fields do not apply)."""
        return footprint_moments(self.noise, uv, duv_dx, duv_dy)


#: Field values the phasor colour map spans per axis (the noise has unit variance).
PHASOR_RANGE = 4.0


def phasor_colormap(cmap):
    """A phasor map (profile ∘ atan2 around the centre of its domain) on the field's
    domain ``[−PHASOR_RANGE, PHASOR_RANGE]²``, centred on (0, 0)."""
    from .colormap import Colormap

    if cmap.ndim != 2:
        raise MicropatternsError(f"colour map {cmap.name!r} is 1D: a phasor pattern needs a 2D map (profile ∘ atan2)")
    return Colormap(cmap.texels, ((-PHASOR_RANGE, PHASOR_RANGE),) * 2, cmap.name, dict(cmap.meta))


class GaborPattern(Pattern):
    """A :class:`GaborField` through a 2D colour map: the procedural route.

    ``sample``, ``colour``, ``colour_of_moments`` and ``reference`` are the image
    pattern's; ``naive`` and ``filtered`` read the closed-form moments instead of
    pyramids (no probes). ``colour_filter``: ``"diagonal"`` (default, as the image
    patterns) or ``"correlated"`` (the Re/Im covariance too: 3–13 % less error with the
    quadrant mixture, 35–45 % more GPU time; docs/phasor.md).
    """

    def __init__(self, field: GaborField, cmap, *, colour_filter: str = "diagonal", **kw):
        super().__init__(field, phasor_colormap(cmap), colour_filter=colour_filter, **kw)

    def naive(self, uv, duv_dx, duv_dy, **_estimator_settings):
        """C(μ): the colour map of the closed-form footprint mean."""
        mean, _ = self.field.moments(uv, duv_dx, duv_dy)
        return self.colour(mean)

    def filtered(self, uv, duv_dx, duv_dy, *, mixture: bool = True, colour_filter: str | None = None,
                 **_estimator_settings):
        """The filtered colour, ``(..., 3)`` linear RGB: the average of S over the four
        quadrants' closed-form moments (:func:`footprint_mixture`), or with
        ``mixture=False`` S(μ, Σ) of the whole footprint's."""
        if not mixture:
            mean, cov = self.field.moments(uv, duv_dx, duv_dy)
            return self.colour_of_moments(mean, cov, colour_filter)
        mean, cov = footprint_mixture(self.field.noise, uv, duv_dx, duv_dy)
        return self.colour_of_moments(mean, cov, colour_filter).mean(axis=-2)

    def gpu_data(self, ctx=None) -> "GaborGPU":
        """The pattern on the GPU (what :func:`micropatterns.render.gpu_renderer` uploads)."""
        return GaborGPU(self, ctx)


#: The procedural presets' noise, at the wavelength of the image presets (32 texels).
def preset_noise(side: int = 1024, seed: int = 0) -> GaborNoise:
    """The Gabor noise of the ``phasor-*`` presets on a ``side``-texel period: frequency
    ``side / 32`` cycles per period, orientation 0.5, bandwidth 0.15 (as
    :func:`micropatterns.presets._phasor`)."""
    return GaborNoise(frequency=side / 32.0, orientation=0.5, bandwidth=0.15, seed=seed)


def gabor_preset(profile: str, side: int = 1024, seed: int = 0, **pattern_kw) -> GaborPattern:
    """The procedural route of preset ``phasor-<profile>``."""
    from .colormap import builtin

    return GaborPattern(GaborField(preset_noise(side, seed), side), builtin(f"phasor-{profile}"), **pattern_kw)


# --------------------------------------------------------------------------------- GPU

class GaborGPU:
    """A :class:`GaborPattern` on the GPU, for :class:`micropatterns.gpu.GPURenderer`:
    ``shaders/phasor.frag`` with the noise's uniforms and the colour table (no other
    texture). Modes 0 (unfiltered), 1 (naive), 2 (filtered: either colour filter, the
    renderer's ``MP_CORRELATED``), 4 and 5 (moments, debug); no in-shader reference.
    """

    fragment = "phasor.frag"
    modes = (0, 1, 2, 4, 5)
    colour_filters = ("diagonal", "correlated")
    k = 2

    def __init__(self, pattern: "GaborPattern", ctx=None, *, table_dtype: str = "f2"):
        from .correlated import DEFAULT_NODES, node_rule
        from .gpu import default_context, pattern_defines, upload_color_table

        self.pattern = pattern
        self.ctx = ctx if ctx is not None else default_context()
        nz = pattern.field.noise
        self.table, nb_t, uniforms = upload_color_table(self.ctx, pattern.table, table_dtype)
        z, w = node_rule(DEFAULT_NODES)
        uniforms.update({
            "mp_table": 0,
            "mp_gabor_f0": tuple(float(x) for x in nz.frequency_at(np.zeros(2))),
            "mp_gabor_orient": (float(nz.frequency), float(nz.orientation), 0.0),
            "mp_gabor_orient_grad": tuple(nz.orientation_gradient),
            "mp_gabor_pb2": float(np.pi * nz.b ** 2),
            "mp_gabor_g": float(nz.envelope_var),
            "mp_gabor_radius": float(nz.radius),
            "mp_gabor_scale": float(nz.scale),
            "mp_gabor_impulses": int(nz.impulses),
            "mp_gabor_seed_word": seed_mix(nz.seed),
            "mp_corr_node": np.stack([z, w], -1),
        })
        self.uniforms = uniforms
        self.nbytes = {"table": nb_t}
        self.defines = {
            **pattern_defines(2),  # no pyramid: the moment switches keep their defaults
            "MP_GABOR_FIELD": int(any(nz.orientation_gradient)),
            "MP_CORR_NODES": int(DEFAULT_NODES),
        }

    def bind(self, program) -> None:
        """Set the uniforms present in ``program`` and bind the colour table."""
        from .gpu import set_uniforms

        set_uniforms(program, self.uniforms)
        self.table.use(0)

    def release(self) -> None:
        self.table.release()
