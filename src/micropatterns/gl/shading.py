"""The GPU renderer of the LEAN shading (mirrors shading.cpu)."""

from __future__ import annotations

import numpy as np

from ..core.conventions import SKY
from ..core.noise import seed_mix
from ..errors import MicropatternsError
from ..shading.cpu import check_field
from ..shading.lean import MODE_IDS, SHADING_DEFAULT, Lighting, check_mode
from .context import build_program, import_moderngl
from .renderer import MAX_REFERENCE_SPP, GPURenderer
from .uniforms import set_uniforms, view_uniforms

# ----------------------------------------------------------------------------- GPU

def shading_defines(pattern_defines: dict, mode: str, mixture: bool = True) -> dict:
    """The defines of ``shaders/shading.frag`` for a shading ``mode``: the pattern's
    (``MP_K``, ``MP_RAW_MOMENTS``, ``MP_MOMENT_AFFINE``) plus the mode's switches; only
    ``lean`` reads the covariance pyramid. Used by :class:`ShadingRenderer` and the viewer."""
    return dict(pattern_defines, MP_SHADING_MODE=MODE_IDS[check_mode(mode)], MP_COVARIANCE=int(mode == "lean"),
                MP_MIXTURE=int(bool(mixture)))

from .cache import renderer


class ShadingRenderer(GPURenderer):
    """Renders the shaded plane with ``shaders/shading.frag`` from a
    :class:`~micropatterns.gl.pattern.GPUPattern` (its moment and covariance pyramids): a
    :class:`~micropatterns.gl.renderer.GPURenderer` (same target, readback and release) with its
    own programs."""

    def shading_program(self, mode: str, mixture: bool = True):
        """The (cached) program and vertex array of a shading mode."""

        key = ("shading", mode, bool(mixture))
        if key not in self._programs:
            defines = shading_defines(self.gpu.defines, mode, mixture)
            prog = build_program(self.ctx, "shading.frag", "quad.vert", target=self.target, defines=defines)
            self._programs[key] = (prog, self.ctx.vertex_array(prog, []))
        return self._programs[key]

    def render(self, view, mode: str, lighting: Lighting = Lighting(), *, estimator=None, probes: int | None = None,
               max_aniso: int | None = None, mixture: bool | None = None, spp: int | None = 256,
               seed: int = 0) -> np.ndarray:
        """``(H, W, 3)`` float32 linear RGB, rows top to bottom (as :func:`render_shading_cpu`,
        whose estimator settings these are).
        ``reference`` takes ``spp ≤ 1024`` (rounded to n²) in one pass, jittered by PCG2D, not
        numpy: it agrees with the CPU's within Monte-Carlo noise, not sample for sample."""
        moderngl = import_moderngl()


        check_field(self.gpu.pattern.field)
        mode = check_mode(mode)
        s = (SHADING_DEFAULT if estimator is None else estimator).with_(probes=probes, max_aniso=max_aniso,
                                                                        mixture=mixture)
        n = max(1, int(round(np.sqrt(256 if spp is None else spp))))
        if n * n > MAX_REFERENCE_SPP:
            raise MicropatternsError(f"spp {spp} is too many for the GPU reference: at most {MAX_REFERENCE_SPP}")
        prog, vao = self.shading_program(mode, s.mixture)
        w, h = int(view.width), int(view.height)
        fbo = self._target(w, h)
        fbo.use()
        self.ctx.viewport = (0, 0, w, h)
        self.ctx.disable(moderngl.BLEND)
        self.gpu.bind(prog)
        set_uniforms(prog, view_uniforms(view))
        set_uniforms(prog, lighting.uniforms())
        set_uniforms(prog, {"mp_sky": tuple(float(c) for c in SKY), "mp_probes": s.probes, "mp_max_aniso": s.max_aniso,
                            "mp_ref_n": n, "mp_ref_seed": seed_mix(seed)})
        vao.render(moderngl.TRIANGLES, vertices=3)
        return np.ascontiguousarray(self._read(fbo, w, h)[..., :3])


def shading_renderer(pattern) -> ShadingRenderer:
    """The cached :class:`ShadingRenderer` of ``pattern`` on the default GL context:
    :func:`micropatterns.gl.cache.renderer`, the one cache of GPU renderers."""
    return renderer(pattern, ShadingRenderer)
