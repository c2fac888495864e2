"""Phasor benchmark: ms/frame of the procedural route on the GPU, filtered against unfiltered.

``micropatterns bench --backend gpu --phasor``. The procedural phasor noise of preset
``phasor-sine`` (:func:`micropatterns.procedural.gabor_pattern.gabor_preset`: 9 cells × 4 impulses per pixel)
is drawn on the perspective cameras: unfiltered C(N(uv)), naive C(μ), and filtered — the
quadrant mixture with the diagonal and the correlated colour filter, and the single
Gaussian (``mixture=False``). For context, the
example route of the same preset (tiling and blending of the Gabor pair, the GPU's default
setting) is timed too. Every frame is drawn, ``ctx.finish()``-ed and read back (llvmpipe
may skip a draw nobody reads). The modes are timed in interleaved rounds and each one's
median over all rounds is reported, so a load change on a shared machine hits every mode
alike; the ratios to unfiltered come from the same run.
"""

from __future__ import annotations

import statistics

from ..core.settings import REALTIME, REALTIME_FIELDS, EstimatorSettings
from ..figures.pages import Table, text_table
from ..presets import load_preset
from ..procedural.gabor_pattern import gabor_preset
from ..render.dispatch import gpu_renderer
from ..scene import make_view

CAMERAS = ("oblique", "grazing")


def run_phasor_bench(*, quick: bool = False, width: int = 1024, height: int = 1024, rounds: int = 5,
                     progress=print) -> dict:
    """Measure (see the module docstring); returns the JSON-ready result. ``quick``: a
    128² image and 2 rounds of 2 frames (for tests; the numbers are not comparable)."""

    if quick:
        width = height = 128
        rounds = 2
    frames, warmup = (2, 1) if quick else (4, 1)
    side = 256 if quick else 1024
    procedural = {cf: gpu_renderer(gabor_preset("sine", side=side, estimator=EstimatorSettings(colour_filter=cf)))
                  for cf in ("diagonal", "correlated")}
    example = gpu_renderer(load_preset("phasor-sine", side))
    runs = [("procedural", "unfiltered", None, procedural["diagonal"], {}),
            ("procedural", "naive", None, procedural["diagonal"], {}),
            ("procedural", "filtered", "diagonal", procedural["diagonal"], {}),
            ("procedural", "filtered", "correlated", procedural["correlated"], {}),
            ("procedural", "filtered", "diagonal", procedural["diagonal"], {"mixture": False}),
            ("example", "unfiltered", None, example, {}),
            ("example", "filtered", "diagonal", example, REALTIME.keywords(REALTIME_FIELDS))]
    out = {"backend": "gpu", "renderer": example.renderer, "size": [int(width), int(height)],
           "preset": "phasor-sine", "quick": bool(quick), "rounds": int(rounds), "frames": []}
    for camera in CAMERAS:
        view = make_view(camera, width, height, side=side)
        times = [[] for _ in runs]
        for _ in range(rounds):
            for i, (_, mode, _, r, kw) in enumerate(runs):
                times[i] += r.time_frames(view, mode, r.settings(**kw), frames=frames, warmup=warmup)
        rows = []
        for (route, mode, cf, _, kw), t in zip(runs, times):
            rows.append({"camera": camera, "route": route, "filter": mode, "colour_filter": cf,
                         "mixture": bool(kw.get("mixture", True)) if mode == "filtered" else None,
                         "probes": kw.get("probes"), "ms": float(statistics.median(t)), "frames": len(t)})
        for row in rows:
            base = next(x["ms"] for x in rows if x["route"] == row["route"] and x["filter"] == "unfiltered")
            row["ratio_to_unfiltered"] = row["ms"] / base
            if progress:
                progress(f"  {camera:8s} {row['route']:10s} {row['filter']:10s} {row['colour_filter'] or '':10s} "
                         f"mixture={row['mixture']} {row['ms']:8.2f} ms  x{row['ratio_to_unfiltered']:.2f}")
        out["frames"] += rows
    return out


def format_phasor_bench(result: dict) -> str:
    """The result as a terminal report."""

    w, h = result["size"]
    lines = [f"GPU: {result['renderer']}, {w}x{h}, preset {result['preset']}, median of {result['rounds']} "
             "interleaved rounds", ""]
    lines.append(text_table(Table(
        ["camera", "route", "filter", "colour filter", "mixture", "ms/frame", "x unfiltered (same route)"],
        [[f["camera"], f["route"], f["filter"], f["colour_filter"] or "", "" if f["mixture"] is None else f["mixture"],
          f"{f['ms']:.2f}", f"{f['ratio_to_unfiltered']:.2f}"] for f in result["frames"]])))
    return "\n".join(lines)
