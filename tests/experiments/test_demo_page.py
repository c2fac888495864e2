"""The demo page (``make demo`` -> ``out/demo/index.html``) explains itself to a newcomer: it
opens with what the pictures are, why the filtered colour becomes flat at a distance and how
to read the curves; it writes μ̂ and σ̂ as glyphs, names the variants in words, and says "the
paper" where it means the paper."""

from __future__ import annotations

import html
import re
from html.parser import HTMLParser

import pytest

from micropatterns.experiments.demo import run_demo
from micropatterns.experiments.evaluate import VARIANT_LABELS


class _Text(HTMLParser):
    """The page's headings in order, its visible text and its table header cells."""

    def __init__(self):
        super().__init__()
        self.h2, self.th, self.text, self._tag = [], [], [], None

    def handle_starttag(self, tag, attrs):
        self._tag = tag

    def handle_endtag(self, tag):
        self._tag = None

    def handle_data(self, data):
        if self._tag == "h2":
            self.h2.append(data)
        elif self._tag == "th":
            self.th.append(data)
        if self._tag not in ("style", "title"):
            self.text.append(data)


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    out = tmp_path_factory.mktemp("demo") / "demo"
    run_demo(out, quick=True, progress=False)
    parsed = _Text()
    parsed.feed((out / "index.html").read_text(encoding="utf-8"))
    parsed.all = " ".join(parsed.text)
    return parsed


def test_opens_with_an_introduction(page):
    assert page.h2[:4] == ["What the pictures are", "Why the filtered colour becomes flat at a distance",
                           "How to read the curves", "Gallery (the paper's Fig. 12)"]
    text = page.all
    # What the pictures are: inputs, distances, the three rows.
    for words in ("inputs", "footprint", "Unfiltered: one sample per pixel", "Naive: the colour map",
                  "Filtered (ours)"):
        assert words in text, words
    # Why flat is right: the features are smaller than a pixel, the footprint's average is the answer.
    assert "features are smaller than a pixel" in text and "average colour over its footprint" in text
    assert "flat colour, and that is the right answer" in text
    # How to read the curves: what is plotted against what, and which way is better.
    assert "colour error against the footprint" in text and "lower is better" in text


def test_glyphs_and_readable_labels(page):
    text = page.all
    assert "μ̂" in text and "σ̂" in text and "S(μ̂, σ̂)" in text
    assert not re.search(r"mu\^|sigma\^", text)
    # The table's columns are the variants' words, not their short names.
    assert page.th == ["footprint", "pixels", "spp",
                       *(html.unescape(VARIANT_LABELS[v]) for v in ("naive", "exact_exact", "approx_approx"))]
    assert not re.search(r"exact_exact|approx_approx|exact_approx|approx_exact", text)
    assert "the seed" not in text and "seed Fig" not in text
