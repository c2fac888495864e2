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
  (:func:`micropatterns.reference.stratified`), at the pixel centre's light and view.

``lean`` and ``lean-diag`` shade each probe of the footprint with its own slope Gaussian
and average (a mixture, :func:`shade_probes`, the default), or shade the footprint's
collapsed moments (``mixture=False``: one Gaussian, LEAN as published).

The GLSL in ``shaders/shading.glsl`` mirrors this module function for function;
:class:`ShadingRenderer` drives it (``shaders/shading.frag``). Radiance is a scalar (a
grey surface under a white light); images are ``(H, W, 3)`` linear RGB with sky pixels
set to :data:`micropatterns.render.SKY`. ``docs/shading.md`` has the derivation and the
measurements.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .errors import MicropatternsError
from .gpu import GPURenderer
from .render import GPU_DEFAULT

MODES = ("unfiltered", "mean", "lean-diag", "lean", "reference")
#: The modes measured against the reference (``metrics.json`` ``radiance_rmse``).
FILTERS = ("unfiltered", "mean", "lean-diag", "lean")
#: ``MP_SHADING_MODE`` of each mode in ``shaders/shading.frag``.
MODE_IDS = {m: i for i, m in enumerate(MODES)}
#: Filter names only shading has (``render --filter``).
SHADING_ONLY = ("mean", "lean-diag", "lean")
#: Estimator settings when none are given: the renderer's quality setting, as for colour.
DEFAULT_PROBES = GPU_DEFAULT["probes"]
DEFAULT_MAX_ANISO = GPU_DEFAULT["max_aniso"]


def _unit(v) -> tuple:
    v = np.asarray(v, dtype=np.float64)
    return tuple(float(x) for x in v / np.linalg.norm(v))


def direction(azimuth_deg: float, elevation_deg: float) -> tuple:
    """Unit vector ``(3,)`` at ``azimuth`` (degrees from +y towards +x, the cameras' yaw
    convention) and ``elevation`` (degrees above the plane)."""
    az, el = np.radians(azimuth_deg), np.radians(elevation_deg)
    return (float(np.cos(el) * np.sin(az)), float(np.cos(el) * np.cos(az)), float(np.sin(el)))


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
            if not (np.isfinite(v) and v > 0):
                raise MicropatternsError(f"shading {name} {v!r} must be a positive number")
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


# ----------------------------------------------------------------------------- footprints

def view_directions(view, uv: np.ndarray, lighting: Lighting) -> np.ndarray:
    """Unit vectors towards the viewer ``(..., 3)`` at pixel centres ``uv (..., 2)``.

    Perspective views: from the plane point ``(uv / scale, 0)`` to the eye. The footprint
    sweep is orthographic and has no eye: :attr:`Lighting.sweep_view` everywhere.
    """
    from .scene import PerspectiveView

    if not isinstance(view, PerspectiveView):
        return np.broadcast_to(np.asarray(lighting.sweep_view), uv.shape[:-1] + (3,))
    p = np.asarray(uv, np.float64) / view.scale
    d = np.asarray(view.camera.eye, np.float64) - np.concatenate([p, np.zeros(p.shape[:-1] + (1,))], axis=-1)
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def reference_radiance(field, uv, dx, dy, view_dir, lighting: Lighting, spp: int | None = None, *,
                       seed: int = 0, chunk_samples: int = 1 << 20) -> np.ndarray:
    """Supersampled unfiltered radiance over each footprint ``uv + s·dx + t·dy``.

    ``uv, dx, dy`` ``(n, 2)``, ``view_dir`` ``(n, 3)``; ``spp`` defaults to
    :func:`micropatterns.reference.default_spp`; the samples of
    :func:`micropatterns.reference.footprint_samples`, deterministic for a seed. Returns ``(n,)``.
    """
    from .reference import footprint_samples

    out = np.empty(uv.shape[0])
    for a, b, v in footprint_samples(field, uv, dx, dy, spp, seed=seed, chunk_samples=chunk_samples):
        out[a:b] = shade_values(v, view_dir[a:b, None, :], field.mean, lighting).mean(axis=1)
    return out


def check_field(field) -> None:
    if field.k != 2:
        raise MicropatternsError(
            f"shading reads the two noises as the slopes in x and y: the field has {field.k} noise(s); "
            "give two --noise files or a two-noise preset (e.g. ridges)"
        )


