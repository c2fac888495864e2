"""Connections waiting for a request: held by one thread and a selector, not a thread each.

A thread per connection let 2,000 half-sent requests hold 2,000 threads, and a cap on
connections let 32 silent sockets lock the page out. Here a connection gets a worker thread
only once its whole request has arrived: its header block and, when it has a small body
(at most ``max_body`` bytes: a design, a preset's name), the body too; 32 designs trickling
one byte every 5 s held all 32 workers and the page answered 503. Until then it is a socket
and a buffer in :class:`Gate`:

* at most :data:`MAX_PENDING` wait at once; one more drops the one that has waited longest
  (a slow client loses its place, a new page request never waits behind it);
* each has :data:`HEADER_TIMEOUT` seconds, from its connection or from its previous answer
  (keep-alive), to send a whole header block of at most :data:`MAX_HEADER_BYTES`, then
  ``body_timeout`` seconds for a small body (past it: 408 and close);
* a request line that is not ``METHOD TARGET HTTP/1.x`` is answered at once, without a
  worker (:func:`start_problem`): 400 for HTTP/0.9, a TLS hello or any other bytes, 505
  for another HTTP version (40 ``GET /`` lines without a version held 40 workers for 10 s);
* a kept-alive connection goes back here between requests, with any bytes already read
  (:meth:`Prefixed.leftover`), so an idle browser holds no thread either.

The worker side (bounded by :data:`micropatterns.viewer.server.MAX_CONNECTIONS`) reads the
rest through :class:`Prefixed`, which serves the bytes the gate read before the socket's.
"""

from __future__ import annotations

import collections
import contextlib
import re
import selectors
import socket
import threading
import time

#: Sockets waiting for a header block at once; one more drops the longest waiting.
MAX_PENDING = 256
#: Seconds a connection has to send a whole header block (from its connection, or from its
#: previous answer on a kept-alive connection).
HEADER_TIMEOUT = 10.0
#: Bytes of a request line and headers at most (the stdlib's own line limit is 64 KB).
MAX_HEADER_BYTES = 65536

_TOO_LARGE = (b"HTTP/1.1 431 Request Header Fields Too Large\r\nContent-Length: 0\r\n"
              b"Connection: close\r\n\r\n")
_TOKEN = rb"[!#$%&'*+.^_`|~0-9A-Za-z-]"
#: A request line: a method token, a target of printable ASCII, HTTP/digit.digit.
_REQUEST_LINE = re.compile(_TOKEN + rb"+ [\x21-\x7e]+ HTTP/([0-9])\.[0-9]\r?\n")
#: The same with any bytes in the target (refused with its own message: percent-encode).
_RAW_TARGET = re.compile(_TOKEN + rb"+ [^ \r\n]+ HTTP/[0-9]\.[0-9]\r?\n")
#: What may start a request line before its end has arrived: a method token (a TLS hello
#: starts with 0x16), then anything up to the line's end.
_LINE_PREFIX = re.compile(_TOKEN + rb"*(?: [^\n]*)?")
_CONTENT_LENGTH = re.compile(rb"(?im)^content-length[ \t]*:[ \t]*([0-9]{1,12})[ \t]*\r?$")


def answer(status: int, reason: str, message: str) -> bytes:
    """A whole JSON error answer that closes the connection (the server's ``{"error"}`` form)."""
    body = ('{"error": "%s"}' % message).encode("ascii")
    return (f"HTTP/1.1 {status} {reason}\r\nContent-Type: application/json\r\nContent-Length: {len(body)}\r\n"
            "Connection: close\r\n\r\n").encode("ascii") + body


_NOT_HTTP = answer(400, "Bad Request", "not an HTTP/1.x request: send METHOD PATH HTTP/1.1 and headers")
_NOT_ASCII = answer(400, "Bad Request", "the request path holds bytes that are not printable ASCII: "
                                         "percent-encode them (encodeURIComponent)")
_VERSION = answer(505, "HTTP Version Not Supported", "this server speaks HTTP/1.0 and HTTP/1.1 only")
_BODY_LATE = answer(408, "Request Timeout", "the request body did not arrive in time")


def start_problem(data: bytes) -> bytes | None:
    """The answer to send at once when ``data`` cannot start an HTTP/1.x request (its
    request line so far), else None (it can, or its line has not ended yet)."""
    line, nl, _ = data.partition(b"\n")
    if not nl:
        return None if _LINE_PREFIX.fullmatch(line) else _NOT_HTTP
    m = _REQUEST_LINE.fullmatch(line + nl)
    if m is None:
        return _NOT_ASCII if _RAW_TARGET.fullmatch(line + nl) else _NOT_HTTP
    return _VERSION if m.group(1) != b"1" else None


