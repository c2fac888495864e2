"""The estimator settings the viewer's page sets are the table's (core.settings.SETTINGS):
/api/config names each with its uniform, and the page (renderer.js) fills in exactly those."""

from __future__ import annotations

import re
from pathlib import Path

import micropatterns.viewer
from micropatterns.core.settings import REALTIME, SETTINGS
from micropatterns.viewer import page


def test_the_page_sets_the_uniforms_the_config_names():
    cfg = page.config()
    assert cfg["estimator_uniforms"] == {s.name: s.uniform for s in SETTINGS if s.uniform}
    assert {k: cfg["defaults"][k] for k in cfg["estimator_uniforms"]} == REALTIME.keywords(cfg["estimator_uniforms"])
    static = Path(micropatterns.viewer.__file__).parent / "static"
    js = (static / "renderer.js").read_text(encoding="utf-8")
    body = re.search(r"function estimatorUniforms\(\) \{\s*const value = \{(.*?)\};", js, re.S).group(1)
    # Each setting the config names has its value in the page, and the page names no uniform itself.
    assert re.findall(r"(\w+): S\.\w+", body) == list(cfg["estimator_uniforms"])
    every = "".join(f.read_text(encoding="utf-8") for f in sorted(static.glob("*.js")))
    assert not set(re.findall(r"\b(mp_\w+):", every)) & {s.uniform for s in SETTINGS if s.uniform}
