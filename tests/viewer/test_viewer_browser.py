"""The WebGL2 viewer in headless Debian Chromium (Playwright; WebGL2 on llvmpipe; flags in
DEVELOPERS.md): it loads without console errors, its canvas matches the moderngl render of
the same view (PSNR ≥ 35 dB, ours and unfiltered, the correlated colour filter, the lean
shading of the ridges preset), modes, split screen, camera, footprint readout, preset gallery,
the toggles (disabled for a 1D map) and uploads (good files render, a bad one shows its
message and keeps the previous pattern). One page load for the whole module; 256² canvas,
128² examples.

Never skips: without Chromium or Playwright the ``browser`` fixture fails with the fix.
"""

from __future__ import annotations

import base64
import json

import browser as chromium
import numpy as np
import pytest
from PIL import Image

from micropatterns.core.colormap import Colormap
from micropatterns.core.conventions import RenderMode
from micropatterns.core.settings import REALTIME
from micropatterns.core.field import NoiseField
from micropatterns.core.metrics import psnr, srgb8
from micropatterns.core.pattern import Pattern
from micropatterns.core.temporal import ACCUMULATION_WINDOW
from micropatterns.gl import uniforms as gpu
from micropatterns.presets import load_preset
from micropatterns.render.dispatch import render
from micropatterns.render.shading import render_shading
from micropatterns.scene import CAMERAS, PerspectiveView
from micropatterns.shading.lean import Lighting
from micropatterns.viewer import cache as viewer_cache, page as viewer_page, server as viewer_server

SIZE = 256
PRESET_SIZE = 128
MIN_PSNR = 35.0


class Viewer:
    def __init__(self, page, server, logs):
        self.page, self.server, self.logs = page, server, logs

    def pixels(self) -> np.ndarray:
        """The canvas as displayed, ``(H, W, 3)`` uint8, rows top to bottom."""
        return chromium.canvas_pixels(self.page)

    def set(self, **opts) -> dict:
        return self.page.evaluate("(o) => mpViewer.set(o)", opts)

    def state(self) -> dict:
        return self.page.evaluate("mpViewer.state")

    def wait_pattern_change(self, old: str):
        self.page.wait_for_function(
            "(old) => (mpViewer.state.pattern !== old) || document.getElementById('error').textContent",
            arg=old, timeout=60_000)

    def pick_preset(self, name: str):
        """Choose ``name`` in the preset gallery and wait until it is drawn without error."""
        old = self.state()["pattern"]
        self.page.click(f"#gallery button[data-preset='{name}']")
        self.wait_pattern_change(old)
        assert self.page.text_content("#error") == ""
        assert self.state()["label"].startswith(name)


@pytest.fixture(scope="module")
def viewer(browser, tmp_path_factory):
    root = tmp_path_factory.mktemp("viewer")
    cache = viewer_cache.Cache(root / "cache", preset_size=PRESET_SIZE)
    server = viewer_server.ViewerServer(cache, cache.preset("camo"), port=0).start()
    page = browser.new_page(viewport={"width": SIZE + 340, "height": 760})
    logs = []
    page.on("console", lambda m: logs.append((m.type, m.text)))
    page.on("pageerror", lambda e: logs.append(("pageerror", str(e))))
    page.goto(f"{server.url}?size={SIZE}x{SIZE}")
    page.wait_for_function("() => (window.mpViewer && mpViewer.ready) || document.getElementById('error').textContent",
                           timeout=60_000)
    try:
        yield Viewer(page, server, logs)
    finally:
        page.close()
        server.close()


@pytest.fixture(scope="module")
def camo():
    return load_preset("camo", PRESET_SIZE)


def moderngl_render(pattern, camera: str, mode: str, scale: float = 1.0, **kw) -> np.ndarray:
    v = PerspectiveView(CAMERAS[camera], SIZE, SIZE, scale)
    # The page's filtered mode is the real-time estimator's (split, gradient floor) at its probes.
    kw = {"split": REALTIME.split, "gradient": REALTIME.gradient, **kw}
    return srgb8(render(pattern, v, mode, backend="gpu", probes=2, max_aniso=16, spp=64, **kw))


# ------------------------------------------------------------------------------ loading

