"""GPU benchmark: ms/frame of every filter mode on the perspective cameras, and the
equal-error speedup over supersampling.

* Frames: for each camera (oblique, grazing) and mode — unfiltered, naive, ours with
  probes 1 and 2 at aniso caps 1, 4, 16 (probes 2 as mixture and collapsed), probes 4 and
  automatic at aniso 16, the default setting with the correlated colour filter — the
  median of ``frames`` frames after a warm-up, each frame drawn, ``ctx.finish()``-ed and
  read back (llvmpipe can skip a draw nobody reads). The settings are drawn in turn, one
  frame each, round after round: on a shared machine a slow spell then slows them all
  alike instead of whichever setting it falls on (measured here: sequential runs put the
  same ratio anywhere from 3.3× to 4.3×).
* Cost against error: every timed setting's colour RMSE (linear RGB, ground pixels)
  against the ground truth below, next to its ms/frame.
* Equal error: a 1024-spp in-shader reference is the ground truth; ours (the default
  quality setting) has some colour RMSE against it; the supersampled renderer (the
  reference mode at n² spp, another seed) is run at coarse steps of n, then bisected, to
  the smallest n whose RMSE falls to ours. The speedup is that renderer's frame time
  (median of ≤ 5 frames: they take seconds each) divided by ours. Every ratio comes from
  one run on one machine.
* The authors' shader (:mod:`micropatterns.bench.authors`, when their demo folder is found):
  their filtered frame at ``aniso_level`` 1 (their default), 4 and 16 on the same cameras, timed
  in the same rounds as ours, with its RMSE against their own truth on that camera (their tiling
  point-sampled at level 0, 16² regular samples per pixel, linear RGB) and that truth's own
  error bound (against its 8² grid). Their sRGB outputs are decoded before the RMSE.
* ``frontier``: the top-down footprint sweep and every point of the cost-error plot
  (:mod:`micropatterns.bench.frontier`, :mod:`micropatterns.bench.frontier_plot`).

Settings are dicts of renderer keyword arguments, variations of the default setting
(:data:`~micropatterns.core.settings.REALTIME`'s real-time fields, every key passed through): the JSON rows
carry each as ``setting``.
"""

from __future__ import annotations

from ..core.settings import REALTIME, REALTIME_FIELDS
from ..core.metrics import rmse
from ..figures.pages import Table, text_table
from ..gl.cost import fetches_per_probe
from ..presets import preset_inputs, preset_pattern
from ..render.dispatch import gpu_renderer
from ..scene import make_view
from .authors import ANISO_LEVELS, authors_error, authors_row, authors_timers, open_authors
from .frames import fetches, frame_row, interleaved, setting_label
from .frontier import frontier_points, run_sweep

CAMERAS = ("oblique", "grazing")
#: The temporal mode's rows: the error after this many frames of a static camera.
TEMPORAL_FRAMES = (1, 4, 16, 64)
PROBES = (1, 2, 4, 0)
ANISO = (1, 4, 16)
REFERENCE_SPP = 1024
#: Samples per pixel side of the authors' truth (full, quick): their point-sample frame costs
#: about 2.5x our unfiltered on llvmpipe, so 16² = 256 passes, not our reference's 1024.
AUTHORS_TRUTH_D = {False: 16, True: 8}


def _rmse(a, b, valid) -> float:
    return rmse(a[valid], b[valid])


def bench_settings(default: dict, frame_table: bool = True) -> list:
    """The timed ``(mode, kwargs)`` of a camera: unfiltered, naive at the default, the paper's
    estimator family (probe mixtures without the real-time estimator's split and gradient
    floor, the previous default among them), the default, the default at higher aniso caps,
    and the default with the correlated colour filter."""
    rows = [("unfiltered", {}), ("naive", dict(default))]
    plain = dict(default, split=1, gradient=False)
    for k in PROBES if frame_table else ():
        # The aniso sweep for the cheap settings only: probes 4 and automatic cost
        # seconds per frame on a software rasteriser.
        for aniso in (ANISO if k in (1, 2) else ANISO[-1:]):
            for mixture in ((True, False) if k == 2 else (True,)):
                rows.append(("ours", dict(plain, probes=k, max_aniso=aniso, mixture=mixture)))
    if not frame_table:
        rows = rows[:1]
    if ("ours", default) not in rows:
        rows.append(("ours", dict(default)))
    if frame_table:
        # The real-time estimator with a higher aniso cap: what the grazing camera's long
        # footprints gain for their cost.
        rows += [("ours", dict(default, max_aniso=a)) for a in (8, 16) if a != default.get("max_aniso")]
    # The full-covariance colour filter at the default setting: its cost over the diagonal.
    rows.append(("ours", dict(default, colour_filter="correlated")))
    return rows


