"""A Gabor or phasor pattern on the GPU (mirrors procedural.gabor)."""

from __future__ import annotations

import numpy as np

from ..core.conventions import RenderMode
from ..core.correlated import DEFAULT_NODES, node_rule
from ..core.noise import seed_mix
from ..procedural.gabor_pattern import GaborPattern
from .context import default_context
from .glsl import pattern_defines
from .textures import upload_color_table
from .uniforms import set_uniforms

# --------------------------------------------------------------------------------- GPU

class GaborGPU:
    """A :class:`GaborPattern` on the GPU, for :class:`micropatterns.gl.renderer.GPURenderer`:
    ``shaders/phasor.frag`` with the noise's uniforms and the colour table (no other
    texture). Modes 0 (unfiltered), 1 (naive), 2 (filtered: either colour filter, the
    renderer's ``MP_CORRELATED``), 4 and 5 (moments, debug); no in-shader reference.
    """

    fragment = "phasor.frag"
    # No in-shader reference, and no temporal mode (no moment pyramid to probe).
    modes = tuple(m for m in RenderMode if m not in (RenderMode.REFERENCE, RenderMode.TEMPORAL))
    colour_filters = ("diagonal", "correlated")
    k = 2

    def __init__(self, pattern: "GaborPattern", ctx=None, *, table_dtype: str = "f2"):
        self.pattern = pattern
        self.ctx = ctx if ctx is not None else default_context()
        nz = pattern.field.noise
        self.table, nb_t, uniforms = upload_color_table(self.ctx, pattern.table, table_dtype)
        z, w = node_rule(DEFAULT_NODES)
        uniforms.update({
            "mp_table": 0,
            "mp_gabor_f0": tuple(float(x) for x in nz.frequency_at(np.zeros(2))),
            "mp_gabor_orient": (float(nz.frequency), float(nz.orientation), 0.0),
            "mp_gabor_orient_grad": tuple(nz.orientation_gradient),
            "mp_gabor_pb2": float(np.pi * nz.b ** 2),
            "mp_gabor_g": float(nz.envelope_var),
            "mp_gabor_radius": float(nz.radius),
            "mp_gabor_scale": float(nz.scale),
            "mp_gabor_impulses": int(nz.impulses),
            "mp_gabor_seed_word": seed_mix(nz.seed),
            "mp_corr_node": np.stack([z, w], -1),
        })
        self.uniforms = uniforms
        self.nbytes = {"table": nb_t}
        self.defines = {
            **pattern_defines(2),  # no pyramid: the moment switches keep their defaults
            "MP_GABOR_FIELD": int(any(nz.orientation_gradient)),
            "MP_CORR_NODES": int(DEFAULT_NODES),
        }

    def bind(self, program) -> None:
        """Set the uniforms present in ``program`` and bind the colour table."""

        set_uniforms(program, self.uniforms)
        self.table.use(0)

    def release(self) -> None:
        self.table.release()