def test_loads_with_webgl2_and_no_console_errors(viewer):
    page = viewer.page
    assert page.text_content("#error") == ""
    assert page.evaluate("mpViewer.ready")
    assert page.evaluate("document.getElementById('view').getContext('webgl2') instanceof WebGL2RenderingContext")
    renderer = page.evaluate("mpViewer.renderer")
    assert renderer and page.text_content("#renderer") == renderer
    bad = [entry for entry in viewer.logs if entry[0] in ("error", "pageerror")]
    assert bad == [], bad
    chromium.ARTIFACTS.mkdir(exist_ok=True)
    page.screenshot(path=str(chromium.ARTIFACTS / "viewer.png"))


def test_camera_uniforms_are_the_scene_cameras(viewer):
    """The page's camera maths is scene.Camera.basis: same uniforms for every preset."""
    for name, cam in CAMERAS.items():
        viewer.set(camera=name, scale=2.0)
        got = viewer.page.evaluate("mpViewer.viewUniforms()")
        want = gpu.view_uniforms(PerspectiveView(cam, SIZE, SIZE, 2.0))
        assert set(got) == set(want)
        for k, v in want.items():
            np.testing.assert_allclose(np.ravel(got[k]), np.ravel(v), rtol=1e-9, atol=1e-12, err_msg=f"{name} {k}")


@pytest.mark.parametrize("mode", ["ours", "unfiltered"])
@pytest.mark.parametrize("camera", ["oblique", "grazing"])
def test_canvas_matches_moderngl(viewer, camo, mode, camera):
    viewer.set(camera=camera, scale=1.0, modeL=viewer_page.PAGE_MODES[{"unfiltered": 0, "ours": 2}[mode]],
               split=False, probes=2, aniso=16)
    got = viewer.pixels()
    want = moderngl_render(camo, camera, mode)
    assert got.shape == want.shape
    assert psnr(got, want) >= MIN_PSNR, psnr(got, want)


@pytest.mark.parametrize("camera", ["oblique", "grazing"])
def test_temporal_mode_accumulates_like_the_renderer(viewer, camo, camera):
    """The page's running average of the temporal mode, left to refine under a still camera,
    is the renderer's average of as many frames; it restarts when the view changes."""
    window = ACCUMULATION_WINDOW
    st = viewer.set(camera=camera, scale=1.0, modeL=int(RenderMode.TEMPORAL), split=False, aniso=4)
    assert st["temporalFrame"] == 1
    viewer.page.wait_for_function("(n) => mpViewer.state.temporalFrame >= n", arg=window, timeout=60_000)
    got = viewer.pixels()
    view = PerspectiveView(CAMERAS[camera], SIZE, SIZE, 1.0)
    want = srgb8(render(camo, view, "temporal", backend="gpu", frames=window, max_aniso=4))
    assert psnr(got, want) >= MIN_PSNR, psnr(got, want)
    first = srgb8(render(camo, view, "temporal", backend="gpu", frames=1, max_aniso=4))
    assert psnr(got, first) < psnr(got, want) - 3.0, (psnr(got, first), psnr(got, want))
    assert viewer.page.text_content("#label-left") == f"temporal ({window} frames)"
    assert viewer.state()["temporalFrame"] == window     # it stops refining there
    # A change of the view starts again from frame 0.
    assert viewer.set(scale=1.5)["temporalFrame"] == 1


def test_mode_and_split_screen_change_the_pixels(viewer):
    viewer.set(camera="grazing", scale=1.0, modeL=0, split=False)
    unfiltered = viewer.pixels().astype(int)
    viewer.set(modeL=2)
    ours = viewer.pixels().astype(int)
    assert np.abs(unfiltered - ours).mean() > 2.0
    viewer.set(modeL=0, modeR=2, split=True, splitX=0.5)
    both = viewer.pixels().astype(int)
    half = SIZE // 2
    assert np.array_equal(both[:, : half - 1], unfiltered[:, : half - 1])
    assert np.array_equal(both[:, half + 1:], ours[:, half + 1:])
    assert (both[:, half] == 255).all()                       # the divider
    # Dragging the divider moves it.
    box = viewer.page.locator("#view").bounding_box()
    viewer.page.mouse.move(box["x"] + half, box["y"] + 100)
    viewer.page.mouse.down()
    viewer.page.mouse.move(box["x"] + 64, box["y"] + 100, steps=4)
    viewer.page.mouse.up()
    st = viewer.set()
    assert st["splitX"] == pytest.approx(64 / SIZE, abs=1 / SIZE)
    viewer.set(split=False)


