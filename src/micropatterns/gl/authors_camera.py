"""The authors' shader on our cameras: their fragment stage fed the plane's uv per pixel.

:class:`AuthorsCamera` reuses the textures of an :class:`~micropatterns.gl.authors.AuthorsScheme`
(their preprocessing) and builds their ``micro_patterns.frag`` with
:data:`~micropatterns.gl.authors_source.CAMERA_PATCHES` (``tc`` a global, their ``main``
renamed ``mp_authors_main``; the point-sample patches only in the truth's program) followed by :data:`WRAPPER`: our ``scene.glsl`` and a ``main``
that sets ``tc`` to the uv (example periods) where the pixel's ray meets the plane, exactly as
our renderer computes it, then runs theirs. Their ``dFdx/dFdy(uv)`` are then the screen
derivatives of our camera's uv, what their demo has on its own mesh.

* :meth:`AuthorsCamera.render`: their filtered (``aniso_level`` a) or naive frame of a view
  (:class:`~micropatterns.scene.PerspectiveView` or :class:`~micropatterns.scene.SweepView`),
  sRGB values as their shader outputs them, rows top first (our image convention);
* :meth:`AuthorsCamera.frame_timer`: one frame timed like
  :meth:`micropatterns.gl.renderer.GPURenderer.frame_timer` (draw, ``ctx.finish()``, readback);
* :meth:`AuthorsCamera.truth`: their own ground truth on that view: their tiling point-sampled
  at level 0 (the patched point mode) on a regular ``d × d`` grid per pixel, each sample
  decoded to linear RGB in the wrapper and summed by additive blending, one pass per
  sub-pixel offset (the way our reference sums its strata), divided by ``d²``.

Sky pixels (rays that miss the plane) get our sky colour, sRGB-encoded in their frames and
linear in the truth; benches compare ground pixels only.
"""

from __future__ import annotations

import numpy as np

from ..core.colormap import linear_to_srgb
from ..core.conventions import SKY
from ..errors import MicropatternsError
from .authors import NB_CM, RENDER_OUT, AuthorsScheme
from .authors_source import CAMERA_PATCHES, PATCHES, load_sources
from .context import import_moderngl
from .glsl import read_shader
from .uniforms import set_uniforms, view_uniforms

#: Appended after their patched text: our view (scene.glsl) and the main that feeds theirs.
WRAPPER = """
// ---- micropatterns wrapper (not the authors' code): tc from our camera, see authors_camera.py
{scene}
uniform vec2 mp_subpixel;      // window-space offset of this pass's sample from the pixel centre
uniform int mp_linear_out;     // 1: decode their sRGB value to linear RGB (the truth's passes)
uniform vec3 mp_sky_out;       // sky colour, in the encoding of this frame
void main()
{{
    vec2 uv_view, dx_view, dy_view;
    bool valid = mp_view_footprint(gl_FragCoord.xy + mp_subpixel, uv_view, dx_view, dy_view);
    tc = uv_view;
    mp_authors_main();          // their main, unchanged: uniform control flow for dFdx/dFdy
    vec3 c = clamp(frag_out.rgb, 0.0, 1.0);
    if (mp_linear_out != 0)
        c = mix(c / 12.92, pow((c + 0.055) / 1.055, vec3(2.4)), step(vec3(0.04045), c));
    frag_out = vec4(valid ? c : mp_sky_out, 1.0);
}}
"""

VERTEX = """#version 330
void main()
{
    vec2 p = 2.0 * vec2(float(gl_VertexID % 2), float(gl_VertexID / 2));
    gl_Position = vec4(2.0 * p - 1.0, 0.0, 1.0);
}
"""


#: The patches of the point-sample mode: only the truth's program has them (llvmpipe evaluates
#: both sides of their ``mp_point_sample ? textureLod : textureGrad``, which would slow the
#: timed frames by a fetch per tile).
POINT_PATCHES = ("point_sample_uniform", "point_sample_fetches")


def camera_fragment(demo=None, point: bool = False) -> str:
    """Their ``micro_patterns.frag`` with the patches (``point``: with the point-sample mode,
    else without it: their filtered code as they wrote it) and :data:`WRAPPER`."""
    patches = tuple(p for p in PATCHES if point or p.name not in POINT_PATCHES) + CAMERA_PATCHES
    text = load_sources(demo, patches)["micro_patterns.frag"]
    return text + WRAPPER.format(scene=read_shader("scene.glsl"))


def aniso_fetches(dx: np.ndarray, dy: np.ndarray, side: int, aniso: float) -> dict:
    """Their texture fetches per pixel over footprints ``dx, dy`` (``(..., 2)`` example
    periods) of a ``side``-texel example: ``Tile_n_blend_NoAniso`` (``aniso`` ≤ 1) is 3 tile
    fetches + the ``texelFetch`` of ν + 1 colour-map fetch; ``Tile_n_blend_Aniso_X`` does that
    per probe, ``NB = min(ceil(Pmax / Pmin), aniso, ceil(Pmax · W))`` probes, counted from the
    analytic footprint here (their shader takes it from ``dFdx/dFdy``)."""
    if aniso <= 1.0:
        nb = np.ones(np.shape(dx)[:-1])
    else:
        px, py = np.linalg.norm(dx, axis=-1), np.linalg.norm(dy, axis=-1)
        pmax, pmin = np.maximum(px, py), np.minimum(px, py)
        with np.errstate(divide="ignore", invalid="ignore"):
            n = np.minimum(np.ceil(np.where(pmin > 0, pmax / pmin, np.inf)), float(aniso))
        nb = np.maximum(1.0, np.floor(np.minimum(n, np.ceil(pmax * side))))
    f = 4.0 * nb + 1.0
    return {"probes_per_pixel": float(nb.mean()), "fetches_per_pixel": float(f.mean()),
            "max_fetches_per_pixel": int(f.max())}


