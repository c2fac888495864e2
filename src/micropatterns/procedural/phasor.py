"""Phasor noise patterns (Tricard et al. 2019) through the method: the model, its probe rule and its profile colour maps."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.colormap import PROFILES, phasor_map, phasor_profile_row
from ..core.estimate import MAX_PROBES_PER_PIXEL
from ..errors import MicropatternsError

ROUTES = ("example", "procedural")
#: Probe cells of the example route's automatic setting, texels. Phasor noise changes
#: phase by a quarter turn every 8 texels at the presets' wavelength (the authors' pairs:
#: about as fast), and one Gaussian per 4-texel probe (the library's default cell) then
#: misses the arc the values trace; 1-texel cells are within the demo bound at every
#: footprint (docs/phasor.md).
EXAMPLE_CELL_TEXELS = 1.0
#: Most probes per side the rule gives: the library's cap of probes per pixel (256: 16 per
#: side). 32 per side would halve the error at footprints 64–128 (docs/phasor.md).
EXAMPLE_MAX_PROBES = int(np.sqrt(MAX_PROBES_PER_PIXEL))


def probe_rule(cell_texels: float = EXAMPLE_CELL_TEXELS, max_probes: int = EXAMPLE_MAX_PROBES):
    """Probes per side for a footprint of f texels: ``clip(⌈f / cell⌉, 2, max_probes)``.

    Returns a callable ``footprint -> int`` with a ``description`` (recorded in
    ``metrics.json``).
    """
    def rule(footprint) -> int:
        return int(np.clip(np.ceil(float(footprint) / cell_texels - 1e-9), 2, max_probes))

    rule.description = f"phasor rule: ceil(footprint / {cell_texels:g} texel), 2..{max_probes} per side"
    return rule


def profile_colormap(profile: str):
    """The 2D map of a profile: a built-in name (:data:`PROFILES`) or an image file whose
    bottom row is the profile (phase left to right)."""
    if profile in PROFILES:
        return phasor_map(profile)
    path = Path(profile)
    if not path.is_file():
        raise MicropatternsError(
            f"phasor profile {profile!r} is neither {', '.join(PROFILES)} nor an image file (its bottom row is the profile)"
        )
    return phasor_map(phasor_profile_row(path), name=f"phasor-{path.stem}")


def phase_colours(cmap, samples: int) -> np.ndarray:
    """A phasor map's colour at phases ``(i + ½)/samples``, linear RGB ``(samples, 3)``, read
    on a circle around the domain centre (at 0.4 of the domain's width)."""
    (x0, x1), (y0, y1) = cmap.domain
    a = 2 * np.pi * (np.arange(samples) + 0.5) / samples
    r = 0.4 * min(x1 - x0, y1 - y0)
    return cmap.lookup(np.stack([0.5 * (x0 + x1) + r * np.cos(a), 0.5 * (y0 + y1) + r * np.sin(a)], -1))


def profile_average(cmap, samples: int = 4096) -> np.ndarray:
    """The average colour of a phasor map over the phase, linear RGB ``(3,)``: the colour a
    fully averaged footprint must reach."""
    return phase_colours(cmap, samples).mean(axis=0)