def test_footprint_under_the_cursor(viewer, camo):
    viewer.set(camera="grazing", scale=1.0)
    box = viewer.page.locator("#view").bounding_box()
    px, py = 77, 200
    viewer.page.mouse.move(box["x"] + px + 0.5, box["y"] + py + 0.5)
    viewer.page.wait_for_function("() => mpViewer.state.footprint !== null")
    fp = viewer.set()["footprint"]
    assert fp["pixel"] == [px, py]
    uv, dx, dy, valid = PerspectiveView(CAMERAS["grazing"], SIZE, SIZE, 1.0).footprints()
    side = camo.field.side
    np.testing.assert_allclose(fp["uv"], uv[py, px], rtol=1e-4)
    np.testing.assert_allclose(fp["texels"], [np.hypot(*dx[py, px]) * side, np.hypot(*dy[py, px]) * side], rtol=1e-3)
    assert "texels" in viewer.page.text_content("#footprint")


def test_orbit_zoom_pan_and_touch(viewer):
    page = viewer.page
    viewer.set(camera="oblique")
    box = page.locator("#view").bounding_box()
    cx, cy = box["x"] + SIZE / 2, box["y"] + SIZE / 2
    s0 = viewer.state()["cam"]
    page.mouse.move(cx, cy)
    page.mouse.down()
    page.mouse.move(cx + 40, cy + 30, steps=5)
    page.mouse.up()
    s1 = viewer.state()["cam"]
    assert s1["yaw"] != pytest.approx(s0["yaw"]) and s1["pitch"] > s0["pitch"]
    page.mouse.wheel(0, 300)
    page.wait_for_timeout(50)
    s2 = viewer.state()["cam"]
    assert s2["dist"] > s1["dist"] * 1.2
    page.mouse.move(cx, cy)
    page.mouse.down(button="right")
    page.mouse.move(cx + 50, cy, steps=5)
    page.mouse.up(button="right")
    s3 = viewer.state()["cam"]
    assert (s3["tx"], s3["ty"]) != pytest.approx((s2["tx"], s2["ty"])) and s3["dist"] == pytest.approx(s2["dist"])
    # Two touch pointers moving apart: pinch zoom in.
    page.evaluate("""([x, y]) => {
        const c = document.getElementById('view');
        const ev = (type, id, px) => c.dispatchEvent(new PointerEvent(type, {pointerId: id, pointerType: 'touch',
            clientX: px, clientY: y, bubbles: true, isPrimary: id === 11}));
        ev('pointerdown', 11, x - 10); ev('pointerdown', 12, x + 10);
        for (let i = 1; i <= 5; i++) { ev('pointermove', 11, x - 10 - 8 * i); ev('pointermove', 12, x + 10 + 8 * i); }
        ev('pointerup', 11, x - 50); ev('pointerup', 12, x + 50);
    }""", [cx, cy])
    s4 = viewer.state()["cam"]
    assert s4["dist"] < s3["dist"] * 0.4
    # A camera button puts the preset back exactly.
    page.click("button[data-camera=top]")
    page.wait_for_timeout(50)
    eye = page.evaluate("mpViewer.eye()")
    np.testing.assert_allclose(eye, CAMERAS["top"].eye, atol=1e-9)


def test_readouts_and_inputs_panel(viewer):
    page = viewer.page
    assert not page.is_visible("#inputs")
    viewer.set(camera="oblique")
    assert "ms/frame" in page.text_content("#fps") and "FPS" in page.text_content("#fps")
    page.check("#show-inputs")
    assert page.is_visible("#inputs")
    imgs = page.eval_on_selector_all("#inputs img", "els => els.map(e => [e.complete && e.naturalWidth > 0, e.alt])")
    assert len(imgs) == 3 and all(ok for ok, _ in imgs)
    page.uncheck("#show-inputs")
    assert not page.is_visible("#inputs")


def test_preset_picker(viewer):
    viewer.pick_preset("green")
    viewer.set(camera="oblique", scale=1.0, modeL=2, split=False, probes=2, aniso=16)
    got = viewer.pixels()
    assert psnr(got, moderngl_render(load_preset("green", PRESET_SIZE), "oblique", "ours")) >= MIN_PSNR


# ------------------------------------------------------------------------------ uploads

