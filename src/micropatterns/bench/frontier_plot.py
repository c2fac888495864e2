"""The cost-error frontier as SVG: a pure function of the bench's result, no plotting library.

Three panels side by side (:data:`micropatterns.bench.frontier.PANELS` present in the result):
colour RMSE (log) against ms/frame (log), one marker per point of ``result["frontier"]``, each
setting in one colour and marker on every panel (the legend below), our default setting
ringed and labelled in bold, points that coincide labelled once (``a = b``), the authors' shader as diamonds joined in ``aniso_level`` order.
On the camera panels each point is labelled; on the top-down panel each setting is a curve over
the footprints, its ends marked ``f=4`` and ``f=128`` on the default's curve. Every point is an
SVG group ``<g class="point" data-panel=... data-label=...>`` and every panel a
``<g class="panel" data-panel=...>``, so tests can count them.
"""

from __future__ import annotations

import html
import math

from ..figures.svg import PALETTE, log_ticks, marker, tick_text
from ..io.atomic import atomic_write_text

_TITLES = {"oblique": "oblique camera", "grazing": "grazing camera",
           "top": "top-down, square footprints (curves over f)"}
_AUTHORS_COLOURS = ("#000000", "#8c564b", "#e377c2")
_MARKERS = ("circle", "square", "triangle", "cross")
PANEL_W, PANEL_H = 420, 380
LEFT, RIGHT, TOP, BOTTOM = 64, 16, 40, 48


