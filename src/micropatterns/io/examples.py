"""Example images: checks and loading of the noise examples (square, power of two)."""

from __future__ import annotations

import math
import os
from collections.abc import Iterable

import numpy as np
from PIL import Image

from micropatterns.errors import MicropatternsError

from .images import MAX_SIDE, MIN_SIDE, path_label, read_image, real_array, shape_text, to_grey


def _is_pow2(n: int) -> bool:
    return n > 0 and (n & (n - 1)) == 0


# --------------------------------------------------------------------------- examples


def _resample_square(a: np.ndarray, side: int) -> np.ndarray:
    """LANCZOS-resample a finite 2D float64 array to ``(side, side)`` (Pillow, mode 'F').

    Values are scaled by an exact power of two into ``[-1, 1]`` before the float32
    round trip (so that huge values cannot overflow), and the result is clipped to the
    input's range (LANCZOS rings slightly past sharp edges).
    """
    lo, hi = float(a.min()), float(a.max())
    peak = max(abs(lo), abs(hi))
    _, exp = math.frexp(peak) if peak > 0 else (0.0, 0)
    scaled = np.ascontiguousarray(np.ldexp(a, -exp), dtype=np.float32)
    im = Image.fromarray(scaled)  # mode 'F'
    out = np.asarray(im.resize((side, side), Image.Resampling.LANCZOS), dtype=np.float64)
    # Ringing past ±1 times 2^exp can pass float64's largest value: inf, clipped just below.
    with np.errstate(over="ignore"):
        out = np.ldexp(out, exp)
    return np.clip(out, lo, hi)


def _nearest_pow2_side(h: int, w: int) -> int:
    """``2 ** round(log2(sqrt(h * w)))``, ties rounded up, clamped to ``[MIN_SIDE, MAX_SIDE]``.

    Ties (``h * w`` an odd power of two, e.g. 8x16) go up, so 8x16 -> 16 and 16x32 -> 32
    (Python's ``round`` would alternate: 16 and 16).
    """
    exponent = math.floor((math.log2(h * w) + 1) / 2)
    return int(min(max(2**exponent, MIN_SIDE), MAX_SIDE))


def check_example(arr: np.ndarray, name: str = "example", *, resize: bool = False) -> np.ndarray:
    """Validate (and optionally resample) a 2D array used as a noise example.

    Parameters
    ----------
    arr : array_like
        ``(H, W)`` array of a bool, integer or float dtype.
    name : str, optional
        How to call the example in error messages (usually its file name).
    resize : bool, optional
        If the array is not a power-of-two square of side 4 to :data:`MAX_SIDE`,
        resample it (Pillow LANCZOS, float mode) to the power-of-two square nearest in
        area: side ``2 ** round(log2(sqrt(H * W)))`` (ties up) clamped to ``[4, MAX_SIDE]``. The
        result is clipped to the input's value range. If False, such an array is an
        error.

    Returns
    -------
    numpy.ndarray
        A new C-contiguous float64 array of shape ``(N, N)``, ``N`` a power of two in
        ``[4, MAX_SIDE]``, all finite and not all equal. Values keep the input's units.

    Raises
    ------
    MicropatternsError
        Not 2D, empty, non-numeric dtype, NaN or inf, not a power-of-two square (without
        ``resize``), too small or too large, or constant.
    """
    a = real_array(arr, name)
    if a.ndim != 2:
        hint = "pick one channel first" if a.ndim == 3 else "pass a 2D grey image"
        raise MicropatternsError(
            f"{name} has shape {a.shape}: a noise example must be a 2D grey image; {hint}"
        )
    h, w = a.shape
    if h == 0 or w == 0:
        raise MicropatternsError(f"{name} is empty ({w}x{h}): a noise example needs pixels")
    with np.errstate(all="ignore"):
        out = a.astype(np.float64)  # always a copy
    finite = np.isfinite(out)
    if not finite.all():
        bad = "NaN" if np.isnan(out).any() else "inf"
        raise MicropatternsError(
            f"{name} contains {bad} values ({int((~finite).sum())} of {out.size}): "
            "a noise example must be finite; replace them first"
        )
    if out.max() == out.min():
        raise MicropatternsError(
            f"{name} is constant (zero variance): a noise example needs contrast; "
            "use another image or channel"
        )
    good = h == w and _is_pow2(h) and MIN_SIDE <= h <= MAX_SIDE
    if not good:
        if not resize:
            if h == w and _is_pow2(h) and h < MIN_SIDE:
                problem = f"examples must be at least {MIN_SIDE}x{MIN_SIDE}"
            elif h == w and _is_pow2(h):
                problem = f"examples may be at most {MAX_SIDE}x{MAX_SIDE}"
            else:
                problem = "examples must be square with a power-of-two side"
            raise MicropatternsError(f"{name} is {w}x{h}: {problem}; resize it or pass --resize")
        side = _nearest_pow2_side(h, w)
        out = _resample_square(out, side)
        if not np.isfinite(out).all() or out.max() == out.min():
            raise MicropatternsError(
                f"{name} is constant (zero variance) once resized to {side}x{side}: "
                "a noise example needs contrast; use a larger or more varied image"
            )
    return np.ascontiguousarray(out)


def load_example(
    path: str | os.PathLike, *, channel: str = "luma", resize: bool = False
) -> np.ndarray:
    """Load one noise example: :func:`read_image`, :func:`to_grey`, :func:`check_example`.

    Parameters
    ----------
    path : str or os.PathLike
        Image or ``.npy`` file.
    channel : {"luma", "r", "g", "b", "a"}
        Channel to use, see :func:`to_grey`.
    resize : bool
        Resample to the nearest power-of-two square, see :func:`check_example`.

    Returns
    -------
    numpy.ndarray
        ``(N, N)`` float64, ``N`` a power of two in ``[4, MAX_SIDE]``; values in
        ``[0, 1]`` for image files, as stored for ``.npy`` files.
    """
    label = path_label(path)
    img = read_image(path)
    grey = to_grey(img, channel, name=label)
    return check_example(grey, label, resize=resize)


def load_examples(
    paths: Iterable[str | os.PathLike], *, channel: str = "luma", resize: bool = False
) -> list[np.ndarray]:
    """Load the noise examples of one field; they must all have the same size.

    Parameters
    ----------
    paths : iterable of str or os.PathLike
        One file per noise, in order.
    channel, resize
        As in :func:`load_example`, applied to every file.

    Returns
    -------
    list of numpy.ndarray
        One ``(N, N)`` float64 array per path, all with the same ``N``.

    Raises
    ------
    MicropatternsError
        No paths, any file failing :func:`load_example`, or sizes that differ.
    """
    if isinstance(paths, (str, bytes, os.PathLike)):
        paths = [paths]  # type: ignore[list-item]
    paths = list(paths)
    if not paths:
        raise MicropatternsError("no noise example files given: pass at least one image")
    out: list[np.ndarray] = []
    for p in paths:
        arr = load_example(p, channel=channel, resize=resize)
        if out and arr.shape != out[0].shape:
            raise MicropatternsError(
                f"{path_label(paths[0])} is {shape_text(out[0].shape)} but {path_label(p)} is {shape_text(arr.shape)}: "
                "the noises of one field must have the same size; resample one of them to match"
            )
        out.append(arr)
    return out
