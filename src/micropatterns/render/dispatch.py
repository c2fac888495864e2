"""Render a view of the textured plane, or of a mesh, with either backend.

Both backends take the same inputs and return the same thing: ``(H, W, 3)`` float32 LINEAR
RGB, rows top to bottom (the pixel convention of :mod:`micropatterns.scene`), sky pixels set
to :data:`SKY`. Encode with :func:`micropatterns.core.colormap.linear_to_srgb` for display.

* ``backend="cpu"`` (:func:`render_cpu`): the reference path — the view's footprints
  (``view.footprints()``) through :class:`~micropatterns.core.pattern.Pattern`.
* ``backend="gpu"``: :class:`micropatterns.gl.renderer.GPURenderer`, the GLSL library of
  ``shaders/`` mirroring the CPU path function for function.

Meshes (:class:`micropatterns.mesh.MeshView`) give each pixel up to three weighted lookups (a
triplanar mapping's projections), each a footprint of its own: every mode runs per lookup and
the colours are summed by weight. Their ``"reference"`` is the truth of :mod:`.truth`, the
``spp`` sub-rays of each pixel cast on the mesh itself (its image: the mesh over the sky by
coverage); ``"footprint"`` is the texture-space reference, each lookup's footprint
parallelogram supersampled, as the plane's reference is of its one: what a texture filter can
reach, blind to the surface's curvature within the pixel.

Modes: ``"unfiltered"`` (Pattern.sample), ``"naive"`` (Pattern.naive), ``"filtered"`` or
``"ours"`` (Pattern.filtered), ``"reference"`` (Pattern.reference; a mesh's sub-ray truth),
``"temporal"`` (the average of ``frames`` frames of :mod:`micropatterns.core.temporal`),
``"footprint"`` (Pattern.reference, on a mesh too), or their numbers 0–3 and 6 (the shader's
``MP_MODE``) and 7.
"""

from __future__ import annotations

import numpy as np

from ..core.conventions import SKY, RenderMode, mode_id
from ..core.reference import supersample
from ..core.temporal import DEFAULT_FRAMES, temporal_average, window_pixels
from ..errors import MicropatternsError
from ..gl.cache import renderer
from ..gl.mesh import is_mesh_view
from ..gl.renderer import GPURenderer
from ..io.progress import add_work
from ..mesh.view import plane_lookups
from .truth import mesh_truth


def render_cpu(pattern, view, mode, *, estimator=None, probes: int | None = None, max_aniso: int | None = None,
               mixture: bool | None = None, spp: int = 256, seed: int = 0,
               colour_filter: str | None = None, split: int | None = None, gradient: bool | None = None,
               progress=None, frames: int = DEFAULT_FRAMES, first_frame: int = 0) -> np.ndarray:
    """Render ``view`` of ``pattern`` on the CPU: ``(H, W, 3)`` float32 linear RGB.

    Parameters
    ----------
    pattern : Pattern
    view : PerspectiveView, SweepView or MeshView
    mode : str or int
        See the module docstring.
    estimator : EstimatorSettings, optional
        The settings of every mode (default: the pattern's), with the overrides below that
        are given; resolved here once.
    probes, max_aniso : int, optional
        Estimator settings of ``naive`` and ``filtered`` (default: the pattern's).
    mixture : bool
        ``filtered``: average S over the probes (True) or collapse them first.
    colour_filter : {"diagonal", "correlated"}, optional
        ``filtered``: S of the variances only or of the full covariance (default: the
        pattern's).
    split, gradient : optional
        ``naive`` / ``filtered``: finer probes for wide cells; ``filtered``: the gradient
        floor, its derivatives paired as the GPU's quads pair them (default: the pattern's).
    spp, seed : int
        ``reference``: samples per pixel (a square number n²) and jitter seed (also the
        temporal mode's).
    frames, first_frame : int
        ``temporal``: how many frames are averaged, from which frame number.
    progress : progress bar, optional
        A :func:`micropatterns.io.progress.progress` bar: its total grows by the ground
        pixels, and it ticks as they are done.
    """

    m = mode_id(mode)
    if m == RenderMode.REFERENCE and is_mesh_view(view):
        return mesh_truth(pattern, view, spp, "cpu", progress).image()
    s = (pattern.estimator if estimator is None else estimator).with_(
        probes=probes, max_aniso=max_aniso, mixture=mixture, colour_filter=colour_filter, split=split,
        gradient=gradient)
    lk = view_lookups(view)
    out = np.zeros(lk.valid.shape + (3,), dtype=np.float64)
    masks = [lk.valid & (w > 0) for w in lk.weight]
    add_work(progress, sum(int(mk.sum()) for mk in masks))
    tick = None if progress is None else progress.update
    # One lookup per pixel on a plane (weight 1: the image is exactly the one-lookup one);
    # up to three on a triplanar mesh, each a footprint of its own, summed by weight.
    for weight, uv, dx, dy, mask in zip(lk.weight, lk.uv, lk.dx, lk.dy, masks):
        if mask.any():
            c = _shade(pattern, m, s, uv, dx, dy, mask, spp=spp, seed=seed, frames=frames,
                       first_frame=first_frame, tick=tick)
            out[mask] += weight[mask][:, None] * c
    out[~lk.valid] = SKY
    return out.astype(np.float32)


