"""The estimator's settings: one frozen object, validated once when it is made (as
:class:`micropatterns.shading.lean.Lighting`), instead of loose ``probes`` / ``max_aniso`` /
``colour_filter`` arguments checked again at every layer they pass through.

A :class:`~micropatterns.core.pattern.Pattern` (and a bake read back,
:class:`~micropatterns.export.load.BakedPattern`) holds its settings as ``estimator``. The
public entry points (``Pattern.naive`` / ``filtered``, ``render``, ``render_cpu``,
``GPURenderer.render``, ``NoiseField.moments``) take keyword overrides and resolve them once
with :meth:`EstimatorSettings.with_`; every function below them takes the one validated
object and reads it as it is.

Where a setting appears outside Python — a GLSL uniform, a compile-time define, the bake
include's ``#define`` override (which the three.js module and the viewer accept), the bake
manifest's ``estimator`` key — is written once, in :data:`SETTINGS`. A new setting (the
material's ``mapping`` or ``shiny``, issue 27) is a field of the class, its check in
``__post_init__`` and one row there; the uniforms, defines, the include's ``#ifndef`` block,
the manifest and the JavaScript override lists follow from the row.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import MicropatternsError
from .correlated import check_filter
from .estimate import AUTO_PROBES, DEFAULT_MAX_ANISO


def check_split(split) -> int:
    """``split`` (:func:`micropatterns.core.estimate.probe_layout`) as an int, 1 to 4."""
    try:
        v = int(split)
    except (TypeError, ValueError):
        raise MicropatternsError(f"split={split!r}: must be an integer") from None
    if isinstance(split, bool) or v != split or not 1 <= v <= 4:
        raise MicropatternsError(f"split={split!r}: must be 1 (no split) to 4")
    return v


#: Probes per footprint side and the anisotropy cap at most (the CLI's --probes, --aniso).
MAX_PROBES = 64
MAX_ANISO = 64


def check_probes(probes, max_aniso) -> tuple[int, int]:
    """``probes ≥ 0`` (0 = automatic) and ``max_aniso ≥ 1`` as ints."""
    for name, v in (("probes", probes), ("max_aniso", max_aniso)):
        # An integer, or a float that is one (4.0); not "2", 1.5 or True.
        if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)) \
                or not np.isfinite(v) or v != int(v):
            raise MicropatternsError(f"{name}={v!r}: must be an integer")
    p, a = int(probes), int(max_aniso)
    if p < 0 or p > MAX_PROBES or a < 1 or a > MAX_ANISO:
        raise MicropatternsError(
            f"probes={p}, max_aniso={a}: probes must be 0 (automatic) to {MAX_PROBES} and max_aniso 1 to {MAX_ANISO}"
        )
    return p, a


@dataclass(frozen=True)
class Setting:
    """Where one field of :class:`EstimatorSettings` appears outside Python (None: nowhere).

    Attributes
    ----------
    name : str
        The field.
    uniform : str or None
        The GLSL library's uniform (``gl/shaders``), set per frame.
    define : str or None
        The library's compile-time switch, set per program.
    override : str or None
        The bake include's ``#define`` (``#ifndef`` block, written with the bake's value), the
        name the three.js module's ``defines`` option and the viewer accept.
    manifest : str or None
        The key of a bake manifest's ``estimator`` block.
    needs_derivatives : bool
        Off (0) where the include is compiled with ``MP_NO_DERIVATIVES`` (no dFdx/dFdy).
    """

    name: str
    uniform: str | None = None
    define: str | None = None
    override: str | None = None
    manifest: str | None = None
    needs_derivatives: bool = False


#: The one table of the settings' names outside Python, in the order of a manifest's
#: ``estimator`` block and the include's overrides. ``tests/core/test_settings.py`` checks it
#: names every field once; ``tests/export`` that the JavaScript lists come from it.
SETTINGS = (
    Setting("probes", uniform="mp_probes", override="MP_PROBES", manifest="probes"),
    Setting("max_aniso", uniform="mp_max_aniso", override="MP_MAX_ANISO", manifest="max_aniso"),
    Setting("split", uniform="mp_split", override="MP_SPLIT", manifest="split"),
    Setting("gradient", define="MP_GRADIENT", override="MP_GRADIENT", manifest="gradient", needs_derivatives=True),
    # The GPU renderer compiles the mixture per program (MP_MIXTURE) and a bake always bakes
    # it on; the colour filter is a bake's colour_table "filter" (it sets MP_CORRELATED only
    # with two noises); the sub-texel covariance is the CPU's only.
    Setting("mixture"),
    Setting("colour_filter"),
    Setting("subtexel"),
)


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

    probes: int = AUTO_PROBES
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
        """These settings with the overrides that are not None (validated): what a public
        entry point's optional ``probes=None, ...`` arguments mean."""
        given = {k: v for k, v in overrides.items() if v is not None}
        return replace(self, **given) if given else self

    def realtime(self) -> EstimatorSettings:
        """These settings at the GPU renderer's real-time setting (:data:`REALTIME`: probes,
        anisotropy cap, mixture, split, gradient floor; the colour filter and the sub-texel
        switch stay): what a bake records (``micropatterns bake``, the viewer's designs)."""
        return self.with_(**REALTIME.keywords(REALTIME_FIELDS))

    def keywords(self, names=None) -> dict:
        """The fields ``names`` (default: all) as keyword overrides of the public entry points,
        e.g. the benches' settings rows (``render(..., **REALTIME.keywords(REALTIME_FIELDS))``)."""
        return {name: getattr(self, name) for name in (names or (s.name for s in SETTINGS))}

    def uniforms(self) -> dict:
        """The estimator's uniforms of the GLSL library (``mp_probes``, ``mp_max_aniso``,
        ``mp_split``); ``gradient`` is the compile-time ``MP_GRADIENT`` (:meth:`defines`)."""
        return {s.uniform: getattr(self, s.name) for s in SETTINGS if s.uniform}

    def defines(self) -> dict:
        """The estimator's compile-time switches: ``MP_GRADIENT``."""
        return {s.define: int(getattr(self, s.name)) for s in SETTINGS if s.define}

    def overrides(self) -> dict:
        """The include's ``#define`` overrides with these settings' values (ints)."""
        return {s.override: int(getattr(self, s.name)) for s in SETTINGS if s.override}

    def manifest(self) -> dict:
        """A bake manifest's ``estimator`` settings (its constants are added by the bake)."""
        return {s.manifest: getattr(self, s.name) for s in SETTINGS if s.manifest}

    @classmethod
    def from_manifest(cls, estimator: dict, colour_filter: str = "diagonal") -> EstimatorSettings:
        """The settings a bake recorded (its manifest's ``estimator`` block and its colour
        table's ``filter``), validated like any."""
        return cls(colour_filter=colour_filter, **{s.name: estimator[s.manifest] for s in SETTINGS if s.manifest})


