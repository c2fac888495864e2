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
"""

from __future__ import annotations

import statistics

from ..core.conventions import GPU_DEFAULT
from ..core.metrics import rmse
from ..experiments.pages import Table, text_table
from ..presets import load_preset
from ..render.dispatch import gpu_renderer
from ..scene import make_view

CAMERAS = ("oblique", "grazing")
PROBES = (1, 2, 4, 0)
ANISO = (1, 4, 16)
REFERENCE_SPP = 1024


def _rmse(a, b, valid) -> float:
    return rmse(a[valid], b[valid])


def run_gpu_bench(*, quick: bool = False, width: int = 1024, height: int = 1024,
                  default=None, progress=print, cameras=CAMERAS, frame_table: bool = True) -> dict:
    """Measure (see the module docstring); returns the JSON-ready result.

    ``cameras`` and ``frame_table`` (False: time only unfiltered and the default) narrow the
    run. ``default`` is the default quality setting (renderer keywords ``probes``, ``max_aniso``,
    ``mixture``, ``split``, ``gradient``)
    (:data:`micropatterns.core.conventions.GPU_DEFAULT` when None). ``quick``: a 128² image, a
    64² preset and few frames — for tests, the numbers are not comparable.
    """

    default = dict(GPU_DEFAULT if default is None else default)
    if quick:
        width = height = 128
    frames, warmup = (3, 1) if quick else (20, 3)
    pattern = load_preset("camo", 64 if quick else 1024)
    r = gpu_renderer(pattern)
    out = {"backend": "gpu", "renderer": r.renderer, "size": [int(width), int(height)],
           "preset": "camo", "quick": bool(quick), "default_setting": default, "frames": [],
           "equal_error": []}

    def interleaved(view, settings, rounds, warmup_rounds):
        """Median ms of each ``(mode, kw)``, one frame of each in turn per round."""
        timers = [r.frame_timer(view, mode, **kw) for mode, kw in settings]
        for _ in range(warmup_rounds):
            for t in timers:
                t()
        times = [[] for _ in timers]
        for _ in range(rounds):
            for i, t in enumerate(timers):
                times[i].append(t())
        return [float(statistics.median(ts)) for ts in times]

    ref_spp = 64 if quick else REFERENCE_SPP
    for camera in cameras:
        view = make_view(camera, width, height, side=pattern.field.side)
        valid = view.footprints()[3]
        truth = r.render(view, "reference", spp=ref_spp, seed=1)
        ours_kw = dict(default)
        rows = [("unfiltered", {}), ("naive", {k: default[k] for k in ("probes", "max_aniso", "split") if k in default})]
        for k in PROBES if frame_table else ():
            # The aniso sweep for the cheap settings only: probes 4 and automatic cost
            # seconds per frame on a software rasteriser.
            for aniso in (ANISO if k in (1, 2) else ANISO[-1:]):
                for mixture in ((True, False) if k == 2 else (True,)):
                    rows.append(("ours", {"probes": k, "max_aniso": aniso, "mixture": mixture}))
        if not frame_table:
            rows = rows[:1]
        if ("ours", ours_kw) not in rows:
            rows.append(("ours", ours_kw))
        if frame_table:
            # The real-time estimator with a higher aniso cap: what the grazing camera's long
            # footprints gain for their cost.
            rows += [("ours", dict(ours_kw, max_aniso=a)) for a in (8, 16) if a != ours_kw.get("max_aniso")]
        # The full-covariance colour filter at the default setting: its cost over the diagonal.
        rows.append(("ours", dict(ours_kw, colour_filter="correlated")))
        for (mode, kw), ms in zip(rows, interleaved(view, rows, frames, warmup)):
            is_default = mode == "ours" and kw == ours_kw
            row = {"camera": camera, "filter": mode, "probes": kw.get("probes"),
                   "aniso": kw.get("max_aniso", 16), "mixture": kw.get("mixture", True),
                   "colour_filter": kw.get("colour_filter", "diagonal"),
                   "split": kw.get("split", 1), "gradient": bool(kw.get("gradient", False)),
                   "default": bool(is_default), "ms": ms,
                   # cost against error: every timed setting's colour RMSE against the truth
                   "rmse": _rmse(r.render(view, mode, **kw), truth, valid)}
            out["frames"].append(row)
            if progress:
                progress(f"  {camera:8s} {mode:10s} probes={row['probes']} aniso={row['aniso']} "
                         f"mixture={row['mixture']} split={row['split']} gradient={row['gradient']} "
                         f"{row['colour_filter']}: {ms:8.2f} ms, RMSE {row['rmse']:.5f}")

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
        t_ref, t_ours = interleaved(view, [("reference", {"spp": spp}), ("ours", ours_kw)],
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
    for f in out["frames"]:
        f["ratio_to_unfiltered"] = f["ms"] / unf[f["camera"]]
    # The correlated filter's cost over the diagonal one, both at the default setting.
    out["correlated_over_diagonal"] = {
        c: next(f["ms"] for f in out["frames"] if f["camera"] == c and f["colour_filter"] == "correlated")
        / next(f["ms"] for f in out["frames"] if f["camera"] == c and f["default"]) for c in unf}
    return out


def format_gpu_bench(result: dict) -> str:
    """The result as a terminal report."""

    w, h = result["size"]
    lines = [f"GPU: {result['renderer']}, {w}x{h}, preset {result['preset']}", ""]
    lines.append(text_table(Table(
        ["camera", "filter", "probes", "aniso", "mixture", "split", "gradient", "S", "default", "ms/frame",
         "x unfiltered", "RMSE"],
        [[f["camera"], f["filter"], "" if f["probes"] is None else ("auto" if f["probes"] == 0 else f["probes"]),
          f["aniso"], f["mixture"], f["split"], f["gradient"], f["colour_filter"], "*" if f["default"] else "",
          f"{f['ms']:.2f}",
          f"{f['ratio_to_unfiltered']:.2f}", f"{f['rmse']:.5f}"] for f in result["frames"]])))
    lines.append("")
    lines.append(text_table(Table(
        ["camera", "ours RMSE", "naive RMSE", "unfiltered RMSE", "equal-error spp", "ref ms", "ours ms", "speedup"],
        [[e["camera"], f"{e['ours_rmse']:.4f}", f"{e['naive_rmse']:.4f}", f"{e['unfiltered_rmse']:.4f}",
          e["spp"] if e["spp"] else f"> {e['reference_spp_truth'] - 1}", f"{e['reference_ms']:.1f}",
          f"{e['ours_ms']:.2f}",
          (">= " if e.get("speedup_is_lower_bound") else "") + f"{e['speedup']:.1f}"]
         for e in result["equal_error"]])))
    return "\n".join(lines)
