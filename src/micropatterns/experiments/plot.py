"""SVG plots of the experiments: error against footprint, one curve per variant.

A pure function of metric rows, with no plotting library: the plot comes out as SVG text
(its axes and markers are :mod:`micropatterns.figures.svg`'s).
"""

from __future__ import annotations

import html
import math
from typing import Sequence

from ..figures.svg import PALETTE, linear_ticks, log_ticks, marker, tick_text

# Curves of the error plots: (colour, stroke width, dash pattern, marker). The S variants
# often coincide, so none may hide another: they are drawn widest first, each narrower than
# the one below with its own dash and a smaller marker on top, so coinciding curves show as
# nested strokes. No curve is offset: a point's position is its value.
_VARIANT_STYLES = {
    "unfiltered": ("#7f7f7f", 2.0, "", "circle"), "naive": ("#d62728", 2.0, "", "cross"),
    "approx_approx": ("#1f3b8c", 6.0, "", "circle"), "exact_exact": ("#2ca02c", 3.5, "", "square"),
    "approx_exact": ("#ff7f0e", 2.0, "8 4", "triangle"), "exact_approx": ("#9467bd", 1.2, "2 3", "diamond"),
}
_DASHES = ("", "8 4", "2 3", "10 3 2 3")
_MARKERS = ("circle", "square", "triangle", "diamond", "cross")


def _style(variant: str, i: int) -> tuple[str, float, str, str]:
    return _VARIANT_STYLES.get(variant) or (PALETTE[i % len(PALETTE)], 2.0, _DASHES[i % len(_DASHES)],
                                            _MARKERS[i % len(_MARKERS)])


def svg_error_plot(rows: Sequence[dict], variants: Sequence[str], key: str = "color_rmse_srgb", *,
                   title: str | None = None, ylabel: str | None = None, log_y: bool | None = None,
                   width: int = 720, height: int = 420, labels: dict | None = None) -> str:
    """Error against footprint, one polyline per variant, as SVG text.

    Parameters
    ----------
    rows : list of dict
        ``metrics.json`` rows: ``row["footprint"]`` and ``row[key][variant]``.
    variants : list of str
    key : str
        Which error of the rows to plot.
    title, ylabel : str, optional
    log_y : bool, optional
        Logarithmic error axis; by default, when the positive errors span over a decade.
    width, height : int
        Size of the plot in pixels; the legend below it adds a line per variant.
    labels : dict, optional
        Words of each variant for the legend (e.g.
        :data:`micropatterns.experiments.evaluate.VARIANT_LABELS`), after its name.

    Returns
    -------
    str
        A standalone SVG document. The footprint axis is log2 with a tick per footprint.
        Curves are drawn widest first, each with its own dash pattern and marker, so that
        coinciding curves stay visible.
    """
    fps = [float(r["footprint"]) for r in rows]
    series = {v: [float(r[key][v]) for r in rows] for v in variants}
    values = [y for ys in series.values() for y in ys if math.isfinite(y)]
    positive = [y for y in values if y > 0]
    if log_y is None:
        log_y = bool(positive) and max(positive) / min(positive) > 10.0
    if log_y and positive:
        y0, y1, yticks = log_ticks(min(positive), max(positive))
        ty = lambda y: math.log10(y)  # noqa: E731
    else:
        log_y = False
        y0, y1, yticks = linear_ticks(min([0.0] + values), max(values or [1.0]))
        ty = lambda y: y  # noqa: E731
    xs = [math.log2(f) for f in fps] or [0.0]
    x0, x1 = min(xs), max(xs)
    if x1 == x0:
        x0, x1 = x0 - 0.5, x1 + 0.5

    left, right, top, bottom = 70, 20, 36 if title else 16, 50
    pw, ph = width - left - right, height - top - bottom
    total = height + 20 * len(variants) + 8

    def px(f):
        return left + (math.log2(f) - x0) / (x1 - x0) * pw

    def py(y):
        return top + ph - (ty(y) - ty(y0)) / (ty(y1) - ty(y0)) * ph

    esc = html.escape
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{total}" '
        f'viewBox="0 0 {width} {total}" font-family="sans-serif" font-size="12">',
        f'<rect width="{width}" height="{total}" fill="white"/>',
    ]
    if title:
        out.append(f'<text x="{left}" y="20" font-size="14">{esc(title)}</text>')
    for t in yticks:
        y = py(t)
        out.append(f'<line x1="{left}" y1="{y:.1f}" x2="{left + pw}" y2="{y:.1f}" stroke="#e4e4e4"/>')
        out.append(f'<text x="{left - 6}" y="{y + 4:.1f}" text-anchor="end">{esc(tick_text(t))}</text>')
    for f in sorted(set(fps)):
        x = px(f)
        out.append(f'<line x1="{x:.1f}" y1="{top}" x2="{x:.1f}" y2="{top + ph}" stroke="#f0f0f0"/>')
        out.append(f'<line x1="{x:.1f}" y1="{top + ph}" x2="{x:.1f}" y2="{top + ph + 5}" stroke="black"/>')
        out.append(f'<text x="{x:.1f}" y="{top + ph + 18}" text-anchor="middle">{esc(tick_text(f))}</text>')
    out.append(f'<rect x="{left}" y="{top}" width="{pw}" height="{ph}" fill="none" stroke="black"/>')
    out.append(f'<text x="{left + pw / 2:.1f}" y="{height - 12}" text-anchor="middle">'
               'footprint (texels per pixel side, log2 scale)</text>')
    ylab = (ylabel or key) + (" (log scale)" if log_y else "")
    out.append(f'<text transform="translate(16 {top + ph / 2:.1f}) rotate(-90)" text-anchor="middle">'
               f'{esc(ylab)}</text>')
    styles = {v: _style(v, i) for i, v in enumerate(variants)}
    for v in sorted(variants, key=lambda v: -styles[v][1]):   # stable: equal widths keep their order
        colour, sw, dash, shape = styles[v]
        pts = [(px(f), py(y)) for f, y in zip(fps, series[v]) if math.isfinite(y) and (y > 0 or not log_y)]
        if pts:
            path = " ".join(f"{x:.1f},{y:.1f}" for x, y in pts)
            dashes = f' stroke-dasharray="{dash}"' if dash else ""
            out.append(f'<polyline points="{path}" fill="none" stroke="{colour}" stroke-width="{sw:g}"{dashes}'
                       f' data-variant="{esc(v, quote=True)}"/>')
            out += [marker(shape, x, y, sw, colour) for x, y in pts]
    for i, v in enumerate(variants):   # the legend, below the axis caption
        colour, sw, dash, shape = styles[v]
        ly, lx = height + 8 + 20 * i, left
        dashes = f' stroke-dasharray="{dash}"' if dash else ""
        out.append(f'<line x1="{lx}" y1="{ly}" x2="{lx + 40}" y2="{ly}" stroke="{colour}" '
                   f'stroke-width="{sw:g}"{dashes}/>')
        out.append(marker(shape, lx + 20, ly, sw, colour))
        words = f"{v}: {labels[v]}" if labels and v in labels else v
        out.append(f'<text x="{lx + 50}" y="{ly + 4}">{esc(words)}</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"
