"""Image input and output for the whole package.

Everything that reads or writes a file goes through this module, so that every
problem with a user's file surfaces as one :class:`~micropatterns.errors.MicropatternsError`
whose message is a single line naming the file, the problem and the fix.

Conventions
-----------
* Pixel arrays are ``numpy`` arrays indexed ``[row, column, channel]``; sizes in
  messages are written ``WIDTHxHEIGHT`` (columns x rows), as image viewers do.
* Values read from image files are float64 in ``[0, 1]``: an 8-bit value ``v``
  becomes ``v / 255``, a 16-bit value ``v / 65535``. Values are the stored code
  values: no ICC profile, ``gAMA`` chunk or EXIF orientation is applied (the
  authors' WebGL demo uploads the stored bytes the same way).
* ``.npy`` files (recognised by their magic bytes, whatever the suffix) hold raw
  float or integer arrays whose values are used as they are, not scaled (integers
  must be exact in float64: within ±2⁵³); a bool array is refused (a mask has no scale).
* Every file is opened by :func:`micropatterns.io.files.open_regular`: regular files
  only, at most :data:`MAX_IMAGE_BYTES`.
* Outputs are written atomically: to a temporary sibling first, then renamed over
  the target with :func:`os.replace`, so that a crash never leaves a partial file.
"""

from __future__ import annotations

import os
import re
import struct
import warnings
from pathlib import Path

import numpy as np
from PIL import Image

from micropatterns.errors import MicropatternsError

from .files import one_line, open_regular, os_error, path_label
from .pngdata import data_rows

#: Largest width or height (pixels) accepted for any input image or noise example.
MAX_SIDE = 8192
#: Smallest side (pixels) of a noise example.
MIN_SIDE = 4
#: Bytes of an input image file at most: the ``.npy`` of a MAX_SIDE² four-channel float64
#: image and its header (every other format of that size is smaller).
MAX_IMAGE_BYTES = MAX_SIDE * MAX_SIDE * 4 * 8 + 2**20
#: Rec. 709 luma weights (R, G, B), applied to the stored (gamma-encoded) values.
LUMA_WEIGHTS = (0.2126, 0.7152, 0.0722)
#: Channel names accepted by :func:`to_grey`.
CHANNELS = ("luma", "r", "g", "b", "a")

# Only these decoders are ever asked to open a file: Pillow's other plugins
# include formats that shell out to external programs (EPS) or are rarely
# exercised; none of them is needed for noise examples or colour maps.
_FORMATS = ("PNG", "JPEG", "BMP", "GIF", "TIFF", "WEBP", "PPM")
NPY_MAGIC = b"\x93NUMPY"


# --------------------------------------------------------------------------- helpers


#: Longest file name (one path component) in bytes: the usual file systems' NAME_MAX.
NAME_MAX = 255


def as_path(path: object, what: str = "path") -> Path:
    """``path`` as a :class:`~pathlib.Path`, or a one-line error naming ``what`` it should be."""
    try:
        raw = os.fspath(path)  # type: ignore[arg-type]
    except TypeError:
        raise MicropatternsError(
            f"{what} {path!r} is not a file path: pass a str or os.PathLike"
        ) from None
    if isinstance(raw, bytes):
        raw = os.fsdecode(raw)
    if raw == "":
        raise MicropatternsError(f"{what} is empty: give a file or directory name")
    for part in Path(raw).parts:
        n = len(os.fsencode(part))
        if n > NAME_MAX:
            raise MicropatternsError(
                f"{what} has a name of {n} bytes ({part[:24]}...): file systems allow {NAME_MAX}; "
                "choose a shorter name")
    return Path(raw)


def shape_text(shape: tuple[int, ...]) -> str:
    """``WIDTHxHEIGHT`` for an array shape ``(H, W, ...)``."""
    if len(shape) >= 2:
        return f"{shape[1]}x{shape[0]}"
    return "x".join(str(s) for s in shape) or "a scalar"


# --------------------------------------------------------------------------- reading


def npy_header(f) -> tuple[tuple[int, ...], bool, np.dtype]:
    """``(shape, fortran_order, dtype)`` of the ``.npy`` file ``f`` (binary, at its start),
    nothing else read; numpy's errors (ValueError, SyntaxError, ...) pass through."""
    version = np.lib.format.read_magic(f)
    if version == (1, 0):
        return np.lib.format.read_array_header_1_0(f)
    return np.lib.format.read_array_header_2_0(f)