#: The fields the real-time setting fixes (:meth:`EstimatorSettings.realtime`).
REALTIME_FIELDS = ("probes", "max_aniso", "mixture", "split", "gradient")

#: The GPU's default quality setting, the real-time estimator (docs/realtime.md): one probe
#: per cell, at most 4 cells along the long edge of a footprint, mixture of the probes, every
#: probe's covariance floored by the gradient of the noise between neighbouring pixels
#: (core/gradient.py, no fetch), and 2 × 2 probes instead of one on near-square footprints of
#: more than 2 texels (``split``). Measured on llvmpipe (camo preset with 1024² examples,
#: 1024² frames, `micropatterns bench --backend gpu`, frames interleaved), colour RMSE against
#: a 1024-spp reference, oblique / grazing: 0.0031 / 0.0064 at 3.44× / 3.45× unfiltered, where
#: the previous default (no floor, no split) was 0.0054 / 0.0070 at 3.41× / 3.03×. Aniso 8
#: takes the grazing camera to 0.0041 at 4.6×. `--probes`/`--aniso` trade cost for error.
REALTIME = EstimatorSettings(probes=1, max_aniso=4, mixture=True, split=2, gradient=True)


def override_text(overrides: dict) -> str:
    """``MP_PROBES 1, MP_MAX_ANISO 4, ...``: overrides as the include's headers state them."""
    return ", ".join(f"{name} {value}" for name, value in overrides.items())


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
