"""Example stage: Gaussianisation (METHOD §2.2) and the built-in generated examples.

Examples are 2D arrays, square with a power-of-two side, values in example units (grey
levels in [0, 1] for images). Tiling and blending preserves mean and variance but not the
histogram, so non-Gaussian examples are first sent to Gaussian space by the rank transform
``T = Φ⁻¹ ∘ F_E``; the colour map absorbs ``T⁻¹`` (see :mod:`micropatterns.core.colormap`), so
rendering costs nothing extra.

The built-in examples are generated here, seeded, with no files: random-phase Gaussian
noise with a parametric power spectrum, and pairs (Re, Im) of complex Gabor noise. All are
periodic (made in the Fourier domain) so they tile seamlessly, and are mapped to [0, 1]
like an 8-bit image: mean 0.5, standard deviation 1/6, clipped.
"""

from __future__ import annotations

import functools
import threading
from dataclasses import dataclass

import numpy as np
from scipy.special import ndtri

from ..errors import MicropatternsError
from ..io.images import MAX_SIDE, MIN_SIDE
from .batch import map_tasks, row_bands
from .ranks import distinct


@dataclass(frozen=True)
class GaussianTransform:
    """Rank-based transform T of one example and its inverse, as monotone piecewise-linear maps.

    Attributes
    ----------
    values : (n,) float64
        The example's distinct values, increasing.
    gauss : (n,) float64
        ``Φ⁻¹`` of their mid-rank cumulative frequency: tied texels share one Gaussian value,
        so an 8-bit example keeps its 256 levels and T stays invertible.
    """

    values: np.ndarray
    gauss: np.ndarray

    @classmethod
    def fit(cls, example: np.ndarray) -> "GaussianTransform":
        x = np.asarray(example, dtype=np.float64).ravel()
        values, counts = np.unique(x, return_counts=True)
        return cls._from_counts(values, counts, x.size)

    @classmethod
    def _from_counts(cls, values: np.ndarray, counts: np.ndarray, size: int) -> "GaussianTransform":
        if len(values) < 2:
            raise MicropatternsError(
                "example is constant (zero variance): a noise example needs contrast"
            )
        below = np.cumsum(counts) - counts
        single = counts == 1
        if size > MAX_QUANTILE_TABLE or 4 * np.count_nonzero(single) < len(counts):
            return cls(values, ndtri((below + 0.5 * counts) / size))
        # A value of count 1 has p = (k + ½) / size, k its texels below: the table's entry k,
        # the same float64 expression, so the same bits.
        gauss = np.empty(len(counts))
        gauss[single] = _single_quantiles(size)[below[single]]
        rest = ~single
        gauss[rest] = ndtri((below[rest] + 0.5 * counts[rest]) / size)
        return cls(values, gauss)

    def forward(self, x: np.ndarray) -> np.ndarray:
        """T: example units -> Gaussian units (clamped to the example's range)."""
        return np.interp(x, self.values, self.gauss)

    def inverse(self, g: np.ndarray) -> np.ndarray:
        """T⁻¹: Gaussian units -> example units (clamped beyond the extreme quantiles)."""
        return np.interp(g, self.gauss, self.values)


#: Examples of at most this many texels share :func:`_single_quantiles`' table (8 MB at 1024²).
MAX_QUANTILE_TABLE = 1 << 20
_QUANTILES_LOCK = threading.Lock()


def _single_quantiles(size: int) -> np.ndarray:
    """``ndtri((k + ½) / size)`` for every k, read-only: the Gaussian value of an example's
    value of count 1, whose texels below number k. Generated noise has a million such values a
    1024² example and one size for both examples of a field, whose second then needs no
    ``ndtri`` (0.03 CPU seconds an example on this project's 2-core container; the lock makes the
    second example's thread wait for the first's table instead of making its own)."""
    with _QUANTILES_LOCK:
        return _cached_quantiles(size)


