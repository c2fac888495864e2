"""A mesh view on the GPU: its program's defines, its vertex buffer and the depth passes
(``shaders/mesh.vert``, ``mesh.frag``); :class:`micropatterns.gl.renderer.GPURenderer` draws
with them."""

from __future__ import annotations

import numpy as np

from ..core.conventions import SKY, RenderMode
from ..core.mapping import MAPPINGS
from ..errors import MicropatternsError
from .context import import_moderngl

#: ``MP_MAPPING`` of mesh.frag per mapping name (core.mapping.MAPPINGS, in order).
MAPPING_IDS = {name: i for i, name in enumerate(MAPPINGS)}
#: The modes mesh.frag draws (the footprint debug modes are the plane's).
MESH_MODES = (RenderMode.UNFILTERED, RenderMode.NAIVE, RenderMode.FILTERED, RenderMode.REFERENCE,
              RenderMode.TEMPORAL)


def is_mesh_view(view) -> bool:
    return getattr(view, "kind", None) == "mesh"


def check_mesh_frame(gpu, mode) -> None:
    """One line where a mesh cannot be drawn: a pattern of another stage (procedural phasor
    noise), or a debug mode."""
    if gpu.fragment != "plane.frag":
        raise MicropatternsError("meshes are drawn with example patterns (moment pyramids): use --route example, "
                                 "or render this pattern on the plane")
    if mode not in MESH_MODES:
        raise MicropatternsError(f"a mesh has no {RenderMode(mode).name.lower()} mode: "
                                 "use unfiltered, naive, ours, reference or temporal")


class MeshBuffers:
    """The vertex buffer and vertex array of one mesh view for one program."""

    def __init__(self, ctx, prog, view):
        self.vbo = ctx.buffer(view.vertex_data().tobytes())
        # skip_errors: a mapping's program drops the inputs it does not read (uv, normal).
        self.vao = ctx.vertex_array(prog, [(self.vbo, "3f 3f 2f 3f", "mp_position", "mp_normal", "mp_uv",
                                            "mp_face_normal")], skip_errors=True)

    def release(self) -> None:
        self.vao.release()
        self.vbo.release()


def draw_mesh(ctx, fbo, buffers: MeshBuffers, passes, set_pass, tick=None) -> None:
    """Draw the mesh into ``fbo`` (colour + depth), cleared to transparent black: one pass,
    or (several ``passes``, summed by additive blending) a depth pre-pass first, so that
    every pass adds the nearest surface only. ``set_pass(p)`` sets pass p's uniforms."""
    moderngl = import_moderngl()
    fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
    ctx.enable(moderngl.DEPTH_TEST)
    ctx.depth_func = "<"
    if len(passes) > 1 or passes[0] != (0, 0):
        # moderngl applies a framebuffer's masks when it is bound: use() after each change.
        fbo.color_mask = (False, False, False, False)
        fbo.use()
        set_pass(passes[0])
        buffers.vao.render(moderngl.TRIANGLES)
        fbo.color_mask = (True, True, True, True)
        fbo.depth_mask = False
        fbo.use()
        ctx.depth_func = "<="
        ctx.enable(moderngl.BLEND)
        ctx.blend_func = (moderngl.ONE, moderngl.ONE)
        ctx.blend_equation = moderngl.FUNC_ADD
    else:
        ctx.disable(moderngl.BLEND)
    for p in passes:
        set_pass(p)
        buffers.vao.render(moderngl.TRIANGLES)
        if tick is not None:
            ctx.finish()
            tick(1)
    fbo.depth_mask = True
    fbo.use()
    ctx.disable(moderngl.BLEND)
    ctx.disable(moderngl.DEPTH_TEST)


def composite_sky(rgba: np.ndarray) -> np.ndarray:
    """``(H, W, 3)``: the mesh's colour where it covers the pixel (alpha, the passes' sum of
    coverage, over ½), the sky elsewhere."""
    return np.where(rgba[..., 3:] > 0.5, rgba[..., :3], np.asarray(SKY, np.float32))