def _grey(side: int, seed: int) -> np.ndarray:
    # Smooth noise (a blurred random field) so the pattern has structure at any distance.
    from scipy.ndimage import gaussian_filter

    a = gaussian_filter(np.random.default_rng(seed).standard_normal((side, side)), 3, mode="wrap")
    return np.rint(255 * (a - a.min()) / (a.max() - a.min())).astype(np.uint8)


def _write(path, a):
    Image.fromarray(a).save(path)
    return path


def test_upload_valid_files_renders_them(viewer, tmp_path):
    n1 = _write(tmp_path / "n1.png", _grey(64, 1))
    n2 = _write(tmp_path / "n2.png", _grey(64, 2))
    y, x = np.mgrid[0:16, 0:16]
    cm = _write(tmp_path / "cm.png", np.stack([x * 16, y * 16, 255 - x * 8], -1).astype(np.uint8))
    page = viewer.page
    old = viewer.state()["pattern"]
    page.set_input_files("input[data-field=noise1]", str(n1))
    page.set_input_files("input[data-field=noise2]", str(n2))
    page.set_input_files("input[data-field=colormap]", str(cm))
    page.click("#upload")
    viewer.wait_pattern_change(old)
    assert page.text_content("#error") == ""
    viewer.set(camera="oblique", scale=1.0, modeL=2, split=False, probes=2, aniso=16)
    pattern = Pattern(NoiseField.from_images([str(n1), str(n2)], seed=0), Colormap.load(str(cm)))
    assert psnr(viewer.pixels(), moderngl_render(pattern, "oblique", "ours")) >= MIN_PSNR


def test_upload_bad_file_shows_message_and_keeps_pattern(viewer, tmp_path):
    page = viewer.page
    viewer.set(camera="oblique", modeL=2, split=False)
    before, pid = viewer.pixels(), viewer.state()["pattern"]
    flat = _write(tmp_path / "flat.png", np.full((64, 64), 90, np.uint8))
    page.click("#clear-files")
    page.set_input_files("input[data-field=noise1]", str(flat))
    page.set_input_files("input[data-field=colormap]", str(_write(tmp_path / "p.png", np.zeros((1, 8, 3), np.uint8))))
    page.click("#upload")
    page.wait_for_function("() => document.getElementById('error').textContent", timeout=60_000)
    msg = page.text_content("#error")
    assert "flat.png" in msg and "constant" in msg and "\n" not in msg
    assert viewer.state()["pattern"] == pid
    viewer.set()
    assert np.array_equal(viewer.pixels(), before)
    # Not an image at all: refused by the server with its message, pattern kept.
    (tmp_path / "notes.png").write_text("not a png")
    page.set_input_files("input[data-field=noise1]", str(tmp_path / "notes.png"))
    page.click("#upload")
    page.wait_for_function("() => document.getElementById('error').textContent.includes('notes.png')",
                           timeout=60_000)
    assert "PNG or JPEG" in page.text_content("#error") and viewer.state()["pattern"] == pid


def test_drop_one_noise_and_a_1d_map(viewer, tmp_path):
    """Drag and drop on the plane: one noise and a 1D colour map (1 pixel high)."""
    page = viewer.page
    noise = _write(tmp_path / "stone.png", _grey(64, 3)).read_bytes()
    ramp = np.stack([np.linspace(20, 240, 32), np.linspace(60, 200, 32), np.linspace(10, 90, 32)], -1)
    palette = _write(tmp_path / "palette.png", np.rint(ramp)[None].astype(np.uint8)).read_bytes()
    old = viewer.state()["pattern"]
    page.evaluate("""(files) => {
        const dt = new DataTransfer();
        for (const [name, b64] of files) {
            const bytes = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
            dt.items.add(new File([bytes], name, {type: 'image/png'}));
        }
        document.getElementById('view').dispatchEvent(new DragEvent('drop', {dataTransfer: dt, bubbles: true}));
    }""", [["palette.png", base64.b64encode(palette).decode()], ["stone.png", base64.b64encode(noise).decode()]])
    viewer.wait_pattern_change(old)
    assert page.text_content("#error") == ""
    info = json.loads(json.dumps(viewer.state()))
    assert "stone.png" in info["label"] and "palette.png" in info["label"]
    viewer.set(camera="grazing", scale=1.0, modeL=2, split=False, probes=2, aniso=16)
    pattern = Pattern(NoiseField.from_images([str(tmp_path / "stone.png")], seed=0),
                      Colormap.load(str(tmp_path / "palette.png")))
    assert psnr(viewer.pixels(), moderngl_render(pattern, "grazing", "ours")) >= MIN_PSNR
    bad = [entry for entry in viewer.logs if entry[0] == "pageerror"]
    assert bad == [], bad


