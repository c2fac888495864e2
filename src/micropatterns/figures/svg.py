"""SVG pieces shared by the plots: axis ticks, markers and a categorical palette.

Pure functions that return numbers or SVG element text; the plots that assemble them are
``micropatterns.experiments.plot`` (error against footprint) and
``micropatterns.bench.frontier_plot`` (the cost-error frontier).
"""

from __future__ import annotations

import math

#: Colours of curves and settings without a style of their own (matplotlib's "tab10").
PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2",
           "#7f7f7f", "#bcbd22", "#17becf")


def _nice_step(span: float, target: int = 5) -> float:
    raw = span / max(target, 1)
    mag = 10.0 ** math.floor(math.log10(raw))
    return next(m * mag for m in (1, 2, 5, 10) if m * mag >= raw)


def linear_ticks(lo: float, hi: float) -> tuple[float, float, list[float]]:
    """A linear axis over ``[lo, hi]``: its ends and ticks, at a step of 1, 2 or 5 × 10^k."""
    if hi <= lo:
        hi = lo + (abs(lo) or 1.0)
    step = _nice_step(hi - lo)
    a, b = math.floor(lo / step) * step, math.ceil(hi / step) * step
    return a, b, [a + i * step for i in range(int(round((b - a) / step)) + 1)]


def log_ticks(lo: float, hi: float) -> tuple[float, float, list[float]]:
    """A log axis over ``[lo, hi]`` (both > 0): its ends and ticks at 1, 2, 5 × 10^k (only
    the powers of ten beyond four decades)."""
    e0, e1 = math.floor(math.log10(lo)), math.ceil(math.log10(hi))
    mantissas = (1,) if e1 - e0 > 4 else (1, 2, 5)
    cands = [m * 10.0 ** e for e in range(e0, e1 + 1) for m in mantissas]
    # The axis runs between the candidate ticks that enclose the data.
    a = max(c for c in cands if c <= lo * (1 + 1e-9))
    b = min(c for c in cands if c >= hi * (1 - 1e-9))
    return a, b, [c for c in cands if a <= c <= b]


def tick_text(v: float) -> str:
    """A tick's label: three significant digits."""
    return f"{v:.3g}"


def marker(shape: str, x: float, y: float, width: float, colour: str) -> str:
    """An SVG marker centred on ``(x, y)``: circle, square, cross, triangle or (any other
    shape) diamond, sized for a curve of stroke ``width``."""
    r = 2.0 + 0.6 * width   # narrower curves get smaller markers, drawn on top of larger ones
    if shape == "circle":
        return f'<circle cx="{x:.1f}" cy="{y:.1f}" r="{r:.1f}" fill="{colour}"/>'
    if shape == "square":
        return f'<rect x="{x - r:.1f}" y="{y - r:.1f}" width="{2 * r:.1f}" height="{2 * r:.1f}" fill="{colour}"/>'
    if shape == "cross":
        return (f'<path d="M{x - r:.1f},{y - r:.1f}L{x + r:.1f},{y + r:.1f}M{x - r:.1f},{y + r:.1f}'
                f'L{x + r:.1f},{y - r:.1f}" stroke="{colour}" stroke-width="1.5"/>')
    corners = (((0, -1.3), (1.15, 0.75), (-1.15, 0.75)) if shape == "triangle"
               else ((0, -1.3), (1.3, 0), (0, 1.3), (-1.3, 0)))
    pts = " ".join(f"{x + a * r:.1f},{y + b * r:.1f}" for a, b in corners)
    return f'<polygon points="{pts}" fill="{colour}"/>'