def head_end(data: bytes) -> int:
    """Where the header block of ``data`` ends (after its blank line), or -1."""
    ends = [i + len(sep) for sep in (b"\r\n\r\n", b"\n\n") if (i := data.find(sep)) >= 0]
    return min(ends) if ends else -1


def body_length(head: bytes, limit: int) -> int:
    """Bytes of body the gate waits for after ``head``: its one plain Content-Length when it
    is at most ``limit``; else 0 (none, too large for the gate, or framing the handler
    refuses: it answers, the gate does not wait)."""
    lengths = _CONTENT_LENGTH.findall(head)
    if len(lengths) != 1 or re.search(rb"(?im)^transfer-encoding[ \t]*:", head):
        return 0
    n = int(lengths[0])
    return n if n <= limit else 0


def drop(sock: socket.socket, answer: bytes = b"") -> None:
    """Best-effort ``answer``, then close ``sock``."""
    with contextlib.suppress(OSError):
        if answer:
            sock.setblocking(False)
            sock.send(answer)
        sock.shutdown(socket.SHUT_WR)
    with contextlib.suppress(OSError):
        sock.close()


class Conn:
    """What a worker gets from the gate: the socket, the bytes read so far; and what it gives
    back: whether the connection is kept alive, with the bytes read past its request."""

    def __init__(self, sock, data: bytes):
        self.sock, self.data = sock, data
        self.keep, self.leftover = False, b""


class Prefixed:
    """The request's input: the bytes the gate read, then the socket's (the handler's ``rfile``).

    :meth:`read` returns what is buffered or what one ``recv`` brings (at most ``n`` bytes;
    its callers loop), so that a body trickling one byte a second meets its deadline: a read
    that waited for all of ``n`` read a 75-byte body to its end in 75 s, past a 60 s bound.

    Parameters
    ----------
    sock : socket.socket
        In blocking mode with a timeout (each ``recv`` raises ``TimeoutError`` past it).
    data : bytes
        What was read from ``sock`` already.

    Attributes
    ----------
    deadline : float or None
        ``time.monotonic()`` past which a read raises ``TimeoutError`` (the body's bound;
        each ``recv`` waits at most until then).
    """

    def __init__(self, sock: socket.socket, data: bytes):
        self._sock = sock
        self._timeout = sock.gettimeout()
        self._buf = bytearray(data)
        self.closed = False
        self.deadline: float | None = None

    def _fill(self) -> bool:
        if self.deadline is None:
            piece = self._sock.recv(1 << 16)
        else:
            left = self.deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("the request body is past its deadline")
            self._sock.settimeout(left if self._timeout is None else min(self._timeout, left))
            try:
                piece = self._sock.recv(1 << 16)
            finally:
                self._sock.settimeout(self._timeout)
        self._buf += piece
        return bool(piece)

    def _take(self, n: int) -> bytes:
        out = bytes(self._buf[:n])
        del self._buf[:n]
        return out

    def readline(self, limit: int = -1) -> bytes:
        while True:
            i = self._buf.find(b"\n")
            if i >= 0:
                return self._take(i + 1 if limit < 0 else min(i + 1, limit))
            if 0 <= limit <= len(self._buf) or not self._fill():
                return self._take(len(self._buf) if limit < 0 else limit)

    def read(self, n: int = -1) -> bytes:
        if n < 0:
            while self._fill():
                pass
            return self._take(len(self._buf))
        if not self._buf and n > 0:
            self._fill()
        return self._take(n)

    def leftover(self) -> bytes:
        """Bytes read past this request (the next one, pipelined)."""
        return self._take(len(self._buf))

    def close(self) -> None:
        self.closed = True


class _Waiting:
    """A connection in the gate: its bytes so far, its deadline, and the bytes its request
    needs in all once its head is in (-1 until then)."""

    __slots__ = ("buf", "deadline", "address", "need")

    def __init__(self, data: bytes, deadline: float, address):
        self.buf, self.deadline, self.address, self.need = bytearray(data), deadline, address, -1