@functools.lru_cache(maxsize=2)
def _cached_quantiles(size: int) -> np.ndarray:
    table = ndtri((np.arange(size) + 0.5) / size)
    table.flags.writeable = False
    return table


#: Seed offset of a pattern's second noise (``seed + SECOND_SEED``), for the two-noise presets
#: and the designs alike (micropatterns.presets, micropatterns.design.build): changing it
#: changes every such pattern and bake.
SECOND_SEED = 7919


def gaussianize(example: np.ndarray) -> tuple[np.ndarray, GaussianTransform]:
    """Send an example to Gaussian space: returns ``(T(E), T)``, the same values as
    ``T.forward(example)`` of ``T = GaussianTransform.fit(example)``.

    Every texel is one of T's knots, where ``np.interp`` returns the knot's value exactly, so
    T(E) is a gather by each texel's rank among the distinct values: one sort gives T and the
    ranks (a 1024² example: 0.18 CPU seconds instead of 0.64-0.76 on this project's 2-core
    container, one thread, the interpolation's binary searches of a million knots missing the
    cache at every step); :func:`~micropatterns.core.ranks.distinct` gives them without
    ``np.unique``'s argsort (the same arrays), and spreads T over the texels."""
    x = np.asarray(example, dtype=np.float64)
    d = distinct(x.ravel())
    t = GaussianTransform._from_counts(d.values, d.counts, x.size)
    return d.take(t.gauss).reshape(x.shape), t


# --------------------------------------------------------------------------- generated

#: Bytes per texel a generated example needs while it is made (complex spectrum, phases, grids).
GENERATOR_BYTES_PER_TEXEL = 96


def check_generator(size, **numbers) -> int:
    """``size`` as an int from :data:`MIN_SIDE` to :data:`MAX_SIDE` (a bigger one refused
    with the memory it would need, not a bare MemoryError), and each of ``numbers``
    (``name=(value, lo, hi, lo_open)``) a finite real in its range: a
    :class:`MicropatternsError` naming the argument otherwise."""
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)):
        raise MicropatternsError(f"size={size!r}: give an integer from {MIN_SIDE} to {MAX_SIDE}")
    size = int(size)
    if size > MAX_SIDE:
        raise MicropatternsError(f"size={size}: a {size}x{size} example needs about "
                                 f"{GENERATOR_BYTES_PER_TEXEL * size * size / 1e9:,.1f} GB to make; give a size "
                                 f"from {MIN_SIDE} to {MAX_SIDE}")
    if size < MIN_SIDE:
        raise MicropatternsError(f"size={size}: give an integer from {MIN_SIDE} to {MAX_SIDE}")
    for name, (v, lo, hi, lo_open) in numbers.items():
        ok = isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)
        if not ok or not np.isfinite(v) or v > hi or (v <= lo if lo_open else v < lo):
            raise MicropatternsError(f"{name}={v!r}: give a finite number {'above' if lo_open else 'from'} "
                                     f"{lo:g}{'' if hi == np.inf else f' up to {hi:g}'}")
    return size


#: Sides whose frequency grids and random phases are kept for the next noise of that side
#: (:func:`_grids`, :func:`_phases`): a design's noise edit keeps its size and seeds, and these
#: were two thirds of generating a 512² noise. 16 MB of phases at 1024²; larger sides are not kept.
CACHED_SIDE = 1024
#: The smallest side whose spectrum and FFT are made in row bands on the pool's threads.
FFT_BAND_SIDE = 128


def _frequencies(size: int):
    """Frequency grid in cycles per example period, ``(size, size)`` each, FFT order."""
    return _grids(size)[:2]


def _grids(size: int):
    """``fx, fy`` (:func:`_frequencies`), their radius ``hypot(fx, fy)`` and direction
    ``arctan2(fy, fx)``, read-only (cached up to :data:`CACHED_SIDE`)."""
    return _cached_grids(size) if size <= CACHED_SIDE else _make_grids(size)


