"""The one opener of every file the package reads from a user's path.

A FIFO given as ``--design`` hung the command on ``open`` (a FIFO's open blocks until a
writer comes), and a 300 MB palette of whitespace was read whole. So every read goes
through :func:`open_regular`: the file is opened non-blocking (a FIFO's open returns at
once), ``fstat`` on the open descriptor (no race between a check and the open) refuses
anything but a regular file, and a size bound refuses a file larger than its kind can be,
before a byte is read. :func:`read_bounded` reads a small file whole within that bound.
"""

from __future__ import annotations

import fcntl
import os
import stat

from micropatterns.errors import MicropatternsError


def path_label(path: object) -> str:
    """Return ``path`` as text fit for a one-line message (control chars escaped)."""
    try:
        text = os.fspath(path)  # type: ignore[arg-type]
    except TypeError:
        text = str(path)
    if isinstance(text, bytes):
        text = text.decode("utf-8", "backslashreplace")
    if any(ord(ch) < 32 or ord(ch) == 127 for ch in text):
        text = text.encode("unicode_escape").decode("ascii")
    return text


def one_line(text: object) -> str:
    """Collapse any whitespace run (including newlines) in ``text`` to one space."""
    return " ".join(str(text).split())


def os_error(label: str, err: OSError, doing: str = "read") -> MicropatternsError:
    """An OS error as one line: what could not be done to ``label``, why, and what to check."""
    reason = err.strerror or one_line(err) or type(err).__name__
    return MicropatternsError(f"cannot {doing} {label}: {reason}; check the path and its permissions")


def _size_text(n: int) -> str:
    return f"{n / 2**20:,.1f} MiB" if n >= 2**20 else f"{n:,} bytes"


def open_regular(path, what: str, limit: int, *, label: str | None = None):
    """``path`` opened for reading in binary, or one line naming the problem.

    Parameters
    ----------
    path : str or os.PathLike
    what : str
        What the file should be, for the messages ("a design JSON", "an image file").
    limit : int
        Bytes the file may hold at most (its kind's bound, documented where it is set).
    label : str, optional
        How to call the file (default: :func:`path_label` of ``path``).

    Raises
    ------
    MicropatternsError
        Missing, a directory, not a regular file (FIFO, socket, device), over ``limit``
        bytes, or unreadable.
    """
    label = path_label(path) if label is None else label
    try:
        fd = os.open(os.fspath(path), os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise MicropatternsError(f"{label} does not exist: check the path") from None
    except (TypeError, ValueError):     # not a path, or a NUL byte in it
        raise MicropatternsError(f"{label} is not a file path: give {what}") from None
    except OSError as e:
        raise os_error(label, e) from None
    try:
        st = os.fstat(fd)
        if stat.S_ISDIR(st.st_mode):
            raise MicropatternsError(f"{label} is a directory: give {what}")
        if not stat.S_ISREG(st.st_mode):
            raise MicropatternsError(f"{label} is not a regular file (a FIFO, socket or device?): give {what}")
        if st.st_size > limit:
            raise MicropatternsError(f"{label} is {_size_text(st.st_size)}: {what} is at most "
                                     f"{_size_text(limit)}; check that it is the right file")
        # Blocking again: a regular file never blocks, but the reads should not see EAGAIN.
        fcntl.fcntl(fd, fcntl.F_SETFL, fcntl.fcntl(fd, fcntl.F_GETFL) & ~os.O_NONBLOCK)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_bounded(path, what: str, limit: int, *, label: str | None = None) -> bytes:
    """The bytes of the regular file ``path`` (:func:`open_regular`), at most ``limit``: a
    file that grew past the bound while it was read is refused too."""
    label = path_label(path) if label is None else label
    with open_regular(path, what, limit, label=label) as f:
        try:
            data = f.read(limit + 1)
        except OSError as e:
            raise os_error(label, e) from None
    if len(data) > limit:
        raise MicropatternsError(f"{label} is more than {_size_text(limit)}: {what} is at most "
                                 f"{_size_text(limit)}; check that it is the right file")
    return data
