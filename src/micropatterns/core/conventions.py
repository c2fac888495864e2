"""Conventions every renderer shares: the sky colour, the render modes and the backends (the GPU
default estimator is :data:`micropatterns.core.settings.REALTIME`)."""

from __future__ import annotations

from enum import IntEnum

import numpy as np

from ..errors import MicropatternsError
from .colormap import parse_colour

#: Sky colour as written (sRGB); the one place both backends take it from.
SKY_SRGB = "#c9d8e6"
#: Linear RGB ``(3,)`` of sky pixels (rays that miss the plane or meet it beyond ``far``).
SKY = parse_colour(SKY_SRGB)


class RenderMode(IntEnum):
    """What a frame of the plane draws: the shader's ``MP_MODE`` (``plane.frag``,
    ``phasor.frag``), named once for both backends, the viewer and the benches."""

    UNFILTERED = 0   #: one sample at the pixel centre (Pattern.sample)
    NAIVE = 1        #: the colour of the estimated mean (Pattern.naive)
    FILTERED = 2     #: the method (Pattern.filtered)
    REFERENCE = 3    #: the supersampled reference (Pattern.reference)
    MOMENTS = 4      #: debug, GPU: the footprint's estimated mean and variance
    COVARIANCE = 5   #: debug, GPU: the footprint's estimated covariance (k = 2)
    TEMPORAL = 6     #: one jittered probe per frame, frames averaged (core/temporal.py)
    #: not a shader mode: the texture-space reference, each lookup's footprint supersampled
    #: (REFERENCE's shader). The plane's reference itself; on a mesh, what a texture filter
    #: can reach, where ``reference`` is the sub-rays cast on the mesh (render/truth.py).
    FOOTPRINT = 7


#: The modes a user renders (the others are the GPU's debug views), in MP_MODE order.
USER_MODES = (RenderMode.UNFILTERED, RenderMode.NAIVE, RenderMode.FILTERED, RenderMode.REFERENCE,
              RenderMode.TEMPORAL)
#: The modes ``render`` draws: the user modes and the texture-space reference (``footprint``).
RENDER_MODES = USER_MODES + (RenderMode.FOOTPRINT,)
#: The render modes by name, with their synonyms ("sample", "ours").
MODES = {**{m.name.lower(): m for m in RENDER_MODES}, "sample": RenderMode.UNFILTERED, "ours": RenderMode.FILTERED}
#: The render modes' names, in MP_MODE order.
MODE_NAMES = tuple(m.name.lower() for m in RENDER_MODES)
BACKENDS = ("gpu", "cpu")


def mode_id(mode) -> RenderMode:
    """The :class:`RenderMode` of a user mode: its name (:data:`MODES`) or its number
    (0–3, 6 for temporal, 7 for footprint)."""
    if isinstance(mode, (int, np.integer)) and not isinstance(mode, bool) and int(mode) in RENDER_MODES:
        return RenderMode(int(mode))
    if isinstance(mode, str) and mode in MODES:
        return MODES[mode]
    raise MicropatternsError(
        f"unknown render mode {mode!r}: use unfiltered, naive, filtered (or ours), reference, temporal or footprint"
    )
