"""Light bakes in the browser readers (headless Chromium, WebGL2 on llvmpipe): the example page,
the three.js module and the viewer read every encoding of the ``.bin`` files (float16 with
fewer mantissa bits, an sRGB8 table uploaded as SRGB8_ALPHA8, zlib and byte planes inflated
by DecompressionStream) and show what they show for the float32 bake of the same pattern.
Fails, never skips, without Chromium, Playwright, Node.js or npm."""

from __future__ import annotations

import numpy as np
import pytest
from browser import ARTIFACTS, canvas_pixels
from test_bake_example_page import _open, _query
from test_bake_light import ENCODINGS
from test_bake_three import PAGE, _frame, three_js  # noqa: F401  (three_js: the fixture)

from micropatterns.core.metrics import psnr
from micropatterns.export.bake import write_bake
from micropatterns.export.encodings import FULL
from micropatterns.presets import load_preset
from micropatterns.scene import make_view

#: The encodings the browser readers take (the .bin ones; a ktx2-only bake has no page).
PAGES = ("default", "web", "srgb8", "uncompressed")
SIZE = 128


@pytest.fixture(scope="module")
def site(tmp_path_factory, three_js):  # noqa: F811
    """A served root: ``bake/`` (the float32 bake of camo at 64²) and one bake per encoding
    of :data:`PAGES`, the three.js package and its test page."""
    root = tmp_path_factory.mktemp("light_site")
    pattern = load_preset("camo", 64)
    write_bake(pattern, root / "bake", settings=FULL.with_dtype("float32"))   # the module is imported from it
    for name in PAGES:
        write_bake(pattern, root / name, settings=ENCODINGS[name])
    (root / "three").symlink_to(three_js, target_is_directory=True)
    (root / "index.html").write_text(PAGE)
    return root


def test_example_page_reads_every_encoding(browser, serve, site):
    view = make_view("oblique", 160, 120, side=64)
    base = serve(site)

    def shot(name):
        err, res = _open(browser, f"{base}/{name}/example/index.html?{_query(view, 2)}")
        assert err is None, f"the example page failed on the {name} bake: {err}"
        return np.asarray(res["pixels"], np.uint8).reshape(view.height, view.width, 4)[::-1, :, :3]

    want = shot("bake")
    assert want.reshape(-1, 3).std(axis=0).max() > 5
    for name in PAGES:
        p = psnr(shot(name), want)
        print(f"example page, {name} bake against the float32 bake: PSNR {p:.2f} dB")
        assert p >= 50.0, (name, p)


def test_three_module_reads_every_encoding(browser, serve, site):
    view = make_view("grazing", SIZE, SIZE, side=64)
    url = f"{serve(site)}/index.html"
    want = _frame(browser, url, view, url="/bake/")
    for name in ("web", "srgb8"):
        res = _frame(browser, url, view, url=f"/{name}/")
        p = psnr(res["image"], want["image"])
        print(f"three.js, {name} bake against the float32 bake: PSNR {p:.2f} dB")
        assert p >= 50.0, (name, p)
        # The sRGB8 table is an sRGB texture (decoded by the GPU); the moments stay data.
        assert res["table"]["colorSpace"] == ("srgb" if ENCODINGS[name].table == "srgb8" else "")
        assert res["moments"]["colorSpace"] == ""


def test_viewer_reads_every_encoding(browser, site, tmp_path):
    from micropatterns.bench.browser import open_viewer
    from micropatterns.viewer import cache as viewer_cache, server as viewer_server

    def shown(name):
        cache = viewer_cache.Cache(tmp_path / f"cache-{name}", preset_size=64)
        server = viewer_server.ViewerServer(cache, cache.add_bake(site / name), port=0).start()
        try:
            page = open_viewer(browser, server.url, SIZE)
            page.evaluate("(o) => mpViewer.set(o)", {"camera": "oblique", "scale": 1.0, "split": False,
                                                    "modeL": 2, "probes": 2})
            img = canvas_pixels(page)
            page.close()
        finally:
            server.close()
        return img

    want = shown("bake")
    for name in ("web", "srgb8"):
        got = shown(name)
        p = psnr(got, want)
        if p < 40.0:
            from PIL import Image

            ARTIFACTS.mkdir(exist_ok=True)
            Image.fromarray(np.concatenate([got, want], axis=1)).save(ARTIFACTS / f"viewer_light_{name}.png")
        print(f"viewer, {name} bake against the float32 bake: PSNR {p:.2f} dB")
        assert p >= 50.0, (name, p)
