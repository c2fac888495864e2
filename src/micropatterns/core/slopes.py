"""A pattern's slope pair: two more channels of its noise vector field, read as surface slopes.

A shiny pattern carries, beside its colour noises, the slopes ``(∂z/∂x, ∂z/∂y)`` of a relief
(METHOD §7, docs/shading.md). They are tiled and blended with the SAME tiles as the colour
noises — the same seed and tile scale, hence the same tile offsets and blending weights at
every uv — so that the relief moves with the colour, and they are never Gaussianised: the
blend of slopes must stay a slope, and LEAN reads their moments as slope moments.

The slopes are dimensionless (rise over run) and stored centred (mean 0), so the filtered
mean slope is the blend of the stored values with nothing to scale or subtract. Two sources
(:class:`SlopeSettings`):

* ``images``: two slope images ``(sx, sy)`` in image units: ``s = relief · (v − mean v)``
  (the ``ridges`` preset's images carry the slopes of one height as ``0.5 + s / 6σ``);
* ``height``: one height image h (e.g. the colour's own example, so that the relief follows
  the colour): ``s = relief · ∂h/∂(texel)`` by periodic central differences, x along the
  columns, y along the rows: ``relief`` is the height, in texels of the example, of a step of 1
  in h.

Their moment pyramid (means and variances) and covariance pyramid (the cross term) are the
:class:`~micropatterns.core.moments.MomentPyramid` of a two-channel
:class:`~micropatterns.core.field.NoiseField`, built once with the pair.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import MicropatternsError
from ..io.examples import check_example
from .field import NoiseField

#: The two sources of a slope pair and how many images each takes.
SOURCES = {"images": 2, "height": 1}
#: Largest accepted relief: past it the slopes' squares in the float32 chains lose the base
#: roughness entirely (an RMS slope of 1e4 is a wall at 89.99°, as Lighting's amplitude bound).
MAX_RELIEF = 1e4


@dataclass(frozen=True)
class SlopeSettings:
    """Where a slope pair comes from and its scale.

    Attributes
    ----------
    source : {"images", "height"}
        Two slope images, or one height image differentiated (module docstring).
    relief : float
        ``images``: slope per unit of image value; ``height``: the height, in example texels,
        of a step of 1 in the height image.
    """

    source: str = "height"
    relief: float = 1.0

    def __post_init__(self):
        if self.source not in SOURCES:
            raise MicropatternsError(f"slope source {self.source!r} is unknown: use {' or '.join(SOURCES)}")
        r = self.relief
        if isinstance(r, bool) or not isinstance(r, (int, float)) or not (np.isfinite(r) and 0 < r <= MAX_RELIEF):
            raise MicropatternsError(f"relief {r!r} must be a positive number up to {MAX_RELIEF:g}")

    def manifest(self) -> dict:
        """The settings as a bake manifest records them."""
        return {"source": self.source, "relief": float(self.relief)}


def height_slopes(height: np.ndarray, relief: float) -> list[np.ndarray]:
    """``relief · (∂h/∂x, ∂h/∂y)`` per texel of a periodic height ``(W, W)``: periodic central
    differences, x along the columns, y along the rows; two ``(W, W)`` float64 arrays."""
    h = np.asarray(height, np.float64)
    gx = 0.5 * (np.roll(h, -1, axis=1) - np.roll(h, 1, axis=1))
    gy = 0.5 * (np.roll(h, -1, axis=0) - np.roll(h, 1, axis=0))
    return [relief * gx, relief * gy]


def slope_examples(arrays, settings: SlopeSettings, names=None) -> list[np.ndarray]:
    """The two centred slope examples ``(W, W)`` of ``arrays`` (two slope images or one
    height, as ``settings.source`` says; example units), checked as noise examples."""
    arrays = [arrays] if isinstance(arrays, np.ndarray) and arrays.ndim == 2 else list(arrays)
    want = SOURCES[settings.source]
    if len(arrays) != want:
        raise MicropatternsError(f"a slope pair from {settings.source} takes {want} image(s), not {len(arrays)}")
    names = list(names) if names else [f"slope{i + 1}" for i in range(want)]
    arrays = [check_example(a, n) for a, n in zip(arrays, names)]
    if want == 2 and arrays[0].shape != arrays[1].shape:
        raise MicropatternsError(f"the slope images {names[0]} ({arrays[0].shape[1]}x{arrays[0].shape[0]}) and "
                                 f"{names[1]} ({arrays[1].shape[1]}x{arrays[1].shape[0]}) differ in size: give "
                                 "two images of one size")
    if settings.source == "height":
        out = height_slopes(arrays[0], settings.relief)
    else:
        out = [settings.relief * a for a in arrays]
    # Centred: a periodic height's slopes have mean 0 exactly; images are centred on their own
    # mean (a tilt of the whole surface is not a micro-relief).
    return [o - o.mean() for o in out]


@dataclass
class SlopePair:
    """Two slope channels tiled with a colour field's tiles, and their moment pyramids.

    Attributes
    ----------
    field : NoiseField
        Two channels ``(sx, sy)`` in slope units, not Gaussianised, with the colour field's
        seed, tile scale, moment form and sharpening: :attr:`NoiseField.pyramid` holds the
        moment pyramid (E1, E2, V1, V2) and the covariance pyramid (C12).
    settings : SlopeSettings
    """

    field: NoiseField
    settings: SlopeSettings

    @classmethod
    def build(cls, arrays, settings: SlopeSettings, colour: NoiseField, names=None) -> "SlopePair":
        """The slope pair of ``arrays`` (two slope images or one height, example units) for the
        colour field ``colour``: same size, same tiles."""
        if not isinstance(settings, SlopeSettings):
            raise MicropatternsError(f"settings={settings!r}: give a SlopeSettings (micropatterns.core.slopes)")
        ex = slope_examples(arrays, settings, names)
        if ex[0].shape[0] != colour.side:
            raise MicropatternsError(
                f"the slope pair is {ex[0].shape[0]}x{ex[0].shape[0]} but the colour noises are "
                f"{colour.side}x{colour.side}: the slopes are read over the same probes, give images of the "
                "colour noises' size")
        top = max(float(np.max(np.abs(e))) for e in ex)
        if top == 0.0:
            raise MicropatternsError("the slope pair is flat (every slope 0): give a height or slopes that vary")
        field = NoiseField.from_arrays(ex, seed=colour.seed, gaussianize_examples=False,
                                       tile_scale=colour.tile_scale, form=colour.form, names=["slope_x", "slope_y"],
                                       sharpen=colour.sharpen)
        return cls(field, settings)

    def same_tiles(self, colour: NoiseField) -> bool:
        """Whether the pair is tiled with ``colour``'s tiles (same offsets and weights) over
        the same probes (same side)."""
        return self.field.geometry == colour.geometry and self.field.side == colour.side

    @property
    def mean(self) -> np.ndarray:
        """The global mean slope ``(2,)`` (0 up to rounding: the examples are centred)."""
        return self.field.mean

    def sample(self, uv) -> np.ndarray:
        """The unfiltered slopes at ``uv`` ``(..., 2)`` example periods -> ``(..., 2)``."""
        return self.field.sample(uv)

    def moments(self, uv, duv_dx, duv_dy, estimator=None):
        """The footprint's mean slope ``(..., 2)`` and slope covariance ``(..., 2, 2)``
        (:meth:`NoiseField.moments`, the colour's estimator)."""
        return self.field.moments(uv, duv_dx, duv_dy, estimator=estimator)
