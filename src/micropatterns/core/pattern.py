"""A pattern: a noise field seen through a colour map, P(u) = C(N(u)) (METHOD §1).

The four ways to colour a pixel, all returning linear RGB ``(..., 3)``:

* :meth:`Pattern.sample` — unfiltered, C(N(uv)) at one point;
* :meth:`Pattern.naive` — C(μ̂): the colour map of the footprint mean (the "naive MIP");
* :meth:`Pattern.filtered` — the method: the footprint is covered by probes (see
  :func:`~micropatterns.core.estimate.probe_layout`), each probe's mean and covariance are
  estimated from the moment pyramids (eq. 51, 54, 58), and the pixel's colour is the
  average of S(μ̂_p, σ̂_p) over its probes — a Gaussian mixture rather than one Gaussian
  fitted to the whole footprint. With one probe (``probes=1``) both are the seed's
  S(μ̂, σ̂); ``mixture=False`` collapses the probes first (eq. 52, 55, 56);
* :meth:`Pattern.reference` — the ground truth: dense stratified supersampling of
  :meth:`sample` over the footprint (see :mod:`micropatterns.reference`).
"""

from __future__ import annotations

import numpy as np

from ..errors import MicropatternsError
from .batch import map_points
from .colorfilter import DEFAULT_KEEP, DEFAULT_RATIO, ColorTable
from .colormap import Colormap, fold_transforms
from .correlated import check_filter, colour_filter as apply_colour_filter
from .estimate import DEFAULT_MAX_ANISO, DEFAULT_PROBES, over_footprints
from .field import NoiseField, footprints
from .reference import supersample
from .settings import EstimatorSettings, HasEstimator