class Gate:
    """The thread that holds connections until their request is in (the header block, and
    a body of at most ``max_body`` bytes), then ``dispatch``-es them as
    ``dispatch(sock, address, data)`` (``sock`` back in blocking mode).

    Parameters
    ----------
    dispatch : callable
        Called on the gate's thread; must not block (start a worker or refuse).
    max_body : int
        Largest body the gate reads itself; a larger one is the worker's to read (an upload,
        streamed to files under its own bound), or to refuse.
    body_timeout : float
        Seconds a small body has, from the end of its header block.
    """

    def __init__(self, dispatch, *, max_body: int = 0, body_timeout: float = HEADER_TIMEOUT):
        self._dispatch = dispatch
        self._max_body, self._body_timeout = int(max_body), float(body_timeout)
        self._sel = selectors.DefaultSelector()
        self._new: collections.deque = collections.deque()
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)
        self._sel.register(self._wake_r, selectors.EVENT_READ)
        # Insertion order is waiting order: the first is the one to drop.
        self._pending: dict[socket.socket, _Waiting] = {}
        self._closed = False
        self._thread = threading.Thread(target=self._run, name="micropatterns-view-gate", daemon=True)
        self._thread.start()

    def admit(self, sock: socket.socket, address, data: bytes = b"") -> None:
        """Hand ``sock`` to the gate (any thread): a new connection, or a kept-alive one with
        the bytes already read past its last request."""
        self._new.append((sock, address, bytes(data)))
        with contextlib.suppress(OSError):
            self._wake_w.send(b"\0")

    @property
    def waiting(self) -> int:
        return len(self._pending)

    def close(self) -> None:
        self._closed = True
        with contextlib.suppress(OSError):
            self._wake_w.send(b"\0")
        self._thread.join(timeout=5)
        for sock in list(self._pending):
            drop(sock)
        self._pending.clear()
        while self._new:
            drop(self._new.popleft()[0])
        self._sel.close()
        self._wake_r.close()
        self._wake_w.close()

    # ------------------------------------------------------------------ the loop
    def _run(self) -> None:
        while not self._closed:
            for key, _ in self._sel.select(timeout=0.25):
                if key.fileobj is self._wake_r:
                    with contextlib.suppress(OSError):
                        self._wake_r.recv(4096)
                else:
                    self._read(key.fileobj)
            while self._new:
                self._enter(*self._new.popleft())
            now = time.monotonic()
            for sock, w in list(self._pending.items()):
                if now > w.deadline:
                    self._forget(sock)
                    drop(sock, _BODY_LATE if w.need >= 0 else b"")

    def _enter(self, sock, address, data: bytes) -> None:
        w = _Waiting(data, time.monotonic() + HEADER_TIMEOUT, address)
        if self._done(w):
            return self._finish(sock, w)
        while len(self._pending) >= MAX_PENDING:
            oldest = next(iter(self._pending))
            self._forget(oldest)
            drop(oldest)
        try:
            sock.setblocking(False)
            self._sel.register(sock, selectors.EVENT_READ)
        except (OSError, ValueError):
            return drop(sock)
        self._pending[sock] = w

    def _read(self, sock) -> None:
        w = self._pending[sock]
        try:
            piece = sock.recv(1 << 16)
        except BlockingIOError:
            return
        except OSError:
            piece = b""
        if not piece:
            self._forget(sock)
            return drop(sock)
        w.buf += piece
        if self._done(w):
            self._forget(sock)
            self._finish(sock, w)

    def _done(self, w: _Waiting) -> bool:
        """Whether ``w`` is done with the gate: its request is in, or it is to be answered at
        once (:attr:`_Waiting.need` is then -2: not HTTP/1.x, or a head too large)."""
        if w.need < 0:
            end = head_end(w.buf)
            refused = start_problem(bytes(w.buf[:MAX_HEADER_BYTES])) is not None
            if refused or (end < 0 and len(w.buf) > MAX_HEADER_BYTES):
                w.need = -2
                return True
            if end < 0:
                return False
            w.need = end + body_length(bytes(w.buf[:end]), self._max_body)
            w.deadline = time.monotonic() + self._body_timeout
        return len(w.buf) >= w.need

    def _finish(self, sock, w: _Waiting) -> None:
        """Hand a whole request over, or answer one that is refused (out of the gate's books)."""
        if w.need == -2:
            return drop(sock, start_problem(bytes(w.buf[:MAX_HEADER_BYTES])) or _TOO_LARGE)
        self._hand_over(sock, w.address, bytes(w.buf))

    def _forget(self, sock) -> None:
        self._pending.pop(sock, None)
        with contextlib.suppress(KeyError, ValueError, OSError):
            self._sel.unregister(sock)

    def _hand_over(self, sock, address, data: bytes) -> None:
        try:
            sock.setblocking(True)
            self._dispatch(sock, address, data)
        except OSError:
            drop(sock)
