"""The bake's raw WebGPU page (DIR/example/webgpu.html) in headless Chromium's WebGPU (SwiftShader).

A bake written with ``--targets glsl,es300,wgsl`` holds the page beside the WebGL2 one. It
loads the manifest, the ``.bin`` files and ``micropatterns.wgsl`` over HTTP and draws the
plane with the include's ``mp_filtered_grad`` over each pixel's exact ray footprint; the frame
it reads back must match ``micropatterns render --bake`` (moderngl) of the same camera at
PSNR >= 50 dB. Fails, never skips, without Chromium, Playwright or the WGSL tools.
"""

from __future__ import annotations

import browser
import numpy as np
import pytest
from browser import ARTIFACTS
from test_bake_example_page import _query
from test_bake_targets import _tool

from micropatterns.bench.browser import WEBGPU_FLAGS
from micropatterns.cli import app as cli
from micropatterns.core.metrics import psnr, srgb8
from micropatterns.export.load import load_bake, load_baked_pattern
from micropatterns.export.targets import TOOLS
from micropatterns.render.dispatch import render
from micropatterns.scene import make_view

BAR = 50.0


@pytest.fixture(scope="module")
def bakes(tmp_path_factory):
    """``wgsl/``: camo, 128², float16, every web target; ``correlated/``: the same with the
    full-covariance colour filter (the page binds the covariance); ``only/``: the WGSL target
    alone (the WebGPU page without the WebGL one)."""
    for tool in TOOLS:
        _tool(tool)
    root = tmp_path_factory.mktemp("webgpu_page")
    for name, extra in (("wgsl", ["--targets", "glsl,es300,wgsl"]),
                        ("correlated", ["--targets", "glsl,es300,wgsl", "--colour-filter", "correlated"]),
                        ("only", ["--targets", "glsl,wgsl"])):
        assert cli.main(["bake", "--preset", "camo", "--preset-size", "128", "--quiet", *extra,
                         "-o", str(root / name)]) == 0
    return root


def _open(url: str, playwright):
    chrome = playwright.chromium.launch(executable_path=browser.CHROMIUM, args=WEBGPU_FLAGS, headless=True)
    try:
        page = chrome.new_page()
        page.goto(url)
        page.wait_for_function("document.title === 'ready' || document.title === 'error'", timeout=120_000)
        return page.evaluate("window.mpError || null"), page.evaluate("window.mpResult || null")
    finally:
        chrome.close()


def test_the_bake_writes_the_page_with_the_wgsl_target(bakes):
    for name in ("wgsl", "only"):
        manifest, _ = load_bake(bakes / name)
        assert manifest["shaders"]["example_webgpu"] == "example/webgpu.html"
        assert (bakes / name / "example" / "webgpu.html").is_file()
        assert (bakes / name / manifest["shaders"]["bin_decoder"]).is_file()
    assert not (bakes / "only" / "example" / "index.html").exists()   # no es300: no WebGL page
    assert cli.main(["bake", "--preset", "green", "--preset-size", "16", "--quiet", "-o", str(bakes / "gl")]) == 0
    manifest, _ = load_bake(bakes / "gl")
    assert "example_webgpu" not in manifest["shaders"] and not (bakes / "gl" / "example" / "webgpu.html").exists()


@pytest.mark.parametrize("name,camera,scale", [("wgsl", "grazing", 1.0), ("wgsl", "oblique", 1.0),
                                               ("correlated", "oblique", 1.0), ("only", "grazing", 1.0)])
def test_webgpu_page_matches_render_bake(bakes, serve, playwright_session, name, camera, scale):
    bake = bakes / name
    baked = load_baked_pattern(bake)
    view = make_view(camera, 192, 128, side=baked.field.side, scale=scale)
    err, res = _open(f"{serve(bake)}/example/webgpu.html?{_query(view, baked.estimator.probes)}",
                     playwright_session)
    assert err is None, f"the WebGPU page failed: {err}"
    got = np.asarray(res["pixels"], np.uint8).reshape(view.height, view.width, 4)[..., :3]   # rows top-down
    want = srgb8(render(baked, view, "filtered"))
    p = psnr(got, want)
    print(f"WebGPU page ({res['adapter'] or 'adapter'}), camo 128 {name}, {camera} x{scale:g}: PSNR {p:.2f} dB")
    if p < BAR:
        from PIL import Image

        ARTIFACTS.mkdir(exist_ok=True)
        Image.fromarray(np.concatenate([got, want], axis=1)).save(ARTIFACTS / f"webgpu_page_{name}_{camera}.png")
    assert p >= BAR, f"WebGPU page, {name} {camera}: PSNR {p:.1f} dB against render --bake (see {ARTIFACTS})"
    assert got.reshape(-1, 3).std(axis=0).max() > 5   # the plane is there, with a pattern on it
