"""Shading renders, CPU or GPU."""

from __future__ import annotations

from ..errors import MicropatternsError
from ..gl.shading import shading_renderer
from ..shading.cpu import render_shading_cpu
from ..shading.lean import Lighting


def render_shading(pattern, view, mode: str, lighting: Lighting = Lighting(), backend: str = "gpu", **kw):
    """Render with ``backend`` ``"gpu"`` (:class:`ShadingRenderer`) or ``"cpu"``
    (:func:`render_shading_cpu`): ``(H, W, 3)`` float32 linear RGB."""
    if backend == "cpu":
        return render_shading_cpu(pattern.field, view, mode, lighting, **kw)
    if backend == "gpu":
        return shading_renderer(pattern).render(view, mode, lighting, **kw)
    raise MicropatternsError(f"unknown backend {backend!r}: use gpu or cpu")
