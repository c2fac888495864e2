"""The figures' captions: the font has the captions' glyphs, and without it nothing is drawn as
a missing-glyph box."""

from __future__ import annotations

import numpy as np

from micropatterns.figures import report as figures_report


def _title_pixels(text: str) -> np.ndarray:
    return figures_report.grid([("", [None])], [""], cell=8, title=text)


def test_caption_font_has_the_section_sign():
    font = figures_report._font()
    assert not figures_report._missing(font, "§"), (
        f"{figures_report.FONT_FILE} not found, captions fall back to ASCII: apt-get install fonts-dejavu-core "
        "(scripts/system-deps.sh)")
    # Drawn, § is not the missing-glyph box (a code point no font has).
    assert not np.array_equal(_title_pixels("§ 6"), _title_pixels("\U0010fffd 6"))


def test_captions_without_the_font_spell_missing_glyphs(monkeypatch):
    """With Pillow's own font (no §, no Greek) nothing is drawn as a box."""
    monkeypatch.setattr(figures_report, "FONT_FILE", "no-such-font-micropatterns.ttf")
    figures_report._font.cache_clear()
    try:
        font = figures_report._font()
        assert figures_report._missing(font, "§") and not figures_report._missing(font, "A")
        assert figures_report._drawable("paper supplement §6.2 S(μ̂, σ)", font) == "paper supplement sec. 6.2 S(mu^, sigma)"
        text = figures_report._drawable("§ μ × ‖ ★", font)
        assert not any(figures_report._missing(font, c) for c in text if c != " "), text
        assert not np.array_equal(_title_pixels("§ 6"), _title_pixels("\U0010fffd 6"))
    finally:
        figures_report._font.cache_clear()