#: Integers of a ``.npy`` file are used as they are; float64 holds them exactly up to 2⁵³.
NPY_EXACT = 2**53


def _npy_dtype_problem(dtype: np.dtype) -> str | None:
    """Why a ``.npy`` of ``dtype`` is not an example (None: it is one): real integers and
    floats only, and no bool (a mask of two levels has no scale to be a noise's values)."""
    if dtype.hasobject or dtype.fields is not None or dtype.kind not in "biuf":
        return "a .npy example must hold real integers or floats; convert it with arr.astype(float)"
    if dtype.kind == "b":
        return ("a .npy example holds numbers (used as they are), and a bool mask has no scale; "
                "convert it with arr.astype(float) if its two levels are meant")
    return None


def _read_npy(f, label: str, max_side: int) -> np.ndarray:
    """Read a ``.npy`` array from ``f`` (binary, at its start) as (H, W, C) float64, values
    unscaled."""
    try:
        try:
            shape, _fortran, dtype = npy_header(f)
        except (ValueError, SyntaxError, TypeError, struct.error, EOFError) as e:
            raise MicropatternsError(
                f"{label} is not a valid .npy file ({one_line(e)}): save it with numpy.save"
            ) from None
        problem = _npy_dtype_problem(dtype)
        if problem:
            raise MicropatternsError(f"{label} holds dtype {dtype}: {problem}")
        if len(shape) not in (2, 3):
            raise MicropatternsError(
                f"{label} holds an array of shape {tuple(shape)}: a .npy image must be "
                "2D (H, W) or 3D (H, W, C); reshape it before saving"
            )
        if len(shape) == 3 and not 1 <= shape[2] <= 4:
            raise MicropatternsError(
                f"{label} holds an array of shape {tuple(shape)}: the last axis must have "
                "1 to 4 channels (grey, grey+alpha, RGB, RGBA); save one channel per file"
            )
        h, w = int(shape[0]), int(shape[1])
        if h == 0 or w == 0:
            raise MicropatternsError(f"{label} holds an empty {w}x{h} array: save a non-empty image")
        if h > max_side or w > max_side:
            raise MicropatternsError(
                f"{label} is {w}x{h}: images may be at most {max_side} pixels on a side; "
                "downscale it first"
            )
        f.seek(0)
        try:
            arr = np.load(f, allow_pickle=False)
        except (ValueError, EOFError, OSError) as e:
            raise MicropatternsError(
                f"{label} is a truncated or corrupt .npy file ({one_line(e)}): save it again"
            ) from None
    except MicropatternsError:
        raise
    except OSError as e:
        raise os_error(label, e) from None
    if arr.dtype.kind in "iu" and arr.size and max(abs(int(arr.min())), abs(int(arr.max()))) > NPY_EXACT:
        raise MicropatternsError(
            f"{label} holds integers past 2**53, which float64 cannot hold exactly: rescale it, "
            "or save it as floats (arr.astype(float))")
    with np.errstate(all="ignore"):
        out = np.asarray(arr, dtype=np.float64)
    if out.ndim == 2:
        out = out[:, :, None]
    if not np.isfinite(out).all():
        bad = "NaN" if np.isnan(out).any() else "inf"
        raise MicropatternsError(
            f"{label} contains {bad} values: a .npy image must hold finite numbers; "
            "replace them (e.g. numpy.nan_to_num) before saving"
        )
    return np.ascontiguousarray(out)


def _bomb_message(label: str, err: BaseException, max_side: int) -> MicropatternsError:
    m = re.search(r"\((\d+) pixels\)", str(err))
    limit = Image.MAX_IMAGE_PIXELS
    what = f"{int(m.group(1))} pixels" if m else "too many pixels"
    return MicropatternsError(
        f"{label} is {what}, over Pillow's decompression-bomb limit of {limit} pixels: "
        f"images may be at most {max_side}x{max_side}; downscale it first"
    )