def _lobe(size: int, angle: float, anisotropy: float) -> np.ndarray:
    """The oriented spectrum's angular lobe ``exp(-anisotropy sin²(θ - angle))``, read-only
    (the last 2 kept up to :data:`CACHED_SIDE`: a noise's scale edit keeps its orientation, and
    the sine was a third of generating it)."""
    if size <= CACHED_SIDE:
        return _cached_lobe(size, float(angle), float(anisotropy))
    return _make_lobe(size, angle, anisotropy)


def _make_lobe(size: int, angle: float, anisotropy: float) -> np.ndarray:
    theta = _grids(size)[3] - angle
    # cos² of the angle difference folds ±θ together: a real noise has a symmetric spectrum.
    lobe = np.exp(-anisotropy * np.sin(theta) ** 2)
    lobe.flags.writeable = False
    return lobe


_cached_lobe = functools.lru_cache(maxsize=2)(_make_lobe)


def _make_grids(size: int):
    f = np.fft.fftfreq(size, d=1.0 / size)
    fx, fy = np.meshgrid(f, f, indexing="xy")
    out = (fx, fy, np.hypot(fx, fy), np.arctan2(fy, fx))
    for a in out:
        a.flags.writeable = False
    return out


_cached_grids = functools.lru_cache(maxsize=2)(_make_grids)


def clear_caches() -> None:
    """Forget the kept frequency grids, lobes, phases and quantile tables (a benchmark's first build)."""
    _cached_grids.cache_clear()
    _cached_lobe.cache_clear()
    _cached_phases.cache_clear()
    _cached_quantiles.cache_clear()


def _phases(size: int, seed) -> np.ndarray:
    """The random unit phases ``exp(2πi U)`` of a noise, ``U`` uniform of ``default_rng(seed)``,
    read-only (the last 2 kept, up to :data:`CACHED_SIDE`: a design's two noises)."""
    if size <= CACHED_SIDE and isinstance(seed, (int, np.integer)):
        return _cached_phases(size, int(seed))
    return _make_phases(size, seed)


def _make_phases(size: int, seed) -> np.ndarray:
    rng = np.random.default_rng(seed)
    phase = np.exp(2j * np.pi * rng.random((size, size)))
    phase.flags.writeable = False
    return phase


_cached_phases = functools.lru_cache(maxsize=2)(_make_phases)


def to_unit_range(g: np.ndarray) -> np.ndarray:
    """A Gaussian field ``(H, W)`` as an 8-bit-like image: standardised, then mean 0.5 and
    standard deviation 1/6, clipped to [0, 1] (±3σ)."""
    sd = g.std()
    if not (np.isfinite(sd) and sd > 0):     # NaN arrays and RuntimeWarnings otherwise
        raise MicropatternsError("the noise's spectrum holds no energy on this grid (a band past the grid's "
                                 "frequencies, or too narrow to reach one): move frequency or widen bandwidth")
    g = (g - g.mean()) / sd
    return np.clip(0.5 + g / 6.0, 0.0, 1.0)


def spectral_noise(
    size: int = 256,
    *,
    kind: str = "bandpass",
    frequency: float = 16.0,
    bandwidth: float = 0.5,
    angle: float = 0.0,
    anisotropy: float = 4.0,
    beta: float = 2.0,
    seed: int = 0,
) -> np.ndarray:
    """Random-phase Gaussian noise with a parametric amplitude spectrum.

    Parameters
    ----------
    size : int
        Side in texels (power of two).
    kind : {"bandpass", "oriented", "power"}
        ``bandpass``: isotropic ring at ``frequency`` (cycles per period) of relative width
        ``bandwidth``. ``oriented``: the same ring restricted to directions near ``angle``
        (radians), ``anisotropy`` = how much narrower in angle. ``power``: 1/f^β.
    seed : int

    Returns
    -------
    (size, size) float64 in [0, 1], mean ≈ 0.5, std ≈ 1/6, periodic.
    """
    return to_unit_range(spectral_gaussian(size, kind=kind, frequency=frequency, bandwidth=bandwidth, angle=angle,
                                           anisotropy=anisotropy, beta=beta, seed=seed))


