"""Gabor and phasor noise as a pattern: the field the estimator reads and the colour-mapped pattern, with the presets' noise."""

from __future__ import annotations

import numpy as np

from ..core.colormap import Colormap, builtin
from ..core.field import check_uv
from ..core.pattern import Pattern
from ..errors import MicropatternsError
from .gabor import GaborNoise, gabor_noise
from .gabor_moments import footprint_mixture, footprint_moments

# ------------------------------------------------------------------------------ pattern

class GaborField:
    """A procedural (Re, Im) Gabor field with the interface of a
    :class:`~micropatterns.core.field.NoiseField` that the pattern, the reference and the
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

        return gabor_noise(self.noise, check_uv("uv", uv))

    def moments(self, uv, duv_dx, duv_dy, **_estimator_settings):
        """:func:`footprint_moments` (the estimator settings of image fields do not apply)."""
        return footprint_moments(self.noise, uv, duv_dx, duv_dy)


#: Field values the phasor colour map spans per axis (the noise has unit variance).
PHASOR_RANGE = 4.0


def phasor_colormap(cmap):
    """A phasor map (profile ∘ atan2 around the centre of its domain) on the field's
    domain ``[−PHASOR_RANGE, PHASOR_RANGE]²``, centred on (0, 0)."""

    if cmap.ndim != 2:
        raise MicropatternsError(f"colour map {cmap.name!r} is 1D: a phasor pattern needs a 2D map (profile ∘ atan2)")
    return Colormap(cmap.texels, ((-PHASOR_RANGE, PHASOR_RANGE),) * 2, cmap.name, dict(cmap.meta))


class GaborPattern(Pattern):
    """A :class:`GaborField` through a 2D colour map: the procedural route.

    ``sample``, ``colour``, ``colour_of_moments`` and ``reference`` are the image
    pattern's; ``naive`` and ``filtered`` read the closed-form moments instead of
    pyramids (no probes). Its estimator's ``colour_filter``: ``"diagonal"`` (default, as the
    image patterns) or ``"correlated"`` (the Re/Im covariance too: 3–13 % less error with the
    quadrant mixture, 35–45 % more GPU time; docs/phasor.md).
    """

    def __init__(self, field: GaborField, cmap, **kw):
        super().__init__(field, phasor_colormap(cmap), **kw)

    def naive(self, uv, duv_dx, duv_dy, _estimator=None, **_estimator_settings):
        """C(μ): the colour map of the closed-form footprint mean."""
        mean, _ = self.field.moments(uv, duv_dx, duv_dy)
        return self.colour(mean)

    def image_derivatives(self, uv, duv_dx, duv_dy, valid=None, **_estimator_settings):
        """Zeros ``(H, W, 2)`` each: the real-time estimator's gradient floor belongs to the
        probes of image fields; the closed-form moments need none (phasor.frag has none)."""
        z = np.zeros(np.shape(uv)[:2] + (2,))
        return z, z.copy()

    def filtered(self, uv, duv_dx, duv_dy, estimator=None, *, mixture: bool | None = None,
                 colour_filter: str | None = None, **_estimator_settings):
        """The filtered colour, ``(..., 3)`` linear RGB: the average of S over the four
        quadrants' closed-form moments (:func:`footprint_mixture`), or without the mixture
        S(μ, Σ) of the whole footprint's (``estimator``, default the pattern's, with the
        ``mixture`` and ``colour_filter`` given)."""
        s = (self.estimator if estimator is None else estimator).with_(mixture=mixture, colour_filter=colour_filter)
        if not s.mixture:
            mean, cov = self.field.moments(uv, duv_dx, duv_dy)
            return self.colour_of_moments(mean, cov, s.colour_filter)
        mean, cov = footprint_mixture(self.field.noise, uv, duv_dx, duv_dy)
        return self.colour_of_moments(mean, cov, s.colour_filter).mean(axis=-2)



#: The procedural presets' noise, at the wavelength of the image presets (32 texels).
def preset_noise(side: int = 1024, seed: int = 0) -> GaborNoise:
    """The Gabor noise of the ``phasor-*`` presets on a ``side``-texel period: frequency
    ``side / 32`` cycles per period, orientation 0.5, bandwidth 0.15 (as
    :func:`micropatterns.presets._phasor`)."""
    return GaborNoise(frequency=side / 32.0, orientation=0.5, bandwidth=0.15, seed=seed)


def gabor_preset(profile: str, side: int = 1024, seed: int = 0, **pattern_kw) -> GaborPattern:
    """The procedural route of preset ``phasor-<profile>``."""

    return GaborPattern(GaborField(preset_noise(side, seed), side), builtin(f"phasor-{profile}"), **pattern_kw)
