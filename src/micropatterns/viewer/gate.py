"""Connections waiting for a request: held by one thread and a selector, not a thread each.

A thread per connection let 2,000 half-sent requests hold 2,000 threads, and a cap on
connections let 32 silent sockets lock the page out. Here a connection gets a worker thread
only once its whole header block has arrived; until then it is a socket and a buffer in
:class:`Gate`:

* at most :data:`MAX_PENDING` wait at once; one more drops the one that has waited longest
  (a slow client loses its place, a new page request never waits behind it);
* each has :data:`HEADER_TIMEOUT` seconds, from its connection or from its previous answer
  (keep-alive), to send a whole header block of at most :data:`MAX_HEADER_BYTES`;
* a kept-alive connection goes back here between requests, with any bytes already read
  (:meth:`Prefixed.leftover`), so an idle browser holds no thread either.

The worker side (bounded by :data:`micropatterns.viewer.server.MAX_CONNECTIONS`) reads the
rest through :class:`Prefixed`, which serves the bytes the gate read before the socket's.
"""

from __future__ import annotations

import collections
import contextlib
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


def header_complete(data: bytes) -> bool:
    """A whole request head: a blank line after the headers, or a request line without an
    HTTP version (HTTP/0.9, which the handler refuses at once rather than wait for headers)."""
    if b"\r\n\r\n" in data or b"\n\n" in data:
        return True
    line, nl, _ = data.partition(b"\n")
    return bool(nl) and len(line.split()) < 3


def drop(sock: socket.socket, answer: bytes = b"") -> None:
    """Best-effort ``answer``, then close ``sock``."""
    with contextlib.suppress(OSError):
        if answer:
            sock.setblocking(False)
            sock.send(answer)
        sock.shutdown(socket.SHUT_WR)
    with contextlib.suppress(OSError):
        sock.close()


class Prefixed:
    """The request's input: the bytes the gate read, then the socket's (the handler's ``rfile``).

    Parameters
    ----------
    sock : socket.socket
        In blocking mode with a timeout (each ``recv`` raises ``TimeoutError`` past it).
    data : bytes
        What was read from ``sock`` already.
    """

    def __init__(self, sock: socket.socket, data: bytes):
        self._sock = sock
        self._buf = bytearray(data)
        self.closed = False

    def _fill(self) -> bool:
        piece = self._sock.recv(1 << 16)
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
        while len(self._buf) < n and self._fill():
            pass
        return self._take(n)

    def leftover(self) -> bytes:
        """Bytes read past this request (the next one, pipelined)."""
        return self._take(len(self._buf))

    def close(self) -> None:
        self.closed = True


class Gate:
    """The thread that holds connections until their header block is in, then ``dispatch``-es
    them as ``dispatch(sock, address, data)`` (``sock`` back in blocking mode).

    Parameters
    ----------
    dispatch : callable
        Called on the gate's thread; must not block (start a worker or refuse).
    """

    def __init__(self, dispatch):
        self._dispatch = dispatch
        self._sel = selectors.DefaultSelector()
        self._new: collections.deque = collections.deque()
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)
        self._sel.register(self._wake_r, selectors.EVENT_READ)
        # Insertion order is waiting order: the first is the one to drop.
        self._pending: dict[socket.socket, tuple[bytearray, float, object]] = {}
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
            for sock, (_, deadline, _) in list(self._pending.items()):
                if now > deadline:
                    self._forget(sock)
                    drop(sock)

    def _enter(self, sock, address, data: bytes) -> None:
        if header_complete(data):
            return self._hand_over(sock, address, data)
        while len(self._pending) >= MAX_PENDING:
            oldest = next(iter(self._pending))
            self._forget(oldest)
            drop(oldest)
        try:
            sock.setblocking(False)
            self._sel.register(sock, selectors.EVENT_READ)
        except (OSError, ValueError):
            return drop(sock)
        self._pending[sock] = (bytearray(data), time.monotonic() + HEADER_TIMEOUT, address)

    def _read(self, sock) -> None:
        buf, _, address = self._pending[sock]
        try:
            piece = sock.recv(1 << 16)
        except BlockingIOError:
            return
        except OSError:
            piece = b""
        if not piece:
            self._forget(sock)
            return drop(sock)
        buf += piece
        if header_complete(buf):
            self._forget(sock)
            self._hand_over(sock, address, bytes(buf))
        elif len(buf) > MAX_HEADER_BYTES:
            self._forget(sock)
            drop(sock, _TOO_LARGE)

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
