"""Numeric option types with a documented range, checked when the command line is parsed.

``bake --table-first 1e-300`` built a table of a thousand copies (4.4 GB, overflow
warnings) and ``--table-keep 1e9`` was taken: every numeric option is now one of these
types, whose range is printed in ``--help`` (:attr:`Ranged.text`, appended by the option's
help) and listed in ``docs/cli.md``; ``tests/cli/test_numeric_options.py`` checks that the
three agree.
"""

from __future__ import annotations

import argparse
import math


class Ranged:
    """An argparse type: an ``int`` or a finite ``float`` from ``lo`` to ``hi`` (inclusive).

    ``kind`` int takes integer text only (``"64"``, not ``"64.0"`` or ``"1e3"``: an option
    documented as a count takes a count); ``kind`` float any finite number.
    """

    def __init__(self, kind: type, lo, hi):
        self.kind, self.lo, self.hi = kind, lo, hi
        self.__name__ = kind.__name__   # argparse names the type in its own messages

    @property
    def text(self) -> str:
        """The range as the help and the docs write it: ``from 1 to 65,536``."""
        def num(v):
            return f"{v:,}" if self.kind is int else f"{v:g}"
        return f"from {num(self.lo)} to {num(self.hi)}"

    def parse(self, text: str):
        """``text`` as a number in range, or :class:`argparse.ArgumentTypeError` saying the range."""
        word = "an integer" if self.kind is int else "a number"
        try:
            v = self.kind(text.strip())
        except (ValueError, OverflowError):
            raise argparse.ArgumentTypeError(f"{text!r} is not {word}: give {word} {self.text}") from None
        if self.kind is float and not math.isfinite(v) or not self.lo <= v <= self.hi:
            raise argparse.ArgumentTypeError(f"{text} is out of range: give {word} {self.text}")
        return v

    __call__ = parse


def ranged_help(help_text: str, kind: Ranged) -> str:
    """``help_text`` with the option's range: "…; from 1 to 65,536"."""
    return f"{help_text}; {kind.text}"
