"""A pattern's slope pair on the GPU: the textures and uniforms ``shaders/slopes.glsl`` reads."""

from __future__ import annotations

from .context import default_context
from .textures import upload_mip_chain
from .uniforms import padded_vec, set_uniforms

#: Texture units of the slope pair's pyramids (after GPUPattern's 0, 1, 2).
SLOPE_UNITS = {"mp_slope_moments": 3, "mp_slope_covariance": 4}


def slope_uniforms(mean) -> dict:
    """The non-sampler uniforms of ``slopes.glsl`` for a slope pair of global mean ``mean`` (2,)
    (a bake's include writes the same as constants)."""
    return {"mp_slope_mean": padded_vec(mean, 2)}


class GPUSlopes:
    """A :class:`~micropatterns.core.slopes.SlopePair`'s moment pyramid (RGBA: E1, E2, V1, V2)
    and covariance pyramid (R: C12), float32, every level, on texture units :data:`SLOPE_UNITS`."""

    def __init__(self, slopes, ctx=None):
        self.ctx = ctx if ctx is not None else default_context()
        chain = slopes.field.pyramid.chain
        levels = [chain.level(lv) for lv in range(chain.levels)]
        self.moments, _ = upload_mip_chain(self.ctx, [lv[..., :4] for lv in levels], "f4")
        self.covariance, _ = upload_mip_chain(self.ctx, [lv[..., 4:5] for lv in levels], "f4")
        self.uniforms = {**slope_uniforms(slopes.mean), **SLOPE_UNITS}

    def bind(self, program) -> None:
        """Set the slope uniforms present in ``program`` and bind the two pyramids."""
        set_uniforms(program, self.uniforms)
        self.moments.use(SLOPE_UNITS["mp_slope_moments"])
        self.covariance.use(SLOPE_UNITS["mp_slope_covariance"])

    def release(self) -> None:
        self.moments.release()
        self.covariance.release()