def _styles(points) -> dict:
    """label -> (colour, marker), in order of first appearance; the authors' in their own family."""
    out, ours, theirs = {}, 0, 0
    for p in points:
        if p["label"] in out:
            continue
        if p["filter"] == "authors":
            out[p["label"]] = (_AUTHORS_COLOURS[theirs % len(_AUTHORS_COLOURS)], "diamond")
            theirs += 1
        else:
            out[p["label"]] = (PALETTE[ours % len(PALETTE)], _MARKERS[(ours // len(PALETTE)) % len(_MARKERS)])
            ours += 1
    return out


def _panel(name: str, points, styles, x0: float, result: dict) -> list[str]:
    esc = html.escape
    pw, ph = PANEL_W - LEFT - RIGHT, PANEL_H - TOP - BOTTOM
    good = [p for p in points if p["ms"] > 0 and p["rmse"] > 0]
    out = [f'<g class="panel" data-panel="{esc(name, quote=True)}">']
    size = result["size"] if name != "top" else result.get("sweep", {}).get("size", result["size"])
    out.append(f'<text x="{x0 + LEFT}" y="22" font-size="13">{esc(_TITLES.get(name, name))}, '
               f'{size[0]}x{size[1]}</text>')
    if not good:
        out.append("</g>")
        return out
    xa, xb, xt = log_ticks(min(p["ms"] for p in good), max(p["ms"] for p in good))
    ya, yb, yt = log_ticks(min(p["rmse"] for p in good), max(p["rmse"] for p in good))
    lx = (math.log10(xa), math.log10(xb) if xb > xa else math.log10(xa) + 1)
    ly = (math.log10(ya), math.log10(yb) if yb > ya else math.log10(ya) + 1)

    def px(v):
        return x0 + LEFT + (math.log10(v) - lx[0]) / (lx[1] - lx[0]) * pw

    def py(v):
        return TOP + ph - (math.log10(v) - ly[0]) / (ly[1] - ly[0]) * ph

    for t in xt:
        out.append(f'<line x1="{px(t):.1f}" y1="{TOP}" x2="{px(t):.1f}" y2="{TOP + ph}" stroke="#eeeeee"/>')
        out.append(f'<text x="{px(t):.1f}" y="{TOP + ph + 16}" text-anchor="middle">{esc(tick_text(t))}</text>')
    for t in yt:
        out.append(f'<line x1="{x0 + LEFT}" y1="{py(t):.1f}" x2="{x0 + LEFT + pw}" y2="{py(t):.1f}" stroke="#eeeeee"/>')
        out.append(f'<text x="{x0 + LEFT - 5}" y="{py(t) + 4:.1f}" text-anchor="end">{esc(tick_text(t))}</text>')
    out.append(f'<rect x="{x0 + LEFT}" y="{TOP}" width="{pw}" height="{ph}" fill="none" stroke="black"/>')
    out.append(f'<text x="{x0 + LEFT + pw / 2:.1f}" y="{PANEL_H - 10}" text-anchor="middle">'
               'ms/frame (log scale)</text>')
    out.append(f'<text transform="translate({x0 + 14} {TOP + ph / 2:.1f}) rotate(-90)" text-anchor="middle">'
               'colour RMSE, linear RGB (log scale)</text>')

    # Curves: the authors' over aniso_level on every panel; on the top panel every setting over f.
    groups: dict = {}
    for p in good:
        key = p["label"] if name == "top" else (p["label"] if p["filter"] == "authors" else None)
        if key is not None:
            groups.setdefault(key, []).append(p)
    if name != "top":
        theirs = sorted((p for p in good if p["filter"] == "authors"), key=lambda p: p["setting"].get("aniso_level", 1))
        groups = {"authors": theirs} if len(theirs) > 1 else {}
    for key, ps in groups.items():
        ps = sorted(ps, key=lambda p: p["footprint"] or 0) if name == "top" else ps
        colour = styles[ps[0]["label"]][0] if name == "top" else _AUTHORS_COLOURS[0]
        dash = ' stroke-dasharray="5 3"' if ps[0]["filter"] == "authors" else ""
        pts = " ".join(f"{px(p['ms']):.1f},{py(p['rmse']):.1f}" for p in ps)
        out.append(f'<polyline points="{pts}" fill="none" stroke="{colour}" stroke-width="1.2"{dash}/>')

    # Points that land on one another (same cost and error) share one label.
    texts: dict = {}
    for p in good:
        x, y = px(p["ms"]), py(p["rmse"])
        text = None
        if name != "top":
            text = p["label"] + (" (their default)" if p.get("their_default") else "")
        elif p["default"] and p["footprint"] in (min(result["sweep"]["footprints"]),
                                                 max(result["sweep"]["footprints"])):
            text = f"f={p['footprint']}"
        if text:
            key = next((k for k in texts if abs(k[0] - x) < 5 and abs(k[1] - y) < 5), (x, y))
            texts.setdefault(key, []).append((text, p["default"]))
    for p in sorted(good, key=lambda p: p["default"]):      # the default on top
        colour, shape = styles[p["label"]]
        x, y = px(p["ms"]), py(p["rmse"])
        attrs = (f'class="point" data-panel="{esc(name, quote=True)}" data-label="{esc(p["label"], quote=True)}" '
                 f'data-ms="{p["ms"]:.4g}" data-rmse="{p["rmse"]:.4g}"'
                 + (f' data-footprint="{p["footprint"]}"' if p.get("footprint") else ""))
        out.append(f"<g {attrs}>")
        if p["default"]:
            out.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="7.5" fill="none" stroke="black" stroke-width="2"/>')
        out.append(marker(shape, x, y, 1.5 if name == "top" else 2.5, colour))
        out.append("</g>")
    for (x, y), items in texts.items():
        bold = any(d for _, d in items)
        words = " = ".join(t for t, _ in items)
        anchor = "end" if x > x0 + LEFT + 0.72 * pw else "start"
        dx = -7 if anchor == "end" else 7
        weight = ' font-weight="bold"' if bold else ""
        out.append(f'<text x="{x + dx:.1f}" y="{y - 5:.1f}" font-size="10" text-anchor="{anchor}"{weight}>'
                   f'{esc(words)}</text>')
    out.append("</g>")
    return out


def frontier_svg(result: dict) -> str:
    """The frontier of ``result`` (:func:`micropatterns.bench.gpu.run_gpu_bench` with
    ``frontier=True``) as a standalone SVG document."""
    esc = html.escape
    fr = result["frontier"]
    points, panels = fr["points"], fr["panels"]
    styles = _styles(points)
    width = PANEL_W * max(1, len(panels))
    per_row = max(1, width // 260)
    legend_rows = math.ceil(len(styles) / per_row)
    total = PANEL_H + 30 + 18 * legend_rows + 40
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{total}" '
           f'viewBox="0 0 {width} {total}" font-family="sans-serif" font-size="11">',
           f'<rect width="{width}" height="{total}" fill="white"/>']
    for i, name in enumerate(panels):
        out += _panel(name, [p for p in points if p["panel"] == name], styles, i * PANEL_W, result)
    y0 = PANEL_H + 20
    for i, (label, (colour, shape)) in enumerate(styles.items()):
        x, y = 20 + (i % per_row) * 260, y0 + 18 * (i // per_row)
        out.append(marker(shape, x, y, 2.5, colour))
        out.append(f'<text x="{x + 12}" y="{y + 4}">{esc(label)}</text>')
    d = result["default_setting"]
    note = (f"default (ringed): {', '.join(f'{k}={v}' for k, v in d.items())}. {result['renderer']}. "
            "Ours against our supersampled reference; the authors' shader (diamonds) against their own "
            "point-sampled truth.")
    out.append(f'<text x="20" y="{total - 14}" font-size="10">{esc(note)}</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def write_frontier_svg(result: dict, path) -> None:
    """Write :func:`frontier_svg` of ``result`` to ``path`` atomically."""
    atomic_write_text(path, frontier_svg(result))
