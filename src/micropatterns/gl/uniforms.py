"""The uniforms of a pattern, its colour table and a view, from their CPU objects: the one place a GPU path takes them from."""

from __future__ import annotations

import numpy as np

from ..core.correlated import DEFAULT_NODES as CORR_NODES, DEFAULT_RULE as CORR_RULE, node_rule
from ..core.noise import seed_mix
from ..errors import MicropatternsError
from .glsl import MAX_COPIES

#: Uniforms of ``view.uniforms()`` whose GLSL name differs: ``mp_view_footprint`` is also the
#: name of the scene function, so the shader's uniform is ``mp_view_footprint_texels``.
VIEW_UNIFORM_NAMES = {"mp_view_footprint": "mp_view_footprint_texels"}


def level_affine(levels):
    """Per-channel (scale, bias) mapping every level's values onto [0, 1]."""
    allv = np.concatenate([lv.reshape(-1, lv.shape[-1]) for lv in levels])
    lo = allv.min(axis=0).astype(np.float64)
    hi = allv.max(axis=0).astype(np.float64)
    scale = np.where(hi > lo, hi - lo, 1.0)
    return scale, lo


def padded_vec(a, n: int, fill: float = 0.0) -> tuple:
    """``a``'s values as ``n`` floats, padded with ``fill`` (a vecN uniform)."""
    a = [float(x) for x in np.ravel(a)]
    return tuple(a + [fill] * (n - len(a)))


def table_uniforms(axes, atlas_size, max_copies: int = MAX_COPIES) -> dict:
    """The colour-table uniforms of ``shaders/colortable.glsl``.

    Parameters
    ----------
    axes : sequence of 1 or 2 objects with ``lo``, ``hi``, ``sigmas``, ``sizes``,
        ``offsets``, ``ratio``
        :attr:`ColorTable.axes` (or the same fields read back from a bake's manifest); a
        1D table's single axis also fills the second slot.
    atlas_size : (int, int)
        Atlas width and height in texels.
    max_copies : int
        The program's ``MP_MAX_COPIES`` (copies per axis the arrays hold).

    Returns
    -------
    dict
        ``mp_table_texel`` (2,), ``mp_table_axis`` (2, 4) float32, ``mp_table_ladder``
        (2, 2) float32, ``mp_table_copy`` (2 · max_copies, 4) float32.
    """
    axes = list(axes)
    axes = axes + [axes[0]] * (2 - len(axes))
    copies = np.zeros((2, max_copies, 4), np.float32)
    axis_info = np.zeros((2, 4), np.float32)
    ladder = np.zeros((2, 2), np.float32)
    for a, ax in enumerate(axes):
        n = len(ax.sigmas)
        if n > max_copies:
            raise MicropatternsError(
                f"colour table axis {a} has {n} sigma copies: the GPU backend takes at most {max_copies}; "
                "use a larger ratio"
            )
        s = np.asarray(ax.sigmas, np.float64)
        # The shader rebuilds the ladder from sigmas[1] and the ratio: it must be geometric.
        if n < 3 or s[0] != 0 or not np.allclose(s[2:], s[1] * float(ax.ratio) ** np.arange(1, n - 1), rtol=1e-9):
            raise MicropatternsError(f"colour table axis {a}: sigmas are not 0 then geometric with ratio {ax.ratio}")
        sizes, offsets = np.asarray(ax.sizes), np.asarray(ax.offsets)
        copies[a, :n, 0] = offsets
        copies[a, :n, 1] = sizes
        copies[a, : n - 1, 2] = offsets[1:]
        copies[a, : n - 1, 3] = sizes[1:]
        axis_info[a] = (ax.lo, 1.0 / (ax.hi - ax.lo), s[1] ** 2, 0.5 / np.log2(ax.ratio))
        ladder[a] = (1.0 / (float(ax.ratio) ** 2 - 1.0), n - 2)
    nx, ny = atlas_size
    return {
        "mp_table_texel": (1.0 / nx, 1.0 / ny),
        "mp_table_axis": axis_info,
        "mp_table_ladder": ladder,
        "mp_table_copy": copies.reshape(-1, 4),
    }


def pattern_uniforms(mean, side: int, tile_scale: float, seed: int) -> dict:
    """The uniforms of a pattern that need no GPU: the field and its tiling, the correlated
    filter's rule, the sampler units, and the identity storage transform of float moment
    textures (:class:`GPUPattern` overrides it for RGBA8). The colour table's come from
    :func:`table_uniforms`.

    Parameters
    ----------
    mean : (k,) float
        The field's mean (:attr:`MomentPyramid.mean`), k = 1 or 2.
    side : int
        Example side in texels.
    tile_scale : float
    seed : int
        The tiling seed (hashed by :func:`seed_mix`).
    """
    return {
        "mp_moment_scale": (1.0, 1.0, 1.0, 1.0),
        "mp_moment_bias": (0.0, 0.0, 0.0, 0.0),
        "mp_cov_scale_bias": (1.0, 0.0),
        "mp_field_mean": padded_vec(mean, 2),
        "mp_side": float(side),
        "mp_tile_scale": float(tile_scale),
        "mp_seed_mix": seed_mix(seed),
        # (z_i, w_i) of the correlated filter's rule (programs built with MP_CORRELATED).
        "mp_corr_node": np.stack(node_rule(CORR_NODES, CORR_RULE), -1).astype(np.float32),
        "mp_moments": 0,
        "mp_covariance": 1,
        "mp_table": 2,
    }


def set_uniforms(program, values: dict) -> None:
    """Write ``values`` into the uniforms of ``program`` that exist (the compiler drops the
    unused ones); arrays as numpy arrays, scalars and tuples as they are."""
    for name, v in values.items():
        u = program.get(name, None)
        if u is None:
            continue
        if isinstance(v, np.ndarray):
            # The compiler may shorten an array to the elements the program can reach.
            dt = np.int32 if v.dtype.kind in "iu" else np.float32
            a = np.ascontiguousarray(v, dtype=dt).reshape(-1, u.dimension)[: max(1, u.array_length)]
            u.write(a.tobytes())
        else:
            u.value = v


def view_uniforms(view) -> dict:
    """``view.uniforms()`` under the names ``shaders/scene.glsl`` declares."""
    return {VIEW_UNIFORM_NAMES.get(k, k): v for k, v in view.uniforms().items()}
