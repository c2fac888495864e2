"""Figures of the phasor experiment."""

from __future__ import annotations

import numpy as np

from ..core.colormap import linear_to_srgb
from ..figures.report import colormap_image, grid
from ..procedural.phasor import phase_colours


def profiles_figure(cmaps, cell: int = 128) -> np.ndarray:
    """Fig. 13's top rows: each profile (its colour along the phase, and the curve of its
    luminance) above its 2D colour map. ``cmaps``: phasor maps; returns ``(H, W, 3)`` uint8."""

    plots = []
    for cm in cmaps:
        srgb = linear_to_srgb(phase_colours(cm, cell))
        y = srgb @ np.array([0.2126, 0.7152, 0.0722])
        span = max(float(y.max() - y.min()), 1e-6)
        h = cell * 3 // 4
        rows = np.clip(np.round((1.0 - (y - y.min()) / span) * (h - 8) + 4).astype(int), 0, h - 1)
        img = np.full((cell, cell, 3), 255, np.uint8)
        img[h:] = np.round(srgb * 255).astype(np.uint8)[None]
        for i in range(cell):
            lo, hi = sorted((rows[i], rows[max(i - 1, 0)]))
            img[lo:hi + 1, i] = (20, 20, 20)
        plots.append(img)
    return grid([("profile (phase 0..1)", plots), ("colour map", [colormap_image(cm, cell) for cm in cmaps])],
                [cm.name for cm in cmaps], cell=cell)
