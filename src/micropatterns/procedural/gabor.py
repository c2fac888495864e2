"""Complex Gabor noise, procedural, and its footprint moments in closed form (METHOD §6).

The noise is a sparse convolution (Lagae et al. 2009; Tricard et al. 2019 for the complex
pair behind phasor noise)::

    N(x) = s · Σ_i e^{iφ_i} · exp(−π b² |x − x_i|²) · e^{2πi f_i·(x − x_i)},   |x − x_i| < R

* impulses: a jittered grid — the plane is cut into square cells of side R (the kernel
  radius), each holding ``impulses`` points uniform in the cell, with uniform phases φ_i;
  cell (i, j) is seeded by ``core.noise.pcg2d`` of its integer id xor the seed word, and each
  impulse's 24 + 24 position bits and 8 + 8 phase bits come from one more PCG2D step, so
  the GLSL mirror (``shaders/gabor.glsl``) draws exactly the same impulses;
* kernel: ``b = bandwidth · frequency · √(2π)``, so the power spectrum is the Gaussian lobe
  of :func:`micropatterns.core.example.gabor_pair` with the same ``frequency`` and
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

from ..core.batch import map_points
from ..core.noise import pcg2d, seed_mix
from ..errors import MicropatternsError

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
        Relative width of the spectral lobe (as :func:`~micropatterns.core.example.gabor_pair`):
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
        """:func:`core.noise.seed_mix` of the seed: xor-ed into the cell ids (as :func:`core.noise.tile_offsets`)."""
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
