"""What a bake's encodings cost in colour error: each variant against today's float16 bake.

A bake stores the pattern's data in fewer bits (:mod:`micropatterns.export.encodings`). This
measures what that does to the filtered colour, on both paths, against one reference:

* **footprints** (the ``evaluate`` experiment): the pattern's filtered colour (``Pattern.filtered``,
  the ``approx_approx`` variant of :mod:`micropatterns.experiments.evaluate`) on a square
  region at each footprint, with the moment pyramid and the colour table replaced by what the
  bake stores (decoded as a GPU reads it), against the supersampled reference of the pattern;
* **cameras** (the GPU bench): the bake rendered by the GPU backend (as ``render --bake``)
  with the renderer's default setting on each camera of :data:`micropatterns.bench.gpu.CAMERAS`,
  against the pattern's in-shader reference.

Each variant's colour RMSE (linear RGB) is reported with its change over the ``float16``
variant (today's bake: float16 pyramid, the pattern's own table in float16), in percent.
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np

from ..core.colorfilter import ColorTable
from ..core.settings import REALTIME, REALTIME_FIELDS
from ..core.metrics import rmse
from ..core.reference import supersample
from ..export.bake import bake_arrays
from ..export.encodings import FULL, BakeSettings, decode_texels, encode_texels
from ..export.load import BakedPattern
from ..gl.pattern import GPUPattern
from ..gl.renderer import GPURenderer
from ..render.dispatch import gpu_renderer
from ..scene import make_view
from .evaluate import footprint_pixels

__all__ = ["BASELINE", "stored", "variant_pattern", "bake_error"]

#: Today's float16 bake: what every variant is compared with.
BASELINE = FULL.with_(formats=("bin",))


def stored(pattern, settings: BakeSettings):
    """The bake manifest of ``pattern`` and its blobs as a reader gets them back (encoded with
    ``settings``, then decoded to float32: the GPU's view of the stored texels)."""
    manifest, blobs = bake_arrays(pattern, dtype=settings.moments, settings=settings)
    out = {}
    for name, a in blobs.items():
        texel = manifest["files"][name]["dtype"]
        raw = encode_texels(name, a, texel, manifest["files"][name].get("mantissa_bits", 10)).tobytes()
        out[name] = decode_texels(raw, texel, a.shape)
    return manifest, out


def variant_pattern(pattern, settings: BakeSettings):
    """A copy of ``pattern`` whose moment pyramid and colour table are the ones a bake with
    ``settings`` stores (the covariance and the point-sampled level 0 stay the pattern's:
    the diagonal filter does not read the former, the reference reads the latter)."""
    manifest, blobs = stored(pattern, settings)
    p = copy.copy(pattern)
    pattern.field._level0     # made now (it is made when first sampled), so the copy keeps the pattern's
    p.field = copy.copy(pattern.field)
    pyr = pattern.field.pyramid
    chain = dataclasses.replace(pyr.chain, data=pyr.chain.data.copy())
    k = int(pyr.k)
    for lv in range(chain.levels):
        level = chain.level(lv)          # a view into chain.data
        level[..., : 2 * k] = blobs[f"moments_l{lv}"][..., : 2 * k]
    p.field.pyramid = dataclasses.replace(pyr, chain=chain)
    axes = settings.build_table(pattern).axes
    atlas = blobs["colour_table"][..., :3]
    p.table = ColorTable(np.ascontiguousarray(atlas if pattern.table.ndim == 2 else atlas[0]), tuple(axes))
    return p, BakedPattern({**manifest, "inputs": []}, blobs)


def bake_error(pattern, variants: dict, *, size: int = 256, footprints=(1, 2, 4, 8, 16, 32, 64, 128),
               cameras=("oblique", "grazing"), width: int = 512, spp: int | None = None,
               reference_spp: int = 256, progress=None) -> dict:
    """Colour RMSE of each bake variant at each footprint and camera (module docstring).

    Parameters
    ----------
    pattern : Pattern
    variants : dict of str -> BakeSettings
        The encodings to measure; :data:`BASELINE` is added as ``float16``.
    size : int
        Side of the evaluated region in level-0 texels (a multiple of every footprint).
    footprints : sequence of int
    cameras : sequence of str
        Cameras of :func:`micropatterns.scene.make_view`, rendered ``width`` x ``width``.
    spp, reference_spp : int
        Samples per pixel of the footprint reference (default: evaluate's) and of the
        in-shader reference.

    Returns
    -------
    dict
        ``footprints``: rows ``{footprint, rmse: {variant: float}, delta_pct: {variant: float}}``;
        ``cameras``: rows ``{camera, rmse, delta_pct}``; ``settings``: what was measured.
    """
    variants = {"float16": BASELINE, **variants}
    built = {name: variant_pattern(pattern, s) for name, s in variants.items()}

    def deltas(errs):
        return {n: 100.0 * (e / errs["float16"] - 1.0) for n, e in errs.items()}

    out = {"settings": {"size": size, "width": width, "reference_spp": reference_spp, "spp": spp,
                        "gpu_setting": REALTIME.keywords(REALTIME_FIELDS)}, "footprints": [], "cameras": []}
    side = pattern.field.side
    for f in footprints:
        uv, dx, dy = footprint_pixels(size, f, side)
        ref = supersample(pattern, uv, dx, dy, spp=spp, seed=0)
        errs = {n: rmse(p.filtered(uv, dx, dy, derivatives="image"), ref.colour) for n, (p, _) in built.items()}
        out["footprints"].append({"footprint": int(f), "rmse": errs, "delta_pct": deltas(errs)})
        if progress:
            progress(f"footprint {f:4d}: " + ", ".join(f"{n} {e:.5f}" for n, e in errs.items()))
    views = {cam: make_view(cam, width, width, side=side) for cam in cameras}
    truths = {cam: gpu_renderer(pattern).render(v, "reference", spp=reference_spp, seed=1) for cam, v in views.items()}
    errs = {cam: {} for cam in cameras}
    for n, (_, baked) in built.items():
        # One variant's textures at a time (as render --bake uploads a bake), released after.
        r = GPURenderer(GPUPattern(baked))
        try:
            for cam, v in views.items():
                valid = v.footprints()[3]
                errs[cam][n] = rmse(r.render(v, "ours", **REALTIME.keywords(REALTIME_FIELDS))[valid], truths[cam][valid])
        finally:
            r.release()
    for cam in cameras:
        out["cameras"].append({"camera": cam, "rmse": errs[cam], "delta_pct": deltas(errs[cam])})
        if progress:
            progress(f"camera {cam:8s}: " + ", ".join(f"{n} {e:.5f}" for n, e in errs[cam].items()))
    return out