def spectral_gaussian(size: int = 256, *, kind: str = "bandpass", frequency: float = 16.0, bandwidth: float = 0.5,
                      angle: float = 0.0, anisotropy: float = 4.0, beta: float = 2.0, seed: int = 0) -> np.ndarray:
    """The Gaussian field behind :func:`spectral_noise` (same parameters), before
    :func:`to_unit_range`: ``(size, size)`` float64, mean 0, unnormalised variance; for
    callers that combine fields in Gaussian units (a design's correlated noises)."""
    inf = np.inf
    size = check_generator(size, frequency=(frequency, 0.0, inf, True), bandwidth=(bandwidth, 0.0, inf, True),
                           angle=(angle, -inf, inf, False), anisotropy=(anisotropy, 0.0, inf, False),
                           beta=(beta, -inf, inf, False))
    r = _grids(size)[2]
    if kind not in ("bandpass", "oriented", "power"):
        raise MicropatternsError(f"unknown spectrum kind {kind!r}: use bandpass, oriented or power")
    lobe = _lobe(size, angle, anisotropy) if kind == "oriented" else None
    phases = _phases(size, seed)

    def spectrum(r0, r1):       # rows r0:r1 of the random-phase spectrum
        rows = r[r0:r1]
        if kind == "power":
            amp = np.where(rows > 0, np.maximum(rows, 1.0) ** (-beta / 2.0), 0.0)
        else:
            amp = np.exp(-0.5 * ((rows - frequency) / (bandwidth * frequency)) ** 2)
            if lobe is not None:
                amp *= lobe[r0:r1]
        if r0 == 0:
            amp[0, 0] = 0.0
        return amp * phases[r0:r1]

    return np.real(inverse_fft2(spectrum, size))


def inverse_fft2(spectrum, size: int) -> np.ndarray:
    """``np.fft.ifft2`` of the ``(size, size)`` spectrum whose rows ``r0:r1`` ``spectrum(r0, r1)``
    makes: the rows made and transformed in bands on the pool's threads, then the columns
    (numpy's FFT lets go of the GIL; each 1-D transform is the one ``ifft2`` makes, so are its
    bits). A noise edit's field was one thread's FFT and spectrum."""
    out = np.empty((size, size), np.complex128)
    bands = row_bands(size, FFT_BAND_SIDE)

    def rows(band):
        out[band[0]:band[1]] = np.fft.ifft(spectrum(*band), axis=1)

    def columns(band):
        out[:, band[0]:band[1]] = np.fft.ifft(out[:, band[0]:band[1]], axis=0)

    map_tasks(rows, bands)
    map_tasks(columns, bands)
    return out


def gabor_pair(
    size: int = 256,
    *,
    frequency: float = 16.0,
    angle: float = 0.0,
    bandwidth: float = 0.15,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """The real and imaginary parts of a complex Gabor noise (the dense-impulse limit).

    The spectrum is ONE Gaussian lobe at ``frequency`` (cycles per period) in direction
    ``angle``: its inverse FFT is an analytic-like complex noise whose Re and Im are in
    quadrature, the pair behind phasor noise (Tricard et al. 2019).

    Returns
    -------
    re, im : (size, size) float64 in [0, 1] each, same normalisation as :func:`spectral_noise`
    """
    inf = np.inf
    size = check_generator(size, frequency=(frequency, 0.0, inf, True), angle=(angle, -inf, inf, False),
                           bandwidth=(bandwidth, 0.0, inf, True))
    fx, fy = _frequencies(size)
    cx, cy = frequency * np.cos(angle), frequency * np.sin(angle)
    amp = np.exp(-0.5 * ((fx - cx) ** 2 + (fy - cy) ** 2) / (bandwidth * frequency) ** 2)
    phases = _phases(size, seed)
    z = inverse_fft2(lambda r0, r1: amp[r0:r1] * phases[r0:r1], size)
    return to_unit_range(z.real), to_unit_range(z.imag)
