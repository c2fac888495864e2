"""The CPU renders of the LEAN shading: the reference by stratified supersampling and the filtered estimate from the moment pyramid."""

from __future__ import annotations

import numpy as np

from ..core.batch import map_points
from ..core.conventions import SKY
from ..core.estimate import over_footprints
from ..core.metrics import srgb8
from ..core.reference import footprint_samples
from ..errors import MicropatternsError
from ..scene import PerspectiveView
from .lean import SHADING_DEFAULT, Lighting, check_mode, shade_moments, shade_values

# ----------------------------------------------------------------------------- footprints

def view_directions(view, uv: np.ndarray, lighting: Lighting) -> np.ndarray:
    """Unit vectors towards the viewer ``(..., 3)`` at pixel centres ``uv (..., 2)``.

    Perspective views: from the plane point ``(uv / scale, 0)`` to the eye. The footprint
    sweep is orthographic and has no eye: :attr:`Lighting.sweep_view` everywhere.
    """

    if not isinstance(view, PerspectiveView):
        return np.broadcast_to(np.asarray(lighting.sweep_view), uv.shape[:-1] + (3,))
    p = np.asarray(uv, np.float64) / view.scale
    d = np.asarray(view.camera.eye, np.float64) - np.concatenate([p, np.zeros(p.shape[:-1] + (1,))], axis=-1)
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def reference_radiance(field, uv, dx, dy, view_dir, lighting: Lighting, spp: int | None = None, *,
                       seed: int = 0, chunk_samples: int = 1 << 20) -> np.ndarray:
    """Supersampled unfiltered radiance over each footprint ``uv + s·dx + t·dy``.

    ``uv, dx, dy`` ``(n, 2)``, ``view_dir`` ``(n, 3)``; ``spp`` defaults to
    :func:`micropatterns.core.reference.default_spp`; the samples of
    :func:`micropatterns.core.reference.footprint_samples`, deterministic for a seed. Returns ``(n,)``.
    """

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


def shade_probes(field, uv, dx, dy, view_dir, mode: str, lighting: Lighting, settings) -> np.ndarray:
    """lean / lean-diag as a mixture: the average over each footprint's probes (laid out by
    ``settings``, an :class:`~micropatterns.core.settings.EstimatorSettings`) of the radiance
    of the probe's own slope Gaussian (eq. 51, 54, 58 per probe). ``(n,)``.

    One Gaussian fitted to a whole footprint (``mixture=False``) misses the shape of its slope
    distribution — a footprint crossing a few ridges has the two-peaked slopes of a sine —
    and with it the energy of a highlight that falls where the fit puts too much or too
    little mass (measured in ``docs/shading.md``); the probes keep that shape.
    """

    pyr, geom, mean = field.pyramid, field.geometry, field.mean

    def per_probe(means, covs, view):
        return shade_moments(means, covs, view[:, None, :], mean, lighting, mode).mean(axis=-1)

    return map_points(lambda a, b, c, v: over_footprints(pyr, geom, a, b, c, per_probe, settings, extra=(v,)),
                      uv, dx, dy, np.ascontiguousarray(np.broadcast_to(view_dir, uv.shape[:-1] + (3,))))


def shade_footprints(field, uv, dx, dy, view_dir, mode: str, lighting: Lighting, settings=SHADING_DEFAULT, *,
                     spp: int | None = None, seed: int = 0) -> np.ndarray:
    """Radiance ``(n,)`` of footprints ``(n, 2)`` seen from ``view_dir (n, 3)`` in one mode.

    ``settings`` (an :class:`~micropatterns.core.settings.EstimatorSettings`): its probes and
    anisotropy cap, and its ``mixture``: lean and lean-diag average over the probes
    (:func:`shade_probes`), or use the footprint's collapsed moments (eq. 52, 55, 56; one
    Gaussian). ``mean`` always uses the collapsed mean slope.
    """

    check_field(field)
    mode = check_mode(mode)
    if mode == "unfiltered":
        return shade_values(field.sample(uv), view_dir, field.mean, lighting)
    if mode == "reference":
        return reference_radiance(field, uv, dx, dy, view_dir, lighting, spp, seed=seed)
    if settings.mixture and mode != "mean":
        return shade_probes(field, uv, dx, dy, view_dir, mode, lighting, settings)
    mean, cov = field.moments(uv, dx, dy, estimator=settings)
    return shade_moments(mean, cov, view_dir, field.mean, lighting, mode)


def to_image(radiance: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Radiance ``(n,)`` of the valid pixels -> ``(H, W, 3)`` float32 linear RGB, sky elsewhere."""

    out = np.empty(valid.shape + (3,), np.float64)
    out[...] = SKY
    out[valid] = radiance[:, None]
    return out.astype(np.float32)


def render_shading_cpu(field, view, mode: str, lighting: Lighting = Lighting(), *, estimator=None,
                       probes: int | None = None, max_aniso: int | None = None, mixture: bool | None = None,
                       spp: int | None = 256, seed: int = 0) -> np.ndarray:
    """Render ``view`` of the shaded plane on the CPU: ``(H, W, 3)`` float32 linear RGB.

    ``spp`` (samples per pixel of ``reference``; None: :func:`~micropatterns.core.reference.
    default_spp`) and ``seed`` drive the reference; ``estimator`` (default
    :data:`~micropatterns.shading.lean.SHADING_DEFAULT`) with the ``probes``, ``max_aniso`` and
    ``mixture`` given, resolved here once, the estimate (:func:`shade_footprints`).
    """
    s = (SHADING_DEFAULT if estimator is None else estimator).with_(probes=probes, max_aniso=max_aniso,
                                                                    mixture=mixture)
    check_field(field)
    uv, dx, dy, valid = view.footprints()
    u, a, b = uv[valid], dx[valid], dy[valid]
    rad = np.empty(0)
    if u.shape[0]:
        rad = shade_footprints(field, u, a, b, view_directions(view, u, lighting), mode, lighting, s,
                               spp=spp, seed=seed)
    return to_image(rad, valid)


def display(img: np.ndarray) -> np.ndarray:
    """Linear radiance image -> sRGB uint8 for PNGs (clipped at 1: E = 1 lights white)."""

    return srgb8(img)
