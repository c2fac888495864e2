"""Answers streamed from files (a bake's files, its zip): in pieces, against a deadline.

Read whole into memory, 32 slow downloads of a 25.8 MB zip took the server to 1.42 GB; a
file here costs a 64 KB buffer whatever its size. A reader must take the answer at
:data:`MIN_SEND_RATE` on average (a browser on the same machine takes hundreds of MB/s), so
a client reading a byte at a time cannot hold a worker for hours: past the deadline the
connection is dropped.
"""

from __future__ import annotations

import contextlib
import io
import os
import time
from http import HTTPStatus

from .cache import ViewerError

#: Zip downloads at once: each holds its worker while its client reads; more are answered
#: 503, and the page's own requests keep their workers.
MAX_DOWNLOADS = 4
#: Bytes a second an answer's reader takes at least on average, after the socket timeout's grace.
MIN_SEND_RATE = 1 << 20
_CHUNK = 1 << 16


def send_file(handler, path, ctype: str, *, cache: bool = False, attachment: str | None = None) -> None:
    """Answer 200 with the file at ``path`` (``handler``: the server's request handler).

    The file is opened before the status line is sent: an entry evicted since it was looked
    up is a clean 404 (:class:`ViewerError`), and once open it is read to its end even if
    it is evicted meanwhile (the open file outlives its name). A reader slower than
    :data:`MIN_SEND_RATE` raises ``TimeoutError`` (the connection is dropped)."""
    send_files(handler, [path], ctype, cache=cache, attachment=attachment)


def send_files(handler, paths, ctype: str, *, cache: bool = False, attachment: str | None = None) -> None:
    """:func:`send_file` of the files at ``paths``, one after the other in one answer (a
    pattern's texels: the page reads them in one request, not one each); every file is
    opened before the status line. A ``bytes`` item is sent as it is (a live bake's file,
    :mod:`micropatterns.viewer.live`)."""
    with contextlib.ExitStack() as stack:
        try:
            files = [stack.enter_context(io.BytesIO(p) if isinstance(p, bytes) else open(p, "rb")) for p in paths]
        except OSError:
            raise ViewerError("not found: the pattern is not in the cache any more; load it again",
                              HTTPStatus.NOT_FOUND) from None
        size = sum(len(p) if isinstance(p, bytes) else os.fstat(f.fileno()).st_size for p, f in zip(paths, files))
        handler.start_answer(200, ctype, size, cache=cache, attachment=attachment)
        if handler.command == "HEAD":
            return
        sock = handler.connection
        timeout = sock.gettimeout() or 10.0
        deadline = time.monotonic() + timeout + size / MIN_SEND_RATE
        try:
            for f in files:
                while piece := f.read(_CHUNK):
                    left = deadline - time.monotonic()
                    if left <= 0:
                        raise TimeoutError("the client takes the answer too slowly")
                    sock.settimeout(min(timeout, left))
                    sock.sendall(piece)
        finally:
            sock.settimeout(timeout)
