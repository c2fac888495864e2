"""What :class:`~micropatterns.gl.renderer.GPURenderer` reads from the data it draws: the
interface :class:`~micropatterns.gl.pattern.GPUPattern` and
:class:`~micropatterns.gl.gabor.GaborGPU` implement (a ``typing.Protocol``, checked
structurally, so that a new kind of pattern needs no base class)."""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable


@runtime_checkable
class GPUData(Protocol):
    """A pattern's data on the GPU.

    Attributes
    ----------
    pattern : object
        The CPU pattern it was uploaded from; the renderer reads its ``estimator``
        (:class:`~micropatterns.core.settings.EstimatorSettings`).
    ctx : moderngl.Context
    k : int
        Noise channels, 1 or 2.
    fragment : str
        The library's fragment stage that draws it (``plane.frag``, ``phasor.frag``).
    modes : tuple of int
        The ``MP_MODE`` values that stage implements.
    colour_filters : tuple of str
        The colour filters it implements (``"diagonal"``, ``"correlated"``).
    defines : dict
        Its ``#define`` set (``MP_K`` and the rest, as :mod:`micropatterns.gl.glsl` writes them).
    uniforms : dict
        Every uniform the stage reads from the pattern.
    nbytes : dict
        GPU bytes per texture.
    """

    pattern: Any
    ctx: Any
    k: int
    fragment: str
    modes: tuple
    colour_filters: tuple
    defines: dict
    uniforms: dict
    nbytes: dict

    def bind(self, program) -> None:
        """Set the uniforms present in ``program`` and bind the textures."""

    def release(self) -> None:
        """Free the GPU textures."""
