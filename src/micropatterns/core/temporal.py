"""The temporal estimator: one jittered probe per frame, averaged over frames as TAA does.

Stochastic texture filtering (Pharr et al. 2024) moves the filter out of the pixel and into
time: each frame evaluates one probe of the footprint at a random position, and the
temporal accumulation a renderer already runs (TAA, or a plain average under a static
camera) integrates the footprint. Frame ``f`` of pixel ``p`` reads

    (s, t)_f = frac(ρ(p) + f · (α₁, α₂)) − ½,      uv_f = uv + s·dx + t·dy
    colour_f = S(N̄_l(uv_f), σ̄²_l(uv_f))           (eq. 51, 54, 58; one probe)

with (α₁, α₂) = (1/φ₂, 1/φ₂²), φ₂ = 1.3247… the plastic number: the R2 sequence (Roberts
2018), low-discrepancy over every run of consecutive frames, so a short exponential TAA
window sees the footprint evenly covered. ρ(p) is a per-pixel rotation of it
(Cranley–Patterson) from PCG2D, so neighbouring pixels do not move in lockstep. All of it is
32-bit fixed-point integer arithmetic, bit-exact with ``shaders/temporal.glsl``.

The probe's level ``l`` is the automatic estimator's (:func:`estimate.probe_layout` with
``probes = 0``): probes of at most ``AUTO_CELL_TEXELS`` texels, so that the average over
frames tends to the continuous version of the many-probe mixture, at the cost of one probe
(7 fetches) per frame. Sub-texel footprints are read at level 0 at jittered points: their
average is supersampling.

This is its own mode (``render --filter temporal``), never the real-time default: a single
frame is noisy, and the numbers in ``docs/realtime.md`` are the average of N frames of a
static camera.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..errors import MicropatternsError
from .batch import map_points
from .estimate import AUTO_PROBES, probe_layout, texel_estimate
from .field import footprints
from .noise import pcg2d, seed_mix

#: The R2 sequence's increments (1/φ₂, 1/φ₂²) in 32-bit fixed point.
R2_STEP = (0xC13FA9A9, 0x91E10DA5)
#: Or-ed into the pixel's x before the rotation's hash: bit 31, which the reference's
#: stratum keys (``pixel.x | s << 16``, s < 2¹⁵) never set, so the rotation is not stratum
#: 0's jitter of a reference drawn with the same seed.
ROTATION_SALT = 0x80000000
#: The most frames :func:`temporal_average` takes in one call.
MAX_FRAMES = 4096
#: Frames ``render --filter temporal`` averages by default (a TAA window of α ≈ 0.1 weighs
#: about as many: its variance is (2 − α)/α ≈ 19 frames' worth).
DEFAULT_FRAMES = 16
#: Frames the viewer's temporal mode averages evenly under a still camera; after that its
#: average is exponential, of weight 1 / ACCUMULATION_WINDOW, as a TAA history is.
ACCUMULATION_WINDOW = 64


def check_frames(frames) -> int:
    """``frames`` as an int from 1 to :data:`MAX_FRAMES`, or a one-line error."""
    if isinstance(frames, bool) or not isinstance(frames, (int, np.integer)) or not 1 <= int(frames) <= MAX_FRAMES:
        raise MicropatternsError(f"frames={frames!r}: give an integer from 1 to {MAX_FRAMES}")
    return int(frames)


def temporal_offsets(pixel: np.ndarray, frame: int, seed_word: int) -> np.ndarray:
    """Footprint coordinates ``(s, t)`` in ``[−½, ½)²`` of each pixel's probe in ``frame``.

    Parameters
    ----------
    pixel : (n, 2) int
        Window coordinates (x right, y up from the bottom row), as ``gl_FragCoord``.
    frame : int
        Frame number, from 0 (taken modulo 2³²).
    seed_word : int
        :func:`noise.seed_mix` of the jitter seed.

    Returns
    -------
    (n, 2) float64, multiples of 2⁻²⁴ (exact in float32)
    """
    p = np.asarray(pixel).astype(np.int64).astype(np.uint32)
    key = np.stack([p[..., 0] | np.uint32(ROTATION_SALT), p[..., 1] ^ np.uint32(seed_word & 0xFFFFFFFF)], -1)
    f = np.uint32(int(frame) & 0xFFFFFFFF)
    with np.errstate(over="ignore"):
        h = pcg2d(key) + f * np.array(R2_STEP, dtype=np.uint32)
    return (h >> np.uint32(8)).astype(np.float64) * (1.0 / 16777216.0) - 0.5


def temporal_frame(pattern, uv, dx, dy, pixel, frame: int, estimator=None, *, seed: int = 0) -> np.ndarray:
    """One frame of the temporal estimator: ``(n, 3)`` linear RGB (module docstring).

    Parameters
    ----------
    pattern : Pattern
    uv, dx, dy : (n, 2) float
        Pixel centres and footprint edges, example periods.
    pixel : (n, 2) int
        Window coordinates of the pixels (:func:`temporal_offsets`).
    frame : int
    estimator : EstimatorSettings, optional
        Its ``max_aniso`` caps the level's layout and its ``colour_filter`` is the probe's S
        (default: the pattern's).
    seed : int
        Jitter seed.
    """
    s = pattern.estimator if estimator is None else estimator
    uv, dx, dy, shape = footprints(uv, dx, dy)
    pixel = np.asarray(pixel).reshape(-1, 2)
    if pixel.shape[0] != uv.shape[0]:
        raise MicropatternsError(f"pixel holds {pixel.shape[0]} points for {uv.shape[0]} footprints")
    field = pattern.field
    # The level of automatic probes without a split: the frame's one probe covers its cell.
    _, _, lod = probe_layout(dx, dy, field.side, replace(s, probes=AUTO_PROBES, split=1))
    st = temporal_offsets(pixel, frame, seed_mix(seed))
    pos = uv + st[:, :1] * dx + st[:, 1:] * dy

    def one(p, level):
        mean, cov = texel_estimate(field.pyramid, field.geometry, p, level)
        return pattern.colour_of_moments(mean, cov, s.colour_filter)

    return map_points(one, pos, lod).reshape(shape + (3,))


def temporal_average(pattern, uv, dx, dy, pixel, frames: int, *, first: int = 0, **kw) -> np.ndarray:
    """The plain average of frames ``first .. first + frames − 1`` (a static camera's
    accumulation): ``(n, 3)`` linear RGB; ``kw`` as :func:`temporal_frame`."""
    n = check_frames(frames)
    total = None
    for f in range(first, first + n):
        c = temporal_frame(pattern, uv, dx, dy, pixel, f, **kw)
        total = c if total is None else total + c
    return total / n


def window_pixels(height: int, width: int) -> np.ndarray:
    """Window coordinates ``(H, W, 2)`` of an image's pixels, rows top to bottom (the
    convention of :mod:`micropatterns.scene`): ``(x, H − 1 − row)``, as ``gl_FragCoord``."""
    y, x = np.mgrid[0:height, 0:width]
    return np.stack([x, height - 1 - y], -1).astype(np.int64)