# ------------------------------------------------------------------------------ toggles

def test_toggles_are_disabled_for_a_1d_map(viewer):
    """After the drop above the pattern is one noise and a 1D map: no cross term, no slopes."""
    assert viewer.state()["label"].startswith("stone.png")
    st = viewer.set(colourFilter="correlated", shading="specular", modeL=2)
    assert st["effective"] == {"correlated": False, "specular": False}
    assert viewer.page.is_disabled("#colour-filter") and viewer.page.is_disabled("#shading")
    assert viewer.page.input_value("#shading") == "colour"
    viewer.set(colourFilter="diagonal", shading="colour")


@pytest.fixture(scope="module")
def ridges(viewer):
    viewer.pick_preset("ridges")
    return load_preset("ridges", PRESET_SIZE)


@pytest.mark.parametrize("camera, scale", [("grazing", 1.0), ("oblique", 4.0)])
def test_correlated_colour_filter_matches_moderngl(viewer, ridges, camera, scale):
    """The toggle draws plane.frag's correlated variant with the covariance pyramid. The
    ridges' two noises are strongly correlated, so the filters differ visibly (on camo's
    independent noises they agree to within a few 8-bit steps)."""
    page = viewer.page
    viewer.set(camera=camera, scale=scale, modeL=2, split=False, probes=2, aniso=16, colourFilter="diagonal")
    diagonal = viewer.pixels()
    page.select_option("#colour-filter", "correlated")
    st = viewer.set()
    assert st["effective"]["correlated"] and page.text_content("#label-left") == "ours (correlated)"
    got = viewer.pixels()
    want = moderngl_render(ridges, camera, "ours", scale, colour_filter="correlated")
    want_diag = moderngl_render(ridges, camera, "ours", scale, colour_filter="diagonal")
    viewer.set(colourFilter="diagonal")
    assert psnr(got, want) >= MIN_PSNR, psnr(got, want)
    # Another image than the diagonal filter's, on the page and in moderngl alike.
    assert np.abs(got.astype(int) - diagonal.astype(int)).max() >= 8
    assert psnr(got, want) > psnr(got, want_diag) + 3.0, (psnr(got, want), psnr(got, want_diag))
    assert page.text_content("#error") == ""


def shading_render(pattern, camera: str, mode: str, scale: float = 1.0) -> np.ndarray:
    v = PerspectiveView(CAMERAS[camera], SIZE, SIZE, scale)
    return srgb8(render_shading(pattern, v, mode, Lighting(), "gpu", probes=2, max_aniso=16, spp=64))


@pytest.mark.parametrize("camera, scale", [("grazing", 1.0), ("oblique", 4.0)])
def test_shading_lean_matches_shading_renderer(viewer, ridges, camera, scale):
    """shading.frag served as ES 3.00, the light from shading.Lighting: the canvas is
    ShadingRenderer's image of the same view."""
    page = viewer.page
    page.select_option("#shading", "specular")
    # The mode selectors now list the shading modes.
    assert page.eval_on_selector_all("#mode-left option", "os => os.map(o => o.value)") == \
        ["unfiltered", "mean", "lean-diag", "lean", "reference"]
    st = viewer.set(camera=camera, scale=scale, shadeL="lean", split=False, probes=2, aniso=16)
    assert st["effective"]["specular"] and page.text_content("#label-left") == "specular: lean"
    got = viewer.pixels()
    want = shading_render(ridges, camera, "lean", scale)
    assert psnr(got, want) >= MIN_PSNR, psnr(got, want)
    # The cross term is there (the covariance pyramid is bound): closer to lean than to lean-diag.
    diag = shading_render(ridges, camera, "lean-diag", scale)
    assert psnr(got, want) > psnr(got, diag) + 3.0, (psnr(got, want), psnr(got, diag))
    # mean (the naive MIP of the normals) is another image.
    viewer.set(shadeL="mean")
    mean = viewer.pixels()
    assert psnr(mean, shading_render(ridges, camera, "mean", scale)) >= MIN_PSNR
    assert np.abs(mean.astype(int) - got.astype(int)).max() >= 8
    assert page.text_content("#error") == ""


