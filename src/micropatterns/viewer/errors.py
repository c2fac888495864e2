"""The viewer's refusal: one line and the HTTP status it is answered with."""

from __future__ import annotations

from ..errors import MicropatternsError


class ViewerError(MicropatternsError):
    """A request the server refuses: ``status`` is the HTTP status, the message one line."""

    def __init__(self, message: str, status: int = 400):
        super().__init__(message)
        self.status = int(status)
