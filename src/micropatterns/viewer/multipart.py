"""An upload's multipart/form-data body, streamed from the socket into files.

Parsing the whole body in memory (the stdlib's ``email`` parser) held it two or three times
over per upload; here each part goes to its own file in a staging folder of the cache as it
arrives, so an upload costs a 64 KB buffer, whatever its size. What is bounded, and refused
in one line (:class:`~micropatterns.viewer.cache.ViewerError`, status 400 unless noted):

* the parts (at most ``max_parts``, counted as their headers arrive: the form sends three);
* a part's header block (:data:`MAX_PART_HEADER` bytes); a part that is itself multipart
  (nesting); a ``Content-Transfer-Encoding`` other than binary (browsers send none);
* a field given twice; a body that ends before its closing boundary, or is not
  multipart/form-data at all (415);
* the body's bytes (its Content-Length, checked by the caller) and its time (``deadline``).
"""

from __future__ import annotations

import time
from email.parser import BytesHeaderParser
from email.policy import HTTP as _HTTP_POLICY
from http import HTTPStatus
from pathlib import Path

from .cache import ViewerError

#: Bytes of one part's header block at most.
MAX_PART_HEADER = 8192
_CHUNK = 1 << 16


def boundary_of(content_type: str) -> bytes:
    """The delimiter ``--BOUNDARY`` of a multipart/form-data Content-Type."""
    if not content_type.lower().startswith("multipart/form-data") or "boundary=" not in content_type:
        raise ViewerError("an upload must be multipart/form-data", HTTPStatus.UNSUPPORTED_MEDIA_TYPE)
    boundary = content_type.split("boundary=", 1)[1].split(";", 1)[0].strip().strip('"')
    if not boundary or len(boundary) > 70:     # RFC 2046: 1 to 70 characters
        raise ViewerError("the upload's multipart boundary is empty or longer than 70 characters")
    return b"--" + boundary.encode("latin-1", "replace")


class Body:
    """A request body of ``length`` bytes from ``rfile``, in pieces of at most 64 KB, against
    one ``deadline`` for the whole of it (the socket's timeout bounds each read).

    :meth:`read` returns the next piece, ``b""`` once all is read; it raises ``TimeoutError``
    past the deadline and :class:`ViewerError` if the body ends short."""

    def __init__(self, rfile, length: int, deadline: float):
        self.rfile, self.length, self.left, self.deadline = rfile, length, length, deadline

    def read(self) -> bytes:
        if self.left <= 0:
            return b""
        if time.monotonic() > self.deadline:
            raise TimeoutError
        piece = self.rfile.read(min(_CHUNK, self.left))
        if not piece:
            raise ViewerError(f"the body ended after {self.length - self.left:,} of its {self.length:,} bytes")
        self.left -= len(piece)
        return piece


def _part_header(block: bytes) -> tuple[str | None, str | None]:
    """(field name, file name) of a part's header block."""
    msg = BytesHeaderParser(policy=_HTTP_POLICY).parsebytes(block + b"\r\n\r\n")
    if msg.get_content_maintype() == "multipart":
        raise ViewerError("an upload part is itself multipart: send one file per field")
    cte = (msg.get("Content-Transfer-Encoding") or "binary").strip().lower()
    if cte not in ("binary", "8bit", "7bit"):
        raise ViewerError(f"an upload part has Content-Transfer-Encoding {cte}: send the file as it is")
    return msg.get_param("name", header="content-disposition"), msg.get_filename()


def receive(rfile, content_type: str, length: int, stage: Path, *, deadline: float,
            max_parts: int) -> dict:
    """Stream a multipart/form-data body into ``stage``.

    Parameters
    ----------
    rfile : file-like
        The request's input, positioned at the body.
    content_type : str
        The request's Content-Type (with its boundary).
    length : int
        The body's Content-Length (already bounded by the caller).
    stage : pathlib.Path
        An empty folder of the cache; part ``i`` is written to ``stage / f"part{i}"``.
    deadline : float
        ``time.monotonic()`` by which the whole body must have arrived.
    max_parts : int

    Returns
    -------
    dict
        ``{field: (file name or field, path)}`` of the named parts, in body order.

    Raises
    ------
    ViewerError
        One line, see the module docstring; ``TimeoutError`` / ``OSError`` from the socket
        pass through (the caller answers 408).
    """
    delim = boundary_of(content_type)
    body = Body(rfile, length, deadline)
    buf = bytearray()
    out: dict = {}
    count = 0

    def more() -> bool:
        piece = body.read()
        buf.extend(piece)
        return bool(piece)

    # The preamble, up to the first delimiter (at the start or after a line break).
    while True:
        i = buf.find(delim)
        if i == 0 or (i > 0 and buf[i - 2:i] == b"\r\n"):
            del buf[:i + len(delim)]
            break
        if i < 0 and len(buf) > len(delim):
            del buf[:len(buf) - len(delim)]
        if not more():
            raise ViewerError("the upload is not a readable multipart/form-data body")
    marker = b"\r\n" + delim
    while True:
        while len(buf) < 2 and more():
            pass
        if buf[:2] == b"--":
            # The closing delimiter. The epilogue is read and ignored: left in the socket, a
            # kept-alive connection would take it for its next request.
            while body.read():
                pass
            return out
        if buf[:2] != b"\r\n":
            raise ViewerError("the upload's multipart body is malformed after a boundary")
        del buf[:2]
        count += 1
        if count > max_parts:
            raise ViewerError(f"the upload has more than {max_parts} parts (the form sends noise1, "
                              "noise2 and colormap)")
        while (end := buf.find(b"\r\n\r\n")) < 0:
            if len(buf) > MAX_PART_HEADER or not more():
                raise ViewerError("an upload part's headers are too long or never end")
        if end > MAX_PART_HEADER:
            raise ViewerError("an upload part's headers are too long")
        field, filename = _part_header(bytes(buf[:end]))
        del buf[:end + 4]
        if field is not None and field in out:
            raise ViewerError(f"upload field {field!r} is given twice")
        path = stage / f"part{count}"
        with open(path, "wb") as f:
            while (j := buf.find(marker)) < 0:
                keep = len(marker) - 1       # a marker may straddle two reads
                if len(buf) > keep:
                    f.write(buf[:len(buf) - keep])
                    del buf[:len(buf) - keep]
                if not more():
                    raise ViewerError("the upload ended inside a part: its closing boundary is missing")
            f.write(buf[:j])
            del buf[:j + len(marker)]
        if field:
            out[field] = (filename or field, path)
        else:
            path.unlink()
