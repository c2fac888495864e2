"""Filtered normal and roughness for an engine's GGX: LEAN's slope moments mapped onto GGX alphas.

A footprint's slopes have mean b̄ and covariance Σ (the slope pair's moment and covariance
pyramids, :mod:`micropatterns.core.slopes`). The normal of the mean slope is
``normalize(−b̄x, −b̄y, 1)`` in tangent space; the micro-facets of the engine's own base
roughness r0 add their own slope spread. LEAN (docs/shading.md) would shade the Beckmann lobe of
covariance ``A = Σ + (α0²/2) I``. An engine shades GGX, whose slope distribution
``P22(d) = 1 / (π αt αb (1 + (dt/αt)² + (db/αb)²)²)`` has no finite variance, so the mapping
cannot match variances. It matches the lobe's PEAK and its axes instead:

* A's eigenvectors are the lobe's axes (t: the larger variance λ1, at angle θ from the
  tangent x; b: λ2);
* a Beckmann lobe of per-axis variance λ has the peak density ``1 / (2π √(λ1 λ2))`` and
  the GGX one ``1 / (π αt αb)``: equal, axis by axis, for ``α = √(2λ)`` — the same relation
  as a Beckmann roughness ``α_B`` (variance α_B²/2) to the GGX α of the same peak, α = α_B,
  which is how the base roughness enters: ``α0 = r0²`` (the engines' perceptual roughness),
  per-axis variance α0²/2.

So ``αt = √(2 λ1)``, ``αb = √(2 λ2)`` (anisotropic) and, folded into one roughness for an
isotropic material, ``α = √(λ1 + λ2)`` (the RMS of αt and αb: the lobe's total spread kept).
For three.js: MeshStandardMaterial's ``roughness = √α``; MeshPhysicalMaterial's
``roughness = √αb``, ``anisotropy = √((αt − αb) / (1 − αb))`` (its
``alphaT = mix(roughness², 1, anisotropy²)``), ``anisotropyRotation = θ``. The error of the
mapping against the supersampled unfiltered normals is measured in docs/shading.md.

``gl/shaders/slopes.glsl`` mirrors these functions statement for statement (a test renders both).
Covariances are packed ``(..., 3)``: (σxx, σyy, σxy).
"""

from __future__ import annotations

import numpy as np

from .lean import Lighting, diffuse, facet_slope, half_vector, slope_normal, specular_scale

#: The largest GGX alpha (a roughness of 1) the mappings return.
MAX_ALPHA = 1.0


def pack(cov: np.ndarray) -> np.ndarray:
    """``(..., 2, 2)`` covariances -> ``(..., 3)`` (σxx, σyy, σxy)."""
    cov = np.asarray(cov, np.float64)
    return np.stack([cov[..., 0, 0], cov[..., 1, 1], cov[..., 0, 1]], -1)


