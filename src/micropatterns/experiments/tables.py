"""The experiments' metric rows as tables: one line per footprint, one column per variant
(the rows of ``metrics.json``, see :mod:`micropatterns.experiments.evaluate`)."""

from __future__ import annotations

from typing import Sequence

from ..figures.pages import Table


def metrics_table(rows: Sequence[dict], variants: Sequence[str], key: str = "color_rmse_srgb",
                  labels: dict | None = None, names: bool = True) -> Table:
    """One line per footprint: pixels, samples per pixel and ``row[key]`` of each variant
    (column ``"name: words"`` where ``labels`` has words for it; the words alone when ``names``
    is False, for a page without the variants' short names)."""
    columns = [(f"{v}: {labels[v]}" if names else labels[v]) if labels and v in labels else v for v in variants]
    return Table(["footprint", "pixels", "spp", *columns],
                 [[r["footprint"], r["pixels"], r.get("spp", ""), *(r[key][v] for v in variants)] for r in rows])


def moments_table(rows: Sequence[dict]) -> Table:
    """One line per footprint: the moment errors per channel (in σ, or σ² for the variance)."""
    return Table(["footprint", "mean RMSE / sigma", "std RMSE / sigma", "var RMSE / sigma^2"],
                 [[r["footprint"], r["mean_rmse"], r["std_rmse"], r["var_rmse"]] for r in rows])