def _decode(im: Image.Image, label: str) -> np.ndarray:
    """Decode an opened Pillow image to (H, W, C) float64 (C in 1..4)."""
    mode = im.mode
    rawmode = None
    if im.tile:
        rawmode = getattr(im.tile[0], "args", None)
        if isinstance(rawmode, tuple):
            rawmode = rawmode[0] if rawmode else None
    im.load()  # raises OSError & co. for truncated data; LOAD_TRUNCATED_IMAGES is left alone
    if mode == "1":
        return np.asarray(im.convert("L"), dtype=np.float64)[:, :, None] / 255.0
    if mode in ("L", "LA", "RGB", "RGBA"):
        arr = np.asarray(im, dtype=np.float64) / 255.0
        if arr.ndim == 2:
            arr = arr[:, :, None]
        if mode == "RGBA" and rawmode == "LA;16B":
            # Pillow decodes 16-bit grey+alpha PNGs as 8-bit RGBA with R = G = B.
            arr = arr[:, :, [0, 3]]
        return arr
    if mode == "La":
        return np.asarray(im.convert("LA"), dtype=np.float64) / 255.0
    if mode in ("P", "PA"):
        target = "RGBA" if (mode == "PA" or "transparency" in im.info) else "RGB"
        return np.asarray(im.convert(target), dtype=np.float64) / 255.0
    if mode.startswith("I;16"):
        return np.asarray(im).astype(np.float64)[:, :, None] / 65535.0
    if mode == "I":
        arr = np.asarray(im).astype(np.float64)
        if arr.size and (arr.min() < 0 or arr.max() > 65535):
            raise MicropatternsError(
                f"{label} is a 32-bit integer image with values outside 0..65535: "
                "only 8- and 16-bit images are supported; convert it to a 16-bit PNG"
            )
        return arr[:, :, None] / 65535.0
    if mode == "F":
        # Float images (TIFF) carry their values as they are, like .npy files.
        return np.asarray(im).astype(np.float64)[:, :, None]
    if mode in ("RGBX", "CMYK", "YCbCr", "HSV"):
        return np.asarray(im.convert("RGB"), dtype=np.float64) / 255.0
    if mode == "RGBa":
        return np.asarray(im.convert("RGBA"), dtype=np.float64) / 255.0
    raise MicropatternsError(
        f"{label} has unsupported pixel mode {mode}: convert it to an 8- or 16-bit PNG"
    )


def read_image(path: str | os.PathLike, *, max_side: int = MAX_SIDE) -> np.ndarray:
    """Read an image or ``.npy`` file into a float64 array.

    Parameters
    ----------
    path : str or os.PathLike
        PNG (1-, 2-, 4-, 8- or 16-bit grey; grey+alpha; palette; 8-bit RGB/RGBA; 16-bit
        RGB/RGBA, which Pillow reduces to 8 bits), JPEG (grey, RGB, CMYK), BMP, GIF,
        TIFF, WebP or PPM/PGM, or a ``.npy`` file holding a 2D ``(H, W)`` or 3D
        ``(H, W, C)`` real array. Only the first frame of animated images is read; a
        PNG ``tRNS`` colour key on a grey or RGB image is ignored (no alpha added).
    max_side : int, optional
        Largest width or height accepted, in pixels. It is checked from the header,
        before any pixel data is decoded, as is Pillow's decompression-bomb limit
        (``PIL.Image.MAX_IMAGE_PIXELS``; exceeding it, even at the warning level, is
        an error).

    Returns
    -------
    numpy.ndarray
        float64 array of shape ``(H, W, C)``, C-contiguous, with ``C`` = 1 (grey),
        2 (grey, alpha), 3 (RGB) or 4 (RGBA). Image values are in ``[0, 1]``
        (code value / 255 or / 65535; palette images are expanded to RGB, or RGBA when
        they have transparency; CMYK and other colour spaces are converted to RGB).
        ``.npy`` and float-TIFF values are returned as stored (finite, unscaled).

    Raises
    ------
    MicropatternsError
        If the file is missing, a directory, unreadable, not a supported image,
        truncated or corrupt, larger than ``max_side`` or the bomb limit, or (for
        ``.npy``) of an unsupported shape or dtype, or holding NaN or inf.
    """
    p = as_path(path, "image path")
    label = path_label(path)
    with open_regular(p, "an image file", MAX_IMAGE_BYTES, label=label) as f:
        try:
            head = f.read(len(NPY_MAGIC))
            f.seek(0)
        except OSError as e:
            raise os_error(label, e) from None
        if head == NPY_MAGIC:
            return _read_npy(f, label, max_side)
        if not head:
            raise MicropatternsError(f"{label} is empty (0 bytes): it is not an image; save it again")
        return _read_pillow(f, label, max_side)


