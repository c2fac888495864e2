"""The shading experiment: filtered LEAN shading against the supersampled reference, with its pages."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np

from ..core.reference import default_spp
from ..figures.pages import Figure, Section, Table, index_html, text_table
from ..figures.report import grid, strip, upscale
from ..core.settings import EstimatorSettings
from ..io.atomic import atomic_directory, atomic_write_text
from ..io.png import write_png
from ..io.progress import progress as progress_bar
from ..render.shading import render_shading
from ..scene import make_view
from ..shading.cpu import check_field, display, shade_footprints
from ..shading.lean import FILTERS, MODES, SHADING_DEFAULT, Lighting
from .evaluate import FIGURE_CELL, check_footprints, footprint_pixels
from .plot import svg_error_plot
from .tables import metrics_table

# ----------------------------------------------------------------------------- the experiment

def far_half(view) -> np.ndarray:
    """``(H, W)`` bool: the plane pixels of the farther half of the rows that see the plane
    (rows above the median plane row of a perspective view)."""
    valid = view.footprints()[3]
    rows = np.nonzero(valid.any(axis=1))[0]
    if rows.size == 0:
        return valid
    cut = rows[0] + rows.size // 2
    out = valid.copy()
    out[cut:] = False
    return out


def grazing_energy(pattern, *, size: int = 64, lighting: Lighting = Lighting(), spp: int = 256,
                   backend: str = "cpu", estimator=SHADING_DEFAULT, seed: int = 0) -> dict:
    """Mean radiance over the far half of the grazing camera, per mode (``estimator``: the
    shading's settings), and each filter's ratio to the reference's:
    ``{"mean_radiance": {...}, "ratio": {...}}``."""

    view = make_view("grazing", size, size)
    far = far_half(view)
    means = {}
    for mode in MODES:
        img = render_shading(pattern, view, mode, lighting, backend, estimator=estimator, spp=spp, seed=seed)
        means[mode] = float(img[far][:, 0].astype(np.float64).mean())
    ref = means["reference"]
    return {"pixels": int(far.sum()), "spp": int(spp), "mean_radiance": means,
            "ratio": {m: means[m] / ref for m in FILTERS}}


def evaluate_shading_footprint(field, size: int, footprint: int, lighting: Lighting, settings=SHADING_DEFAULT, *,
                               spp: int | None = None, seed: int = 0) -> tuple[dict, dict]:
    """Radiance of every mode on the footprint sweep with the estimator ``settings`` (the
    mixture's, and without it for the one-Gaussian errors): its ``metrics.json`` row and the
    images ``(n, n)`` per mode (n = size / footprint)."""

    uv, dx, dy = footprint_pixels(size, footprint, field.side)
    shape = uv.shape[:2]
    uv = uv.reshape(-1, 2)
    dx, dy = np.broadcast_to(dx, uv.shape), np.broadcast_to(dy, uv.shape)
    view = np.broadcast_to(np.asarray(lighting.sweep_view), (uv.shape[0], 3))

    n_spp = default_spp(dx, dy, field.side) if spp is None else int(spp)
    kw = dict(spp=n_spp, seed=seed)
    mixture, one = replace(settings, mixture=True), replace(settings, mixture=False, gradient=False)
    images = {m: shade_footprints(field, uv, dx, dy, view, m, lighting, mixture, **kw) for m in MODES}
    single = {m: shade_footprints(field, uv, dx, dy, view, m, lighting, one, **kw) for m in ("lean-diag", "lean")}
    ref = images["reference"]

    def err(img):
        return float(np.sqrt(np.mean((img - ref) ** 2)))

    row = {
        "footprint": int(footprint), "pixels": int(uv.shape[0]), "spp": int(round(np.sqrt(n_spp))) ** 2,
        "radiance_rmse": {m: err(images[m]) for m in FILTERS},
        "radiance_rmse_one_gaussian": {m: err(v) for m, v in single.items()},
        "mean_radiance": {m: float(images[m].mean()) for m in MODES},
    }
    return row, {m: v.reshape(shape) for m, v in images.items()}


def run_shading_evaluate(pattern, *, size: int, footprints, out_dir, inputs, spp: int | None = None, seed: int = 0, lighting: Lighting = Lighting(),
                         progress: bool = True, force: bool = False) -> dict:
    """``evaluate --shading specular``: radiance RMSE of every filter against the reference
    over the footprint sweep; writes ``metrics.json``, ``shading.png`` (the modes per
    footprint), ``error_vs_footprint.svg`` and ``index.html`` into ``out_dir`` atomically.
    ``progress``: a bar over the footprints on a terminal (:mod:`micropatterns.io.progress`). The
    estimator is the pattern's probes and anisotropy cap (the shading has no split or floor).

    Returns the content of ``metrics.json``: ``rows`` (per footprint ``radiance_rmse``
    ``{"unfiltered", "mean", "lean-diag", "lean"}`` and ``mean_radiance``), ``lighting``,
    ``settings``.
    """

    field = pattern.field
    check_field(field)
    fps = check_footprints(size, footprints)
    settings = EstimatorSettings(probes=pattern.probes, max_aniso=pattern.max_aniso)
    rows, tiles = [], {m: [] for m in MODES}
    with atomic_directory(out_dir, kind="evaluate", force=force) as tmp:
        for f in progress_bar(fps, desc="evaluate: footprints", unit="footprint", enabled=progress):
            row, images = evaluate_shading_footprint(field, int(size), f, lighting, settings, spp=spp, seed=seed)
            rows.append(row)
            for m in MODES:
                tiles[m].append(display(np.repeat(upscale(images[m], FIGURE_CELL)[..., None], 3, axis=-1)))
        metrics = {
            "size": int(size), "inputs": [str(i) for i in inputs], "rows": rows,
            "lighting": {k: (list(v) if isinstance(v, tuple) else v) for k, v in lighting.__dict__.items()},
            "settings": {"probes": settings.probes, "max_aniso": settings.max_aniso, "seed": int(seed),
                         "spp": None if spp is None else int(spp), "example_side": int(field.side),
                         "gaussianized": bool(field.gaussianized)},
        }
        write_png(tmp / "shading.png", strip([(m, tiles[m]) for m in MODES], fps, FIGURE_CELL))
        atomic_write_text(tmp / "error_vs_footprint.svg", svg_error_plot(
            rows, FILTERS, "radiance_rmse", title="Radiance error against footprint", ylabel="radiance RMSE"))
        atomic_write_text(tmp / "metrics.json", json.dumps(metrics, indent=2, allow_nan=False) + "\n")
        atomic_write_text(tmp / "index.html", index_html("micropatterns shading evaluation", [
            Section("Setup", "Slopes b = a·(N − ē) of the two noises, Beckmann specular and Lambert diffuse "
                    "under a fixed directional light, orthographic footprint sweep (docs/shading.md).",
                    links=[("metrics.json", "metrics.json (all numbers)")],
                    table=Table(["setting", "value"], [[k, str(v)] for k, v in metrics["lighting"].items()])),
            Section("Radiance error against footprint",
                    figures=[Figure("error_vs_footprint.svg", "RMSE of the radiance against the reference."),
                             Figure("shading.png", "Radiance per mode (rows) and footprint (columns).")],
                    table=metrics_table(rows, FILTERS, "radiance_rmse")),
        ]))
    return metrics


def summary(rows) -> str:
    """Terminal table of an evaluation: radiance RMSE per filter, lean/mean and lean/lean-diag."""

    return text_table(Table(
        ["footprint", *FILTERS, "lean/mean", "lean/lean-diag"],
        [[r["footprint"], *(r["radiance_rmse"][m] for m in FILTERS),
          r["radiance_rmse"]["lean"] / max(r["radiance_rmse"]["mean"], 1e-30),
          r["radiance_rmse"]["lean"] / max(r["radiance_rmse"]["lean-diag"], 1e-30)] for r in rows]))


def comparison(pattern, view, lighting: Lighting = Lighting(), *, backend: str = "gpu",
               estimator=SHADING_DEFAULT, spp: int = 256, seed: int = 0) -> np.ndarray:
    """unfiltered / mean / lean-diag / lean / reference side by side (sRGB uint8) with the
    shading's ``estimator``, each
    filter's radiance RMSE against the reference in its caption (``render --shading
    specular --compare``)."""

    valid = view.footprints()[3]
    kw = dict(estimator=estimator, spp=spp, seed=seed)
    ref = render_shading(pattern, view, "reference", lighting, backend, **kw)
    tiles, headers = [], []
    for mode in ("unfiltered", "mean", "lean-diag", "lean"):
        img = render_shading(pattern, view, mode, lighting, backend, **kw)
        err = float(np.sqrt(np.mean((img[valid][:, 0].astype(np.float64) - ref[valid][:, 0]) ** 2)))
        tiles.append(display(img))
        headers.append(f"{mode}: RMSE {err:.4f}")
    tiles.append(display(ref))
    headers.append(f"reference, {int(round(np.sqrt(spp))) ** 2} spp")
    return grid([("", tiles)], headers, cell=max(view.width, view.height))
