"""Pictures of arrays: labelled image grids and strips, colour maps and display conversions.

Everything here is a pure function of arrays: no file is read or written (the callers write
the results through :mod:`micropatterns.io`, atomically), and nothing depends on a plotting
library. Images come out as ``(H, W, 3)`` uint8 sRGB; the pages and tables are
:mod:`micropatterns.figures.pages`, the SVG axes :mod:`micropatterns.figures.svg`.

Display conventions (the paper's figures, METHOD §8):

* colours are linear RGB, encoded to sRGB for display;
* a mean image maps ``[ē − 3σ, ē + 3σ]`` (ē, σ the field's global mean and standard
  deviation) to black..white; a variance image shows ``10 · V / σ²``; a standard deviation
  image shows ``s / σ``;
* an error image shows a per-pixel Euclidean norm times a gain, clipped, in a dark-to-light
  perceptual ramp (black = no error).

Labels are drawn in DejaVu Sans (:data:`FONT_FILE`, Debian ``fonts-dejavu-core``), which has
§, Greek and the maths signs of the captions. Without it they fall back to Pillow's built-in
font, which has none of these: every character it would draw as a missing-glyph box is
spelled in ASCII instead (``§`` as ``sec.``, ``μ`` as ``mu``, ...). Image labels spell ``mu``,
``sigma`` and write estimates as ``mu^`` either way.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Sequence

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from ..core.colormap import Colormap
from ..core.metrics import srgb8

#: Default gain of colour error images: an sRGB error of 0.1 is shown at full scale.
ERROR_GAIN = 10.0
#: Half-width of the range a mean image shows, in global standard deviations.
MEAN_RANGE = 3.0
#: Factor of variance images (the paper shows variances ×10).
VARIANCE_GAIN = 10.0

KINDS = ("rgb", "grey", "mean", "var", "std", "error")

# An approximation of matplotlib's "inferno" (sRGB keys): dark = small error, and the
# lightness increases monotonically, so the ramp also reads in grey.
_RAMP_KEYS = [
    (0.0, "#000004"), (0.125, "#1f0c48"), (0.25, "#550f6d"), (0.375, "#88226a"),
    (0.5, "#ba3655"), (0.625, "#e35933"), (0.75, "#f98e09"), (0.875, "#f6d543"),
    (1.0, "#fcffa4"),
]

_BACKGROUND = (255, 255, 255)
_INK = (20, 20, 20)
_MARGIN = 8
_GAP = 4


# ------------------------------------------------------------------------------ pixels

def _to_uint8(x: np.ndarray) -> np.ndarray:
    return np.clip(np.rint(np.asarray(x, dtype=np.float64) * 255.0), 0, 255).astype(np.uint8)


@lru_cache(maxsize=1)
def _ramp() -> Colormap:
    return Colormap.from_palette(_RAMP_KEYS, resolution=256, name="error ramp")


def upscale(img: np.ndarray, cell: int) -> np.ndarray:
    """Resample an image to ``cell × cell`` pixels, nearest neighbour.

    Parameters
    ----------
    img : (h, w) or (h, w, c) array
    cell : int
        Side of the output.

    Returns
    -------
    (cell, cell) or (cell, cell, c) array, same dtype
        Output pixel ``i`` takes input pixel ``floor((i + ½) · h / cell)``. An image larger
        than the cell is subsampled, not averaged, so that every displayed pixel is one
        evaluated pixel (averaging would hide the very aliasing the figures show).
    """
    a = np.asarray(img)
    h, w = a.shape[:2]
    rows = ((np.arange(cell) + 0.5) * h / cell).astype(np.int64)
    cols = ((np.arange(cell) + 0.5) * w / cell).astype(np.int64)
    return a[rows][:, cols]


def _one_channel(img: np.ndarray, kind: str) -> np.ndarray:
    a = np.asarray(img, dtype=np.float64)
    if a.ndim == 3 and a.shape[-1] == 1:
        a = a[..., 0]
    if a.ndim != 2:
        raise ValueError(f"a {kind!r} image must have one channel, not shape {a.shape}")
    return a


def _grey(v: np.ndarray) -> np.ndarray:
    return np.repeat(_to_uint8(v)[..., None], 3, axis=-1)


def to_display(img: np.ndarray, kind: str, *, mean: float = 0.0, sigma: float = 1.0,
               gain: float = ERROR_GAIN) -> np.ndarray:
    """Convert an evaluated image to displayable sRGB pixels.

    Parameters
    ----------
    img : array
        ``(h, w, 3)`` linear RGB for ``"rgb"``; ``(h, w)`` or ``(h, w, 1)`` for the moment
        kinds and ``"grey"``; ``(h, w, c)`` differences (or ``(h, w)`` magnitudes) for
        ``"error"``.
    kind : {"rgb", "grey", "mean", "var", "std", "error"}
        ``rgb``: encoded to sRGB. ``grey``: values in [0, 1] as grey levels (noise
        examples). ``mean``: ``[mean − 3 sigma, mean + 3 sigma]`` -> black..white.
        ``var``: ``10 · img / sigma²``. ``std``: ``img / sigma``. ``error``: the Euclidean
        norm along the last axis times ``gain``, in a perceptual ramp.
    mean, sigma : float
        The field channel's global mean and standard deviation (moment kinds).
    gain : float
        Error gain (``error`` only).

    Returns
    -------
    (h, w, 3) uint8
    """
    if kind == "rgb":
        a = np.asarray(img, dtype=np.float64)
        if a.ndim != 3 or a.shape[-1] != 3:
            raise ValueError(f"an 'rgb' image must have shape (h, w, 3), not {a.shape}")
        return srgb8(a)
    if kind == "error":
        a = np.asarray(img, dtype=np.float64)
        mag = np.abs(a) if a.ndim == 2 else np.sqrt(np.sum(a * a, axis=-1))
        lin = _ramp().lookup(np.clip(mag * gain, 0.0, 1.0)[..., None])
        return srgb8(lin)
    a = _one_channel(img, kind)
    if kind == "grey":
        return _grey(a)
    if kind == "mean":
        return _grey((a - mean) / (2.0 * MEAN_RANGE * sigma) + 0.5)
    if kind == "var":
        return _grey(VARIANCE_GAIN * a / (sigma * sigma))
    if kind == "std":
        return _grey(a / sigma)
    raise ValueError(f"unknown display kind {kind!r}: use one of {', '.join(KINDS)}")


def colormap_image(cmap: Colormap, cell: int = 128) -> np.ndarray:
    """A colour map as a ``cell × cell`` sRGB picture: noise 1 to the right, noise 2 up.

    A 1D map is drawn as vertical bands (the colour depends on x only).
    """
    t = cmap.texels
    t = t[None] if cmap.ndim == 1 else t[::-1]  # image row 0 is the top, map row 0 is "low"
    return upscale(to_display(t, "rgb"), cell)


# ------------------------------------------------------------------------------ text

#: The figures' font; Pillow finds a bare file name in the system's font folders.
FONT_FILE = "DejaVuSans.ttf"
# ASCII spellings of the captions' other characters, for a font that lacks them.
_ASCII = {"§": "sec. ", "μ": "mu", "σ": "sigma", "Σ": "Sigma", "\u0302": "^", "²": "^2", "×": "x",
          "−": "-", "–": "-", "—": "-", "±": "+/-", "·": "*", "‖": "||", "≤": "<=", "≥": ">="}


@lru_cache(maxsize=4)
def _font(size: int = 12):
    try:
        return ImageFont.truetype(FONT_FILE, size)
    except OSError:  # not installed: Pillow's own font, with ASCII spellings (_drawable)
        try:
            return ImageFont.load_default(size=size)
        except TypeError:  # Pillow < 10.1: only the fixed bitmap font
            return ImageFont.load_default()


def _mask(font, ch: str):
    try:
        m = font.getmask(ch)
    except UnicodeError:  # the bitmap font encodes text as Latin-1
        return None
    return m.size, bytes(m)


@lru_cache(maxsize=1024)
def _missing(font, ch: str) -> bool:
    """Whether ``font`` draws ``ch`` as its missing-glyph box: the glyph of a private-use code
    point, which no font has."""
    m = _mask(font, ch)
    return m is None or m == _mask(font, "\U0010fffd")


def _drawable(text: str, font) -> str:
    """``text`` with every character ``font`` lacks spelled in ASCII (``?`` if unknown)."""
    return "".join(_ASCII.get(c, "?") if not c.isascii() and _missing(font, c) else c for c in text)


def _text_size(text: str, font) -> tuple[int, int]:
    left, top, right, bottom = font.getbbox(text or " ")
    return int(math.ceil(right)), int(math.ceil(bottom))


def footprint_label(footprint) -> str:
    """Column caption of a footprint: ``"f = 4"``."""
    return f"f = {footprint}"


def grid(rows: Sequence[tuple[str, Sequence]], headers: Sequence[str], *, cell: int = 128,
         title: str | None = None) -> np.ndarray:
    """Labelled grid of images: one row per label, one column per header.

    Parameters
    ----------
    rows : list of (label, list of images)
        Each image is ``(h, w, 3)`` uint8 (see :func:`to_display`), resampled to
        ``cell × cell``; ``None`` leaves its cell blank. Rows may be shorter than
        ``headers``.
    headers : list of str
        Column captions.
    cell : int
        Side of every image, pixels.
    title : str, optional
        A line above the grid.

    Returns
    -------
    (H, W, 3) uint8
    """
    font = _font()
    title = _drawable(title, font) if title else title
    headers = [_drawable(h, font) for h in headers]
    rows = [(_drawable(lab, font), ims) for lab, ims in rows]
    line = _text_size("Ag", font)[1]
    label_w = max([_text_size(lab, font)[0] for lab, _ in rows] + [0]) + 2 * _MARGIN
    ncol = max([len(headers)] + [len(ims) for _, ims in rows])
    # Columns widen (images stay centred) rather than let long captions overlap.
    col = max([cell] + [_text_size(h, font)[0] + 2 * _GAP for h in headers])
    pad = (col - cell) // 2
    top = _MARGIN + ((line + _GAP) if title else 0)
    head = line + _GAP
    width = max(label_w + ncol * (col + _GAP) - _GAP, _text_size(title or "", font)[0] + _MARGIN) + _MARGIN
    height = top + head + len(rows) * (cell + _GAP) - _GAP + _MARGIN
    canvas = np.empty((height, width, 3), np.uint8)
    canvas[:] = _BACKGROUND
    for r, (_, images) in enumerate(rows):
        y = top + head + r * (cell + _GAP)
        for c, im in enumerate(images):
            if im is not None:
                x = label_w + c * (col + _GAP) + pad
                canvas[y : y + cell, x : x + cell] = upscale(np.asarray(im, np.uint8), cell)
    pic = Image.fromarray(canvas)
    draw = ImageDraw.Draw(pic)
    if title:
        draw.text((_MARGIN, _MARGIN), title, font=font, fill=_INK)
    for c, h in enumerate(headers):
        tw = _text_size(h, font)[0]
        draw.text((label_w + c * (col + _GAP) + (col - tw) // 2, top), h, font=font, fill=_INK)
    for r, (lab, _) in enumerate(rows):
        y = top + head + r * (cell + _GAP) + (cell - line) // 2
        draw.text((_MARGIN, y), lab, font=font, fill=_INK)
    return np.asarray(pic)


def strip(rows: Sequence[tuple[str, Sequence]], footprints: Sequence, cell: int = 128, *,
          title: str | None = None) -> np.ndarray:
    """A figure strip: footprints left to right, one row per label (see :func:`grid`)."""
    return grid(rows, [footprint_label(f) for f in footprints], cell=cell, title=title)


def stack(images: Sequence[np.ndarray], gap: int = _GAP) -> np.ndarray:
    """Images one above the other, left-aligned, on the figure background."""
    width = max(im.shape[1] for im in images)
    height = sum(im.shape[0] for im in images) + gap * (len(images) - 1)
    out = np.empty((height, width, 3), np.uint8)
    out[:] = _BACKGROUND
    y = 0
    for im in images:
        out[y : y + im.shape[0], : im.shape[1]] = im
        y += im.shape[0] + gap
    return out
