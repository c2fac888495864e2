"""The one exception type that user-facing entry points turn into a single error line."""

from __future__ import annotations


class MicropatternsError(ValueError):
    """Bad input or an unusable environment.

    The message is one line that names the problem and the fix, e.g.
    ``"noise.png is 300x200: examples must be square with a power-of-two side; pass --resize"``.
    The CLI prints it as ``micropatterns: error: <message>`` and exits with status 2.
    """


class UsageError(MicropatternsError):
    """A bad command line, reported like any other bad input."""