def shade_probes(field, uv, dx, dy, view_dir, mode: str, lighting: Lighting, *,
                 probes: int = DEFAULT_PROBES, max_aniso: int = DEFAULT_MAX_ANISO) -> np.ndarray:
    """lean / lean-diag as a mixture: the average over each footprint's probes of the radiance
    of the probe's own slope Gaussian (eq. 51, 54, 58 per probe). ``(n,)``.

    One Gaussian fitted to a whole footprint (``mixture=False``) misses the shape of its slope
    distribution — a footprint crossing a few ridges has the two-peaked slopes of a sine —
    and with it the energy of a highlight that falls where the fit puts too much or too
    little mass (measured in ``docs/shading.md``); the probes keep that shape.
    """
    from .batch import map_points
    from .estimate import over_footprints

    pyr, geom, mean = field.pyramid, field.geometry, field.mean

    def per_probe(means, covs, view):
        return shade_moments(means, covs, view[:, None, :], mean, lighting, mode).mean(axis=-1)

    return map_points(lambda a, b, c, v: over_footprints(pyr, geom, a, b, c, per_probe, probes=probes,
                                                         max_aniso=max_aniso, extra=(v,)),
                      uv, dx, dy, np.ascontiguousarray(np.broadcast_to(view_dir, uv.shape[:-1] + (3,))))


def shade_footprints(field, uv, dx, dy, view_dir, mode: str, lighting: Lighting, *,
                     probes: int = DEFAULT_PROBES, max_aniso: int = DEFAULT_MAX_ANISO, mixture: bool = True,
                     spp: int | None = None, seed: int = 0) -> np.ndarray:
    """Radiance ``(n,)`` of footprints ``(n, 2)`` seen from ``view_dir (n, 3)`` in one mode.

    ``mixture``: lean and lean-diag average over the probes (:func:`shade_probes`), or use
    the footprint's collapsed moments (eq. 52, 55, 56; one Gaussian). ``mean`` always uses
    the collapsed mean slope.
    """
    from .field import check_probes

    check_field(field)
    mode = check_mode(mode)
    probes, max_aniso = check_probes(probes, max_aniso)
    if mode == "unfiltered":
        return shade_values(field.sample(uv), view_dir, field.mean, lighting)
    if mode == "reference":
        return reference_radiance(field, uv, dx, dy, view_dir, lighting, spp, seed=seed)
    if mixture and mode != "mean":
        return shade_probes(field, uv, dx, dy, view_dir, mode, lighting, probes=probes, max_aniso=max_aniso)
    mean, cov = field.moments(uv, dx, dy, probes=probes, max_aniso=max_aniso)
    return shade_moments(mean, cov, view_dir, field.mean, lighting, mode)


