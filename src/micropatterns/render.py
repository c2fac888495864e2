"""Render a view of the textured plane with either backend.

Both backends take the same inputs and return the same thing: ``(H, W, 3)`` float32 LINEAR
RGB, rows top to bottom (the pixel convention of :mod:`micropatterns.scene`), sky pixels set
to :data:`SKY`. Encode with :func:`micropatterns.colormap.linear_to_srgb` for display.

* ``backend="cpu"`` (:func:`render_cpu`): the reference path — the view's footprints
  (``view.footprints()``) through :class:`~micropatterns.pattern.Pattern`.
* ``backend="gpu"``: :class:`micropatterns.gpu.GPURenderer`, the GLSL library of
  ``shaders/`` mirroring the CPU path function for function.

Modes: ``"unfiltered"`` (Pattern.sample), ``"naive"`` (Pattern.naive), ``"filtered"`` or
``"ours"`` (Pattern.filtered), ``"reference"`` (Pattern.reference), or their numbers 0–3
(the shader's ``MP_MODE``).
"""

from __future__ import annotations

import numpy as np

from .colormap import parse_colour
from .errors import MicropatternsError

#: Sky colour as written (sRGB); the one place both backends take it from.
SKY_SRGB = "#c9d8e6"
#: Linear RGB ``(3,)`` of sky pixels (rays that miss the plane or meet it beyond ``far``).
SKY = parse_colour(SKY_SRGB)

#: The GPU's default quality setting: one probe per cell, at most 4 cells along the long
#: edge of a footprint, mixture of the probes — the most accurate setting measured within
#: 3.5× the frame time of unfiltered tiling and blending on llvmpipe (camo preset with
#: 1024² examples, 1024² frames, `micropatterns bench --backend gpu`, frames interleaved).
#: Colour RMSE against a 1024-spp reference, oblique / grazing, and cost × unfiltered:
#: probes 1 aniso 1 0.0099 / 0.0235 (1.6×), aniso 2 0.0061 / 0.0121 (2.8× / 2.3×),
#: aniso 4 0.0054 / 0.0070 (3.4× / 3.3×), aniso 16 0.0054 / 0.0042 (3.4× / 5.4×);
#: probes 2 aniso 16 0.0019 / 0.0016 at 10–20×. `--probes`/`--aniso` trade cost for error.
GPU_DEFAULT = {"probes": 1, "max_aniso": 4, "mixture": True}

MODES = {"unfiltered": 0, "sample": 0, "naive": 1, "filtered": 2, "ours": 2, "reference": 3}
MODE_NAMES = ("unfiltered", "naive", "filtered", "reference")
BACKENDS = ("gpu", "cpu")


def mode_id(mode) -> int:
    """The shader's ``MP_MODE`` (0 unfiltered, 1 naive, 2 filtered, 3 reference) of a mode."""
    if isinstance(mode, (int, np.integer)) and not isinstance(mode, bool) and 0 <= int(mode) <= 3:
        return int(mode)
    if isinstance(mode, str) and mode in MODES:
        return MODES[mode]
    raise MicropatternsError(
        f"unknown render mode {mode!r}: use unfiltered, naive, filtered (or ours) or reference"
    )


def render_cpu(pattern, view, mode, *, probes: int | None = None, max_aniso: int | None = None,
               mixture: bool = True, spp: int = 256, seed: int = 0,
               colour_filter: str | None = None, progress=None) -> np.ndarray:
    """Render ``view`` of ``pattern`` on the CPU: ``(H, W, 3)`` float32 linear RGB.

    Parameters
    ----------
    pattern : Pattern
    view : PerspectiveView or SweepView
    mode : str or int
        See the module docstring.
    probes, max_aniso : int, optional
        Estimator settings of ``naive`` and ``filtered`` (default: the pattern's).
    mixture : bool
        ``filtered``: average S over the probes (True) or collapse them first.
    colour_filter : {"diagonal", "correlated"}, optional
        ``filtered``: S of the variances only or of the full covariance (default: the
        pattern's).
    spp, seed : int
        ``reference``: samples per pixel (a square number n²) and jitter seed.
    progress : progress bar, optional
        A :func:`micropatterns.progress.progress` bar: its total grows by the ground
        pixels, and it ticks as they are done.
    """
    from .progress import add_work
    from .reference import supersample

    m = mode_id(mode)
    uv, dx, dy, valid = view.footprints()
    out = np.empty(uv.shape[:2] + (3,), dtype=np.float64)
    out[...] = SKY
    u, a, b = uv[valid], dx[valid], dy[valid]
    n = u.shape[0]
    add_work(progress, n)
    tick = None if progress is None else progress.update
    if n and m == 3:
        # The reference ticks per chunk of its own; its jitter is drawn chunk after chunk,
        # so it must see all pixels in one call (same image as Pattern.reference).
        out[valid] = supersample(pattern, u, a, b, spp=spp, seed=seed, progress=tick).colour
    elif n:
        def shade(u, a, b):
            if m == 0:
                return pattern.sample(u)
            if m == 1:
                return pattern.naive(u, a, b, probes=probes, max_aniso=max_aniso)
            return pattern.filtered(u, a, b, probes=probes, max_aniso=max_aniso, mixture=mixture,
                                    colour_filter=colour_filter)

        # Every mode is per pixel, so slices give the same image; each slice still spans
        # many of batch's chunks, so all cores stay busy. Without a bar: one call.
        step = n if tick is None else max(_CPU_SLICE, -(-n // 100))
        c = np.empty((n, 3))
        for i in range(0, n, step):
            c[i:i + step] = shade(u[i:i + step], a[i:i + step], b[i:i + step])
            if tick is not None:
                tick(min(step, n - i))
        out[valid] = c
    return out.astype(np.float32)


#: Pixels per progress tick of :func:`render_cpu` (a few of batch's chunks per worker).
_CPU_SLICE = 1 << 18


#: Renderers of the most recently rendered patterns (a bounded cache: each holds GPU textures).
_renderers: list = []
_CACHE = 4


def gpu_renderer(pattern):
    """The cached :class:`~micropatterns.gpu.GPURenderer` of ``pattern`` on the default GL
    context (moments f4, table f2); built on first use. The last few patterns stay
    cached; older ones are released."""
    from .gpu import GPUPattern, GPURenderer, default_context

    for i, r in enumerate(_renderers):
        if r.gpu.pattern is pattern:
            _renderers.insert(0, _renderers.pop(i))
            return r
    # A pattern with no pyramids (gabor.GaborPattern) says how it goes to the GPU.
    upload = getattr(pattern, "gpu_data", None) or (lambda ctx: GPUPattern(pattern, ctx))
    r = GPURenderer(upload(default_context()))
    _renderers.insert(0, r)
    while len(_renderers) > _CACHE:
        _renderers.pop().release()
    return r


def render(pattern, view, mode, backend: str = "gpu", **kw) -> np.ndarray:
    """Render ``view`` of ``pattern`` with ``backend`` (``"gpu"`` or ``"cpu"``).

    ``kw`` are the settings of :func:`render_cpu` / :meth:`GPURenderer.render`
    (``probes``, ``max_aniso``, ``mixture``, ``colour_filter``, ``spp``, ``seed``, ``progress``). Returns ``(H, W, 3)``
    float32 linear RGB, rows top to bottom.
    """
    if backend == "cpu":
        return render_cpu(pattern, view, mode, **kw)
    if backend == "gpu":
        return gpu_renderer(pattern).render(view, mode, **kw)
    raise MicropatternsError(f"unknown backend {backend!r}: use gpu or cpu")
