"""A design's examples, colour map and pattern (the CPU path every command and the viewer use).

Noise ``i`` (0, 1) of a spectral design is seeded ``seed + SECOND_SEED · i``
(:data:`micropatterns.core.example.SECOND_SEED`, as the two-noise presets). The correlation
ρ mixes the two standardised Gaussian fields before they become images:
``g2' = ρ g1 + sqrt(1 − ρ²) g2``, so noise 2 keeps unit variance and its correlation with
noise 1 is ρ (the fields are independent draws); noise 2's spectrum is then the mix
``ρ² P1 + (1 − ρ²) P2`` of both. Each field is then mapped to [0, 1] like an 8-bit image
(:func:`micropatterns.core.example.to_unit_range`).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..core.colormap import Colormap, parse_colour, phasor_map
from ..core.example import CACHED_SIDE, SECOND_SEED, gabor_pair, spectral_gaussian, to_unit_range
from ..core.field import NoiseField
from ..core.pattern import Pattern
from .spec import KEYS_RESOLUTION, Design, Keys, Phasor, SpectralNoise, Stops


def _spectral(spec: SpectralNoise, size: int, seed: int) -> np.ndarray:
    """Noise ``spec``'s Gaussian field, read-only; the last four up to
    :data:`~micropatterns.core.example.CACHED_SIDE` kept: a noise edit changes one of a design's
    two noises, and the other's field (a 512² one: 0.03-0.06 s) is the one it had."""
    if size > CACHED_SIDE:
        return _make_spectral(spec, size, seed)
    return _cached_spectral(spec, size, seed)


def _make_spectral(spec: SpectralNoise, size: int, seed: int) -> np.ndarray:
    field = _field(spec, size, seed)
    field.flags.writeable = False
    return field


def _field(spec: SpectralNoise, size: int, seed: int) -> np.ndarray:
    if spec.spectrum == "power":
        return spectral_gaussian(size, kind="power", beta=spec.beta, seed=seed)
    # The band's frequency direction is across the features: orientation + 90°. Anisotropy 0
    # is the isotropic band (the oriented lobe is exp(0) = 1 everywhere).
    return spectral_gaussian(size, kind="oriented", frequency=size / spec.scale, bandwidth=spec.bandwidth,
                             angle=math.radians(spec.orientation + 90.0), anisotropy=spec.anisotropy, seed=seed)


_cached_spectral = functools.lru_cache(maxsize=4)(_make_spectral)


def design_examples(design: Design) -> list[np.ndarray]:
    """The design's noises, ``[(size, size), ...]`` float64 in [0, 1] (one or two)."""
    n, seed = design.size, design.seed
    if design.generator == "gabor":
        g = design.noises[0]
        re, im = gabor_pair(n, frequency=n / g.scale, angle=math.radians(g.orientation + 90.0), bandwidth=g.spread,
                            seed=seed)
        return [re, im]
    noises = [(s, n, seed + SECOND_SEED * i) for i, s in enumerate(design.noises)]
    if len(noises) == 2 and design.correlation != 0.0:
        g1, g2 = (_noise(*s, "standard") for s in noises)
        rho = design.correlation
        return [_noise(*noises[0], "unit standard"), to_unit_range(rho * g1 + math.sqrt(1.0 - rho * rho) * g2)]
    return [_noise(*s, "unit") for s in noises]


def _noise(spec: SpectralNoise, size: int, seed: int, form: str) -> np.ndarray:
    """Noise ``spec``'s field standardised (``standard``), as an example (``unit``) or both
    (``unit standard``), read-only; kept as :func:`_spectral` keeps the field: a noise edit's
    other noise is these passes over it again (a tenth of a 512² edit's examples)."""
    if size > CACHED_SIDE:
        return _make_noise(spec, size, seed, form)
    return _cached_noise(spec, size, seed, form)


