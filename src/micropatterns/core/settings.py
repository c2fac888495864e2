"""The estimator's settings: one frozen object, validated once when it is made (as
:class:`micropatterns.shading.lean.Lighting`), instead of loose ``probes`` / ``max_aniso`` /
``colour_filter`` arguments checked again at every layer they pass through.

A :class:`~micropatterns.core.pattern.Pattern` (and a bake read back,
:class:`~micropatterns.export.load.BakedPattern`) holds its settings as ``estimator``; a call
that overrides some of them gets a new validated object from :meth:`EstimatorSettings.with_`,
which every path below it (the CPU pattern, the GPU renderer) reads as it is.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import MicropatternsError
from .conventions import GPU_DEFAULT
from .correlated import check_filter
from .estimate import DEFAULT_MAX_ANISO, DEFAULT_PROBES


def check_split(split) -> int:
    """``split`` (:func:`micropatterns.core.estimate.probe_layout`) as an int, 1 to 4."""
    try:
        v = int(split)
    except (TypeError, ValueError):
        raise MicropatternsError(f"split={split!r}: must be an integer") from None
    if isinstance(split, bool) or v != split or not 1 <= v <= 4:
        raise MicropatternsError(f"split={split!r}: must be 1 (no split) to 4")
    return v


def check_probes(probes, max_aniso) -> tuple[int, int]:
    """``probes ≥ 0`` (0 = automatic) and ``max_aniso ≥ 1`` as ints."""
    for name, v in (("probes", probes), ("max_aniso", max_aniso)):
        # An integer, or a float that is one (4.0); not "2", 1.5 or True.
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
                or not np.isfinite(v) or v != int(v):
            raise MicropatternsError(f"{name}={v!r}: must be an integer")
    p, a = int(probes), int(max_aniso)
    if p < 0 or p > 64 or a < 1 or a > 64:
        raise MicropatternsError(
            f"probes={p}, max_aniso={a}: probes must be 0 (automatic) to 64 and max_aniso 1 to 64"
        )
    return p, a


@dataclass(frozen=True)
class EstimatorSettings:
    """How a pixel footprint is estimated and colour-filtered.

    Parameters
    ----------
    probes : int
        Probes per side of the footprint: 0 = automatic (the default), 1 = the paper's method.
    max_aniso : int
        Cap on the probes along the footprint's long edge, 1 to 64.
    mixture : bool
        Average the colour filter S over the probes (True) or apply it once to their
        collapsed moments.
    colour_filter : {"diagonal", "correlated"}
        S of the variances only, or of the full 2×2 covariance.
    subtexel : bool
        The probes' covariance from the spread of the probe grid (CPU only).
    split : int
        Cells wider than a few texels get ``split × split`` finer probes, within a budget
        (:func:`micropatterns.core.estimate.probe_layout`; fixed ``probes`` only). 1 = off.
    gradient : bool
        Floor each probe's covariance by the linear change of the footprint mean between
        neighbouring pixels (:mod:`micropatterns.core.gradient`; needs the mixture).
    """

    probes: int = DEFAULT_PROBES
    max_aniso: int = DEFAULT_MAX_ANISO
    mixture: bool = True
    colour_filter: str = "diagonal"
    subtexel: bool = False
    split: int = 1
    gradient: bool = False

    def __post_init__(self):
        p, a = check_probes(self.probes, self.max_aniso)
        object.__setattr__(self, "probes", p)
        object.__setattr__(self, "max_aniso", a)
        object.__setattr__(self, "colour_filter", check_filter(self.colour_filter))
        object.__setattr__(self, "split", check_split(self.split))
        for name in ("mixture", "subtexel", "gradient"):
            v = getattr(self, name)
            if not isinstance(v, (bool, int)) or isinstance(v, int) and v not in (0, 1):
                raise MicropatternsError(f"{name}={v!r}: must be True or False")
            object.__setattr__(self, name, bool(v))
        if self.gradient and not self.mixture:
            raise MicropatternsError("gradient=True needs mixture=True: the floor is applied to each probe")

    def with_(self, **overrides) -> EstimatorSettings:
        """These settings with the overrides that are not None (validated): what a call's
        optional ``probes=None, ...`` arguments mean."""
        given = {k: v for k, v in overrides.items() if v is not None}
        return replace(self, **given) if given else self

    def realtime(self, probes: int | None = None, max_aniso: int | None = None) -> EstimatorSettings:
        """These settings at the GPU renderer's real-time setting (:data:`GPU_DEFAULT`: probes,
        anisotropy cap, split, gradient floor), ``probes`` / ``max_aniso`` when given: what a
        bake records (``micropatterns bake``, the viewer's designs)."""
        return self.with_(probes=GPU_DEFAULT["probes"] if probes is None else probes,
                          max_aniso=GPU_DEFAULT["max_aniso"] if max_aniso is None else max_aniso,
                          split=GPU_DEFAULT["split"], gradient=GPU_DEFAULT["gradient"])

    def uniforms(self) -> dict:
        """The estimator's uniforms of the GLSL library (``mp_probes``, ``mp_max_aniso``,
        ``mp_split``); ``gradient`` is the compile-time ``MP_GRADIENT`` (:meth:`defines`)."""
        return {"mp_probes": self.probes, "mp_max_aniso": self.max_aniso, "mp_split": self.split}

    def defines(self) -> dict:
        """The estimator's compile-time switches: ``MP_GRADIENT``."""
        return {"MP_GRADIENT": int(self.gradient)}


class HasEstimator:
    """The settings of an object with an ``estimator`` (:class:`EstimatorSettings`), read as
    attributes: ``probes``, ``max_aniso``, ``colour_filter``, ``subtexel``, ``split``, ``gradient``."""

    estimator: EstimatorSettings

    @property
    def probes(self) -> int:
        return self.estimator.probes

    @property
    def max_aniso(self) -> int:
        return self.estimator.max_aniso

    @property
    def colour_filter(self) -> str:
        return self.estimator.colour_filter

    @property
    def subtexel(self) -> bool:
        return self.estimator.subtexel

    @property
    def split(self) -> int:
        return self.estimator.split

    @property
    def gradient(self) -> bool:
        return self.estimator.gradient