def to_image(radiance: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Radiance ``(n,)`` of the valid pixels -> ``(H, W, 3)`` float32 linear RGB, sky elsewhere."""
    from .render import SKY

    out = np.empty(valid.shape + (3,), np.float64)
    out[...] = SKY
    out[valid] = radiance[:, None]
    return out.astype(np.float32)


def render_shading_cpu(field, view, mode: str, lighting: Lighting = Lighting(), *,
                       probes: int = DEFAULT_PROBES, max_aniso: int = DEFAULT_MAX_ANISO, mixture: bool = True,
                       spp: int | None = 256, seed: int = 0) -> np.ndarray:
    """Render ``view`` of the shaded plane on the CPU: ``(H, W, 3)`` float32 linear RGB.

    ``spp`` (samples per pixel of ``reference``; None: :func:`~micropatterns.reference.
    default_spp`) and ``seed`` drive the reference; ``probes``/``max_aniso`` the estimator;
    ``mixture`` as in :func:`shade_footprints`.
    """
    check_field(field)
    uv, dx, dy, valid = view.footprints()
    u, a, b = uv[valid], dx[valid], dy[valid]
    rad = np.empty(0)
    if u.shape[0]:
        rad = shade_footprints(field, u, a, b, view_directions(view, u, lighting), mode, lighting,
                               probes=probes, max_aniso=max_aniso, mixture=mixture, spp=spp, seed=seed)
    return to_image(rad, valid)


def render_shading(pattern, view, mode: str, lighting: Lighting = Lighting(), backend: str = "gpu", **kw):
    """Render with ``backend`` ``"gpu"`` (:class:`ShadingRenderer`) or ``"cpu"``
    (:func:`render_shading_cpu`): ``(H, W, 3)`` float32 linear RGB."""
    if backend == "cpu":
        return render_shading_cpu(pattern.field, view, mode, lighting, **kw)
    if backend == "gpu":
        return shading_renderer(pattern).render(view, mode, lighting, **kw)
    raise MicropatternsError(f"unknown backend {backend!r}: use gpu or cpu")


def display(img: np.ndarray) -> np.ndarray:
    """Linear radiance image -> sRGB uint8 for PNGs (clipped at 1: E = 1 lights white)."""
    from .metrics import srgb8

    return srgb8(img)


# ----------------------------------------------------------------------------- slope presets

def slope_pair(height: np.ndarray) -> list[np.ndarray]:
    """The slopes ``(∂h/∂x, ∂h/∂y)`` of a periodic height ``(W, W)`` as two examples in
    [0, 1] (periodic central differences, one common scale: mean 0.5, the larger slope
    channel's std 1/6, clipped), x along the columns, y along the rows."""
    h = np.asarray(height, np.float64)
    gx = 0.5 * (np.roll(h, -1, axis=1) - np.roll(h, 1, axis=1))
    gy = 0.5 * (np.roll(h, -1, axis=0) - np.roll(h, 1, axis=0))
    s = max(gx.std(), gy.std())
    return [np.clip(0.5 + (g - g.mean()) / (6.0 * s), 0.0, 1.0) for g in (gx, gy)]


# ----------------------------------------------------------------------------- the experiment

def far_half(view) -> np.ndarray:
    """``(H, W)`` bool: the plane pixels of the farther half of the rows that see the plane
    (rows above the median plane row of a perspective view)."""
    valid = view.footprints()[3]
    rows = np.nonzero(valid.any(axis=1))[0]
    if rows.size == 0:
        return valid
    cut = rows[0] + rows.size // 2
    out = valid.copy()
    out[cut:] = False
    return out


def grazing_energy(pattern, *, size: int = 64, lighting: Lighting = Lighting(), spp: int = 256,
                   backend: str = "cpu", probes: int = DEFAULT_PROBES, mixture: bool = True,
                   seed: int = 0) -> dict:
    """Mean radiance over the far half of the grazing camera, per mode, and each filter's
    ratio to the reference's: ``{"mean_radiance": {...}, "ratio": {...}}``."""
    from .scene import make_view

    view = make_view("grazing", size, size)
    far = far_half(view)
    means = {}
    for mode in MODES:
        img = render_shading(pattern, view, mode, lighting, backend, probes=probes, mixture=mixture, spp=spp,
                             seed=seed)
        means[mode] = float(img[far][:, 0].astype(np.float64).mean())
    ref = means["reference"]
    return {"pixels": int(far.sum()), "spp": int(spp), "mean_radiance": means,
            "ratio": {m: means[m] / ref for m in FILTERS}}


def evaluate_shading_footprint(field, size: int, footprint: int, lighting: Lighting, *,
                               probes: int = 0, max_aniso: int = DEFAULT_MAX_ANISO, spp: int | None = None,
                               seed: int = 0) -> tuple[dict, dict]:
    """Radiance of every mode on the footprint sweep: its ``metrics.json`` row and the images
    ``(n, n)`` per mode (n = size / footprint)."""
    from .evaluate import footprint_pixels

    uv, dx, dy = footprint_pixels(size, footprint, field.side)
    shape = uv.shape[:2]
    uv = uv.reshape(-1, 2)
    dx, dy = np.broadcast_to(dx, uv.shape), np.broadcast_to(dy, uv.shape)
    view = np.broadcast_to(np.asarray(lighting.sweep_view), (uv.shape[0], 3))
    from .reference import default_spp

    n_spp = default_spp(dx, dy, field.side) if spp is None else int(spp)
    kw = dict(probes=probes, max_aniso=max_aniso, spp=n_spp, seed=seed)
    images = {m: shade_footprints(field, uv, dx, dy, view, m, lighting, **kw) for m in MODES}
    single = {m: shade_footprints(field, uv, dx, dy, view, m, lighting, mixture=False, **kw)
              for m in ("lean-diag", "lean")}
    ref = images["reference"]

    def err(img):
        return float(np.sqrt(np.mean((img - ref) ** 2)))

    row = {
        "footprint": int(footprint), "pixels": int(uv.shape[0]), "spp": int(round(np.sqrt(n_spp))) ** 2,
        "radiance_rmse": {m: err(images[m]) for m in FILTERS},
        "radiance_rmse_one_gaussian": {m: err(v) for m, v in single.items()},
        "mean_radiance": {m: float(images[m].mean()) for m in MODES},
    }
    return row, {m: v.reshape(shape) for m, v in images.items()}


def run_shading_evaluate(pattern, *, size: int, footprints, out_dir, inputs, probes: int | None = None,
                         spp: int | None = None, seed: int = 0, lighting: Lighting = Lighting(),
                         progress: bool = True) -> dict:
    """``evaluate --shading specular``: radiance RMSE of every filter against the reference
    over the footprint sweep; writes ``metrics.json``, ``shading.png`` (the modes per
    footprint), ``error_vs_footprint.svg`` and ``index.html`` into ``out_dir`` atomically.
    ``progress``: a bar over the footprints on a terminal (:mod:`micropatterns.progress`).

    Returns the content of ``metrics.json``: ``rows`` (per footprint ``radiance_rmse``
    ``{"unfiltered", "mean", "lean-diag", "lean"}`` and ``mean_radiance``), ``lighting``,
    ``settings``.
    """
    import json

    from .evaluate import FIGURE_CELL, check_footprints
    from .io import atomic_directory, atomic_write_text, write_png
    from .progress import progress as progress_bar
    from .report import Figure, Section, Table, index_html, metrics_table, strip, svg_error_plot, upscale

    field = pattern.field
    check_field(field)
    fps = check_footprints(size, footprints)
    probes = int(pattern.probes if probes is None else probes)
    rows, tiles = [], {m: [] for m in MODES}
    with atomic_directory(out_dir) as tmp:
        for f in progress_bar(fps, desc="evaluate: footprints", unit="footprint", enabled=progress):
            row, images = evaluate_shading_footprint(field, int(size), f, lighting, probes=probes,
                                                     max_aniso=pattern.max_aniso, spp=spp, seed=seed)
            rows.append(row)
            for m in MODES:
                tiles[m].append(display(np.repeat(upscale(images[m], FIGURE_CELL)[..., None], 3, axis=-1)))
        metrics = {
            "size": int(size), "inputs": [str(i) for i in inputs], "rows": rows,
            "lighting": {k: (list(v) if isinstance(v, tuple) else v) for k, v in lighting.__dict__.items()},
            "settings": {"probes": probes, "max_aniso": int(pattern.max_aniso), "seed": int(seed),
                         "spp": None if spp is None else int(spp), "example_side": int(field.side),
                         "gaussianized": bool(field.gaussianized)},
        }
        write_png(tmp / "shading.png", strip([(m, tiles[m]) for m in MODES], fps, FIGURE_CELL))
        atomic_write_text(tmp / "error_vs_footprint.svg", svg_error_plot(
            rows, FILTERS, "radiance_rmse", title="Radiance error against footprint", ylabel="radiance RMSE"))
        atomic_write_text(tmp / "metrics.json", json.dumps(metrics, indent=2, allow_nan=False) + "\n")
        atomic_write_text(tmp / "index.html", index_html("micropatterns shading evaluation", [
            Section("Setup", "Slopes b = a·(N − ē) of the two noises, Beckmann specular and Lambert diffuse "
                    "under a fixed directional light, orthographic footprint sweep (docs/shading.md).",
                    links=[("metrics.json", "metrics.json (all numbers)")],
                    table=Table(["setting", "value"], [[k, str(v)] for k, v in metrics["lighting"].items()])),
            Section("Radiance error against footprint",
                    figures=[Figure("error_vs_footprint.svg", "RMSE of the radiance against the reference."),
                             Figure("shading.png", "Radiance per mode (rows) and footprint (columns).")],
                    table=metrics_table(rows, FILTERS, "radiance_rmse")),
        ]))
    return metrics


def summary(rows) -> str:
    """Terminal table of an evaluation: radiance RMSE per filter, lean/mean and lean/lean-diag."""
    from .report import Table, text_table

    return text_table(Table(
        ["footprint", *FILTERS, "lean/mean", "lean/lean-diag"],
        [[r["footprint"], *(r["radiance_rmse"][m] for m in FILTERS),
          r["radiance_rmse"]["lean"] / max(r["radiance_rmse"]["mean"], 1e-30),
          r["radiance_rmse"]["lean"] / max(r["radiance_rmse"]["lean-diag"], 1e-30)] for r in rows]))


# ----------------------------------------------------------------------------- GPU

def shading_defines(pattern_defines: dict, mode: str, mixture: bool = True) -> dict:
    """The defines of ``shaders/shading.frag`` for a shading ``mode``: the pattern's
    (``MP_K``, ``MP_RAW_MOMENTS``, ``MP_MOMENT_AFFINE``) plus the mode's switches; only
    ``lean`` reads the covariance pyramid. Used by :class:`ShadingRenderer` and the viewer."""
    return dict(pattern_defines, MP_SHADING_MODE=MODE_IDS[check_mode(mode)], MP_COVARIANCE=int(mode == "lean"),
                MP_MIXTURE=int(bool(mixture)))


class ShadingRenderer(GPURenderer):
    """Renders the shaded plane with ``shaders/shading.frag`` from a
    :class:`~micropatterns.gpu.GPUPattern` (its moment and covariance pyramids): a
    :class:`~micropatterns.gpu.GPURenderer` (same target, readback and release) with its
    own programs."""

    def shading_program(self, mode: str, mixture: bool = True):
        """The (cached) program and vertex array of a shading mode."""
        from .gpu import build_program

        key = ("shading", mode, bool(mixture))
        if key not in self._programs:
            defines = shading_defines(self.gpu.defines, mode, mixture)
            prog = build_program(self.ctx, "shading.frag", "quad.vert", target=self.target, defines=defines)
            self._programs[key] = (prog, self.ctx.vertex_array(prog, []))
        return self._programs[key]

    def render(self, view, mode: str, lighting: Lighting = Lighting(), *, probes: int = DEFAULT_PROBES,
               max_aniso: int = DEFAULT_MAX_ANISO, mixture: bool = True, spp: int | None = 256, seed: int = 0) -> np.ndarray:
        """``(H, W, 3)`` float32 linear RGB, rows top to bottom (as :func:`render_shading_cpu`).
        ``reference`` takes ``spp ≤ 1024`` (rounded to n²) in one pass, jittered by PCG2D, not
        numpy: it agrees with the CPU's within Monte-Carlo noise, not sample for sample."""
        import moderngl

        from .field import check_probes
        from .gpu import MAX_REFERENCE_SPP, set_uniforms, view_uniforms
        from .noise import seed_mix
        from .render import SKY

        check_field(self.gpu.pattern.field)
        mode = check_mode(mode)
        probes, max_aniso = check_probes(probes, max_aniso)
        n = max(1, int(round(np.sqrt(256 if spp is None else spp))))
        if n * n > MAX_REFERENCE_SPP:
            raise MicropatternsError(f"spp {spp} is too many for the GPU reference: at most {MAX_REFERENCE_SPP}")
        prog, vao = self.shading_program(mode, mixture)
        w, h = int(view.width), int(view.height)
        fbo = self._target(w, h)
        fbo.use()
        self.ctx.viewport = (0, 0, w, h)
        self.ctx.disable(moderngl.BLEND)
        self.gpu.bind(prog)
        set_uniforms(prog, view_uniforms(view))
        set_uniforms(prog, lighting.uniforms())
        set_uniforms(prog, {"mp_sky": tuple(float(c) for c in SKY), "mp_probes": probes, "mp_max_aniso": max_aniso,
                            "mp_ref_n": n, "mp_ref_seed": seed_mix(seed)})
        vao.render(moderngl.TRIANGLES, vertices=3)
        return np.ascontiguousarray(self._read(fbo, w, h)[..., :3])


_renderers: list = []


def shading_renderer(pattern) -> ShadingRenderer:
    """The cached :class:`ShadingRenderer` of ``pattern`` on the default GL context (the
    last two patterns stay cached)."""
    from .gpu import GPUPattern, default_context

    for r in _renderers:
        if r.gpu.pattern is pattern:
            return r
    r = ShadingRenderer(GPUPattern(pattern, default_context()))
    _renderers.insert(0, r)
    while len(_renderers) > 2:
        _renderers.pop().release()
    return r


def comparison(pattern, view, lighting: Lighting = Lighting(), *, backend: str = "gpu",
               probes: int = DEFAULT_PROBES, max_aniso: int = DEFAULT_MAX_ANISO, mixture: bool = True, spp: int = 256,
               seed: int = 0) -> np.ndarray:
    """unfiltered / mean / lean-diag / lean / reference side by side (sRGB uint8), each
    filter's radiance RMSE against the reference in its caption (``render --shading
    specular --compare``)."""
    from .report import grid

    valid = view.footprints()[3]
    kw = dict(probes=probes, max_aniso=max_aniso, mixture=mixture, spp=spp, seed=seed)
    ref = render_shading(pattern, view, "reference", lighting, backend, **kw)
    tiles, headers = [], []
    for mode in ("unfiltered", "mean", "lean-diag", "lean"):
        img = render_shading(pattern, view, mode, lighting, backend, **kw)
        err = float(np.sqrt(np.mean((img[valid][:, 0].astype(np.float64) - ref[valid][:, 0]) ** 2)))
        tiles.append(display(img))
        headers.append(f"{mode}: RMSE {err:.4f}")
    tiles.append(display(ref))
    headers.append(f"reference, {int(round(np.sqrt(spp))) ** 2} spp")
    return grid([("", tiles)], headers, cell=max(view.width, view.height))


# ----------------------------------------------------------------------------- commands

def add_shading_arguments(parser):
    """``--shading``, ``--amplitude`` and ``--roughness`` (render and evaluate)."""
    from .cli import _positive_float

    d = Lighting()
    g = parser.add_argument_group("shading (the two noises as slopes; docs/shading.md)")
    g.add_argument("--shading", choices=("colour", "specular"), default="colour",
                   help="colour: the colour-mapped pattern; specular: the noises are the slopes of a shiny "
                        "surface, diffuse + Beckmann specular under a fixed light (default colour)")
    g.add_argument("--amplitude", type=_positive_float, default=d.amplitude, metavar="A",
                   help=f"slope scale: b = A (N - mean), the RMS slope of a Gaussianised noise (default {d.amplitude:g})")
    g.add_argument("--roughness", type=_positive_float, default=d.roughness, metavar="ALPHA",
                   help=f"base Beckmann roughness of a micro-facet (default {d.roughness:g})")
    return g


def _lighting(args) -> Lighting:
    return Lighting().with_(amplitude=args.amplitude, roughness=args.roughness)


def render_command(args, pattern, view):
    """``render --shading specular``: the sRGB image and what it shows."""
    from .cli import UsageError

    if getattr(args, "bake", None) is not None:
        raise UsageError("--shading specular reads the slopes from --preset or --noise files, not from --bake")
    mode = args.filter or "lean"
    if mode not in MODES:
        raise UsageError(f"--filter {mode} is a colour filter: with --shading specular use {', '.join(MODES)}")
    probes = DEFAULT_PROBES if args.probes is None else args.probes
    lighting = _lighting(args)
    if args.compare:
        img = comparison(pattern, view, lighting, backend=args.backend, probes=probes, max_aniso=args.aniso,
                         mixture=not args.collapse, spp=args.spp, seed=args.seed)
        return img, "shading comparison"
    img = render_shading(pattern, view, mode, lighting, args.backend, probes=probes, max_aniso=args.aniso,
                         mixture=not args.collapse, spp=args.spp, seed=args.seed)
    return display(img), f"shading {mode}"


def load_pattern(args):
    """The pattern of a ``--shading specular`` command and its input names: as
    :func:`micropatterns.cli._load_pattern`, except that two ``--noise`` files need no
    ``--colormap`` (shading does not read it; a built-in map stands in)."""
    from .cli import UsageError, _load_pattern
    from .colormap import builtin
    from .field import NoiseField
    from .pattern import Pattern

    if args.preset is not None or args.colormap is not None:
        pattern, inputs, _ = _load_pattern(args)
    elif not args.noise or len(args.noise) != 2:
        raise UsageError("--shading specular reads two slope noises: give --preset NAME or --noise A --noise B")
    else:
        field = NoiseField.from_images(args.noise, seed=args.seed, gaussianize_examples=not args.no_gaussianize,
                                       channel=args.channel or "luma", resize=args.resize, form=args.moments)
        pattern, inputs = Pattern(field, builtin("stripes")), list(args.noise)
    check_field(pattern.field)
    return pattern, inputs


def evaluate_command(args) -> None:
    """``evaluate --shading specular``: the radiance experiment, its table on stdout."""
    from pathlib import Path

    from .evaluate import check_footprints

    fps = check_footprints(args.size, args.footprints)
    pattern, inputs = load_pattern(args)
    metrics = run_shading_evaluate(pattern, size=args.size, footprints=fps, out_dir=args.out, inputs=inputs,
                                   probes=args.probes, spp=args.spp, seed=args.seed, lighting=_lighting(args),
                                   progress=not args.quiet)
    print(summary(metrics["rows"]))
    print(f"radiance RMSE against the supersampled reference; wrote {Path(args.out) / 'index.html'}")
