"""The one cache of GPU renderers: the last :data:`CACHE_SIZE` (pattern, renderer class)
pairs on the default context, the least recently used released first. ``render.dispatch.render``,
``render.shading`` and the benches share it, so a pattern is uploaded once per renderer
class however it is drawn."""

from __future__ import annotations

from ..procedural.gabor_pattern import GaborPattern
from .context import default_context
from .gabor import GaborGPU
from .pattern import GPUPattern
from .protocol import GPUData

#: Renderers kept (each holds its pattern's textures and compiled programs).
CACHE_SIZE = 4

_renderers: list = []


def gpu_data(pattern, ctx=None) -> GPUData:
    """``pattern`` uploaded for the GPU: :class:`GaborGPU` for a procedural
    :class:`GaborPattern` (no pyramids), :class:`GPUPattern` otherwise."""
    if isinstance(pattern, GaborPattern):
        return GaborGPU(pattern, ctx)
    return GPUPattern(pattern, ctx)


def renderer(pattern, cls):
    """The cached ``cls(gpu_data(pattern))`` (a :class:`~micropatterns.gl.renderer.GPURenderer`
    or a :class:`~micropatterns.gl.shading.ShadingRenderer`), built on first use."""
    for i, r in enumerate(_renderers):
        if type(r) is cls and r.gpu.pattern is pattern:
            _renderers.insert(0, _renderers.pop(i))
            return r
    r = cls(gpu_data(pattern, default_context()))
    _renderers.insert(0, r)
    while len(_renderers) > CACHE_SIZE:
        _renderers.pop().release()
    return r


def clear() -> None:
    """Release every cached renderer (tests, and a viewer that reloads)."""
    while _renderers:
        _renderers.pop().release()