def _make_noise(spec: SpectralNoise, size: int, seed: int, form: str) -> np.ndarray:
    f = _spectral(spec, size, seed)
    if form != "unit":
        f = (f - f.mean()) / f.std()
    out = to_unit_range(f) if form.startswith("unit") else f
    out.flags.writeable = False
    return out


_cached_noise = functools.lru_cache(maxsize=4)(_make_noise)


def keys_texels(keys: Keys) -> np.ndarray:
    """A key grid's map, ``(R, R, 3)`` linear RGB: the keys (at the grid's corners and
    evenly between) interpolated bilinearly in linear light, then each paint dab blended
    over it in order: weight 1 inside ``0.7 r``, falling linearly to 0 at ``r``."""
    grid = np.array([[parse_colour(c) for c in row] for row in keys.keys])     # (ky, kx, 3)
    res = keys.resolution
    t = (np.arange(res) + 0.5) / res
    ky, kx = grid.shape[:2]

    def taps(n):
        x = t * (n - 1)
        i0 = np.minimum(np.floor(x).astype(int), n - 2)
        return i0, (x - i0)[:, None]

    (y0, fy), (x0, fx) = taps(ky), taps(kx)
    along_x = grid[:, x0] * (1 - fx) + grid[:, x0 + 1] * fx                # (ky, R, 3)
    tex = along_x[y0] * (1 - fy[..., None]) + along_x[y0 + 1] * fy[..., None]
    if keys.paint:
        yy, xx = np.meshgrid(t, t, indexing="ij")
        for x, y, r, c in keys.paint:
            d = np.hypot(xx - x, yy - y)
            w = np.clip((r - d) / (0.3 * r), 0.0, 1.0)[..., None]
            tex = tex * (1 - w) + parse_colour(c) * w
    return tex


def design_colormap(design: Design) -> Colormap:
    """The design's colour map (domain [0, 1] per axis, like an image map)."""
    cm = design.colormap
    if isinstance(cm, Stops):
        return Colormap.from_palette([list(s) for s in cm.stops], name="design", smooth=cm.smooth)
    if isinstance(cm, Phasor):
        return phasor_map(cm.profile, resolution=KEYS_RESOLUTION, name=f"phasor-{cm.profile}")
    return Colormap(_cached_keys_texels(cm), ((0.0, 1.0),) * 2, "design")


def _make_keys_texels(keys: Keys) -> np.ndarray:
    tex = keys_texels(keys)
    tex.flags.writeable = False
    return tex


#: A noise edit keeps its map: its texels (16-23 ms of a 512² re-bake) are the last ones.
_cached_keys_texels = functools.lru_cache(maxsize=4)(_make_keys_texels)


def input_names(design: Design) -> tuple[list[str], str]:
    """The names a bake records for a design's inputs: ``(noise names, colour map name)``,
    tagged with the design's digest (``micropatterns bake --design`` and the viewer)."""
    tag = f"design:{design.digest()}"
    return [f"{tag}:noise{i + 1}" for i in range(design.channels)], f"{tag}:colormap"


def design_pattern(design: Design, examples=None, *, gaussianize_examples: bool = False, form: str = "centred",
                   **pattern_kw) -> Pattern:
    """The :class:`Pattern` of a design (``examples``: already generated ones, see
    :func:`design_examples`); ``pattern_kw`` go to :class:`Pattern` (``estimator``).

    The noises are Gaussian by construction (an affine image of a Gaussian field, clipped at
    ±3σ), so they are not Gaussianised by default: the rank transform would be the identity
    up to that clipping, and folding it into the map would resample the map to 256² texels
    and make building a 512² pattern 1.41 s instead of 0.26 s (the viewer's re-bake).
    """
    examples = design_examples(design) if examples is None else examples
    field = NoiseField.from_arrays(examples, seed=design.seed, names=[f"noise{i + 1}" for i in range(len(examples))],
                                   gaussianize_examples=gaussianize_examples, form=form)
    return Pattern(field, design_colormap(design), **pattern_kw)