def view_lookups(view):
    """The weighted lookups of every pixel of ``view`` (:class:`micropatterns.mesh.Lookups`):
    a mesh view's own, a plane view's one footprint per pixel."""
    return view.lookups() if hasattr(view, "lookups") else plane_lookups(view)


def _shade(pattern, m, s, uv, dx, dy, valid, *, spp, seed, frames, first_frame, tick):
    """The colours ``(n, 3)`` of one lookup of the ``valid`` pixels: mode ``m`` over the
    footprints ``uv, dx, dy`` ``(H, W, 2)`` (the image, so that the gradient floor pairs
    neighbouring pixels as the GPU's quads do)."""
    u, a, b = uv[valid], dx[valid], dy[valid]
    n = u.shape[0]
    if m in (RenderMode.REFERENCE, RenderMode.FOOTPRINT):
        # The reference ticks per chunk of its own; its jitter is drawn chunk after chunk,
        # so it must see all pixels in one call (same image as Pattern.reference).
        return supersample(pattern, u, a, b, spp=spp, seed=seed, progress=tick).colour
    if m == RenderMode.TEMPORAL:
        # The GPU's pixels: window coordinates, as gl_FragCoord.
        pixel = window_pixels(*uv.shape[:2])[valid]
        c = temporal_average(pattern, u, a, b, pixel, frames, first=first_frame, estimator=s, seed=seed)
        if tick is not None:
            tick(n)
        return c
    grads = ()
    if m == RenderMode.FILTERED and s.gradient:
        gx, gy = pattern.image_derivatives(uv, dx, dy, valid, estimator=s)
        grads = (gx[valid], gy[valid])

    def shade(u, a, b, *g):
        if m == RenderMode.UNFILTERED:
            return pattern.sample(u)
        if m == RenderMode.NAIVE:
            return pattern.naive(u, a, b, s)
        return pattern.filtered(u, a, b, s, derivatives=g if g else "points")

    # Every mode is per pixel, so slices give the same image; each slice still spans
    # many of batch's chunks, so all cores stay busy. Without a bar: one call.
    step = n if tick is None else max(_CPU_SLICE, -(-n // 100))
    c = np.empty((n, 3))
    for i in range(0, n, step):
        c[i:i + step] = shade(u[i:i + step], a[i:i + step], b[i:i + step], *(g[i:i + step] for g in grads))
        if tick is not None:
            tick(min(step, n - i))
    return c


#: Pixels per progress tick of :func:`render_cpu` (a few of batch's chunks per worker).
_CPU_SLICE = 1 << 18


#: Renderers of the most recently rendered patterns (a bounded cache: each holds GPU textures).
def gpu_renderer(pattern) -> GPURenderer:
    """The cached :class:`~micropatterns.gl.renderer.GPURenderer` of ``pattern`` on the default
    GL context (moments f4, table f2): :func:`micropatterns.gl.cache.renderer`."""
    return renderer(pattern, GPURenderer)


def render(pattern, view, mode, backend: str = "gpu", **kw) -> np.ndarray:
    """Render ``view`` of ``pattern`` with ``backend`` (``"gpu"`` or ``"cpu"``).

    ``kw`` are the settings of :func:`render_cpu` / :meth:`GPURenderer.render`
    (``estimator`` and its overrides ``probes``, ``max_aniso``, ``mixture``, ``colour_filter``, ``split``,
    ``gradient``; ``spp``, ``seed``, ``progress``: a mesh's truth takes ``spp`` and
    ``progress`` only, the sub-grid being the same on both backends). Returns ``(H, W, 3)``
    float32 linear RGB, rows top to bottom.
    """
    m = mode_id(mode)
    if m == RenderMode.TEMPORAL and not hasattr(pattern.field, "pyramid"):
        raise MicropatternsError("the temporal mode probes a moment pyramid, which procedural noise has not: "
                                 "use --route example, or another --filter")
    if backend == "cpu":
        return render_cpu(pattern, view, mode, **kw)
    if backend == "gpu":
        if m == RenderMode.REFERENCE and is_mesh_view(view):
            return mesh_truth(pattern, view, kw.get("spp", 256), "gpu", kw.get("progress")).image()
        return gpu_renderer(pattern).render(view, m, **kw)
    raise MicropatternsError(f"unknown backend {backend!r}: use gpu or cpu")
