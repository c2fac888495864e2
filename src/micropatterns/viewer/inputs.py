"""An upload's files, judged from their first bytes and their header before anything is
decoded: their kind (PNG or JPEG), their pixels against :data:`MAX_UPLOAD_PIXELS` (priced),
their digest (the cache's key) and a plain name for messages."""

from __future__ import annotations

import hashlib
import io
import os
import re
import warnings
from http import HTTPStatus
from pathlib import Path

from PIL import Image

from ..io.budget import estimated_peak_bytes, header_size
from ..io.pngdata import png_size
from .errors import ViewerError

#: Most pixels of one uploaded image, read from its header before it is decoded: a bake of a
#: 2048² pair holds ~40 MB; an 84 KB PNG of 8192² would take 1.4 GB of cache and 7.8 GB to bake.
MAX_UPLOAD_PIXELS = 2048 * 2048
#: A file name the cache serves or writes (an input picture, a bake file).
NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,127}$")
_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
_JPEG_MAGIC = b"\xff\xd8\xff"


def image_kind(data: bytes) -> str | None:
    """``"png"`` or ``"jpeg"`` from the file signature, else None."""
    if data.startswith(_PNG_MAGIC):
        return "png"
    if data.startswith(_JPEG_MAGIC):
        return "jpeg"
    return None


def head(data, n: int = 16) -> bytes:
    """The first ``n`` bytes of an upload part: bytes, or a file the server streamed it to."""
    if isinstance(data, Path):
        with open(data, "rb") as f:
            return f.read(n)
    return bytes(data[:n])


def size_of(data) -> int:
    return data.stat().st_size if isinstance(data, Path) else len(data)


def digest(prefix: bytes, data) -> bytes:
    """SHA-256 of ``prefix`` + the part's content, read in pieces from a file."""
    h = hashlib.sha256(prefix)
    if isinstance(data, Path):
        with open(data, "rb") as f:
            for piece in iter(lambda: f.read(1 << 20), b""):
                h.update(piece)
    else:
        h.update(data)
    return h.digest()


#: What :func:`_pixels` says of an image whose header is past Pillow's bomb limit, size untold.
_PAST_BOMB = (-1, -1)


def _pixels(data) -> tuple[int, int] | None:
    """(width, height) from an upload's header, nothing decoded: the CLI's reader
    (:func:`micropatterns.io.budget.header_size`) for a file, the PNG header itself for bytes
    (Pillow gives no size past its bomb limit: a 60000² PNG was "cannot be decoded");
    :data:`_PAST_BOMB` for another format past that limit; None when it cannot be read."""
    if isinstance(data, Path):
        size = header_size(data)
    else:
        size = png_size(bytes(data[:24]))
    if size is not None:
        return size
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")     # a bomb warning: the size below says it
            with Image.open(data if isinstance(data, Path) else io.BytesIO(data)) as im:
                return im.size
    except Image.DecompressionBombError:
        return _PAST_BOMB
    except Exception:   # not decodable: the loader says why, in its own words
        return None


def check_pixels(data, name: str, role: str, *, cost=None) -> None:
    """Refuse an image of more than :data:`MAX_UPLOAD_PIXELS` from its header, undecoded, with
    what it would cost: ``cost(pixels)`` bytes (default: building a pattern of it, the CLI's
    estimate :func:`micropatterns.io.budget.estimated_peak_bytes`)."""
    wh = _pixels(data)
    if wh is None:
        return
    side = int(MAX_UPLOAD_PIXELS ** 0.5)
    if wh == _PAST_BOMB:
        what = f"past Pillow's decompression-bomb limit of {Image.MAX_IMAGE_PIXELS:,} pixels"
    elif wh[0] * wh[1] > MAX_UPLOAD_PIXELS:
        w, h = wh
        need = (cost or (lambda n: estimated_peak_bytes([n])))(w * h)
        what = f"{w}x{h} ({w * h:,} pixels; about {need / 1e9:.1f} GB to read)"
    else:
        return
    raise ViewerError(f"{name} ({role}) is {what}: the viewer takes images of at most {side}x{side} pixels; "
                      "resize it, or bake it with micropatterns bake and view the bake",
                      HTTPStatus.REQUEST_ENTITY_TOO_LARGE)


def safe_name(name: str, role: str) -> str:
    """A plain file name for an uploaded file (for messages and the staging folder)."""
    base = re.sub(r"[^A-Za-z0-9_.-]", "_", os.path.basename(str(name or "").replace("\\", "/")))[:100]
    base = base.lstrip(".") or role
    return base if NAME.match(base) else role
