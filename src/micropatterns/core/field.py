"""A noise vector field: k examples tiled and blended with shared offsets, and their moments.

This is the object the rest of the pipeline passes around: it owns the examples (in field
units, Gaussianised by default), the per-channel transforms T, the tiling geometry, and the
moment pyramids built from them once.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field as dc_field
from pathlib import Path

import numpy as np

from ..errors import MicropatternsError
from ..io.examples import check_example, load_examples
from .batch import map_points, map_tasks
from .estimate import Geometry, footprint_estimate, texel_estimate
from .example import gaussianize
from .moments import MomentPyramid
from .noise import tiling_and_blending
from .settings import EstimatorSettings

#: The largest |value| of an example used as it is (``gaussianize_examples=False``): the moment
#: chains are stored in float32, as on the GPU, so squares and products must stay below float32's
#: 3.4e38 (1e36 here).
MAX_RAW_VALUE = 1e18
#: The smallest standard deviation of such an example: below it the variance (1e-36) underflows
#: float32's normal range and the bake looks constant.
MIN_RAW_STD = 1e-18
from .noise import check_seed
from .texture import MipChain


def check_uv(name: str, a) -> np.ndarray:
    """Coordinates for the estimators: finite floats with a last axis of 2."""
    try:
        raw = np.asarray(a) if a is not None else None
    except (TypeError, ValueError):     # ragged nested lists
        raise MicropatternsError(f"{name} must be a float array of shape (..., 2)") from None
    # None would become NaN and complex values lose their imaginary part with a warning:
    # both are the wrong kind of argument, not bad numbers.
    if raw is None or raw.dtype.kind not in "biuf":
        kind = "None" if raw is None else f"of dtype {raw.dtype}"
        raise MicropatternsError(f"{name} is {kind}: give a real float array of shape (..., 2)")
    a = raw.astype(np.float64)
    if a.ndim < 1 or a.shape[-1] != 2:
        raise MicropatternsError(f"{name} has shape {a.shape}: expected (..., 2), one (u, v) per point")
    if not np.all(np.isfinite(a)):
        raise MicropatternsError(f"{name} holds NaN or inf: give finite coordinates")
    if a.size and np.max(np.abs(a)) > 1e6:
        raise MicropatternsError(
            f"{name} reaches |{np.max(np.abs(a)):.3g}| periods: beyond 1e6 float precision breaks tiling; wrap uv first"
        )
    return a


def footprints(uv, duv_dx, duv_dy):
    """Validated, broadcast and flattened pixel footprints: three ``(n, 2)`` and the shape."""
    # Each argument's own check first: MicropatternsError is a ValueError, and the broadcast
    # below must not swallow its message.
    checked = [check_uv("uv", uv), check_uv("duv_dx", duv_dx), check_uv("duv_dy", duv_dy)]
    try:
        uv, dx, dy = np.broadcast_arrays(*checked)
    except ValueError:
        raise MicropatternsError(
            f"uv {np.shape(uv)}, duv_dx {np.shape(duv_dx)} and duv_dy {np.shape(duv_dy)} do not broadcast: "
            "give arrays of one shape (..., 2), or (2,) for a derivative shared by all points"
        ) from None
    shape = uv.shape[:-1]
    return uv.reshape(-1, 2), dx.reshape(-1, 2), dy.reshape(-1, 2), shape


@dataclass
class NoiseField:
    """k-channel tiling-and-blending noise with its moment pyramids.

    Attributes
    ----------
    examples : (k, W, W) float64
        The examples in field units (Gaussian space when ``transforms`` are set).
    transforms : list of GaussianTransform or None
        Per channel, T (example units -> field units) or None when not Gaussianised.
    seed : int
    tile_scale : float
    form : {"centred", "raw"}
        Moment storage form (see :mod:`micropatterns.core.moments`).
    names : list of str
    sharpen : bool
        Deblurred mean pyramid (see :mod:`micropatterns.core.moments`).
    """

    examples: np.ndarray
    transforms: list
    seed: int = 0
    tile_scale: float = 1.0
    form: str = "centred"
    names: list = dc_field(default_factory=list)
    sharpen: bool = True

    def __post_init__(self):
        ex = np.asarray(self.examples, dtype=np.float64)
        self.examples = ex
        self.pyramid = MomentPyramid.build(ex, self.form, self.sharpen)
        self.geometry = Geometry(int(self.seed), float(self.tile_scale))

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_arrays(cls, arrays, *, seed: int = 0, gaussianize_examples: bool = True,
                    tile_scale: float = 1.0, form: str = "centred", names=None, resize: bool = False,
                    sharpen: bool = True):
        """Field from 2D arrays (same square power-of-two size), in example units."""

        if isinstance(arrays, np.ndarray) and arrays.ndim == 2:
            arrays = [arrays]
        if not isinstance(arrays, (list, tuple, np.ndarray)):
            raise MicropatternsError(f"arrays={arrays!r:.60}: give a 2D array or a list of 1 to 4 of them")
        arrays = list(arrays)
        if not 1 <= len(arrays) <= 4:
            raise MicropatternsError(f"a field takes 1 to 4 examples, not {len(arrays)}")
        names = list(names) if names else [f"noise{i + 1}" for i in range(len(arrays))]
        # Each example's checks (a copy, its finiteness, its range) on the pool's threads, the
        # first failing one's message raised as before (a noise edit's two: 5 ms of one thread).
        arrays = map_tasks(lambda an: check_example(*an, resize=resize), list(zip(arrays, names)))
        shapes = {a.shape for a in arrays}
        if len(shapes) > 1:
            desc = " but ".join(f"{n} is {a.shape[1]}x{a.shape[0]}" for n, a in zip(names, arrays))
            raise MicropatternsError(f"{desc}: the noises of one field must have the same size")
        if not np.isfinite(tile_scale) or tile_scale <= 0:
            raise MicropatternsError(f"tile scale {tile_scale} must be a positive number")
        if gaussianize_examples:
            pairs = map_tasks(gaussianize, arrays)      # a sort each, which lets go of the GIL
            ex = np.stack([p[0] for p in pairs])
            transforms = [p[1] for p in pairs]
        else:
            def spread(a):      # the std only below the bound: above it, it overflows (a warning)
                top = float(np.max(np.abs(a)))
                return top, float(np.std(a)) if top <= MAX_RAW_VALUE else None

            for n, (top, sd) in zip(names, map_tasks(spread, arrays)):
                # In example units the moments square the values (and their products): past this
                # they overflow the float32 chains into inf and warnings.
                if top > MAX_RAW_VALUE:
                    raise MicropatternsError(
                        f"{n} holds values up to {top:.3g}: without Gaussianisation the moment pyramids "
                        f"square them and overflow; rescale it to |x| <= {MAX_RAW_VALUE:.0e}, or drop "
                        "--no-gaussianize")
                # ... and below this their variance underflows float32 (a constant-looking bake).
                if sd < MIN_RAW_STD:
                    raise MicropatternsError(
                        f"{n} has a standard deviation of {sd:.3g}: without Gaussianisation the moment "
                        f"pyramids lose a variance that small; rescale it to a std of at least "
                        f"{MIN_RAW_STD:.0e}, or drop --no-gaussianize")
            ex = np.stack(arrays)
            transforms = [None] * len(arrays)
        return cls(ex, transforms, check_seed(seed), float(tile_scale), form, names, bool(sharpen))

    @classmethod
    def from_images(cls, paths, *, seed: int = 0, gaussianize_examples: bool = True,
                    channel: str = "luma", resize: bool = False, tile_scale: float = 1.0,
                    form: str = "centred", sharpen: bool = True):
        """Field from grey example images (8/16-bit, grey/RGB/RGBA/palette PNG, JPEG)."""

        if isinstance(paths, (str, bytes)) or hasattr(paths, "__fspath__"):
            paths = [paths]
        if not isinstance(paths, (list, tuple)) or not all(
                isinstance(p, (str, bytes)) or hasattr(p, "__fspath__") for p in paths):
            raise MicropatternsError(f"paths={paths!r}: give an image path or a list of 1 to 4 of them")
        check_seed(seed)   # before the slow loading
        arrays = load_examples(list(paths), channel=channel, resize=resize)
        return cls.from_arrays(arrays, seed=seed, gaussianize_examples=gaussianize_examples,
                               tile_scale=tile_scale, form=form, names=[Path(p).name for p in paths],
                               sharpen=sharpen)

    # ------------------------------------------------------------------ properties
    @property
    def k(self) -> int:
        return self.examples.shape[0]

    @property
    def side(self) -> int:
        return self.examples.shape[1]

    @property
    def gaussianized(self) -> bool:
        return self.transforms[0] is not None

    @property
    def mean(self) -> np.ndarray:
        return self.pyramid.mean

    @property
    def std(self) -> np.ndarray:
        return self.pyramid.std

    # ------------------------------------------------------------------ evaluation
    @functools.cached_property
    def _level0(self) -> MipChain:
        """Level 0's means alone, the noise :meth:`sample` blends: made when first sampled (a
        bake never samples; the copy was 4-8 ms of a viewer's 512² noise edit)."""
        return MipChain.from_levels([self.pyramid.chain.level(0)[..., : self.k]])

    def sample(self, uv) -> np.ndarray:
        """The noise at ``uv`` (``(..., 2)`` example periods) -> ``(..., k)`` field units."""
        uv = check_uv("uv", uv)
        flat = uv.reshape(-1, 2)
        level0 = self._level0       # here, not in each of the pool's threads
        out = map_points(lambda p: tiling_and_blending(level0, self.mean, p, self.seed, self.tile_scale), flat)
        return out.reshape(uv.shape[:-1] + (self.k,))

    def texel_moments(self, uv, lod):
        """Eq. 51/54/58: mean ``(..., k)`` and covariance ``(..., k, k)`` over a level-lod texel."""
        return texel_estimate(self.pyramid, self.geometry, check_uv("uv", uv), lod)

    def moments(self, uv, duv_dx, duv_dy, estimator: EstimatorSettings | None = None, *,
                probes: int | None = None, max_aniso: int | None = None, subtexel: bool | None = None,
                split: int | None = None):
        """Estimated mean ``(..., k)`` and covariance ``(..., k, k)`` of the noise over each
        pixel footprint ``uv + s·dx + t·dy``, ``s, t ∈ [−½, ½]`` (eq. 52, 55, 56).
        ``estimator`` (default ``EstimatorSettings()``) with the overrides given:
        ``subtexel``, see :func:`~micropatterns.core.estimate.grid_corrected_covariance` (off by
        default); ``split``, see :func:`~micropatterns.core.estimate.probe_layout`."""
        uv, dx, dy, shape = footprints(uv, duv_dx, duv_dy)
        s = (EstimatorSettings() if estimator is None else estimator).with_(
            probes=probes, max_aniso=max_aniso, subtexel=subtexel, split=split)
        mean, cov = map_points(
            lambda a, b, c: footprint_estimate(self.pyramid, self.geometry, a, b, c, s), uv, dx, dy)
        return mean.reshape(shape + (self.k,)), cov.reshape(shape + (self.k, self.k))

    def to_example_units(self, values: np.ndarray) -> np.ndarray:
        """Apply T⁻¹ per channel (identity where not Gaussianised): ``(..., k)``."""
        out = np.array(values, dtype=np.float64)
        for i, t in enumerate(self.transforms):
            if t is not None:
                out[..., i] = t.inverse(out[..., i])
        return out
