"""How far the viewer's bake in hand has got, for the page to show while it waits.

A re-bake of a 512² design takes about a second on two cores, longer at 1024² or under load;
the page polls ``GET /api/progress`` and shows the stage and the steps done instead of a bare
wait. :class:`BakeProgress` is what :func:`micropatterns.export.bake.write_bake` ticks (the
subset of the :mod:`tqdm` bar it uses: ``total``, ``refresh``, ``update``,
``set_postfix_str``), and what the cache sets around the steps before it.
"""

from __future__ import annotations

import threading
import time


class BakeProgress:
    """The stage, steps done and total steps of the bake in hand (one at a time: the bake lock)."""

    def __init__(self):
        self._lock = threading.Lock()
        self._state = {"baking": False, "stage": "", "done": 0, "total": 0}
        self._since = 0.0

    # ---------------------------------------------------------------- the cache's side
    def start(self, stage: str = "building the pattern") -> None:
        with self._lock:
            self._state = {"baking": True, "stage": stage, "done": 0, "total": 0}
            self._since = time.monotonic()

    def finish(self) -> None:
        with self._lock:
            self._state = {"baking": False, "stage": "", "done": 0, "total": 0}

    # ---------------------------------------------------------------- the bar's side
    @property
    def total(self) -> int:
        return self._state["total"]

    @total.setter
    def total(self, n: int) -> None:
        with self._lock:
            self._state["total"] = int(n)

    def refresh(self) -> None:
        pass

    def update(self, n: int = 1) -> None:
        with self._lock:
            self._state["done"] += int(n)

    def set_postfix_str(self, stage: str) -> None:
        with self._lock:
            self._state["stage"] = str(stage)

    def snapshot(self) -> dict:
        """``{"baking", "stage", "done", "total", "seconds"}`` (JSON), at this moment."""
        with self._lock:
            out = dict(self._state)
            out["seconds"] = round(time.monotonic() - self._since, 2) if out["baking"] else 0.0
        return out
