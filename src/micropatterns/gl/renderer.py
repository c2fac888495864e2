"""The GPU renderer of a pattern: the plane, the views and the supersampled reference pass."""

from __future__ import annotations

import time

import numpy as np

from ..core.conventions import SKY, RenderMode, mode_id
from ..core.noise import seed_mix
from ..core.temporal import DEFAULT_FRAMES, check_frames
from ..errors import MicropatternsError
from ..io.progress import add_work
from .context import build_program, import_moderngl
from .glsl import PRELUDES
from .mesh import MAPPING_IDS, MeshBuffers, check_mesh_frame, composite_sky, draw_mesh, is_mesh_view
from .pattern import GPUPattern
from .uniforms import set_uniforms, view_uniforms

#: The reference splits its strata into passes of at most this many samples per pixel.
REFERENCE_PASS = 64
#: At most this many samples per pixel in the GPU reference (32 × 32 strata).
MAX_REFERENCE_SPP = 1024


class GPURenderer:
    """Renders views of a :class:`GPUPattern` (see :mod:`micropatterns.render` for the
    conventions: linear RGB, rows top to bottom, sky = :data:`micropatterns.core.conventions.SKY`)."""

    def __init__(self, gpu_pattern: GPUPattern, *, target: str = "gl330"):
        if target not in PRELUDES:
            raise MicropatternsError(f"unknown shader target {target!r}: use gl330 or es300")
        self.gpu = gpu_pattern
        self.ctx = gpu_pattern.ctx
        self.target = target
        self._programs: dict = {}
        self._fbo = None
        self._fbo_size = None
        self._meshes: list = []

    def release(self) -> None:
        """Free the programs, the render target and the pattern's textures."""
        for prog, vao in self._programs.values():
            vao.release()
            prog.release()
        self._programs.clear()
        self.release_meshes()
        if self._fbo is not None:
            for t in (*self._fbo.color_attachments, self._fbo.depth_attachment):
                t.release()
            self._fbo.release()
            self._fbo = self._fbo_size = None
        self.gpu.release()

    def release_meshes(self) -> None:
        """Free the vertex buffers of the mesh frames drawn so far."""
        for b in self._meshes:
            b.release()
        self._meshes.clear()

    @property
    def renderer(self) -> str:
        """GL_RENDERER of the context (e.g. ``llvmpipe (LLVM 15.0.6, 256 bits)``)."""
        return str(self.ctx.info["GL_RENDERER"])

    # ---------------------------------------------------------------- programs
    def program(self, mode: int, *, mixture: bool = True, covariance: bool = False,
                screen_derivatives: bool = False, correlated: bool = False, gradient: bool = False,
                mapping: str | None = None):
        """The (cached) program and its empty vertex array for an ``MP_MODE``
        (``correlated``: the full-covariance colour filter, which reads the covariance;
        ``gradient``: the gradient floor, ``MP_GRADIENT``; ``mapping``: a mesh's, mesh.frag
        with ``MP_MAPPING``, else the plane's full-screen stage)."""
        covariance = bool(covariance or correlated)
        gradient = bool(gradient) and int(mode) == RenderMode.FILTERED
        key = (int(mode), bool(mixture), covariance, bool(screen_derivatives), bool(correlated), gradient, mapping)
        if key not in self._programs:
            defines = dict(self.gpu.defines, MP_MODE=int(mode), MP_MIXTURE=int(bool(mixture)),
                           MP_COVARIANCE=int(covariance), MP_CORRELATED=int(bool(correlated)),
                           MP_SCREEN_DERIVATIVES=int(bool(screen_derivatives)), MP_GRADIENT=int(gradient))
            # Each data object names its fragment stage (GaborGPU: phasor.frag).
            frag, vert = self.gpu.fragment, "quad.vert"
            if mapping is not None:
                frag, vert, defines["MP_MAPPING"] = "mesh.frag", "mesh.vert", MAPPING_IDS[mapping]
            prog = build_program(self.ctx, frag, vert, target=self.target, defines=defines)
            self._programs[key] = (prog, self.ctx.vertex_array(prog, []))
        return self._programs[key]

    def _target(self, width: int, height: int):
        # A depth buffer too, for meshes (a full-screen plane never enables the depth test).
        if self._fbo_size != (width, height):
            if self._fbo is not None:
                for t in (*self._fbo.color_attachments, self._fbo.depth_attachment):
                    t.release()
                self._fbo.release()
            tex = self.ctx.texture((width, height), 4, dtype="f4")
            self._fbo = self.ctx.framebuffer(color_attachments=[tex],
                                             depth_attachment=self.ctx.depth_renderbuffer((width, height)))
            self._fbo_size = (width, height)
        return self._fbo

    def settings(self, estimator=None, **overrides):
        """``estimator`` (default: the pattern's) with ``overrides`` (``probes``, ``max_aniso``,
        ``mixture``, ``colour_filter``, ``split``, ``gradient``; None: unchanged), validated once:
        what the public methods resolve their keywords into."""
        return (self.gpu.pattern.estimator if estimator is None else estimator).with_(**overrides)

    def _frame(self, view, mode: int, s, *, spp=256, seed=0, covariance=False, screen_derivatives=False,
               frames=DEFAULT_FRAMES, first_frame=0):
        """Everything for one frame of the settings ``s`` (an :class:`EstimatorSettings`,
        validated): returns ``draw()`` (renders into the target)."""
        moderngl = import_moderngl()

        if mode not in self.gpu.modes:
            raise MicropatternsError(
                f"this pattern's GPU program has no {RenderMode(mode).name.lower()} "
                "mode: render it with backend='cpu'"
            )
        filters = self.gpu.colour_filters
        name = s.colour_filter
        coloured = mode in (RenderMode.FILTERED, RenderMode.TEMPORAL)   # the modes S applies to
        if coloured and name not in filters:
            raise MicropatternsError(
                f"this pattern's GPU program has no {name} colour filter: "
                f"use {' or '.join(filters)}, or render with backend='cpu'"
            )
        # A 1D map has no cross term: its correlated filter is the diagonal one.
        correlated = coloured and name == "correlated" and self.gpu.k == 2
        mesh = is_mesh_view(view)
        if mesh:
            check_mesh_frame(self.gpu, mode)
        prog, vao = self.program(mode, mixture=s.mixture, covariance=covariance,
                                 screen_derivatives=screen_derivatives, correlated=correlated, gradient=s.gradient,
                                 mapping=view.mapping if mesh else None)
        width, height = int(view.width), int(view.height)
        fbo = self._target(width, height)
        passes = [(0, 0)]
        n = 1
        if mode == RenderMode.REFERENCE:
            n = max(1, int(round(np.sqrt(spp))))
            if n * n > MAX_REFERENCE_SPP:
                raise MicropatternsError(
                    f"spp {spp} is too many for the GPU reference: at most {MAX_REFERENCE_SPP} samples per pixel"
                )
            passes = [(a, min(REFERENCE_PASS, n * n - a)) for a in range(0, n * n, REFERENCE_PASS)]
        elif mode == RenderMode.TEMPORAL:
            # One pass per frame, summed like the reference's (frame, weight).
            count = check_frames(frames)
            passes = [(int(first_frame) + i, 1.0 / count) for i in range(count)]
        ctx = self.ctx
        gp = self.gpu
        buffers = None
        if mesh:
            buffers = MeshBuffers(ctx, prog, view)
            self._meshes.append(buffers)

        def set_pass(p):
            first, count = p
            if mode == RenderMode.TEMPORAL:
                set_uniforms(prog, {"mp_frame": first & 0xFFFFFFFF, "mp_frame_weight": count})
            else:
                set_uniforms(prog, {"mp_ref_first": first, "mp_ref_count": count})

        def draw(tick=None):
            fbo.use()
            ctx.viewport = (0, 0, width, height)
            gp.bind(prog)
            set_uniforms(prog, view_uniforms(view))
            set_uniforms(prog, {"mp_sky": tuple(float(c) for c in SKY), **s.uniforms()})
            if mesh:
                set_uniforms(prog, {"mp_ref_n": n, "mp_ref_seed": seed_mix(seed)})
                draw_mesh(ctx, fbo, buffers, passes, set_pass, tick)
                return
            if mode not in (RenderMode.REFERENCE, RenderMode.TEMPORAL):
                ctx.disable(moderngl.BLEND)
                vao.render(moderngl.TRIANGLES, vertices=3)
                if tick is not None:
                    ctx.finish()
                    tick(1)
                return
            fbo.clear(0.0, 0.0, 0.0, 0.0)
            ctx.enable(moderngl.BLEND)
            ctx.blend_func = (moderngl.ONE, moderngl.ONE)
            ctx.blend_equation = moderngl.FUNC_ADD
            set_uniforms(prog, {"mp_ref_n": n, "mp_ref_seed": seed_mix(seed)})
            for p in passes:
                set_pass(p)
                vao.render(moderngl.TRIANGLES, vertices=3)
                if tick is not None:
                    ctx.finish()   # a bar ticks when the pass is drawn, not when it is queued
                    tick(1)
            ctx.disable(moderngl.BLEND)

        draw.passes = len(passes)
        return draw, fbo, width, height

    @staticmethod
    def _read(fbo, width: int, height: int) -> np.ndarray:
        a = np.frombuffer(fbo.read(components=4, dtype="f4"), dtype=np.float32)
        return a.reshape(height, width, 4)[::-1]      # GL rows bottom-up -> image rows top-down

    # ---------------------------------------------------------------- public
    def render(self, view, mode, *, estimator=None, probes: int | None = None, max_aniso: int | None = None,
               mixture: bool | None = None, spp: int = 256, seed: int = 0,
               screen_derivatives: bool = False, colour_filter: str | None = None,
               split: int | None = None, gradient: bool | None = None, progress=None,
               frames: int = DEFAULT_FRAMES, first_frame: int = 0) -> np.ndarray:
        """Render ``view`` (PerspectiveView, SweepView or a mesh's MeshView): ``(H, W, 3)``
        float32 linear RGB.

        ``mode``: unfiltered, naive, filtered (ours), reference (each lookup's footprint
        supersampled; ``footprint`` the same) or temporal (or 0–3, 6, 7);
        temporal is the average of ``frames`` frames from ``first_frame`` (one pass each,
        jittered by ``seed``; :mod:`micropatterns.core.temporal`). ``estimator`` (an
        :class:`~micropatterns.core.settings.EstimatorSettings`) defaults to the pattern's;
        ``probes`` and ``max_aniso`` override it; ``mixture`` picks the filtered variant;
        ``spp`` (≤ 1024, rounded to n²) and ``seed`` drive the reference, which runs in
        passes of ≤ 64 strata summed by additive blending. ``screen_derivatives`` uses
        dFdx/dFdy of uv instead of the view's analytic derivatives (GPU only: what a user's
        own scene would have; not identical to the CPU's footprints). ``colour_filter``
        (``"diagonal"`` or ``"correlated"``), ``split`` and ``gradient`` default to the
        pattern's. ``progress`` (a
        :func:`micropatterns.io.progress.progress` bar) grows by the frame's passes and ticks
        as each is drawn.
        """

        s = self.settings(estimator, probes=probes, max_aniso=max_aniso, mixture=mixture,
                          colour_filter=colour_filter, split=split, gradient=gradient)
        m = mode_id(mode)
        # The GPU's reference is the texture-space one (a mesh's sub-ray truth: render/truth.py).
        m = RenderMode.REFERENCE if m == RenderMode.FOOTPRINT else m
        draw, fbo, w, h = self._frame(view, m, s, spp=spp, seed=seed,
                                      screen_derivatives=screen_derivatives, frames=frames, first_frame=first_frame)
        add_work(progress, draw.passes)
        draw(None if progress is None else progress.update)
        rgba = self._read(fbo, w, h)
        if is_mesh_view(view):
            self.release_meshes()
            return np.ascontiguousarray(composite_sky(rgba))
        return np.ascontiguousarray(rgba[..., :3])

    def mesh_samples(self, view):
        """A mesh view's unfiltered frame, not composited over the sky: colour ``(H, W, 3)``
        and coverage ``(H, W)`` (1 where the pixel centre meets the mesh, else 0), the samples
        that the sub-ray truth (:mod:`micropatterns.render.truth`) box-filters."""
        dims = self.ctx.info["GL_MAX_VIEWPORT_DIMS"]
        if view.width > dims[0] or view.height > dims[1]:
            raise MicropatternsError(f"{view.width}x{view.height} sub-rays are more than this GPU's largest frame "
                                     f"({dims[0]}x{dims[1]}): use a smaller --size or --spp, or --backend cpu")
        draw, fbo, w, h = self._frame(view, RenderMode.UNFILTERED, self.settings())
        draw()
        rgba = self._read(fbo, w, h)
        self.release_meshes()
        return np.ascontiguousarray(rgba[..., :3]), np.ascontiguousarray(rgba[..., 3])

    def moments(self, view, estimator=None, *, covariance: bool = False):
        """Debug path: the estimated footprint moments per pixel (Pattern's
        ``field.moments``) with ``estimator`` (default the pattern's; :meth:`settings`): mean
        ``(H, W, k)``, variance ``(H, W, k)`` and, when ``covariance`` (k = 2), the covariance
        ``(H, W)``. Sky pixels hold garbage."""
        k = self.gpu.k
        s = self.settings(estimator)
        draw, fbo, w, h = self._frame(view, RenderMode.MOMENTS, s)
        draw()
        a = self._read(fbo, w, h)
        mean, var = a[..., :k].copy(), a[..., 2:2 + k].copy()
        if not covariance or k < 2:
            return mean, var, None
        draw, fbo, w, h = self._frame(view, RenderMode.COVARIANCE, s, covariance=True)
        draw()
        return mean, var, self._read(fbo, w, h)[..., 0].copy()

    def frame_timer(self, view, mode, estimator=None, *, spp: int = 256, seed: int = 0, frames: int = 1):
        """A function that draws one frame of ``view`` with ``estimator`` (default the
        pattern's; :meth:`settings`) and returns its milliseconds (draw +
        ``ctx.finish()`` + readback: llvmpipe may skip a draw nobody reads). Benchmarks
        interleave the timers of the settings they compare, so that a slow spell of a
        shared machine hits them all alike. ``frames``: the temporal mode's passes (1: the
        cost of one frame of a TAA accumulation)."""
        draw, fbo, w, h = self._frame(view, mode_id(mode), self.settings(estimator), spp=spp, seed=seed,
                                      frames=frames)

        def timed() -> float:
            t0 = time.perf_counter()
            draw()
            self.ctx.finish()
            fbo.read(components=4, dtype="f4")
            return (time.perf_counter() - t0) * 1000.0
        return timed

    def time_frames(self, view, mode, estimator=None, *, frames: int = 20, warmup: int = 3, **kw) -> list[float]:
        """Milliseconds per frame of ``frames`` frames after ``warmup`` untimed ones
        (:meth:`frame_timer`; ``estimator`` and ``kw`` as there)."""
        timed = self.frame_timer(view, mode, estimator, **kw)
        for _ in range(int(warmup)):
            timed()
        return [timed() for _ in range(int(frames))]