def test_shading_split_screen_and_back_to_colour(viewer, ridges):
    page = viewer.page
    viewer.set(camera="grazing", scale=1.0, shading="specular", shadeL="unfiltered", shadeR="lean", split=True,
               splitX=0.5)
    both = viewer.pixels().astype(int)
    viewer.set(split=False, shadeL="lean")
    lean = viewer.pixels().astype(int)
    half = SIZE // 2
    assert np.array_equal(both[:, half + 1:], lean[:, half + 1:])
    assert page.text_content("#label-right") == ""
    page.select_option("#shading", "colour")
    st = viewer.set(modeL=2)
    assert not st["effective"]["specular"] and page.text_content("#label-left") == "ours"
    assert page.eval_on_selector_all("#mode-left option", "os => os.length") == len(viewer_page.PAGE_MODES)
    assert psnr(viewer.pixels(), moderngl_render(ridges, "grazing", "ours")) >= MIN_PSNR
    # (The refused uploads above logged their HTTP 400s: only script and shader errors count.)
    bad = [entry for entry in viewer.logs if entry[0] == "pageerror" or "shader" in entry[1]]
    assert bad == [], bad


# ------------------------------------------------------------------------------ bake overlay

_OVERLAY_BOX = """() => {
  const o = document.getElementById('overlay'), r = o.getBoundingClientRect(), c = document.getElementById('view').getBoundingClientRect();
  return {hidden: o.hidden, shown: getComputedStyle(o).display !== 'none', text: o.textContent, cls: o.className,
          top: r.top, bottom: r.bottom, left: r.left, right: r.right, vw: innerWidth, vh: innerHeight,
          ctop: c.top, cleft: c.left, cright: c.right};
}"""


def test_bake_overlay_is_on_the_canvas_while_baking_and_shows_errors(viewer):
    """The bake state shows over the top of the canvas, inside the viewport, while the bake
    request is pending (held here), is gone once the pattern is drawn, and an error shows there."""
    page = viewer.page
    if viewer.state()["label"].startswith("rings"):
        viewer.pick_preset("camo")
    held, mode = [], {"now": "hold"}

    def handle(route):
        if mode["now"] == "hold":
            held.append(route)
        elif mode["now"] == "fail":
            route.fulfill(status=500, content_type="application/json",
                          body=json.dumps({"error": "the bake broke: try again"}))
        else:
            route.continue_()

    page.route("**/api/preset", handle)
    try:
        old = viewer.state()["pattern"]
        page.click("#gallery button[data-preset='rings']")
        page.wait_for_function("() => !document.getElementById('overlay').hidden", timeout=30_000)
        box = page.evaluate(_OVERLAY_BOX)
        assert box["shown"] and "baking" in box["text"] and "rings" in box["text"] and box["cls"] == "busy", box
        # In the viewport, over the canvas's top rows, not below the fold.
        assert 0 <= box["top"] < box["bottom"] <= box["vh"] and 0 <= box["left"] < box["right"] <= box["vw"], box
        assert box["ctop"] <= box["top"] < box["ctop"] + SIZE / 2 and box["cleft"] <= box["left"] < box["cright"], box
        assert len(held) == 1
        mode["now"] = "pass"
        held.pop().continue_()
        viewer.wait_pattern_change(old)
        page.wait_for_function("() => document.getElementById('overlay').hidden", timeout=30_000)
        assert page.text_content("#error") == ""

        # A failed bake: its message replaces the bake state on the canvas.
        mode["now"] = "fail"
        page.click("#gallery button[data-preset='green']")
        page.wait_for_function("() => document.getElementById('overlay').className === 'failed'", timeout=30_000)
        box = page.evaluate(_OVERLAY_BOX)
        assert box["shown"] and "the bake broke" in box["text"] and 0 <= box["top"] < box["vh"], box
        assert "the bake broke" in page.text_content("#error")
        page.click("#overlay")
        assert page.evaluate("document.getElementById('overlay').hidden")
    finally:
        mode["now"] = "pass"
        for route in held:
            route.continue_()
        page.unroute("**/api/preset", handle)
    if not viewer.state()["label"].startswith("camo"):
        viewer.pick_preset("camo")