def run_gpu_bench(*, quick: bool = False, width: int = 1024, height: int = 1024,
                  default=None, progress=print, cameras=CAMERAS, frame_table: bool = True,
                  authors: bool = True, authors_demo=None, frontier: bool = False, frames: int | None = None,
                  equal_error: bool = True) -> dict:
    """Measure (see the module docstring); returns the JSON-ready result.

    ``cameras`` and ``frame_table`` (False: time only unfiltered and the default) narrow the
    run. ``default`` is the default quality setting, a dict of renderer keyword arguments
    (those of :data:`micropatterns.core.settings.REALTIME` when None), passed through whole. ``quick``:
    a 128² image, a 64² preset and few frames — for tests, the numbers are not comparable.
    ``authors``: also time the authors' shader (:mod:`micropatterns.bench.authors`) when their
    demo is found (``authors_demo``, else the default places); otherwise one progress line says
    why not. ``frontier``: also the top-down footprint sweep (:mod:`micropatterns.bench.frontier`)
    and ``result["frontier"]``, every point of the cost-error plot. ``frames``: rounds of timed
    frames per setting (default 20, ``quick`` 3); ``equal_error`` False skips the equal-error
    search (its supersampled frames take seconds each).
    """

    default = dict(REALTIME.keywords(REALTIME_FIELDS) if default is None else default)
    if quick:
        width = height = 128
    frames, warmup = ((3, 1) if quick else (20, 3)) if frames is None else (int(frames), 1 if quick else 2)
    examples, cmap = preset_inputs("camo", 64 if quick else 1024)
    pattern = preset_pattern("camo", examples, cmap)
    r = gpu_renderer(pattern)
    out = {"backend": "gpu", "renderer": r.renderer, "size": [int(width), int(height)],
           "preset": "camo", "quick": bool(quick), "default_setting": default, "frames": [],
           "equal_error": []}
    cam, why = open_authors(examples, cmap, r.ctx, quick=quick, demo=authors_demo) if authors \
        else (None, "not asked for")
    out["authors"] = {"status": "skipped" if cam is None else "timed", "reason": why,
                      "aniso_levels": list(ANISO_LEVELS), "frames": []}
    if cam is None and progress:
        progress(f"  the authors' rows are skipped: {why}")

    ref_spp = 64 if quick else REFERENCE_SPP
    d_truth = AUTHORS_TRUTH_D[bool(quick)]
    for camera in cameras:
        view = make_view(camera, width, height, side=pattern.field.side)
        fp = view.footprints()
        valid = fp[3]
        truth = r.render(view, "reference", spp=ref_spp, seed=1)
        ours_kw = dict(default)
        rows = bench_settings(default, frame_table)
        timers = [r.frame_timer(view, mode, r.settings(**kw)) for mode, kw in rows]
        # The temporal mode: one frame's cost, timed with the others.
        tkw = {"max_aniso": default.get("max_aniso", REALTIME.max_aniso)}
        timers.append(r.frame_timer(view, "temporal", r.settings(**tkw), frames=1))
        theirs = authors_timers(cam, view) if cam is not None else []
        times = interleaved(timers + [t for _, t in theirs], frames, warmup)
        t_temporal = times.pop(len(rows))
        for (mode, kw), ms in zip(rows, times):
            # cost against error: every timed setting's colour RMSE against the truth
            row = frame_row(camera, mode, kw, default, ms, _rmse(r.render(view, mode, **kw), truth, valid))
            row.update(fetches(pattern, mode, kw, fp[1][valid], fp[2][valid]))
            out["frames"].append(row)
            if progress:
                progress(f"  {camera:8s} {mode:10s} {setting_label(mode, kw, default)}: {ms:8.2f} ms, "
                         f"RMSE {row['rmse']:.5f}")
        # Its error after N frames of a static camera (their plain average), each N its own row.
        one_probe = sum(fetches_per_probe(pattern.field.k, pattern.colour_filter, True))
        for n in (TEMPORAL_FRAMES[:2] if quick else TEMPORAL_FRAMES):
            kw = dict(tkw, frames=n)
            row = frame_row(camera, "temporal", kw, default, t_temporal,
                            _rmse(r.render(view, "temporal", **kw), truth, valid))
            row.update(fetches_per_pixel=float(one_probe), frames_averaged=n)
            out["frames"].append(row)
            if progress:
                progress(f"  {camera:8s} temporal   {n:3d} frames: {t_temporal:8.2f} ms a frame, "
                         f"RMSE {row['rmse']:.5f} after {n}")
        if theirs:
            their_truth = cam.truth(view, d_truth)
            # Their truth against its own (d/2)² grid: above the truth's own error.
            bound = rmse(cam.truth(view, d_truth // 2)[valid], their_truth[valid])
            for (aniso, _), ms in zip(theirs, times[len(rows):]):
                err = authors_error(cam, view, aniso, their_truth, valid)
                out["authors"]["frames"].append(
                    dict(authors_row(cam, view, camera, aniso, ms, err, d_truth, fp), truth_error_bound=bound))
                if progress:
                    progress(f"  {camera:8s} authors    aniso_level {aniso:g}: {ms:8.2f} ms, RMSE {err:.5f} "
                             "(against their own truth)")

        if not equal_error:
            continue
        # The errors of the default, unfiltered and naive were measured with their frames.
        here = [f for f in out["frames"] if f["camera"] == camera]
        e_ours = next(f["rmse"] for f in here if f["default"])
        def error_at(n):
            return _rmse(r.render(view, "reference", spp=n * n, seed=2), truth, valid)

        # Coarse steps in n, then bisection: the smallest n whose error reaches ours,
        # without rendering every n (each costs n² reference samples per pixel).
        found, prev = None, 0
        for n in (1, 2, 3, 4, 6, 8, 11, 16, 22, 31):
            if n * n >= ref_spp:
                break
            e = error_at(n)
            if e <= e_ours:
                found = (n, e)
                break
            prev = n
        if found:
            lo, (hi, e_hi) = prev, found
            while hi - lo > 1:
                mid = (lo + hi) // 2
                e_mid = error_at(mid)
                if e_mid <= e_ours:
                    hi, e_hi = mid, e_mid
                else:
                    lo = mid
            found = (hi * hi, e_hi)
        entry = {"camera": camera, "ours_rmse": e_ours,
                 "unfiltered_rmse": next(f["rmse"] for f in here if f["filter"] == "unfiltered"),
                 "naive_rmse": next(f["rmse"] for f in here if f["filter"] == "naive"),
                 "reference_spp_truth": ref_spp}
        # Supersampled frames take seconds each: a few rounds, against ours in the same rounds.
        spp = found[0] if found else ref_spp
        t_ref, t_ours = interleaved([r.frame_timer(view, "reference", spp=spp), r.frame_timer(view, "ours", r.settings(**ours_kw))],
                                    min(frames, 5), 1)
        entry["ours_ms"] = t_ours
        if found:
            entry.update({"spp": spp, "reference_rmse": found[1], "reference_ms": t_ref, "speedup": t_ref / t_ours})
        else:
            # Supersampling never reached our error below the ground truth's own spp: the
            # speedup is at least the truth's cost over ours.
            entry.update({"spp": None, "reference_ms": t_ref, "speedup": t_ref / t_ours,
                          "speedup_is_lower_bound": True})
        out["equal_error"].append(entry)
    unf = {f["camera"]: f["ms"] for f in out["frames"] if f["filter"] == "unfiltered"}
    for f in out["frames"] + out["authors"]["frames"]:
        f["ratio_to_unfiltered"] = f["ms"] / unf[f["camera"]]
    # The correlated filter's cost over the diagonal one, both at the default setting.
    out["correlated_over_diagonal"] = {
        c: next(f["ms"] for f in out["frames"] if f["camera"] == c and f["colour_filter"] == "correlated")
        / next(f["ms"] for f in out["frames"] if f["camera"] == c and f["default"]) for c in unf}
    if frontier:
        out["sweep"] = run_sweep(r, pattern, cam, default, quick=quick, ref_spp=ref_spp, d_truth=d_truth,
                                 frames=max(3, frames // 2), warmup=1, progress=progress)
        out["frontier"] = frontier_points(out)
    return out


def _rows_table(rows, default) -> Table:
    return Table(
        ["camera", "filter", "setting", "default", "ms/frame", "x unfiltered", "RMSE", "fetches/px"],
        [[f["camera"], f["filter"], setting_label(f["filter"], f.get("setting", {}), default),
          "*" if f["default"] else "", f"{f['ms']:.2f}", f"{f['ratio_to_unfiltered']:.2f}", f"{f['rmse']:.5f}",
          "" if f.get("fetches_per_pixel") is None else f"{f['fetches_per_pixel']:.1f}"] for f in rows])


def format_gpu_bench(result: dict) -> str:
    """The result as a terminal report."""

    w, h = result["size"]
    lines = [f"GPU: {result['renderer']}, {w}x{h}, preset {result['preset']}", ""]
    default = result["default_setting"]
    lines.append(text_table(_rows_table(result["frames"] + result["authors"]["frames"], default)))
    lines.append("  RMSE: linear RGB over ground pixels, ours against our reference, authors against their own "
                 "point-sampled truth" if result["authors"]["frames"] else
                 f"  the authors' rows are skipped: {result['authors']['reason']}")
    if result["equal_error"]:
            lines.append("")
            lines.append(text_table(Table(
            ["camera", "ours RMSE", "naive RMSE", "unfiltered RMSE", "equal-error spp", "ref ms", "ours ms", "speedup"],
            [[e["camera"], f"{e['ours_rmse']:.4f}", f"{e['naive_rmse']:.4f}", f"{e['unfiltered_rmse']:.4f}",
              e["spp"] if e["spp"] else f"> {e['reference_spp_truth'] - 1}", f"{e['reference_ms']:.1f}",
              f"{e['ours_ms']:.2f}",
              (">= " if e.get("speedup_is_lower_bound") else "") + f"{e['speedup']:.1f}"]
             for e in result["equal_error"]])))
    if result.get("sweep"):
        sw = result["sweep"]
        lines += ["", f"top-down sweep, {sw['size'][0]}x{sw['size'][1]} frames, footprints "
                  f"{', '.join(map(str, sw['footprints']))} texels:",
                  text_table(_rows_table(sw["frames"] + sw["authors"], default))]
    return "\n".join(lines)