def mean_normal(mean: np.ndarray) -> np.ndarray:
    """Tangent-space normal ``normalize(−b̄x, −b̄y, 1)`` of mean slopes ``(..., 2)`` -> ``(..., 3)``
    (mp_filtered_normal)."""
    b = np.asarray(mean, np.float64)
    n = np.concatenate([-b, np.ones(b.shape[:-1] + (1,))], -1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def slope_lobe(cov: np.ndarray, base_roughness) -> np.ndarray:
    """A = Σ + (α0²/2) I with α0 = r0² (mp_slope_lobe): ``(..., 3)`` -> ``(..., 3)``; Σ's
    variances clipped at 0 and its cross term to ``|c| ≤ √(vx vy)`` (positive definite)."""
    cov = np.asarray(cov, np.float64)
    vx = np.maximum(cov[..., 0], 0.0)
    vy = np.maximum(cov[..., 1], 0.0)
    lim = np.sqrt(vx * vy)
    c = np.clip(cov[..., 2], -lim, lim)
    a0 = np.asarray(base_roughness, np.float64) ** 2
    base = 0.5 * a0 * a0
    return np.stack(np.broadcast_arrays(vx + base, vy + base, c), -1)


def ggx_anisotropic(cov: np.ndarray, base_roughness) -> np.ndarray:
    """``(..., 4)``: αt, αb (αt ≥ αb, each ≤ 1) and (cos θ, sin θ), θ the angle of the
    t axis (the larger slope variance) from the tangent x (mp_ggx_anisotropic)."""
    a = slope_lobe(cov, base_roughness)
    m = 0.5 * (a[..., 0] + a[..., 1])
    d = 0.5 * (a[..., 0] - a[..., 1])
    r = np.sqrt(d * d + a[..., 2] * a[..., 2])
    l1 = m + r
    l2 = np.maximum(m - r, 0.0)
    theta = 0.5 * np.arctan2(2.0 * a[..., 2], a[..., 0] - a[..., 1])
    at = np.minimum(np.sqrt(2.0 * l1), MAX_ALPHA)
    ab = np.minimum(np.sqrt(2.0 * l2), MAX_ALPHA)
    return np.stack([at, ab, np.cos(theta), np.sin(theta)], -1)


def ggx_isotropic(cov: np.ndarray, base_roughness) -> np.ndarray:
    """``(...)``: the one GGX α of the fold, ``√(λ1 + λ2) = √(Axx + Ayy)``, at most 1
    (mp_ggx_isotropic)."""
    a = slope_lobe(cov, base_roughness)
    return np.minimum(np.sqrt(a[..., 0] + a[..., 1]), MAX_ALPHA)


def engine_roughness(alpha) -> np.ndarray:
    """The perceptual roughness ``√α`` of a GGX α (three.js, glTF, Unreal) (mp_engine_roughness)."""
    return np.sqrt(np.asarray(alpha, np.float64))


def three_anisotropy(aniso: np.ndarray) -> np.ndarray:
    """MeshPhysicalMaterial's ``(roughness, anisotropy, anisotropyRotation)`` ``(..., 3)`` of
    :func:`ggx_anisotropic`'s ``(..., 4)`` (mp_three_anisotropy): three's
    ``alphaT = mix(roughness², 1, anisotropy²)`` is αt when ``roughness² = αb``."""
    aniso = np.asarray(aniso, np.float64)
    at, ab = aniso[..., 0], aniso[..., 1]
    strength = np.sqrt(np.clip((at - ab) / np.maximum(1.0 - ab, 1e-6), 0.0, 1.0))
    return np.stack([np.sqrt(ab), strength, np.arctan2(aniso[..., 3], aniso[..., 2])], -1)


# ----------------------------------------------------------------------------- GGX radiance

def ggx_slope_pdf(d: np.ndarray, aniso: np.ndarray) -> np.ndarray:
    """GGX's distribution of slopes at slope offsets ``d (..., 2)`` from the mean, for
    ``aniso (..., 4)`` (:func:`ggx_anisotropic`'s layout): per unit slope area."""
    d = np.asarray(d, np.float64)
    at, ab, c, s = (aniso[..., i] for i in range(4))
    dt = c * d[..., 0] + s * d[..., 1]
    db = -s * d[..., 0] + c * d[..., 1]
    q = 1.0 + (dt / at) ** 2 + (db / ab) ** 2
    return 1.0 / (np.pi * at * ab * q * q)


def isotropic_lobe(alpha: np.ndarray) -> np.ndarray:
    """``(..., 4)`` of an isotropic α ``(...)``: αt = αb = α, θ = 0."""
    alpha = np.asarray(alpha, np.float64)
    return np.stack([alpha, alpha, np.ones_like(alpha), np.zeros_like(alpha)], -1)


def shade_ggx(mean_slope: np.ndarray, aniso: np.ndarray, view: np.ndarray, lighting: Lighting) -> np.ndarray:
    """Radiance of a patch of mean slope ``(..., 2)`` under the GGX lobe ``aniso (..., 4)``:
    :func:`micropatterns.shading.lean.shade` with GGX's slope distribution in place of
    Beckmann's (the same Lambert of the mean normal, the same specular factor)."""
    light = np.asarray(lighting.light)
    s_h = facet_slope(half_vector(light, view))
    spec = specular_scale(light, view, lighting.f0) * ggx_slope_pdf(s_h - mean_slope, aniso)
    return lighting.irradiance * (diffuse(slope_normal(mean_slope), light, lighting.albedo) + spec)
