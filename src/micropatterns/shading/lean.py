"""Normal-map filtering with the covariance pyramid: LEAN mapping of noise slopes (METHOD §7).

The two noises of a field are read as the slopes of a height field, ``b = a · (N − ē)``
(``a`` the amplitude, ``ē`` the field's global mean), and the surface normal is
``normalize(−b1, −b2, 1)`` in the plane's frame (x, y along the texture axes, z up). The
plane is lit by one directional light and seen from the camera (see :class:`Lighting`).

Specular reflection is a Beckmann microfacet lobe written in SLOPE space, as LEAN mapping
(Olano & Baker 2010) writes it: the micro-slopes around a point of mean slope ``m`` are
Gaussian with covariance ``A``, and with ``s_h`` the slope of the half vector ``h``

    P22(s_h; m, A) = exp(−½ (s_h − m)ᵀ A⁻¹ (s_h − m)) / (2π √det A)
    L_spec = E · F0 · l_z · P22(s_h; m, A) / (4 (l·h)² h_z⁴)

(``D(h) = P22 / h_z⁴`` is the NDF over solid angle; ``1 / (l·h)²`` is Kelemen and
Szirmay-Kalos' bounded stand-in for ``G / (n·l)(n·v)``). A point of the unfiltered surface
has ``m = b`` and ``A = (α² / 2) I``, the base roughness α. Because every factor but P22
depends only on the light and the view, which are the same over a pixel, the average of
L_spec over a footprint whose slopes are Gaussian ``(b̄, Σ)`` is exactly L_spec with
``m = b̄`` and ``A = Σ + (α²/2) I`` — the convolution of two Gaussians. That is LEAN, and
the covariance pyramid gives the cross term of Σ (eq. 57–60). Diffuse reflection is
Lambert, ``E · (ρ/π) · max(n·l, 0)``, of the normal of the (mean) slope.

Modes (:data:`MODES`):

* ``unfiltered`` — the slope at the pixel centre, base roughness only;
* ``mean`` — the normal of the footprint's mean slope b̄, base roughness (the naive MIP);
* ``lean-diag`` — b̄ and the slope variances only (Falcor's LEAN), plus the base roughness;
* ``lean`` — b̄ and the full slope covariance Σ from the covariance pyramid;
* ``reference`` — stratified supersampling of ``unfiltered`` over the footprint
  (:func:`micropatterns.core.reference.stratified`), at the pixel centre's light and view.

``lean`` and ``lean-diag`` shade each probe of the footprint with its own slope Gaussian
and average (a mixture, :func:`shade_probes`, the default), or shade the footprint's
collapsed moments (``mixture=False``: one Gaussian, LEAN as published).

The GLSL in ``shaders/shading.glsl`` mirrors this module function for function;
:class:`ShadingRenderer` drives it (``shaders/shading.frag``). Radiance is a scalar (a
grey surface under a white light); images are ``(H, W, 3)`` linear RGB with sky pixels
set to :data:`micropatterns.core.conventions.SKY`. ``docs/shading.md`` has the derivation and the
measurements.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..core.settings import REALTIME, EstimatorSettings
from ..core.slopes import height_slopes
from ..errors import MicropatternsError

MODES = ("unfiltered", "mean", "lean-diag", "lean", "reference")
#: The modes measured against the reference (``metrics.json`` ``radiance_rmse``).
FILTERS = ("unfiltered", "mean", "lean-diag", "lean")
#: ``MP_SHADING_MODE`` of each mode in ``shaders/shading.frag``.
MODE_IDS = {m: i for i, m in enumerate(MODES)}
#: Filter names only shading has (``render --filter``).
SHADING_ONLY = ("mean", "lean-diag", "lean")
#: Estimator settings when none are given: the real-time probes and anisotropy cap, as for
#: colour, without its split and gradient floor (shading.frag has neither).
SHADING_DEFAULT = EstimatorSettings(probes=REALTIME.probes, max_aniso=REALTIME.max_aniso)
#: The amplitude of a pattern's slope pair (core.slopes): its channels are slopes already.
SLOPE_PAIR_AMPLITUDE = 1.0


def _unit(v) -> tuple:
    v = np.asarray(v, dtype=np.float64)
    return tuple(float(x) for x in v / np.linalg.norm(v))


def direction(azimuth_deg: float, elevation_deg: float) -> tuple:
    """Unit vector ``(3,)`` at ``azimuth`` (degrees from +y towards +x, the cameras' yaw
    convention) and ``elevation`` (degrees above the plane)."""
    az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
    return (float(np.cos(el) * np.sin(az)), float(np.cos(el) * np.cos(az)), float(np.sin(el)))


#: Upper bounds of the positive settings: past them the slopes (an RMS slope of 1e4 is a wall
#: at 89.99°) or the radiance overflow float64 into inf and RuntimeWarnings (measured:
#: --amplitude 1e154 and --roughness 1e308 did, 1e8 and 1e4 did not); irradiance and f0 scale
#: the radiance linearly and are bounded far below that.
_LIGHTING_MAX = {"irradiance": 1e12, "f0": 1e6, "roughness": 1e4, "amplitude": 1e4}


@dataclass(frozen=True)
class Lighting:
    """The fixed light, material and slope scale of the shading experiments.

    Attributes
    ----------
    light : (3,) float
        Unit vector towards the directional light. Default: azimuth 8°, elevation 40°, in
        front of the cameras (their yaw is 17°), so that the far plane shows the glossy
        reflection of it (a sun glint on the grazing camera).
    sweep_view : (3,) float
        Unit vector towards the viewer for the orthographic footprint sweep (``evaluate``),
        which has no eye. Default: azimuth 197° (where the cameras are), elevation 60°.
    irradiance : float
        E, the light's irradiance on a surface facing it.
    albedo : float
        Diffuse reflectance ρ in [0, 1].
    f0 : float
        Specular reflectance (Fresnel term, constant).
    roughness : float
        Base Beckmann roughness α of a micro-facet (slope variance α²/2 per axis).
    amplitude : float
        Slope scale a: ``b = a · (N − ē)``; with a Gaussianised field (unit variance per
        noise) a is the RMS slope per axis.
    """

    light: tuple = direction(8.0, 40.0)
    sweep_view: tuple = direction(197.0, 60.0)
    irradiance: float = 1.0
    albedo: float = 0.25
    f0: float = 0.08
    roughness: float = 0.12
    amplitude: float = 0.25

    def __post_init__(self):
        for name in ("irradiance", "f0", "roughness", "amplitude"):
            v = getattr(self, name)
            if not (np.isfinite(v) and 0 < v <= _LIGHTING_MAX[name]):
                raise MicropatternsError(
                    f"shading {name} {v!r} must be a positive number up to {_LIGHTING_MAX[name]:g}")
        if not (0.0 <= self.albedo <= 1.0):
            raise MicropatternsError(f"albedo {self.albedo!r} must be in [0, 1]")
        for name in ("light", "sweep_view"):
            v = np.asarray(getattr(self, name), dtype=np.float64)
            if v.shape != (3,) or not np.all(np.isfinite(v)) or v[2] <= 0:
                raise MicropatternsError(f"{name} {getattr(self, name)!r} must be a 3-vector above the plane (z > 0)")
            object.__setattr__(self, name, _unit(v))

    def with_(self, **kw) -> "Lighting":
        """A copy with some fields changed (None values are ignored)."""
        return replace(self, **{k: v for k, v in kw.items() if v is not None})

    def uniforms(self) -> dict:
        """The values ``shaders/shading.glsl`` reads (``mp_shading_*`` uniforms)."""
        return {
            "mp_shading_light": self.light, "mp_shading_sweep_view": self.sweep_view,
            "mp_shading_irradiance": float(self.irradiance), "mp_shading_albedo": float(self.albedo),
            "mp_shading_f0": float(self.f0), "mp_shading_roughness": float(self.roughness),
            "mp_shading_amplitude": float(self.amplitude),
        }


def check_mode(mode: str) -> str:
    if mode not in MODES:
        raise MicropatternsError(f"unknown shading filter {mode!r}: use {', '.join(MODES)}")
    return mode


# ----------------------------------------------------------------------------- the model

def slopes(values: np.ndarray, field_mean: np.ndarray, amplitude: float) -> np.ndarray:
    """Slopes ``b = a · (N − ē)``: noise values ``(..., 2)`` field units -> ``(..., 2)``."""
    return amplitude * (np.asarray(values, np.float64) - field_mean)


def slope_covariance(cov: np.ndarray, amplitude: float, roughness: float, full: bool = True) -> np.ndarray:
    """Covariance of the micro-slopes over a footprint: ``a² Σ + (α²/2) I``, ``(..., 2, 2)``.

    ``cov`` is the noise covariance ``(..., 2, 2)`` (field units). ``full=False`` drops the
    cross term (lean-diag). The cross term is clipped to ``|c| ≤ √(v1 v2)`` so that the
    matrix stays positive definite whatever rounding the estimate carries.
    """
    cov = np.asarray(cov, np.float64)
    vx, vy = np.maximum(cov[..., 0, 0], 0.0), np.maximum(cov[..., 1, 1], 0.0)
    c = np.clip(cov[..., 0, 1], -np.sqrt(vx * vy), np.sqrt(vx * vy)) if full else np.zeros_like(vx)
    base = 0.5 * roughness * roughness
    a2 = amplitude * amplitude
    out = np.empty(vx.shape + (2, 2))
    out[..., 0, 0] = a2 * vx + base
    out[..., 1, 1] = a2 * vy + base
    out[..., 0, 1] = out[..., 1, 0] = a2 * c
    return out


def slope_normal(b: np.ndarray) -> np.ndarray:
    """Unit normal ``normalize(−b1, −b2, 1)`` of slopes ``(..., 2)`` -> ``(..., 3)``."""
    b = np.asarray(b, np.float64)
    n = np.concatenate([-b, np.ones(b.shape[:-1] + (1,))], axis=-1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def half_vector(light: np.ndarray, view: np.ndarray) -> np.ndarray:
    """``normalize(l + v)``: ``(..., 3)`` unit vectors -> ``(..., 3)``."""
    h = np.asarray(light, np.float64) + np.asarray(view, np.float64)
    return h / np.linalg.norm(h, axis=-1, keepdims=True)


def facet_slope(h: np.ndarray) -> np.ndarray:
    """Slope ``(−h_x/h_z, −h_y/h_z)`` ``(..., 2)`` of the facet whose normal is ``h (..., 3)``
    (h_z kept above 1e-4: a half vector in the plane reflects nothing)."""
    hz = np.maximum(h[..., 2:3], 1e-4)
    return -h[..., :2] / hz


def beckmann_slope_pdf(s: np.ndarray, mean: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """Anisotropic Beckmann distribution of slopes, P22: the Gaussian density of ``s``.

    Parameters
    ----------
    s, mean : (..., 2) float
        Slope where it is evaluated, and the distribution's mean slope.
    cov : (..., 2, 2) float
        Slope covariance, positive definite.

    Returns
    -------
    (...) float64, per unit of slope area.
    """
    d = np.asarray(s, np.float64) - mean
    sxx, syy, sxy = cov[..., 0, 0], cov[..., 1, 1], cov[..., 0, 1]
    det = np.maximum(sxx * syy - sxy * sxy, 1e-30)
    q = (syy * d[..., 0] ** 2 - 2.0 * sxy * d[..., 0] * d[..., 1] + sxx * d[..., 1] ** 2) / det
    return np.exp(-0.5 * q) / (2.0 * np.pi * np.sqrt(det))


def specular_scale(light: np.ndarray, view: np.ndarray, f0: float) -> np.ndarray:
    """Everything of L_spec but P22 and E: ``F0 · l_z / (4 (l·h)² h_z⁴)``, ``(...)``."""
    h = half_vector(light, view)
    lh = np.maximum(np.sum(np.asarray(light) * h, axis=-1), 1e-4)
    hz = np.maximum(h[..., 2], 1e-4)
    return f0 * np.maximum(np.asarray(light)[..., 2], 0.0) / (4.0 * lh * lh * hz ** 4)


def diffuse(normal: np.ndarray, light: np.ndarray, albedo: float) -> np.ndarray:
    """Lambert ``(ρ/π) · max(n·l, 0)``: normals ``(..., 3)`` -> ``(...)``."""
    return albedo / np.pi * np.maximum(np.sum(normal * np.asarray(light), axis=-1), 0.0)


def shade(mean_slope: np.ndarray, cov_slope: np.ndarray, view: np.ndarray, lighting: Lighting) -> np.ndarray:
    """Radiance of a surface patch whose micro-slopes are Gaussian ``(mean_slope, cov_slope)``.

    Parameters
    ----------
    mean_slope : (..., 2) float
    cov_slope : (..., 2, 2) float
        Including the base roughness (:func:`slope_covariance`).
    view : (..., 3) or (3,) float
        Unit vector towards the viewer.
    lighting : Lighting

    Returns
    -------
    (...) float64 radiance, in units of E.
    """
    light = np.asarray(lighting.light)
    s_h = facet_slope(half_vector(light, view))
    spec = specular_scale(light, view, lighting.f0) * beckmann_slope_pdf(s_h, mean_slope, cov_slope)
    return lighting.irradiance * (diffuse(slope_normal(mean_slope), light, lighting.albedo) + spec)


def shade_values(values: np.ndarray, view: np.ndarray, field_mean: np.ndarray, lighting: Lighting) -> np.ndarray:
    """Unfiltered radiance of noise values ``(..., 2)``: their slopes, base roughness only."""
    b = slopes(values, field_mean, lighting.amplitude)
    return shade(b, slope_covariance(np.zeros(b.shape[:-1] + (2, 2)), 1.0, lighting.roughness), view, lighting)


def shade_moments(mean: np.ndarray, cov: np.ndarray, view: np.ndarray, field_mean: np.ndarray,
                  lighting: Lighting, mode: str) -> np.ndarray:
    """Filtered radiance of footprints with noise moments ``mean (..., 2)``, ``cov (..., 2, 2)``.

    ``mode``: ``mean`` (b̄, base roughness), ``lean-diag`` (b̄, variances) or ``lean`` (b̄, Σ).
    """
    if mode == "mean":
        cov = np.zeros_like(cov)
    elif mode not in ("lean", "lean-diag"):
        raise MicropatternsError(f"shade_moments takes mean, lean-diag or lean, not {mode!r}")
    b = slopes(mean, field_mean, lighting.amplitude)
    a = slope_covariance(cov, lighting.amplitude, lighting.roughness, full=(mode == "lean"))
    return shade(b, a, view, lighting)


# ----------------------------------------------------------------------------- slope presets

def slope_pair(height: np.ndarray) -> list[np.ndarray]:
    """The slopes ``(∂h/∂x, ∂h/∂y)`` of a periodic height ``(W, W)`` as two examples in
    [0, 1] (periodic central differences, one common scale: mean 0.5, the larger slope
    channel's std 1/6, clipped), x along the columns, y along the rows."""
    gx, gy = height_slopes(height, 1.0)
    s = max(gx.std(), gy.std())
    return [np.clip(0.5 + (g - g.mean()) / (6.0 * s), 0.0, 1.0) for g in (gx, gy)]
