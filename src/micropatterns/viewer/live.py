"""A design's bake drawn from memory while its cache entry is written.

A noise edit's page needs only the new textures (the moments, the covariance; the colour table
when it changed): the shader includes, the input pictures, the files on disk and their fsyncs
were two thirds of its re-bake (cProfile, one thread, 512²). So the bake is prepared in memory
(:func:`micropatterns.export.bake.prepare_bake`), the page's answer and its texels are served
from it, and the complete entry (the same bytes as before: ``download bake`` zips it) is
written after, by a thread that holds the bake lock until it is done: one bake at a time
still, and a request that needs the entry's files (its pictures, its zip, another bake)
waits for them. An entry is never served half-written: until it is complete it is served
from memory, and its folder appears whole (:func:`micropatterns.io.atomic.atomic_directory`).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field

from ..export.bake import PreparedBake

#: Seconds the writer waits for the page before it writes the entry anyway: for its request
#: of the texels, or, where they came in the answer (:mod:`micropatterns.viewer.bundle`), of
#: the input pictures after its first frame (a request that needs the entry, or another bake,
#: starts it at once). Its CPU would otherwise share a 2-core machine with the answer's
#: transfer and the page's frame.
WRITE_DELAY = 1.0
#: Seconds a request for an entry's files waits for its writer at most.
SETTLE_TIMEOUT = 60.0


@dataclass
class Live:
    """One bake answered from memory: its prepared bake and the page's entry; ``go`` starts
    its writer, ``written`` is set once the entry is on disk (or its write failed)."""

    prepared: PreparedBake
    entry: dict
    go: threading.Event = field(default_factory=threading.Event)
    written: threading.Event = field(default_factory=threading.Event)


class LiveBakes:
    """The bakes of a cache served from memory, by entry id (one at a time: the bake lock)."""

    def __init__(self):
        self._lock = threading.Lock()
        self._live: dict[str, Live] = {}

    def add(self, pid: str, live: Live) -> None:
        with self._lock:
            self._live[pid] = live

    def get(self, pid: str) -> Live | None:
        with self._lock:
            return self._live.get(pid)

    def texels(self, pid: str, names) -> list[bytes] | None:
        """The ``.bin`` bytes of the blobs ``names(manifest)`` of a live bake (None: not
        live); the page has its texels, so the writer may start."""
        live = self.get(pid)
        if live is None:
            return None
        live.go.set()
        return [live.prepared.encoded[n] for n in names(live.prepared.manifest)]

    def hurry(self) -> None:
        """Start every writer now (another bake waits for the lock)."""
        with self._lock:
            for live in self._live.values():
                live.go.set()

    def settle(self, pid: str) -> None:
        """Wait until the entry ``pid`` is written, if it is live (its writer starts now)."""
        live = self.get(pid)
        if live is not None:
            live.go.set()
            live.written.wait(SETTLE_TIMEOUT)

    def write(self, pid: str, live: Live, write) -> None:
        """Call ``write()`` once the page took the texels (or :data:`WRITE_DELAY` passed, or a
        request needs the entry), then forget ``pid``: its requests go to the disk."""
        try:
            live.go.wait(WRITE_DELAY)
            write()
        finally:
            with self._lock:
                self._live.pop(pid, None)
            live.written.set()
