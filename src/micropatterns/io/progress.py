"""Progress bars and stage lines of the long commands (``demo``, ``evaluate``, ``bake``,
``render``, ``bench``), decided in one place.

A bar is shown only when the caller allows it (the commands pass ``not --quiet``) AND its
stream — standard error unless told otherwise — is a terminal: a log file or a pipe gets
no ``\r`` updates. Stage lines (:func:`stage`) follow the caller's switch only, so a log
still says what a slow run was doing; ``--quiet`` silences both. Results go to standard
output and are never affected.
"""

from __future__ import annotations

import sys

from tqdm import tqdm


def _stream(file):
    # Read sys.stderr at call time: pytest's capture and redirect_stderr replace it.
    return sys.stderr if file is None else file


def is_terminal(file=None) -> bool:
    """Whether ``file`` (default: standard error) is an interactive terminal."""
    isatty = getattr(_stream(file), "isatty", None)
    try:
        return bool(isatty is not None and isatty())
    except (OSError, ValueError):  # a closed or detached stream is no terminal
        return False


def show_bars(enabled: bool = True, file=None) -> bool:
    """The one rule: bars when ``enabled`` (not ``--quiet``) and ``file`` is a terminal."""
    return bool(enabled) and is_terminal(file)


def progress(iterable=None, *, total=None, desc: str | None = None, unit: str = "it",
             enabled: bool = True, file=None, leave: bool = False, **kw):
    """A :class:`tqdm.tqdm` over ``iterable`` (or a manual one with ``total``, advanced by
    ``update(n)``), on standard error or ``file``; a silent one that costs nothing when
    :func:`show_bars` says no.

    ``leave`` is False by default: a finished bar is erased, so a terminal keeps the stage
    lines and the results, not a column of 100 % bars.
    """

    out = _stream(file)
    return tqdm(iterable, total=total, desc=desc, unit=unit, file=out, leave=leave,
                disable=not show_bars(enabled, out), **kw)


def stage(message: str, *, enabled: bool = True, file=None) -> None:
    """One line saying what a long command does next, on standard error (unless ``enabled``
    is False). Written through tqdm so that it does not tear a bar being drawn."""
    if not enabled:
        return

    tqdm.write(message, file=_stream(file))


def add_work(bar, n: int) -> None:
    """Grow ``bar``'s total by ``n`` units: for work whose size each stage learns only when
    it starts (``render --compare``: four renders into one bar)."""
    if bar is not None:
        bar.total = (bar.total or 0) + int(n)
        bar.refresh()
