"""How many rows a PNG's compressed data really holds: Pillow fills the rows of a zlib stream
that ends early with zeros, without an error, so a PNG whose header says 256² but whose data
holds 16 rows would load as a mostly black image. Reading the IDAT chunks again costs one
decompression of at most the declared size."""

from __future__ import annotations

import struct
import zlib

_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_PIECE = 1 << 24
_CHANNELS = {0: 1, 2: 3, 3: 1, 4: 2, 6: 4}
# Adam7: (x start, y start, x step, y step) of the seven passes.
_ADAM7 = ((0, 0, 8, 8), (4, 0, 8, 8), (0, 4, 4, 8), (2, 0, 4, 4), (0, 2, 2, 4), (1, 0, 2, 2), (0, 1, 1, 2))


def _row_bytes(width: int, channels: int, depth: int) -> int:
    return (width * channels * depth + 7) // 8


def expected_bytes(width: int, height: int, depth: int, colour_type: int, interlace: int) -> int:
    """The decompressed size of the image data: every row, each with its filter byte."""
    channels = _CHANNELS[colour_type]
    if not interlace:
        return height * (1 + _row_bytes(width, channels, depth))
    total = 0
    for x0, y0, dx, dy in _ADAM7:
        pw, ph = (width - x0 + dx - 1) // dx, (height - y0 + dy - 1) // dy
        if pw > 0 and ph > 0:
            total += ph * (1 + _row_bytes(pw, channels, depth))
    return total


def png_size(head: bytes) -> tuple[int, int] | None:
    """``(width, height)`` from a PNG's first 24 bytes (the IHDR chunk comes first), or None
    when ``head`` is not a PNG's. Read here rather than by Pillow, which refuses to give the
    size of an image past its decompression-bomb limit."""
    if head[:8] != _SIGNATURE or head[12:16] != b"IHDR" or len(head) < 24:
        return None
    return struct.unpack(">II", head[16:24])


def data_rows(f) -> tuple[int, int] | None:
    """``(rows held, rows declared)`` of the PNG file ``f`` (binary, seekable), or None when it
    is not a well-formed PNG to judge (Pillow's own errors then apply). For an interlaced image
    the rows are those of the full image that the data covers in proportion."""
    f.seek(0)
    if f.read(8) != _SIGNATURE:
        return None
    z = zlib.decompressobj()
    got, need, h = 0, None, 0
    while True:
        head = f.read(8)
        if len(head) < 8:
            break
        length, kind = struct.unpack(">I4s", head)
        if kind == b"IHDR":
            ihdr = f.read(length)
            if len(ihdr) != 13:
                return None
            w, h, depth, colour_type, _, _, interlace = struct.unpack(">IIBBBBB", ihdr)
            if colour_type not in _CHANNELS:
                return None
            need = expected_bytes(w, h, depth, colour_type, interlace)
            f.seek(4, 1)
            continue
        if kind == b"IDAT" and need is not None:
            data = f.read(length)
            try:
                # Inflate in pieces of at most 16 MiB, never past the declared size (+1 to see
                # an overlong stream): memory stays bounded whatever the chunk expands to.
                while data and got <= need:
                    got += len(z.decompress(data, min(_PIECE, need + 1 - got)))
                    data = z.unconsumed_tail
            except zlib.error:
                return None
            f.seek(4, 1)
            if got > need:
                break
            continue
        if kind == b"IEND":
            break
        f.seek(length + 4, 1)
    if need is None:
        return None
    return min(h, (got * h) // need if need else h), h
