"""What a design costs to build and bake, priced from its parameters before any work.

One design held the viewer's only bake worker for minutes ("resolution": 512 on a tiny
design, 4096 paint dabs): the viewer prices a design with :func:`design_cost` and refuses it
over its budget before it is queued. The model's terms are what grows, measured on this
project's 2-core Debian container (CPU seconds and peak RSS of the viewer's bake of a
two-noise design, numpy 2; the wall time under load was up to three times more):

=============================  ===========  =========
design                          CPU seconds  peak RSS
=============================  ===========  =========
64², keys at 128                0.55         133 MB
64², keys at 256                2.2          211 MB
64², keys at 384                5.0          336 MB
64², keys at 448                59.3         418 MB
64², keys at 512                74.7         513 MB
64², keys at 128, 4096 dabs     9.5          136 MB
64², keys at 256, 2048 dabs     23.1         212 MB
1024², keys at 256              3.8          279 MB
2048², keys at 128              8.2          621 MB
=============================  ===========  =========

* the colour table of a key grid of resolution R: :data:`TABLE_SECONDS` between the
  measured resolutions (linearly; its blur matrices grow faster than R², and past 384
  steeply: ten times the time at 448), :data:`TABLE_BYTES_PER_TEXEL` per map texel;
* each paint dab is blended over the whole map: :data:`DAB_SECONDS` per dab and map texel;
* the noises, their moments and the bake: :data:`EXAMPLE_SECONDS` per example texel, and
  the memory of :func:`micropatterns.io.budget.estimated_peak_bytes` (the CLI's estimate).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..io.budget import estimated_peak_bytes
from .spec import KEYS_RESOLUTION, Design, Keys, Stops

#: CPU seconds of a key grid's colour table by its resolution (measured; see the module table).
TABLE_SECONDS = {16: 0.01, 128: 0.55, 256: 2.2, 384: 5.0, 448: 59.3, 512: 74.7}
#: Peak bytes per texel of a key grid's map while its colour table is built (measured: 64²
#: examples with keys at 384 and 512 took 200 MB and 380 MB over those at 128).
TABLE_BYTES_PER_TEXEL = 1450
#: CPU seconds per paint dab and map texel (4096 dabs at 128: 9.0 s; 2048 at 256: 21 s).
DAB_SECONDS = 1.6e-7
#: CPU seconds per texel of each noise example (2048² pair: 8.2 s with a table of 0.55 s).
EXAMPLE_SECONDS = 1.0e-6


@dataclass(frozen=True)
class Cost:
    """The estimate of one design's build and bake on the reference machine; ``largest``
    names the design's field that costs the most time (for a refusal's fix)."""

    seconds: float
    bytes: int
    largest: str = "size"


def design_cost(design: Design) -> Cost:
    """The CPU seconds and peak bytes of building and baking ``design`` (see the module)."""
    texels = design.size * design.size
    cm = design.colormap
    if isinstance(cm, Stops):
        res, dabs = 0, 0        # a 1D table: a few hundred texels
    else:
        res = cm.resolution if isinstance(cm, Keys) else KEYS_RESOLUTION
        dabs = len(cm.paint) if isinstance(cm, Keys) else 0
    known = sorted(TABLE_SECONDS)
    table = float(np.interp(res, known, [TABLE_SECONDS[r] for r in known])) if res else 0.0
    terms = {"size": EXAMPLE_SECONDS * texels * design.channels, "colormap.resolution": table,
             "colormap.paint": DAB_SECONDS * dabs * res * res}
    memory = estimated_peak_bytes([texels] * design.channels) + TABLE_BYTES_PER_TEXEL * res * res
    return Cost(sum(terms.values()), int(memory), max(terms, key=terms.get))
