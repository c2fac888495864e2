"""The viewer page on software GL (headless Chromium, WebGL2 on llvmpipe): without a fixed
``?size`` it draws at a resolution it picks from the frame times it measures, starting at
1/4, so that it keeps 10 FPS (the lowest scale when even that cannot), says so on the page,
and a user can still force full resolution; its probes menu names what the page draws.

Never skips: without Chromium or Playwright the ``browser`` fixture fails with the fix.
"""

from __future__ import annotations

import math
import re

import pytest

from micropatterns.core.settings import REALTIME
from micropatterns.viewer import cache as viewer_cache, server as viewer_server

PRESET_SIZE = 128
# A canvas of 610 x 700 CSS pixels (the panel takes 290): llvmpipe draws it at a few FPS at
# full resolution in the reference mode.
VIEWPORT = {"width": 900, "height": 700}


@pytest.fixture(scope="module")
def page(browser, tmp_path_factory):
    cache = viewer_cache.Cache(tmp_path_factory.mktemp("resolution") / "cache", preset_size=PRESET_SIZE)
    server = viewer_server.ViewerServer(cache, cache.preset("camo"), port=0).start()
    page = browser.new_page(viewport=VIEWPORT)
    errors = []
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(server.url)
    page.wait_for_function("() => (window.mpViewer && mpViewer.ready) || document.getElementById('error').textContent",
                           timeout=120_000)
    try:
        yield page
        assert errors == [], errors
    finally:
        page.close()
        server.close()


def settled(page) -> dict:
    """The page's resolution once "auto" has measured the frames of the view on screen."""
    page.wait_for_function("() => !mpViewer.state.resolution.adapting", timeout=120_000)
    return page.evaluate("mpViewer.state")


def check_kept(state: dict) -> None:
    """What "auto" settles on: the minimum rate measured at the scale drawn, or the lowest scale;
    the canvas is drawn at that scale of its size, and the page says so with the same numbers."""
    r = state["resolution"]
    assert r["mode"] == "auto" and r["fps"] is not None, r
    assert r["fps"] >= r["minFps"] or r["scale"] == r["lowest"], r
    box = state["box"]
    assert r["width"] == max(1, math.floor(box["width"] * r["scale"] + 0.5)), (r, box)   # JS Math.round
    fps = f"{r['fps']:.1f} FPS measured"
    if r["fps"] >= r["minFps"]:
        assert re.fullmatch(rf"drawing at [0-9/]+ resolution to keep {r['minFps']} FPS: {fps}|"
                            rf"drawing at full resolution to keep {r['minFps']} FPS: {fps}", state["resolutionNote"])
    else:
        assert state["resolutionNote"] == f"drawing at 1/8 resolution, the lowest: {fps}, below {r['minFps']} FPS"


def state_with_box(page) -> dict:
    st = settled(page)
    st["box"] = page.evaluate("(() => { const r = document.getElementById('view').getBoundingClientRect();"
                              " return {width: r.width * devicePixelRatio, height: r.height * devicePixelRatio}; })()")
    return st


def test_auto_resolution_starts_small_and_adapts(page):
    assert page.text_content("#error") == ""
    first = state_with_box(page)
    # It started at 1/4 (a first frame at full resolution took 8-31 s on llvmpipe).
    assert first["resolution"]["history"][0] == pytest.approx(1 / 4)
    check_kept(first)
    assert page.input_value("#resolution") == "auto"

    # The reference at 1024 samples per pixel costs far more per pixel: the scale goes down.
    page.evaluate("mpViewer.set({modeL: 3, spp: 1024, split: false})")
    slow = state_with_box(page)
    check_kept(slow)
    # One noise sample per pixel costs far less: the scale goes up again.
    page.evaluate("mpViewer.set({modeL: 0})")
    fast = state_with_box(page)
    check_kept(fast)
    s, f = slow["resolution"], fast["resolution"]
    # Up again, unless even the lowest scale is below the rate a step up needs (a loaded machine:
    # part of a frame does not shrink with the scale).
    assert s["scale"] < f["scale"] or (f["scale"] == s["scale"] == f["lowest"]
                                       and f["fps"] < f["minFps"] * f["headroom"]), (s, f)
    assert len(f["history"]) > 1    # it moved from where it started
    print("auto resolution (scale, FPS):", [(st["resolution"]["scale"], round(st["resolution"]["fps"], 1))
                                             for st in (first, slow, fast)], "history", fast["resolution"]["history"])
    assert slow["resolution"]["scale"] <= first["resolution"]["scale"] or first["resolution"]["scale"] == 1


def test_full_resolution_can_be_forced(page):
    page.select_option("#resolution", "1")
    page.wait_for_timeout(100)
    st = state_with_box(page)
    r = st["resolution"]
    assert r["mode"] == "fixed" and r["scale"] == 1 and r["width"] == round(st["box"]["width"]), r
    assert st["resolutionNote"].startswith("drawing at full resolution (chosen)")
    page.select_option("#resolution", "auto")
    check_kept(state_with_box(page))


def test_probes_menu_names_the_real_time_default(page):
    """The page draws the real-time estimator: its probe count is the entry selected at start,
    and is called that (not the paper's estimator, which has no split and no gradient floor)."""
    selected = page.eval_on_selector("#probes", "s => s.options[s.selectedIndex].textContent")
    assert selected == f"real-time default ({REALTIME.probes})"
    assert page.evaluate("mpViewer.state.probes") == REALTIME.probes
    texts = page.eval_on_selector_all("#probes option", "os => os.map(o => o.textContent)")
    assert texts == ["automatic", "real-time default (1)", "2×2", "4×4"]
    assert "seed's" not in page.content() and "the seed" not in page.inner_text("body")
