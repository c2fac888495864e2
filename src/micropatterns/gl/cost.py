"""What a filtered pixel costs on the GPU, counted from the GLSL library: the texture fetches
of ``plane.frag``'s filtered mode (``MP_MODE`` 2) for the probes a footprint gets.

Mirrors the shaders call for call (a *fetch* is one ``textureLod`` call; the moment fetches
are trilinear, the colour-table fetches bilinear at level 0):

* ``mp_texel_estimate`` (estimate.glsl): 3 moment fetches, one per tile, and 3 covariance
  fetches more when the program reads the covariance (``MP_COVARIANCE``: the correlated
  colour filter of a 2D map);
* ``mp_color_table_var`` (colortable.glsl): 4 table fetches for a 2D map, 2 for a 1D map;
  ``mp_color_table_full`` (correlated.glsl): that lookup once per node of the correlated
  rule (``MP_CORR_NODES``);
* with the probe mixture (``MP_MIXTURE``) the colour filter runs once per probe, otherwise once
  on the collapsed moments;
* the gradient floor (``MP_GRADIENT``) differences the first probe's mean across the pixel
  quad (``dFdx``/``dFdy``): no fetch.
"""

from __future__ import annotations

import numpy as np

from ..core.correlated import DEFAULT_NODES
from ..core.estimate import probe_layout
from ..core.settings import EstimatorSettings


def fetches_per_probe(k: int, colour_filter: str, mixture: bool) -> tuple[int, int]:
    """``(moment and covariance fetches, colour-table fetches)`` of one probe's estimate and,
    with the mixture, its colour lookup."""
    correlated = colour_filter == "correlated" and k == 2
    moments = 3 * (2 if correlated else 1)
    table = (4 if k == 2 else 2) * (DEFAULT_NODES if correlated else 1)
    return moments, table if mixture else 0


def filtered_cost(dx: np.ndarray, dy: np.ndarray, side: int, k: int, settings: EstimatorSettings) -> dict:
    """The mean probes and texture fetches per pixel of the filtered mode over footprints
    ``dx, dy`` (``(..., 2)`` example periods), for an example of ``side`` texels, ``k``
    noises and the estimator ``settings``.

    Returns
    -------
    dict
        ``probes_per_pixel`` (mean of ns · nt, :func:`micropatterns.core.estimate.probe_layout`),
        ``fetches_per_pixel`` (mean texture fetches), ``max_fetches_per_pixel``.
    """
    dx = np.broadcast_to(np.asarray(dx, np.float64), np.broadcast_shapes(np.shape(dx), np.shape(dy)))
    dy = np.broadcast_to(np.asarray(dy, np.float64), dx.shape)
    ns, nt, _ = probe_layout(dx, dy, int(side), settings)
    n = (ns * nt).astype(np.float64)
    moments, lookup = fetches_per_probe(k, settings.colour_filter, True)
    # With the mixture every probe is looked up; collapsed, one lookup per pixel.
    fetches = n * moments + (n * lookup if settings.mixture else lookup)
    return {"probes_per_pixel": float(n.mean()), "fetches_per_pixel": float(fetches.mean()),
            "max_fetches_per_pixel": int(fetches.max())}
