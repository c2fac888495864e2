"""How far the viewer's bake in hand has got, for the page to show while it waits.

A re-bake of a 512² design takes about a second on two cores, longer at 1024² or under load;
the page polls ``GET /api/progress`` and shows the stage and the steps done instead of a bare
wait. :class:`BakeProgress` is what :func:`micropatterns.export.bake.write_bake` ticks (the
subset of the :mod:`tqdm` bar it uses: ``total``, ``refresh``, ``update``,
``set_postfix_str``), and what the cache sets around the steps before it.

``micropatterns view`` bakes its first pattern before it serves (7-12 s for a preset at
512²): inside :meth:`BakeProgress.on_terminal` a bake also ticks a bar on standard error, as
``micropatterns bake`` does (:func:`micropatterns.io.progress.progress`: on a terminal only,
none with ``--quiet``, erased when done, so that an error after it stays the only line).
"""

from __future__ import annotations

import contextlib
import threading
import time

from ..errors import MicropatternsError
from ..io.progress import progress


class BakeCancelled(MicropatternsError):
    """The server is stopping: the bake in hand unwinds from its next step (its atomic writer
    deletes its temporary folder on the way out)."""


class BakeProgress:
    """The stage, steps done and total steps of the bake in hand (one at a time: the bake lock).

    After :meth:`cancel`, the bake's next step (``update``, a new stage or total) raises
    :class:`BakeCancelled`: a SIGTERM during a 2048² design's encoding left its
    ``.design-*.tmp`` folder in the cache until the next start."""

    def __init__(self):
        self._lock = threading.Lock()
        self._state = {"baking": False, "stage": "", "done": 0, "total": 0}
        self._since = 0.0
        self._echo = None      # inside on_terminal: (the bar, the list of bake times)
        self._cancelled = False

    def cancel(self) -> None:
        """Make the bake in hand, and any later one, stop at its next step."""
        self._cancelled = True

    def check(self) -> None:
        """Raise :class:`BakeCancelled` once :meth:`cancel` was called."""
        if self._cancelled:
            raise BakeCancelled("the viewer is stopping: the bake was cancelled")

    @contextlib.contextmanager
    def on_terminal(self, enabled: bool = True):
        """Inside the block, a bake also ticks a bar of its steps on standard error (when it
        is a terminal and ``enabled``: not ``--quiet``). Yields the list of the seconds each
        bake done inside the block took (empty: the cache had the pattern)."""
        seconds: list[float] = []
        with progress(desc="bake", unit="step", enabled=enabled) as bar:
            self._echo = (bar, seconds)
            try:
                yield seconds
            finally:
                self._echo = None

    # ---------------------------------------------------------------- the cache's side
    def start(self, stage: str = "building the pattern", what: str = "the pattern") -> None:
        self.check()
        with self._lock:
            self._state = {"baking": True, "stage": stage, "done": 0, "total": 0}
            self._since = time.monotonic()
        if self._echo is not None:
            self._echo[0].set_description(f"baking {what}")
            self._echo[0].set_postfix_str(stage)

    def finish(self) -> None:
        with self._lock:
            self._state = {"baking": False, "stage": "", "done": 0, "total": 0}
            seconds = time.monotonic() - self._since
        if self._echo is not None:
            self._echo[1].append(seconds)

    # ---------------------------------------------------------------- the bar's side
    @property
    def total(self) -> int:
        return self._state["total"]

    @total.setter
    def total(self, n: int) -> None:
        self.check()
        with self._lock:
            self._state["total"] = int(n)
        if self._echo is not None:
            self._echo[0].total = int(n)
            self._echo[0].refresh()

    def refresh(self) -> None:
        pass

    def update(self, n: int = 1) -> None:
        self.check()
        with self._lock:
            self._state["done"] += int(n)
        if self._echo is not None:
            self._echo[0].update(int(n))

    def set_postfix_str(self, stage: str) -> None:
        self.check()
        with self._lock:
            self._state["stage"] = str(stage)
        if self._echo is not None:
            self._echo[0].set_postfix_str(str(stage))

    def snapshot(self) -> dict:
        """``{"baking", "stage", "done", "total", "seconds"}`` (JSON), at this moment."""
        with self._lock:
            out = dict(self._state)
            out["seconds"] = round(time.monotonic() - self._since, 2) if out["baking"] else 0.0
        return out
