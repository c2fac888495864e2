"""Colour maps C : R^k -> linear RGB, k = 1 or 2 (METHOD §1, §5.3).

A colour map is a grid of linear-RGB texels over a rectangular domain, read with
(bi)linear interpolation and clamp-to-edge outside the domain. Axis 0 of the value vector
runs along the columns (x), axis 1 along the rows (y), row 0 = low.

Colour maps arrive sRGB-encoded (images, palette keys) and are decoded here: every average
the method takes is an average of light.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import MicropatternsError
from ..io.files import path_label, read_bounded
from ..io.images import read_colormap_image
from ..io.jsondoc import strict_json
from .texture import bilinear_taps

# ------------------------------------------------------------------------------ sRGB

#: Texels of a palette's map at most: far past what a σ ladder resolves, and bounded memory.
MAX_PALETTE_RESOLUTION = 65536
#: Two key positions closer than this (one texel of the finest map) cannot be told apart:
#: equal positions are a sharp step, closer ones a mistake (1e-300 apart was accepted).
MIN_KEY_GAP = 1.0 / MAX_PALETTE_RESOLUTION
#: A JSON palette file, read as strictly as a design: at most this many bytes, these keys,
#: nested at most {"keys": [[pos, [r, g, b]]]} deep, at least two keys (one is a flat colour).
MAX_PALETTE_BYTES = 256 * 1024
PALETTE_FIELDS = ("keys", "smooth")
PALETTE_DEPTH = 4


def _finite(c, name: str) -> np.ndarray:
    """``c`` as float64, or one error naming ``name``: NaN came back as NaN (issue 29)."""
    try:
        a = np.asarray(c, dtype=np.float64)
    except (TypeError, ValueError):
        raise MicropatternsError(f"{name}: {c!r} is not an array of numbers") from None
    if not np.all(np.isfinite(a)):
        raise MicropatternsError(f"{name}: the colours hold NaN or inf: give finite values")
    return a


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 decoding, elementwise; input is clipped to ``[0, 1]`` first (as
    :func:`linear_to_srgb`'s: a negative value's power warned, a huge one overflowed)."""
    c = np.clip(_finite(c, "srgb_to_linear"), 0.0, 1.0)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 encoding, elementwise; input is clipped to ``[0, 1]`` first."""
    c = np.clip(_finite(c, "linear_to_srgb"), 0.0, 1.0)
    return np.where(c <= 0.0031308, c * 12.92, 1.055 * c ** (1 / 2.4) - 0.055)


_HEX_COLOUR = re.compile(r"#[0-9A-Fa-f]{6}")


def parse_colour(c) -> np.ndarray:
    """``"#rrggbb"`` or an sRGB triple in [0, 1] -> linear RGB ``(3,)``.

    Strict: one ``#`` and six hex digits (``int(…, 16)`` alone would take ``"##000000"``,
    ``"#+1+2+3"`` or ``"# 1 2 3"``), and a triple of three real numbers inside [0, 1] (a value
    outside is an error, not clipped)."""
    if isinstance(c, str):
        if not _HEX_COLOUR.fullmatch(c):
            raise MicropatternsError(f"colour {c!r} is not #rrggbb: write it as e.g. '#4a7f3c'")
        rgb = np.array([int(c[i : i + 2], 16) / 255.0 for i in (1, 3, 5)])
    else:
        ok = isinstance(c, (list, tuple, np.ndarray)) and len(c) == 3 and all(
            isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool) for x in c)
        rgb = np.asarray(c, dtype=np.float64) if ok else None
        if rgb is None or not np.all(np.isfinite(rgb)) or np.any(rgb < 0.0) or np.any(rgb > 1.0):
            raise MicropatternsError(f"colour {c!r} is not an sRGB triple: give three numbers in [0, 1]")
    return srgb_to_linear(rgb)


def check_key_positions(pos) -> None:
    """Gradient key positions: finite, in [0, 1], increasing, each step 0 (a sharp step) or
    at least :data:`MIN_KEY_GAP`; a :class:`MicropatternsError` saying which rule otherwise."""
    pos = np.asarray(pos, dtype=np.float64)
    if not np.all(np.isfinite(pos)) or np.any(pos < 0.0) or np.any(pos > 1.0):
        raise MicropatternsError("palette key positions must be finite numbers in [0, 1]")
    step = np.diff(pos)
    if np.any(step < 0):
        raise MicropatternsError("palette key positions must increase: sort the keys")
    if np.any((step > 0) & (step < MIN_KEY_GAP)):
        raise MicropatternsError(f"palette key positions closer than {MIN_KEY_GAP:.3g} (one texel of the finest "
                                 "map) cannot be told apart: give them equal positions for a sharp step, or space them")


# ------------------------------------------------------------------------------ the map

@dataclass(frozen=True)
class Colormap:
    """A 1D or 2D colour map.

    Attributes
    ----------
    texels : (R, 3) or (Ry, Rx, 3) float64
        Linear RGB texels; texel centres at ``lo + (i + ½)(hi − lo)/R`` on each axis.
    domain : tuple of (lo, hi) per axis
        Value range the texels span, in the units of the noise they are applied to.
    name : str
    """

    texels: np.ndarray
    domain: tuple = ((0.0, 1.0),)
    name: str = "colormap"
    meta: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        t = np.asarray(self.texels, dtype=np.float64)
        if t.ndim not in (2, 3) or t.shape[-1] != 3 or min(t.shape[:-1]) < 1:
            raise MicropatternsError(
                f"colour map {self.name!r} has shape {t.shape}: expected (R, 3) or (Ry, Rx, 3)"
            )
        if not np.all(np.isfinite(t)):
            raise MicropatternsError(f"colour map {self.name!r} holds NaN or inf: give finite colours")
        object.__setattr__(self, "texels", t)
        dom = tuple((float(a), float(b)) for a, b in self.domain)
        if len(dom) == 1 and t.ndim == 3:
            dom = dom * 2
        if len(dom) != t.ndim - 1 or any(not (b > a) for a, b in dom):
            raise MicropatternsError(f"colour map {self.name!r} has a bad domain {self.domain}: give lo < hi per axis")
        object.__setattr__(self, "domain", dom)

    @property
    def ndim(self) -> int:
        """Number of noise channels the map takes (1 or 2)."""
        return self.texels.ndim - 1

    @property
    def resolution(self) -> tuple[int, ...]:
        """Texels per axis, in value-axis order (x first)."""
        return tuple(reversed(self.texels.shape[:-1]))

    def lookup(self, x: np.ndarray) -> np.ndarray:
        """C(x): ``(..., ndim)`` values -> ``(..., 3)`` linear RGB, (bi)linear, clamped."""
        x = np.asarray(x, dtype=np.float64)
        if x.ndim < 1 or x.shape[-1] != self.ndim:
            raise MicropatternsError(
                f"colour map {self.name!r} takes values of shape (..., {self.ndim}), not {x.shape}")
        if not np.all(np.isfinite(x)):
            raise MicropatternsError(f"values for colour map {self.name!r} hold NaN or inf: give finite values")
        taps = []
        for a, (lo, hi) in enumerate(self.domain):
            n = self.resolution[a]
            taps.append(bilinear_taps((x[..., a] - lo) / (hi - lo), n, wrap=False))
        t = self.texels
        if self.ndim == 1:
            i0, i1, f = taps[0]
            a, b = np.take(t, i0, axis=0), np.take(t, i1, axis=0)
            return a + (b - a) * f[..., None]
        (x0, x1, fx), (y0, y1, fy) = taps
        flat = t.reshape(-1, 3)
        nx = t.shape[1]
        fx, fy = fx[..., None], fy[..., None]
        t00, t01 = np.take(flat, y0 * nx + x0, axis=0), np.take(flat, y0 * nx + x1, axis=0)
        t10, t11 = np.take(flat, y1 * nx + x0, axis=0), np.take(flat, y1 * nx + x1, axis=0)
        top = t00 + (t01 - t00) * fx
        bot = t10 + (t11 - t10) * fx
        return top + (bot - top) * fy

    def average(self) -> np.ndarray:
        """Mean colour over the domain (uniform weight), ``(3,)``."""
        return self.texels.reshape(-1, 3).mean(axis=0)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_palette(cls, keys, resolution: int = 1024, name: str = "palette", smooth: bool = True):
        """1D map from keys ``[(position in [0, 1], colour), ...]``.

        Colours are sRGB (``"#rrggbb"`` or triples); they are interpolated in linear light
        when ``smooth``, or held piecewise constant (sharp changes at each key) otherwise.
        """
        example = "give [[0, '#rrggbb'], [1, '#rrggbb'], ...]"
        if (isinstance(resolution, bool) or not isinstance(resolution, (int, np.integer))
                or not 2 <= resolution <= MAX_PALETTE_RESOLUTION):
            raise MicropatternsError(
                f"palette resolution={resolution!r}: give an integer from 2 to {MAX_PALETTE_RESOLUTION}")
        if not isinstance(keys, (list, tuple)) or len(keys) < 1:
            raise MicropatternsError(f"a palette needs a list of at least one key: {example}")
        for k in keys:
            # Each key exactly [position, colour]; the position a real number, not a string or a bool.
            if (not isinstance(k, (list, tuple)) or len(k) != 2 or isinstance(k[0], bool)
                    or not isinstance(k[0], (int, float, np.integer, np.floating))):
                raise MicropatternsError(f"palette key {k!r} is not [position, colour]: {example}")
        try:
            pos = np.array([float(p) for p, _ in keys])
        except OverflowError:  # a 400-digit integer
            raise MicropatternsError("palette key positions must be numbers in [0, 1]") from None
        check_key_positions(pos)
        cols = np.stack([parse_colour(c) for _, c in keys])
        x = (np.arange(resolution) + 0.5) / resolution
        if smooth:
            tex = np.stack([np.interp(x, pos, cols[:, i]) for i in range(3)], -1)
        else:
            idx = np.clip(np.searchsorted(pos, x, side="right") - 1, 0, len(pos) - 1)
            tex = cols[idx]
        return cls(tex, ((0.0, 1.0),), name)

    @classmethod
    def from_srgb_image(cls, srgb: np.ndarray, name: str = "image", domain=((0.0, 1.0),)):
        """From sRGB-encoded texels ``(H, W, 3)`` in [0, 1], row 0 = bottom (noise 2 low).

        An image one texel high or wide is a 1D map.
        """
        srgb = np.asarray(srgb, dtype=np.float64)
        lin = srgb_to_linear(srgb)
        if lin.shape[0] == 1 or lin.shape[1] == 1:
            lin = lin.reshape(-1, 3)
        return cls(lin, domain, name)

    @classmethod
    def from_image(cls, path, domain=((0.0, 1.0),)) -> "Colormap":
        """Read a colour-map image the way the authors' demo does.

        Noise 1 runs along the columns (left = low), noise 2 along the rows from the
        bottom row (low) to the top row. A 1-pixel-high (or wide) image is a 1D map.
        """

        return cls.from_srgb_image(read_colormap_image(path), Path(path).stem, domain)

    @classmethod
    def from_json(cls, path) -> "Colormap":
        """A 1D palette ``{"keys": [[pos, "#rrggbb"], ...], "smooth": true}`` from a JSON file."""
        label = path_label(path)
        raw = read_bounded(path, "a JSON palette", MAX_PALETTE_BYTES, label=label)
        fix = 'expected JSON {"keys": [[0.0, "#rrggbb"], [1.0, "#rrggbb"], ...]}'
        spec = strict_json(raw, label, "palette", fix, PALETTE_DEPTH)
        if not isinstance(spec, dict) or "keys" not in spec:
            raise MicropatternsError(f"{label} is not a palette: {fix}")
        extra = sorted(set(spec) - set(PALETTE_FIELDS))
        if extra:
            raise MicropatternsError(f"{label}: unknown key \"{extra[0]}\": a palette has {', '.join(PALETTE_FIELDS)}")
        keys = spec["keys"]
        if not isinstance(keys, list) or len(keys) < 2:
            raise MicropatternsError(f"{label}: \"keys\" must list at least two keys (one key is one flat "
                                     f"colour, no pattern): {fix}")
        smooth = spec.get("smooth", True)
        if not isinstance(smooth, bool):  # "false" would otherwise mean true
            raise MicropatternsError(f"{label}: \"smooth\" must be true or false (JSON booleans), not {smooth!r}")
        try:
            return cls.from_palette(keys, name=Path(path).stem, smooth=smooth)
        except MicropatternsError as e:
            raise MicropatternsError(f"{label}: {e}") from None

    @classmethod
    def load(cls, path) -> "Colormap":
        """An image or a JSON palette, by extension."""
        if str(path).lower().endswith(".json"):
            return cls.from_json(path)
        return cls.from_image(path)


# ----------------------------------------------------------------------- built-in maps

GREEN_KEYS = [
    (0.0, "#0f2a12"), (0.2, "#25522a"), (0.4, "#4a7f3c"), (0.55, "#7ea653"),
    (0.7, "#a9c46c"), (0.85, "#cfe09a"), (1.0, "#eef5d0"),
]
RGB_KEYS = [
    (0.0, "#ff0000"), (0.3, "#00ff00"), (0.45, "#0000ff"), (0.55, "#ff0000"),
    (0.7, "#00ff00"), (0.85, "#0000ff"),
]


def _grid2(resolution: int):
    c = (np.arange(resolution) + 0.5) / resolution
    return np.meshgrid(c, c, indexing="xy")  # x along columns, y along rows (row 0 = low)


#: The built-in periodic profiles, ``(phase in [0, 1), duty) -> values in [0, 1]``: the one
#: registry of their names (:data:`PROFILES`, the ``phasor-*`` maps, the error messages).
_PROFILES = {
    "sine": lambda phase, duty: 0.5 + 0.5 * np.sin(2 * np.pi * phase),
    "square": lambda phase, duty: (phase < duty).astype(np.float64),
    "saw": lambda phase, duty: phase,
    "triangle": lambda phase, duty: 1.0 - np.abs(2.0 * phase - 1.0),
    # Slow rise, sharp fall: the asymmetric ripple of wind-blown sand.
    "sand": lambda phase, duty: np.where(phase < 0.8, phase / 0.8, (1.0 - phase) / 0.2) ** 1.5,
}
PROFILES = tuple(_PROFILES)


def _profile(name: str, phase: np.ndarray, duty: float = 0.5) -> np.ndarray:
    """Periodic profile of a phase in [0, 1): values in [0, 1]."""
    if name not in _PROFILES:
        raise MicropatternsError(f"unknown profile {name!r}: use {', '.join(PROFILES)}")
    return _PROFILES[name](phase, duty)


def _row_profile(row: np.ndarray, phase: np.ndarray) -> np.ndarray:
    """A sampled profile read at ``phase``: sample i sits at phase (i + ½)/n, linear and
    periodic between samples. ``row`` (n,) or (n, c) -> (..., ) or (..., c)."""
    n = row.shape[0]
    x = phase * n - 0.5
    i0 = np.floor(x).astype(np.int64)
    f = x - i0
    a, b = row[i0 % n], row[(i0 + 1) % n]
    if row.ndim == 2:
        f = f[..., None]
    return a + (b - a) * f


def phasor_map(profile="sine", resolution: int = 256, dark="#10131a", light="#e8dcc0",
               duty: float = 0.5, centre=(0.5, 0.5), name: str | None = None) -> Colormap:
    """profile ∘ atan2 around ``centre``: the colour depends only on the phase of (N1, N2).

    Parameters
    ----------
    profile : str, callable or array
        A built-in profile (:data:`PROFILES`); a function ``phase (...) in [0, 1) -> (...)``
        values in [0, 1]; or an image row, sampled at phases ``(i + ½)/n``: ``(n,)`` values
        in [0, 1] (between ``dark`` and ``light``) or ``(n, 3)`` sRGB colours (the row's
        own colours). Phase 0 is the +N1 axis, increasing towards +N2.
    """
    x, y = _grid2(resolution)
    phase = (np.arctan2(y - centre[1], x - centre[0]) / (2 * np.pi)) % 1.0
    a, b = parse_colour(dark), parse_colour(light)
    if isinstance(profile, str):
        tex = a + (b - a) * _profile(profile, phase, duty)[..., None]
        label = profile
    elif callable(profile):
        v = np.asarray(profile(phase), dtype=np.float64)
        if v.shape != phase.shape or not np.all(np.isfinite(v)):
            raise MicropatternsError("a profile function must map a phase array to finite values of the same shape")
        tex = a + (b - a) * np.clip(v, 0.0, 1.0)[..., None]
        label = "custom"
    else:
        row = np.asarray(profile, dtype=np.float64)
        if row.ndim not in (1, 2) or row.shape[0] < 1 or (row.ndim == 2 and row.shape[1] != 3) \
                or not np.all(np.isfinite(row)):
            raise MicropatternsError(
                f"a profile row has shape {row.shape}: give (n,) values or (n, 3) sRGB colours, finite"
            )
        row = np.clip(row, 0.0, 1.0)
        if row.ndim == 1:
            tex = a + (b - a) * _row_profile(row, phase)[..., None]
        else:
            tex = _row_profile(srgb_to_linear(row), phase)
        label = "row"
    return Colormap(tex, ((0.0, 1.0),) * 2, name or f"phasor-{label}")


def phasor_profile_row(path) -> np.ndarray:
    """An image's bottom row (a one-pixel-high image: its only row) as sRGB ``(W, 3)``: a
    user profile for :func:`phasor_map`, phase running left to right."""

    return read_colormap_image(path)[0]


def rings_map(resolution: int = 256, rings: float = 5.0,
              colours=("#2b1d12", "#8a5a32", "#d9b27c")) -> Colormap:
    """Concentric rings around the domain centre (wood, agate), sharp colour bands."""
    x, y = _grid2(resolution)
    r = np.hypot(x - 0.5, y - 0.5) * 2 * rings
    cols = np.stack([parse_colour(c) for c in colours])
    idx = np.floor(r).astype(int) % len(cols)
    return Colormap(cols[idx], ((0.0, 1.0),) * 2, "rings")


def cells_map(resolution: int = 256, cells: int = 12, seed: int = 3,
              colours=("#3b4a2a", "#6b7a3a", "#8c7b52", "#4a3a26", "#2a2e22")) -> Colormap:
    """Voronoi cells of random sites with a palette: camouflage and stone patches."""
    rng = np.random.default_rng(seed)
    sites = rng.random((cells, 2))
    x, y = _grid2(resolution)
    d = (x[..., None] - sites[:, 0]) ** 2 + (y[..., None] - sites[:, 1]) ** 2
    cols = np.stack([parse_colour(c) for c in colours])
    idx = np.argmin(d, axis=-1) % len(cols)
    return Colormap(cols[idx], ((0.0, 1.0),) * 2, "cells")


def stripes_map(resolution: int = 256, stripes: float = 6.0, angle: float = 0.6,
                colours=("#1c2833", "#5d6d7e", "#d5d8dc")) -> Colormap:
    """Parallel bands of a linear combination of the two noises (bark, sediment)."""
    x, y = _grid2(resolution)
    s = ((x - 0.5) * np.cos(angle) + (y - 0.5) * np.sin(angle)) * stripes
    cols = np.stack([parse_colour(c) for c in colours])
    idx = np.floor(s).astype(int) % len(cols)
    return Colormap(cols[idx], ((0.0, 1.0),) * 2, "stripes")


#: The built-in colour maps by name, each made when asked for: the one registry of their
#: names (:data:`BUILTIN_NAMES`, :func:`builtin` and its error message).
_BUILTIN = {
    "green": lambda: Colormap.from_palette(GREEN_KEYS, name="green"),
    "rgb": lambda: Colormap.from_palette(RGB_KEYS, name="rgb", smooth=False),
    "rings": rings_map,
    "cells": cells_map,
    "stripes": stripes_map,
    **{f"phasor-{p}": functools.partial(phasor_map, p) for p in PROFILES},
}
BUILTIN_NAMES = tuple(_BUILTIN)


def builtin(name: str) -> Colormap:
    """Built-in colour maps by name: ``green``, ``rgb`` (1D); ``rings``, ``cells``,
    ``stripes``, ``phasor-<profile>`` (2D)."""
    if name not in _BUILTIN:
        raise MicropatternsError(f"unknown colour map {name!r}: use {', '.join(BUILTIN_NAMES)}")
    return _BUILTIN[name]()


# ------------------------------------------------------------------ domain mapping

GAUSS_RANGE = 4.0


def _resample_axis(n_in: int, lo: float, hi: float, x: np.ndarray) -> np.ndarray:
    """Matrix ``(len(x), n_in)`` of the linear-interpolation weights of a clamped lookup at x."""
    i0, i1, f = bilinear_taps((x - lo) / (hi - lo), n_in, wrap=False)
    m = np.zeros((len(x), n_in))
    np.add.at(m, (np.arange(len(x)), i0), 1.0 - f)
    np.add.at(m, (np.arange(len(x)), i1), f)
    return m


def fold_transforms(cmap: Colormap, transforms, g_range: float = GAUSS_RANGE,
                    resolution=None, supersample: int = 4) -> Colormap:
    """The colour map in field units: C'(g) = C(T⁻¹(g)) per axis (METHOD §2.2).

    Axes whose transform is None are kept as they are. A folded axis spans
    ``[−g_range, g_range]`` Gaussian units with ``resolution`` texels (default: as many as
    the map had, at least 256); each texel averages ``supersample`` lookups so a steep T⁻¹
    does not alias the map.
    """
    if len(transforms) != cmap.ndim:
        raise MicropatternsError(
            f"colour map {cmap.name!r} is {cmap.ndim}D but the field has {len(transforms)} noises: "
            f"a 1D map takes one noise, a 2D map two"
        )
    if all(t is None for t in transforms):
        return cmap
    res = list(cmap.resolution)
    domain = list(cmap.domain)
    mats = []
    for a, t in enumerate(transforms):
        if t is None:
            mats.append(np.eye(res[a]))
            continue
        n_out = int(resolution or max(res[a], 256))
        h = 2 * g_range / n_out
        g = -g_range + (np.arange(n_out)[:, None] + (np.arange(supersample) + 0.5) / supersample) * h
        m = _resample_axis(res[a], *domain[a], t.inverse(g.ravel()))
        mats.append(m.reshape(n_out, supersample, res[a]).mean(axis=1))
        domain[a] = (-g_range, g_range)
    c = cmap.texels
    if cmap.ndim == 1:
        out = mats[0] @ c
    else:
        out = np.einsum("yj,jic,xi->yxc", mats[1], c, mats[0], optimize=True)
    return Colormap(out, tuple(domain), cmap.name, dict(cmap.meta, folded=True))
