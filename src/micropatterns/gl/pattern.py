"""A pattern on the GPU: its textures, uniforms and defines."""

from __future__ import annotations

import numpy as np

from ..core.conventions import RenderMode
from ..errors import MicropatternsError
from .context import default_context
from .glsl import pattern_defines
from .textures import MOMENT_DTYPES, TABLE_DTYPES, upload_color_table, upload_mip_chain
from .uniforms import level_affine, padded_vec, pattern_uniforms, set_uniforms


class GPUPattern:
    """A :class:`Pattern`'s data on the GPU.

    Parameters
    ----------
    pattern : Pattern
        k = 1 (1D colour map) or k = 2 (2D) noises.
    ctx : moderngl.Context, optional
        Default: :func:`default_context`.
    moment_dtype : {"f4", "f2", "u1"}
        Storage of the moment pyramid (and the covariance pyramid).
    table_dtype : {"f2", "f4"}
        Storage of the colour-table atlas.

    Attributes
    ----------
    moments : moderngl.Texture
        k = 2: RGBA (E1, E2, V1, V2); k = 1: RG (E, V) — centred examples, or the raw
        (E, M) of a raw-form pyramid; all levels of :attr:`MomentPyramid.chain`.
    covariance : moderngl.Texture or None
        k = 2: R (C12), same levels; read only by programs built with MP_COVARIANCE.
    table : moderngl.Texture
        The :class:`ColorTable` atlas as stored on the CPU, RGBA (alpha 1), CLAMP, LINEAR.
    nbytes : dict
        GPU bytes of ``moments``, ``covariance`` and ``table`` (texel data as stored).
    uniforms : dict
        Every uniform the library reads from the pattern.
    defines : dict
        The pattern's compile-time switches (``MP_K``, ``MP_RAW_MOMENTS``, ``MP_MOMENT_AFFINE``).
    """

    #: Colour filters its programs implement (correlated: shaders/correlated.glsl).
    colour_filters = ("diagonal", "correlated")
    #: Its fragment stage, and the MP_MODEs that stage implements (4, 5: moments, debug).
    fragment = "plane.frag"
    modes = tuple(RenderMode)

    def __init__(self, pattern, ctx=None, *, moment_dtype: str = "f4", table_dtype: str = "f2"):
        if moment_dtype not in MOMENT_DTYPES:
            raise MicropatternsError(f"moment_dtype {moment_dtype!r} is unknown: use f4, f2 or u1")
        if table_dtype not in TABLE_DTYPES:
            raise MicropatternsError(f"table_dtype {table_dtype!r} is unknown: use f2 or f4")
        self.pattern = pattern
        self.ctx = ctx if ctx is not None else default_context()
        self.moment_dtype = moment_dtype
        self.table_dtype = table_dtype
        field = pattern.field
        pyr = field.pyramid
        k = pyr.k
        if k not in (1, 2):
            raise MicropatternsError(f"the GPU backend renders 1 or 2 noises, not {k}")
        self.k = k
        chain = pyr.chain
        levels = [chain.level(lv) for lv in range(chain.levels)]
        main = [lv[..., : 2 * k] for lv in levels]                 # (E.., V..)
        uniforms = pattern_uniforms(pyr.mean, pyr.side, field.tile_scale, field.seed)
        if moment_dtype == "u1":
            scale, bias = level_affine(main)
        else:
            scale, bias = np.ones(2 * k), np.zeros(2 * k)
        self.moments, nb_m = upload_mip_chain(self.ctx, main, moment_dtype, scale, bias)
        if k == 2:
            uniforms["mp_moment_scale"] = padded_vec(scale, 4, 1.0)
            uniforms["mp_moment_bias"] = padded_vec(bias, 4, 0.0)
        else:
            uniforms["mp_moment_scale"] = (float(scale[0]), float(scale[1]), 1.0, 1.0)
            uniforms["mp_moment_bias"] = (float(bias[0]), float(bias[1]), 0.0, 0.0)
        self.covariance = None
        nb_c = 0
        uniforms["mp_cov_scale_bias"] = (1.0, 0.0)
        if k == 2:
            cov = [lv[..., 2 * k : 2 * k + 1] for lv in levels]
            cs, cb = level_affine(cov) if moment_dtype == "u1" else (np.ones(1), np.zeros(1))
            self.covariance, nb_c = upload_mip_chain(self.ctx, cov, moment_dtype, cs, cb)
            uniforms["mp_cov_scale_bias"] = (float(cs[0]), float(cb[0]))
        self.table, nb_t, tu = upload_color_table(self.ctx, pattern.table, table_dtype)
        uniforms.update(tu)
        self.uniforms = uniforms
        self.nbytes = {"moments": nb_m, "covariance": nb_c, "table": nb_t}
        self.defines = pattern_defines(k, raw=pyr.form == "raw", affine=moment_dtype == "u1")

    def bind(self, program) -> None:
        """Set the pattern's uniforms present in ``program`` and bind its textures."""
        set_uniforms(program, self.uniforms)
        self.moments.use(0)
        if self.covariance is not None:
            self.covariance.use(1)
        self.table.use(2)

    def release(self) -> None:
        for t in (self.moments, self.covariance, self.table):
            if t is not None:
                t.release()
