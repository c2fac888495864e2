"""A pattern: a noise field seen through a colour map, P(u) = C(N(u)) (METHOD §1).

The four ways to colour a pixel, all returning linear RGB ``(..., 3)``:

* :meth:`Pattern.sample` — unfiltered, C(N(uv)) at one point;
* :meth:`Pattern.naive` — C(μ̂): the colour map of the footprint mean (the "naive MIP");
* :meth:`Pattern.filtered` — the method: S(μ̂, σ̂) from the moment estimators and the
  pre-filtered table;
* :meth:`Pattern.reference` — the ground truth: dense stratified supersampling of
  :meth:`sample` over the footprint (see :mod:`micropatterns.reference`).
"""

from __future__ import annotations

import numpy as np

from .colorfilter import DEFAULT_KEEP, DEFAULT_RATIO, ColorTable
from .colormap import Colormap, fold_transforms
from .errors import MicropatternsError
from .estimate import DEFAULT_MAX_ANISO, DEFAULT_PROBES
from .field import NoiseField


class Pattern:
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
        (:class:`~micropatterns.colorfilter.ColorTable`).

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
                 keep: float = DEFAULT_KEEP):
        if cmap.ndim != field.k:
            raise MicropatternsError(
                f"colour map {cmap.name!r} is {cmap.ndim}D but the field has {field.k} noise(s): "
                "a 1D map takes one noise, a 2D map two"
            )
        self.field = field
        self.cmap = cmap
        self.probes = int(probes)
        self.max_aniso = int(max_aniso)
        self.field_cmap = fold_transforms(cmap, field.transforms)
        self.table = ColorTable.build(self.field_cmap, 2.0 * field.std, ratio, keep)

    # ------------------------------------------------------------------ colour of values
    def colour(self, values: np.ndarray) -> np.ndarray:
        """C(N) for field values ``(..., k)``."""
        return self.field_cmap.lookup(values)

    def colour_of_moments(self, mean: np.ndarray, cov: np.ndarray) -> np.ndarray:
        """S(μ, Σ) with the diagonal of Σ: ``(..., k)``, ``(..., k, k)`` -> ``(..., 3)``."""
        var = np.diagonal(cov, axis1=-2, axis2=-1)
        return self.table.lookup(mean, np.sqrt(np.maximum(var, 0.0)))

    # ------------------------------------------------------------------ the four modes
    def sample(self, uv) -> np.ndarray:
        """Unfiltered colour at ``uv`` (``(..., 2)`` example periods)."""
        return self.colour(self.field.sample(uv))

    def _moments(self, uv, dx, dy, probes, max_aniso):
        return self.field.moments(uv, dx, dy, probes=probes or self.probes,
                                  max_aniso=max_aniso or self.max_aniso)

    def naive(self, uv, duv_dx, duv_dy, *, probes: int | None = None, max_aniso: int | None = None):
        """C(μ̂): the colour map of the estimated footprint mean."""
        mean, _ = self._moments(uv, duv_dx, duv_dy, probes, max_aniso)
        return self.colour(mean)

    def filtered(self, uv, duv_dx, duv_dy, *, probes: int | None = None, max_aniso: int | None = None):
        """S(μ̂, σ̂): the filtered colour of each pixel footprint."""
        mean, cov = self._moments(uv, duv_dx, duv_dy, probes, max_aniso)
        return self.colour_of_moments(mean, cov)

    def reference(self, uv, duv_dx, duv_dy, spp: int | None = None, *, seed: int = 0):
        """Supersampled average colour over each footprint (linear RGB)."""
        from .reference import supersample

        return supersample(self, uv, duv_dx, duv_dy, spp=spp, seed=seed).colour
