"""Mesh benchmark (``bench --backend gpu --mesh``): what triplanar mapping costs against world
planar, in texture fetches per pixel and in ms per frame.

* Fetches: per covered pixel, the sum over its lookups of the filtered mode's fetches for
  that lookup's footprint (:func:`micropatterns.gl.cost.filtered_cost`: the estimator's
  probes and their colour lookups); a triplanar lookup whose weight is 0 is skipped, and
  the share of the three so skipped is reported.
* Frames: the filtered mode at the real-time setting, the settings drawn in turn, one frame
  each, round after round (:func:`~micropatterns.bench.frames.interleaved`), so that their
  ratio comes from one run under the same load; each frame drawn, finished and read back.

Inputs: preset camo, the built-in rock and UV sphere, at coverage 1 and 1/4, scale 2.
"""

from __future__ import annotations

import numpy as np

from ..core.settings import REALTIME
from ..figures.pages import Table, text_table
from ..gl.cost import filtered_cost
from ..mesh import MeshView, builtin_mesh, place_camera
from ..presets import load_preset
from ..render.dispatch import gpu_renderer
from .frames import interleaved

MESHES = ("rock", "sphere")
MAPPINGS = ("world", "triplanar")
COVERAGES = (1.0, 0.25)
SCALE = 2.0


def lookup_cost(view, pattern, settings) -> dict:
    """Mean fetches per covered pixel of the filtered mode on ``view`` (skipped lookups cost
    nothing), and the share of a pixel's lookups skipped."""
    lk = view.lookups()
    covered = lk.valid
    total = np.zeros(covered.shape)
    taken = 0
    for w, dx, dy in zip(lk.weight, lk.dx, lk.dy):
        on = covered & (w > 0)
        taken += int(on.sum())
        if on.any():
            c = filtered_cost(dx[on], dy[on], pattern.field.side, pattern.field.k, settings)
            # The slot's mean over its pixels: the mean over all covered pixels below is exact.
            total[on] += c["fetches_per_pixel"]
    n = int(covered.sum())
    return {"pixels": n, "fetches_per_pixel": float(total[covered].mean()),
            "lookups_per_pixel": taken / n, "skipped_share": 1.0 - taken / (n * len(lk.weight))}


def run_mesh_bench(*, quick: bool = False, size: int = 512, progress=print, frames: int | None = None) -> dict:
    """Measure (see the module docstring); returns the JSON-ready result. ``quick``: 96²
    images, a 64² preset, 3 rounds (for tests; the numbers are not comparable)."""
    size = 96 if quick else int(size)
    rounds = (3 if quick else 15) if frames is None else int(frames)
    pattern = load_preset("camo", 64 if quick else 1024, estimator=REALTIME)
    r = gpu_renderer(pattern)
    settings = r.settings()
    out = {"backend": "gpu", "renderer": r.renderer, "size": [size, size], "preset": "camo",
           "quick": bool(quick), "rows": []}
    try:
        for name in MESHES:
            mesh = builtin_mesh(name)
            for coverage in COVERAGES:
                views = [MeshView(mesh, place_camera(mesh, coverage), size, size, SCALE, m) for m in MAPPINGS]
                times = interleaved([r.frame_timer(v, "ours", settings) for v in views], rounds, 1)
                for v, ms in zip(views, times):
                    row = {"mesh": name, "coverage": coverage, "mapping": v.mapping, "ms": ms,
                           **lookup_cost(v, pattern, settings)}
                    out["rows"].append(row)
                    if progress:
                        progress(f"  {name:6s} coverage {coverage:<5g} {v.mapping:9s}: {ms:8.2f} ms, "
                                 f"{row['fetches_per_pixel']:.1f} fetches/px")
                world, tri = out["rows"][-2], out["rows"][-1]
                tri["ms_over_world"] = tri["ms"] / world["ms"]
                tri["fetches_over_world"] = tri["fetches_per_pixel"] / world["fetches_per_pixel"]
    finally:
        r.release_meshes()
    return out


def format_mesh_bench(result: dict) -> str:
    """The result as a terminal report."""
    w, h = result["size"]
    rows = [[f["mesh"], f"{f['coverage']:g}", f["mapping"], f"{f['ms']:.2f}", f"{f['fetches_per_pixel']:.1f}",
             f"{f['lookups_per_pixel']:.2f}", f"{100 * f['skipped_share']:.0f} %",
             f"{f['ms_over_world']:.2f}" if "ms_over_world" in f else "",
             f"{f['fetches_over_world']:.2f}" if "fetches_over_world" in f else ""] for f in result["rows"]]
    table = Table(["mesh", "coverage", "mapping", "ms/frame", "fetches/px", "lookups/px", "skipped",
                   "ms / world", "fetches / world"], rows)
    return "\n".join([f"GPU: {result['renderer']}, {w}x{h}, preset {result['preset']}, filtered (real-time "
                      "setting), covered pixels only", "", text_table(table)])