def _supersampled_offsets(d: int):
    c = (np.arange(d) + 0.5) / d - 0.5
    return [(float(x), float(y)) for y in c for x in c]


class AuthorsCamera:
    """Their shader drawn on our views, sharing ``scheme``'s textures and context."""

    def __init__(self, scheme: AuthorsScheme, demo=None):
        moderngl = import_moderngl()

        self.scheme = scheme
        self.ctx = scheme.ctx
        self._mgl = moderngl
        self._programs = {}
        for point in (False, True):
            try:
                prog = self.ctx.program(vertex_shader=VERTEX, fragment_shader=camera_fragment(demo, point))
            except Exception as e:   # moderngl.Error
                raise MicropatternsError(
                    f"the authors' camera shader failed to build: {' '.join(str(e).split())}") from None
            self._programs[point] = (prog, self.ctx.vertex_array(prog, []))
        self._fbo = None
        self._fbo_size = None

    def _target(self, width: int, height: int):
        if self._fbo_size != (width, height):
            self._release_target()
            self._fbo = self.ctx.framebuffer(color_attachments=[self.ctx.texture((width, height), 4, dtype="f4")])
            self._fbo_size = (width, height)
        return self._fbo

    def _release_target(self):
        if self._fbo is not None:
            self._fbo.color_attachments[0].release()
            self._fbo.release()
            self._fbo = self._fbo_size = None

    def _prepare(self, view, mode: str, aniso: float, linear: bool = False):
        if mode not in RENDER_OUT:
            raise MicropatternsError(f"unknown authors' mode {mode!r}: use {', '.join(RENDER_OUT)}")
        s, ctx = self.scheme, self.ctx
        prog, vao = self._programs[mode == "point"]
        w, h = int(view.width), int(view.height)
        fbo = self._target(w, h)
        sky = tuple(float(c) for c in (SKY if linear else linear_to_srgb(np.asarray(SKY))))
        values = dict(view_uniforms(view), TU_noises=0, TU_cm=1, sc=1.0, tr=(0.0, 0.0), NB_CM=NB_CM,
                      render_out=RENDER_OUT[mode], level_max=s.level_max,
                      aniso_level=1.0 if mode == "point" else float(aniso), mp_point_sample=int(mode == "point"),
                      mp_subpixel=(0.0, 0.0), mp_linear_out=int(linear), mp_sky_out=sky)

        def bind():
            fbo.use()
            ctx.viewport = (0, 0, w, h)
            s.moments_texture.use(0)
            s.colormap_texture.use(1)
            set_uniforms(prog, values)

        def draw():
            bind()
            vao.render(self._mgl.TRIANGLES, vertices=3)
        draw.bind, draw.prog, draw.vao = bind, prog, vao
        return draw, fbo, w, h

    @staticmethod
    def _read(fbo, w: int, h: int) -> np.ndarray:
        a = np.frombuffer(fbo.read(components=4, dtype="f4", alignment=1), np.float32).reshape(h, w, 4)
        return np.ascontiguousarray(a[::-1, :, :3])    # GL rows bottom-up -> image rows top-down

    def render(self, view, mode: str = "filtered", aniso: float | None = None) -> np.ndarray:
        """Their frame of ``view``: ``(H, W, 3)`` float32 sRGB values, rows top first."""
        draw, fbo, w, h = self._prepare(view, mode, self.scheme.aniso if aniso is None else aniso)
        self.ctx.disable(self._mgl.BLEND)
        draw()
        return self._read(fbo, w, h)

    def frame_timer(self, view, mode: str = "filtered", aniso: float | None = None):
        """A function drawing one frame and returning its ms (draw + ``ctx.finish()`` + readback)."""
        import time

        draw, fbo, w, h = self._prepare(view, mode, self.scheme.aniso if aniso is None else aniso)

        def timed() -> float:
            t0 = time.perf_counter()
            self.ctx.disable(self._mgl.BLEND)
            draw()
            self.ctx.finish()
            fbo.read(components=4, dtype="f4")
            return (time.perf_counter() - t0) * 1000.0
        return timed

    def truth(self, view, d: int) -> np.ndarray:
        """Their ground truth of ``view``: ``(H, W, 3)`` float64 linear RGB, rows top first,
        the mean of their level-0 point samples on a regular ``d × d`` grid per pixel."""
        d = int(d)
        if d < 1:
            raise MicropatternsError(f"samples per pixel side {d} must be >= 1")
        draw, fbo, w, h = self._prepare(view, "point", 1.0, linear=True)
        ctx, mgl = self.ctx, self._mgl
        fbo.clear(0.0, 0.0, 0.0, 0.0)
        ctx.enable(mgl.BLEND)
        ctx.blend_func = (mgl.ONE, mgl.ONE)
        ctx.blend_equation = mgl.FUNC_ADD
        draw.bind()
        try:
            for off in _supersampled_offsets(d):
                draw.prog["mp_subpixel"].value = off
                draw.vao.render(mgl.TRIANGLES, vertices=3)
                ctx.finish()
        finally:
            ctx.disable(mgl.BLEND)
        return self._read(fbo, w, h).astype(np.float64) / (d * d)

    def release(self) -> None:
        self._release_target()
        for prog, vao in self._programs.values():
            vao.release()
            prog.release()
        self._programs.clear()
