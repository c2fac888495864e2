"""The seed's experiments (METHOD §8): estimated against exact moments and colours, per footprint.

For a footprint of f texels, the evaluated region (``size`` × ``size`` level-0 texels from
the origin) is cut into ``(size / f)²`` square pixels, ``dx = (f/W, 0)``, ``dy = (0, f/W)``.
Per pixel:

* the reference colour and the exact μ, Σ, from dense stratified samples
  (:mod:`micropatterns.reference`);
* the estimated μ̂, Σ̂ (:meth:`NoiseField.moments`);
* ``unfiltered`` (one sample at the centre), ``naive`` = C(μ̂), and the four S variants
  ``exact_exact`` = S(μ, σ), ``approx_exact`` = S(μ̂, σ), ``exact_approx`` = S(μ, σ̂) and
  ``approx_approx`` = :meth:`Pattern.filtered` (the default method, S(μ̂, σ̂)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .metrics import mean_delta_e, moment_rmse, rmse, rmse_srgb
from .reference import supersample

VARIANTS = ("unfiltered", "naive", "exact_exact", "approx_exact", "exact_approx", "approx_approx")
DEFAULT_FOOTPRINTS = (1, 2, 4, 8, 16, 32, 64, 128)


@dataclass
class FootprintResult:
    """Everything measured at one footprint.

    ``images`` maps a name to an ``(n, n, c)`` array, n = size / f: ``reference``, the six
    :data:`VARIANTS` (linear RGB), ``mean`` / ``mean_exact`` (``(n, n, k)``), ``var`` /
    ``var_exact``, ``std`` / ``std_exact``. ``row`` is the footprint's ``metrics.json`` row.
    """

    footprint: int
    images: dict
    row: dict


def footprint_pixels(size: int, footprint: int, side: int):
    """Pixel centres ``(n, n, 2)`` and edges ``(2,)``, ``(2,)`` of the square grid."""
    n = max(1, size // footprint)
    c = (np.arange(n) + 0.5) * footprint / side
    uv = np.stack(np.meshgrid(c, c, indexing="xy"), -1)
    return uv, np.array([footprint / side, 0.0]), np.array([0.0, footprint / side])


def evaluate_footprint(pattern, size: int, footprint: int, *, probes: int | None = None,
                       spp: int | None = None, seed: int = 0, progress=None) -> FootprintResult:
    """Run the experiment at one footprint (see module docstring)."""
    field = pattern.field
    uv, dx, dy = footprint_pixels(size, footprint, field.side)
    ref = supersample(pattern, uv, dx, dy, spp=spp, seed=seed, progress=progress)
    mean, cov = field.moments(uv, dx, dy, probes=probes or pattern.probes, max_aniso=pattern.max_aniso)
    var = np.diagonal(cov, axis1=-2, axis2=-1)
    var_exact = np.diagonal(ref.cov, axis1=-2, axis2=-1)
    sd, sd_exact = np.sqrt(var), np.sqrt(var_exact)

    def s(mu, sigma):
        return pattern.table.lookup(mu, sigma)

    images = {
        "reference": ref.colour,
        "unfiltered": pattern.sample(uv),
        "naive": pattern.colour(mean),
        "exact_exact": s(ref.mean, sd_exact),
        "approx_exact": s(mean, sd_exact),
        "exact_approx": s(ref.mean, sd),
        "approx_approx": pattern.filtered(uv, dx, dy, probes=probes),
        "mean": mean, "mean_exact": ref.mean,
        "var": var, "var_exact": var_exact,
        "std": sd, "std_exact": sd_exact,
    }
    std = field.std
    row = {
        "footprint": int(footprint),
        "pixels": int(uv.shape[0] * uv.shape[1]),
        "spp": int(ref.spp),
        "mean_rmse": moment_rmse(mean, ref.mean, std),
        "std_rmse": moment_rmse(sd, sd_exact, std),
        "var_rmse": moment_rmse(var, var_exact, std * std),
        "color_rmse": {v: rmse(images[v], ref.colour) for v in VARIANTS},
        "color_rmse_srgb": {v: rmse_srgb(images[v], ref.colour) for v in VARIANTS},
        "color_delta_e": {v: mean_delta_e(images[v], ref.colour) for v in VARIANTS},
    }
    return FootprintResult(int(footprint), images, row)
