"""What a pattern's inputs will cost in memory, read from their headers before any decoding.

An 84 KB PNG of a repeating 8192² image decoded into 7.8 GB: the size in bytes says nothing.
The CLI refuses inputs past ``--max-pixels`` (:data:`DEFAULT_MAX_PIXELS` per image) with
the estimate of :func:`estimated_peak_bytes`, measured on this project's bake (the step of
every command that builds a pattern: moments, pyramid, colour table):

======================  ========  =========  =========
noises (16-bit PNGs)     512²      1024²      2048²
======================  ========  =========  =========
peak RSS, ``bake``       0.24 GB   0.33 GB    0.74 GB
estimate                 0.23 GB   0.34 GB    0.75 GB
======================  ========  =========  =========

(two noises, 2-core Debian container, numpy 2; ``render`` and ``evaluate`` add their frames.)
"""

from __future__ import annotations

import os
import warnings

from PIL import Image

from ..errors import MicropatternsError
from .files import open_regular
from .images import MAX_IMAGE_BYTES, NPY_MAGIC, npy_header
from .pngdata import png_size

#: Peak bytes per texel of each noise example while a pattern is built (measured: module table).
BYTES_PER_TEXEL = 65
#: The rest of the peak: the interpreter, numpy and scipy, the colour table.
BASE_BYTES = 200_000_000
#: Pixels of one input image accepted by default (``--max-pixels``): 4096², about 2.4 GB for a pair.
DEFAULT_MAX_PIXELS = 4096 * 4096


def estimated_peak_bytes(texels: list[int]) -> int:
    """Peak memory of building a pattern whose noise examples have ``texels`` texels each."""
    return BASE_BYTES + BYTES_PER_TEXEL * int(sum(texels))


def header_size(path) -> tuple[int, int] | None:
    """(width, height) from the file's header (PNG, JPEG, ... or ``.npy``), nothing decoded;
    None when the header cannot be read (the loader then says why, in its own words)."""
    try:
        # A FIFO, a directory or an oversized file: the loader refuses it in one line.
        with open_regular(path, "an image file", MAX_IMAGE_BYTES) as f:
            if f.read(len(NPY_MAGIC)) == NPY_MAGIC:
                f.seek(0)
                shape = npy_header(f)[0]
                return (int(shape[1]), int(shape[0])) if len(shape) >= 2 else None
            f.seek(0)
            size = png_size(f.read(24))
            if size is not None:
                return size
            f.seek(0)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")     # a bomb warning: the limit below says it
                with Image.open(f) as im:
                    w, h = im.size
                    return int(w), int(h)
    except Exception:   # any unreadable header: not this check's to report
        return None


def check_inputs(noises, colormap, max_pixels: int, *, option: str = "--max-pixels") -> None:
    """Refuse an input image of more than ``max_pixels`` pixels, before it is decoded.

    Raises
    ------
    MicropatternsError
        One line: the file, its size, the estimated peak memory and the option to raise.
    """
    sizes = [header_size(p) for p in noises]
    files = [*zip(noises, sizes), (colormap, header_size(colormap) if colormap else None)]
    for path, wh in files:
        if wh is not None and wh[0] * wh[1] > max_pixels:
            peak = estimated_peak_bytes([s[0] * s[1] if s else 0 for s in sizes])
            raise MicropatternsError(
                f"{os.fspath(path)} is {wh[0]}x{wh[1]} ({wh[0] * wh[1]:,} pixels), more than {option} "
                f"{max_pixels:,}; building its pattern needs about {peak / 1e9:.1f} GB: downscale it, or "
                f"raise {option} if the machine has the memory")


def check_preset_side(side: int, max_pixels: int, *, option: str = "--max-pixels",
                      what: str = "--preset-size") -> None:
    """The same bound for generated examples (two of ``side``² texels at most): a preset's
    (``what`` = ``--preset-size``) or a design's."""
    if side * side > max_pixels:
        peak = estimated_peak_bytes([side * side] * 2)
        raise MicropatternsError(
            f"{what} {side} makes {side * side:,}-pixel examples, more than {option} {max_pixels:,}; "
            f"building them needs about {peak / 1e9:.1f} GB: make them smaller, or raise {option}")


# ------------------------------------------------------------------------------ evaluate

#: Peak bytes per pixel of ``evaluate`` at its smallest footprint: the reference, the moments
#: and the seven colour images of a footprint are held at once (measured on this project's
#: 2-core container: preset camo at 64², --spp 4, 256² pixels 0.38 GB, 512² 0.74 GB).
EVALUATE_BYTES_PER_PIXEL = 1900
#: ``evaluate --max-memory``'s default, in GB: the default run (1024², footprint 1) needs 2.3.
DEFAULT_MAX_MEMORY_GB = 4.0
#: Reference samples of one ``evaluate`` at most: about 30 times the default run's 1.4e8
#: (hours on two cores past it).
MAX_REFERENCE_SAMPLES = 2**32


def reference_strata(footprint: int, spp: int | None) -> int:
    """``n`` of the reference's ``n × n`` samples per pixel at ``footprint`` texels:
    :func:`micropatterns.core.reference.strata` of a square footprint, priced without it."""
    if spp is None:
        return min(max(4 * int(footprint), 8), 64)
    return max(1, round(spp ** 0.5))


def check_evaluation(size: int, footprints, spp: int | None, max_gb: float,
                     *, option: str = "--max-memory") -> None:
    """Refuse an evaluation whose pixels would not fit ``max_gb`` GB, or whose reference
    would take more than :data:`MAX_REFERENCE_SAMPLES` samples, before any work.

    Raises
    ------
    MicropatternsError
        One line: the pixels or samples, what they cost, and the options that lower it.
    """
    fps = sorted({int(f) for f in footprints})
    pixels = (int(size) // fps[0]) ** 2
    need = BASE_BYTES + EVALUATE_BYTES_PER_PIXEL * pixels
    if need > max_gb * 1e9:
        raise MicropatternsError(
            f"--size {size} at footprint {fps[0]} is {pixels:,} pixels, about {need / 1e9:,.1f} GB, more than "
            f"{option} {max_gb:g} GB: lower --size, drop the small footprints, or raise {option} if the "
            "machine has the memory")
    samples = sum((int(size) // f) ** 2 * reference_strata(f, spp) ** 2 for f in fps)
    if samples > MAX_REFERENCE_SAMPLES:
        raise MicropatternsError(
            f"the reference would take {samples:,} samples, more than {MAX_REFERENCE_SAMPLES:,} (about 30 times "
            "the default run): lower --spp or --size, or drop the small footprints")