class Pattern(HasEstimator):
    """A field plus a colour map.

    Parameters
    ----------
    field : NoiseField
    cmap : Colormap
        In example units (the units of the images the field was made from); a Gaussianised
        field folds T⁻¹ into it.
    probes, max_aniso : int
        Default estimator settings of :meth:`naive` and :meth:`filtered`.
    ratio, keep : float
        σ-ladder ratio and resolution policy of the colour table
        (:class:`~micropatterns.core.colorfilter.ColorTable`).
    colour_filter : {"diagonal", "correlated"}
        Default S of :meth:`colour_of_moments` and :meth:`filtered`: the variances only, or
        the full covariance (:func:`~micropatterns.core.correlated.correlated_lookup`).
    subtexel : bool
        Default of :meth:`filtered`: probe covariances from the probe grid, the local
        linear variation of the blended field over each cell with the pyramid's variances
        as a floor (:func:`~micropatterns.core.estimate.grid_corrected_covariance`). Off by
        default: the GPU path has no probe grid to take it from.

    Attributes
    ----------
    cmap : Colormap
        The map as given.
    field_cmap : Colormap
        The map in field units, the one every method reads.
    table : ColorTable
    """

    def __init__(self, field: NoiseField, cmap: Colormap, *, probes: int = DEFAULT_PROBES,
                 max_aniso: int = DEFAULT_MAX_ANISO, ratio: float = DEFAULT_RATIO,
                 keep: float = DEFAULT_KEEP, colour_filter: str = "diagonal", subtexel: bool = False):
        if cmap.ndim != field.k:
            raise MicropatternsError(
                f"colour map {cmap.name!r} is {cmap.ndim}D but the field has {field.k} noise(s): "
                "a 1D map takes one noise, a 2D map two"
            )
        self.field = field
        self.cmap = cmap
        self.estimator = EstimatorSettings(probes=probes, max_aniso=max_aniso, colour_filter=colour_filter,
                                           subtexel=subtexel)
        self.field_cmap = fold_transforms(cmap, field.transforms)
        self.table = ColorTable.build(self.field_cmap, 2.0 * field.std, ratio, keep)

    # ------------------------------------------------------------------ colour of values
    def colour(self, values: np.ndarray) -> np.ndarray:
        """C(N) for field values ``(..., k)``."""
        values = np.asarray(values, dtype=np.float64)
        flat = values.reshape(-1, values.shape[-1])
        return map_points(self.field_cmap.lookup, flat).reshape(values.shape[:-1] + (3,))

    def colour_of_moments(self, mean: np.ndarray, cov: np.ndarray, colour_filter: str | None = None) -> np.ndarray:
        """S(μ, Σ): ``(..., k)``, ``(..., k, k)`` -> ``(..., 3)``.

        ``colour_filter`` (default: the pattern's) is ``"diagonal"`` (the variances of Σ
        only) or ``"correlated"`` (the full 2×2 Σ; the same as diagonal for a 1D map).
        """
        name = self.colour_filter if colour_filter is None else check_filter(colour_filter)
        # Not chunked through map_points: it may run inside the pool already (the mixture
        # path), and the correlated filter loops over its nodes, so its peak memory is
        # that of one diagonal lookup.
        return apply_colour_filter(self.table, mean, cov, name)

    # ------------------------------------------------------------------ the four modes
    def sample(self, uv) -> np.ndarray:
        """Unfiltered colour at ``uv`` (``(..., 2)`` example periods)."""
        return self.colour(self.field.sample(uv))

    def naive(self, uv, duv_dx, duv_dy, *, probes: int | None = None, max_aniso: int | None = None):
        """C(μ̂): the colour map of the estimated footprint mean."""
        s = self.estimator.with_(probes=probes, max_aniso=max_aniso)
        mean, _ = self.field.moments(uv, duv_dx, duv_dy, probes=s.probes, max_aniso=s.max_aniso)
        return self.colour(mean)

    def filtered(self, uv, duv_dx, duv_dy, *, probes: int | None = None,
                 max_aniso: int | None = None, mixture: bool = True, colour_filter: str | None = None,
                 subtexel: bool | None = None):
        """The filtered colour of each pixel footprint ``uv + s·dx + t·dy``, s, t ∈ [−½, ½].

        Parameters
        ----------
        uv, duv_dx, duv_dy : (..., 2) float
            Pixel centres and screen derivatives of uv, example periods.
        probes : int, optional
            Probes per side: 0 = automatic (the default), 1 = the seed's method.
        max_aniso : int, optional
        mixture : bool
            Average S over the probes (default) or apply S once to the collapsed moments.
        colour_filter : {"diagonal", "correlated"}, optional
            S of every probe (mixture) or of the collapsed moments; default: the pattern's.
        subtexel : bool, optional
            Sub-texel probe covariance (see the class); default: the pattern's.

        Returns
        -------
        (..., 3) float64 linear RGB
        """
        s = self.estimator.with_(probes=probes, max_aniso=max_aniso, mixture=mixture,
                                 colour_filter=colour_filter, subtexel=subtexel)
        name = s.colour_filter
        if not s.mixture:
            mean, cov = self.field.moments(uv, duv_dx, duv_dy, probes=s.probes, max_aniso=s.max_aniso,
                                           subtexel=s.subtexel)
            return self.colour_of_moments(mean, cov, name)
        uv, dx, dy, shape = footprints(uv, duv_dx, duv_dy)
        pyr, geom = self.field.pyramid, self.field.geometry

        def per_probe(means, covs):
            return self.colour_of_moments(means, covs, name).mean(axis=-2)

        out = map_points(lambda a, b, c: over_footprints(pyr, geom, a, b, c, per_probe, probes=s.probes,
                                                         max_aniso=s.max_aniso, subtexel=s.subtexel), uv, dx, dy)
        return out.reshape(shape + (3,))

    def reference(self, uv, duv_dx, duv_dy, spp: int | None = None, *, seed: int = 0):
        """Supersampled average colour over each footprint (linear RGB)."""

        return supersample(self, uv, duv_dx, duv_dy, spp=spp, seed=seed).colour
