"""Conventions every renderer shares: the sky colour, the render modes, the backends and the GPU default estimator."""

from __future__ import annotations

import numpy as np

from ..errors import MicropatternsError
from .colormap import parse_colour

#: Sky colour as written (sRGB); the one place both backends take it from.
SKY_SRGB = "#c9d8e6"
#: Linear RGB ``(3,)`` of sky pixels (rays that miss the plane or meet it beyond ``far``).
SKY = parse_colour(SKY_SRGB)

#: The GPU's default quality setting: one probe per cell, at most 4 cells along the long
#: edge of a footprint, mixture of the probes — the most accurate setting measured within
#: 3.5× the frame time of unfiltered tiling and blending on llvmpipe (camo preset with
#: 1024² examples, 1024² frames, `micropatterns bench --backend gpu`, frames interleaved).
#: Colour RMSE against a 1024-spp reference, oblique / grazing, and cost × unfiltered:
#: probes 1 aniso 1 0.0099 / 0.0235 (1.6×), aniso 2 0.0061 / 0.0121 (2.8× / 2.3×),
#: aniso 4 0.0054 / 0.0070 (3.4× / 3.3×), aniso 16 0.0054 / 0.0042 (3.4× / 5.4×);
#: probes 2 aniso 16 0.0019 / 0.0016 at 10–20×. `--probes`/`--aniso` trade cost for error.
GPU_DEFAULT = {"probes": 1, "max_aniso": 4, "mixture": True}

MODES = {"unfiltered": 0, "sample": 0, "naive": 1, "filtered": 2, "ours": 2, "reference": 3}
MODE_NAMES = ("unfiltered", "naive", "filtered", "reference")
BACKENDS = ("gpu", "cpu")


def mode_id(mode) -> int:
    """The shader's ``MP_MODE`` (0 unfiltered, 1 naive, 2 filtered, 3 reference) of a mode."""
    if isinstance(mode, (int, np.integer)) and not isinstance(mode, bool) and 0 <= int(mode) <= 3:
        return int(mode)
    if isinstance(mode, str) and mode in MODES:
        return MODES[mode]
    raise MicropatternsError(
        f"unknown render mode {mode!r}: use unfiltered, naive, filtered (or ours) or reference"
    )