def _read_pillow(f, label: str, max_side: int) -> np.ndarray:
    """:func:`read_image` of an open image file ``f`` that is not a ``.npy``."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            try:
                im = Image.open(f, formats=_FORMATS)
            except Image.UnidentifiedImageError:
                raise MicropatternsError(
                    f"{label} is not a readable image: expected PNG, JPEG, BMP, GIF, TIFF, "
                    "WebP, PPM or .npy; check the file or convert it to PNG"
                ) from None
            except (Image.DecompressionBombError, Image.DecompressionBombWarning) as e:
                raise _bomb_message(label, e, max_side) from None
            with im:
                w, h = im.size
                if w <= 0 or h <= 0:
                    raise MicropatternsError(f"{label} is an empty {w}x{h} image: save a non-empty image")
                if w > max_side or h > max_side:
                    raise MicropatternsError(
                        f"{label} is {w}x{h}: images may be at most {max_side} pixels on a side; "
                        "downscale it first"
                    )
                limit = Image.MAX_IMAGE_PIXELS
                if limit is not None and w * h > limit:
                    raise MicropatternsError(
                        f"{label} is {w}x{h} ({w * h} pixels), over Pillow's decompression-bomb "
                        f"limit of {limit} pixels: downscale it first"
                    )
                arr = _decode(im, label)
                if im.format == "PNG":
                    rows = data_rows(f)
                    if rows is not None and rows[0] < rows[1]:
                        raise MicropatternsError(
                            f"{label} is truncated: its image data holds {rows[0]} of the {rows[1]} rows "
                            "its header declares; re-export or re-download it")
    except MicropatternsError:
        raise
    except (Image.DecompressionBombError, Image.DecompressionBombWarning) as e:
        raise _bomb_message(label, e, max_side) from None
    except MemoryError:
        raise MicropatternsError(f"{label} is too large to decode in the available memory: downscale it") from None
    except Exception as e:  # Pillow raises OSError, SyntaxError, ValueError, EOFError, zlib.error...
        reason = one_line(e) or type(e).__name__
        raise MicropatternsError(
            f"{label} is truncated or corrupt ({reason}): re-export or re-download it"
        ) from None

    if arr.ndim != 3 or arr.shape[:2] != (h, w) or not 1 <= arr.shape[2] <= 4:
        raise MicropatternsError(
            f"{label} decoded to an unexpected array of shape {arr.shape}: convert it to an 8-bit PNG"
        )
    if not np.isfinite(arr).all():
        raise MicropatternsError(f"{label} contains NaN or inf values: replace them and save it again")
    return np.ascontiguousarray(arr, dtype=np.float64)


# --------------------------------------------------------------------------- channels


def real_array(arr: object, name: str) -> np.ndarray:
    """``np.asarray(arr)`` restricted to bool / integer / float dtypes."""
    try:
        a = np.asarray(arr)
    except Exception as e:
        raise MicropatternsError(
            f"{name} is not an array ({one_line(e) or type(e).__name__}): pass a numeric numpy array"
        ) from None
    if a.dtype.kind not in "biuf" or a.dtype.fields is not None:
        raise MicropatternsError(
            f"{name} has dtype {a.dtype}: it must hold real numbers (bool, int or float); "
            "convert it with .astype(float)"
        )
    return a


def to_grey(img: np.ndarray, channel: str = "luma", *, name: str = "image") -> np.ndarray:
    """Reduce an image to one grey channel.

    Parameters
    ----------
    img : array_like
        ``(H, W)`` grey image, or ``(H, W, C)`` with C = 1 (grey), 2 (grey, alpha),
        3 (RGB) or 4 (RGBA), of a bool, integer or float dtype.
    channel : {"luma", "r", "g", "b", "a"}
        ``"luma"``: Rec. 709 weighted sum ``0.2126 R + 0.7152 G + 0.0722 B`` of the
        stored values (no linearisation), clipped per pixel to the range of that pixel's
        three values, so grey pixels come back exactly. ``"r"``, ``"g"``, ``"b"``: one
        colour channel. ``"a"``: the alpha channel (an error if there is none). On a
        grey or grey+alpha image, every channel but ``"a"`` is the grey value.
    name : str, optional
        How to call the image in error messages (usually its file name).

    Returns
    -------
    numpy.ndarray
        float64 array of shape ``(H, W)`` (a new array, values in the input's units).

    Raises
    ------
    MicropatternsError
        Unknown channel, unsupported shape or dtype, empty image, or ``"a"`` asked of an
        image without alpha.
    """
    if not isinstance(channel, str) or channel.lower() not in CHANNELS:
        raise MicropatternsError(
            f"unknown channel {channel!r} for {name}: choose one of {', '.join(CHANNELS)}"
        )
    channel = channel.lower()
    a = real_array(img, name)
    if a.ndim == 2:
        a = a[:, :, None]
    if a.ndim != 3 or not 1 <= a.shape[2] <= 4:
        raise MicropatternsError(
            f"{name} has shape {a.shape}: an image must be (H, W) or (H, W, C) with C = 1 to 4; "
            "pass one image at a time"
        )
    if a.shape[0] == 0 or a.shape[1] == 0:
        raise MicropatternsError(f"{name} is empty ({shape_text(a.shape)}): pass a non-empty image")
    c = a.shape[2]
    has_alpha = c in (2, 4)
    if channel == "a":
        if not has_alpha:
            kind = "grey" if c == 1 else "RGB"
            raise MicropatternsError(
                f"{name} is a {kind} image without alpha: choose channel luma, r, g or b"
            )
        return a[:, :, -1].astype(np.float64)
    if c <= 2:
        return a[:, :, 0].astype(np.float64)
    if channel != "luma":
        return a[:, :, "rgb".index(channel)].astype(np.float64)
    with np.errstate(all="ignore"):
        rgb = a[:, :, :3].astype(np.float64)
        wr, wg, wb = LUMA_WEIGHTS
        luma = wr * rgb[:, :, 0] + wg * rgb[:, :, 1] + wb * rgb[:, :, 2]
        np.clip(luma, rgb.min(axis=2), rgb.max(axis=2), out=luma)
    return luma


def read_colormap_image(path: str | os.PathLike, *, max_side: int = MAX_SIDE) -> np.ndarray:
    """Read a colour-map image as sRGB-encoded RGB, bottom row first.

    The colour map is indexed by two noise values: noise 1 along columns (left =
    low), noise 2 along rows from the image's bottom (low) to its top (high). The
    returned array is flipped vertically so that ``out[0]`` is the image's bottom
    row, matching the authors' WebGL upload with ``UNPACK_FLIP_Y_WEBGL``. So
    ``out[j, i]`` is the colour for noise 1 = ``i / (W - 1)``, noise 2 = ``j / (H - 1)``.

    Parameters
    ----------
    path : str or os.PathLike
        Any image :func:`read_image` accepts, of any size from 1x1 to
        ``max_side`` x ``max_side`` (a 1-pixel-high or -wide image is a 1D map); a
        ``.npy`` file must hold values in ``[0, 1]``.
    max_side : int, optional
        Largest width or height accepted, in pixels.

    Returns
    -------
    numpy.ndarray
        float64 ``(H, W, 3)`` sRGB-encoded values in ``[0, 1]``, C-contiguous; alpha
        dropped, grey expanded to three equal channels.
    """
    label = path_label(path)
    img = read_image(path, max_side=max_side)
    c = img.shape[2]
    rgb = img[:, :, :3] if c >= 3 else np.repeat(img[:, :, :1], 3, axis=2)
    if rgb.min() < 0.0 or rgb.max() > 1.0:
        raise MicropatternsError(
            f"{label} has colour values outside [0, 1] ({rgb.min():.6g} to {rgb.max():.6g}): "
            "a colour map must hold sRGB values in [0, 1]; rescale it"
        )
    return np.ascontiguousarray(rgb[::-1], dtype=np.float64)
