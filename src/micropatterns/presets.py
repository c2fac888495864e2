"""Built-in patterns: generated examples and colour maps, no files needed.

Each preset is a recipe ``(size, seed) -> (examples, colour map)``; :func:`load_preset`
turns it into a :class:`~micropatterns.core.pattern.Pattern`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from .core.colormap import PROFILES, Colormap, builtin
from .core.example import SECOND_SEED, gabor_pair, spectral_noise
from .core.field import NoiseField
from .core.noise import check_seed
from .core.pattern import Pattern
from .core.settings import EstimatorSettings
from .core.slopes import SlopePair, SlopeSettings
from .errors import MicropatternsError
from .io.budget import estimated_peak_bytes
from .io.images import MAX_SIDE
from .procedural.gabor_pattern import GaborField, GaborPattern, preset_noise
from .procedural.phasor import ROUTES, profile_colormap
from .shading.lean import slope_pair


@dataclass(frozen=True)
class Preset:
    name: str
    description: str
    make: Callable[[int, int], tuple[list[np.ndarray], Colormap]]
    #: A shiny preset's slope pair: its settings, and which of the colour examples is the height
    #: (the relief follows the colour: ``docs/shading.md``).
    slopes: Optional[tuple[SlopeSettings, int]] = None


def _bandpass(freq):
    return lambda size, seed: spectral_noise(size, kind="bandpass", frequency=freq * size / 256, bandwidth=0.4, seed=seed)


def _one(cmap: str, freq: float = 6.0):
    return lambda size, seed: ([_bandpass(freq)(size, seed)], builtin(cmap))


def _two(cmap: str, f1: float, f2: float, kind: str = "bandpass", angle: float = 0.0):
    def make(size, seed):
        kw = dict(kind=kind, bandwidth=0.4, angle=angle, anisotropy=6.0)
        a = spectral_noise(size, frequency=f1 * size / 256, seed=seed, **kw)
        b = spectral_noise(size, frequency=f2 * size / 256, seed=seed + SECOND_SEED, **kw)
        return [a, b], builtin(cmap)
    return make


def _phasor(profile: str, freq: float = 8.0):
    def make(size, seed):
        re, im = gabor_pair(size, frequency=freq * size / 256, angle=0.5, bandwidth=0.15, seed=seed)
        return [re, im], builtin(f"phasor-{profile}")
    return make


def _slopes(cmap: str, freq: float, angle: float, anisotropy: float):
    """Slope preset: the gradient (∂h/∂x, ∂h/∂y) of one oriented height noise, so the two
    noises are strongly correlated (shading.lean.slope_pair; ``--shading specular``)."""
    def make(size, seed):
        h = spectral_noise(size, kind="oriented", frequency=freq * size / 256, bandwidth=0.4, angle=angle,
                           anisotropy=anisotropy, seed=seed)
        return slope_pair(h), builtin(cmap)
    return make


PRESETS: dict[str, Preset] = {p.name: p for p in [
    Preset("green", "1D: band-pass noise through a smooth map of green shades (the paper's supplement §6.2.1)", _one("green")),
    Preset("rgb", "1D: band-pass noise through a saturated map with sharp red/green/blue changes (the paper's supplement §6.2.2)", _one("rgb")),
    Preset("camo", "2D: two independent band-pass noises through Voronoi colour cells (camouflage)", _two("cells", 5.0, 7.0)),
    Preset("rings", "2D: two band-pass noises through concentric rings (agate, wood)", _two("rings", 4.0, 6.0)),
    Preset("bark", "2D: two oriented anisotropic noises through stripes (bark, sediment)", _two("stripes", 6.0, 9.0, "oriented", 1.2)),
] + [
    Preset(f"phasor-{p}", f"2D: complex Gabor pair (Re, Im) through a {p} profile of atan2 (phasor waves)", _phasor(p))
    for p in PROFILES
] + [
    # Slope presets (normal-map filtering, docs/shading.md): two noises that are the slopes
    # of one height, correlated through the ridges' orientation.
    Preset("ridges", "slopes: gradient of oriented ridges at 35° — correlated slopes for --shading specular",
           _slopes("stripes", 6.0, 0.6, 8.0)),
    # Shiny presets: colour noises plus a slope pair, the gradient of the first colour noise
    # (core.slopes), at a relief that makes the RMS slope about 0.25 per axis (stone: 0.016 per
    # texel per unit height at any --preset-size, the frequencies scale with it; bark: 0.025
    # across the grain).
    Preset("shiny-stone", "2D + slopes: camo's cells with the relief of its first noise (a polished stone; "
                          "--shading specular, filtered normals)", _two("cells", 5.0, 7.0),
           (SlopeSettings("height", 16.0), 0)),
    Preset("shiny-bark", "2D + slopes: bark's stripes with the relief of its first noise (lacquered wood)",
           _two("stripes", 6.0, 9.0, "oriented", 1.2), (SlopeSettings("height", 10.0), 0)),
]}

PRESET_NAMES = tuple(PRESETS)


#: Smallest side of a preset's examples (its spectra need the room); the largest is MAX_SIDE.
MIN_PRESET_SIZE = 16


def preset_inputs(name: str, size: int = 512, seed: int = 0):
    """The examples ``[(size, size), ...]`` in [0, 1] and the colour map of a preset."""
    if name not in PRESETS:
        raise MicropatternsError(f"unknown preset {name!r}: choose one of {', '.join(PRESETS)}")
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < MIN_PRESET_SIZE \
            or size & (size - 1):
        raise MicropatternsError(f"preset size={size!r}: give a power of two from {MIN_PRESET_SIZE} to {MAX_SIDE}")
    if size > MAX_SIDE:     # refused up front with its memory, not a bare MemoryError
        raise MicropatternsError(
            f"preset size={size}: its pattern needs about {estimated_peak_bytes([size * size] * 2) / 1e9:,.1f} GB; "
            f"give a power of two from {MIN_PRESET_SIZE} to {MAX_SIDE}")
    return PRESETS[name].make(int(size), check_seed(seed))


def load_preset(name: str, size: int = 512, seed: int = 0, **pattern_kw):
    """A ready :class:`Pattern` for a preset; ``pattern_kw`` go to ``NoiseField.from_arrays``
    (``gaussianize_examples``, ``tile_scale``, ``form``) and ``Pattern`` (the rest)."""
    examples, cmap = preset_inputs(name, size, seed)
    return preset_pattern(name, examples, cmap, seed, **pattern_kw)


def preset_pattern(name: str, examples, cmap, seed: int = 0, **pattern_kw):
    """The :class:`Pattern` of already generated preset inputs (:func:`preset_inputs`), for
    callers that also show the inputs themselves; ``pattern_kw`` as in :func:`load_preset`."""

    field_keys = {"gaussianize_examples", "tile_scale", "form"}
    fkw = {k: v for k, v in pattern_kw.items() if k in field_keys}
    pkw = {k: v for k, v in pattern_kw.items() if k not in field_keys}
    field = NoiseField.from_arrays(examples, seed=seed, names=[f"{name}-{i + 1}" for i in range(len(examples))], **fkw)
    recipe = PRESETS[name].slopes if name in PRESETS else None
    if recipe is not None and "slopes" not in pkw:
        settings, height = recipe
        pkw["slopes"] = SlopePair.build([examples[height]], settings, field, names=[f"{name}-{height + 1}"])
    return Pattern(field, cmap, **pkw)


def phasor_pattern(profile: str = "sine", route: str = "procedural", *, size: int = 1024, seed: int = 0,
                   noises=None, colormap=None, estimator: EstimatorSettings = EstimatorSettings(), **field_kw):
    """A phasor pattern on either route.

    Parameters
    ----------
    profile : str
        Built-in profile or profile image (:func:`profile_colormap`).
    route : {"procedural", "example"}
    size : int
        Procedural: virtual texels per period. Example: side of the generated Gabor pair
        (as preset ``phasor-<profile>``). Both have a 32-texel wavelength.
    noises : list of paths, optional
        Example route: two noise images instead of the generated pair.
    colormap : path, optional
        A colour-map file instead of the profile's map (example route with ``noises``).
    estimator : EstimatorSettings
        The pattern's estimator settings (the procedural route reads its colour filter and mixture).
    field_kw
        ``gaussianize_examples``, ``form``, ``channel``, ``resize`` of the example field.

    Returns
    -------
    pattern : Pattern or GaborPattern
    inputs : list of str
    cmap_name : str
    """

    if route not in ROUTES:
        raise MicropatternsError(f"route {route!r} is unknown: use example or procedural")
    cmap = Colormap.load(colormap) if colormap is not None else profile_colormap(profile)
    if route == "procedural":
        if noises:
            raise MicropatternsError("the procedural route makes its own noise: drop --noise, or use --route example")
        pattern = GaborPattern(GaborField(preset_noise(size, seed), size), cmap, estimator=estimator)
        return pattern, [f"procedural:gabor@{size}"], cmap.name

    if noises:
        if len(noises) != 2:
            raise MicropatternsError(f"a phasor pattern takes two noises (Re, Im), not {len(noises)}")
        load = {k: field_kw[k] for k in ("gaussianize_examples", "form", "channel", "resize") if k in field_kw}
        field = NoiseField.from_images(list(noises), seed=seed, **load)
        return Pattern(field, cmap, estimator=estimator), [str(n) for n in noises], cmap.name

    examples, _ = preset_inputs("phasor-sine", size, seed)   # the Gabor pair; the map is ours
    kw = {k: field_kw[k] for k in ("gaussianize_examples", "form") if k in field_kw}
    pattern = preset_pattern(cmap.name, examples, cmap, seed, estimator=estimator, **kw)
    return pattern, [f"gabor_pair@{size}:re", f"gabor_pair@{size}:im"], cmap.name
