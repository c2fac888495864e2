"""``micropatterns bench --backend browser``: ms/frame of the WebGL2 viewer in headless Chromium.

The viewer (:mod:`micropatterns.viewer`) is served on an ephemeral 127.0.0.1 port with a
temporary cache, and Debian Chromium, driven through Playwright, renders preset ``camo``
(1024² examples) on a 1024² canvas: ours (filtered, the page's default setting, which is
:data:`micropatterns.core.settings.REALTIME`) and
unfiltered, on the oblique and grazing cameras. Every timed frame is the full frame —
plane.frag into the float target, the sRGB present pass — and ends with a read back of
the whole canvas, so the draw has run (llvmpipe renders only what is read). Ratios are of
numbers measured in the same run.

This module also holds the one list of Chromium flags (:data:`FLAGS`) that the browser
tests use (``tests/browser.py``; see DEVELOPERS.md).
"""

from __future__ import annotations

import shutil
import statistics
import tempfile
from pathlib import Path

from ..core.settings import REALTIME
from ..errors import MicropatternsError
from ..figures.pages import Table, text_table
from ..io.progress import progress as progress_bar
from ..viewer.cache import Cache
from ..viewer.server import ViewerServer
from .machine import machine

CHROMIUM = "/usr/bin/chromium"

#: Headless Chromium with WebGL2 on Mesa llvmpipe through ANGLE's GL-over-EGL backend.
_HEADLESS = [
    "--no-sandbox",
    "--headless=new",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
]
FLAGS = _HEADLESS + [
    # WebGL2 on llvmpipe
    "--use-angle=gl-egl",
    "--use-gl=angle",
    "--ignore-gpu-blocklist",
]
#: Headless Chromium with WebGL2 on SwiftShader (ANGLE over SwiftShader's Vulkan): the second
#: rasteriser the engine tests check against, whose interpolated varyings are the least exact.
WEBGL_SWIFTSHADER_FLAGS = _HEADLESS + ["--use-angle=swiftshader", "--use-gl=angle", "--enable-unsafe-swiftshader",
                                       "--ignore-gpu-blocklist"]
#: Headless Chromium with WebGPU on SwiftShader (the CPU; a page must come from 127.0.0.1, a
#: secure context). Its shader compiler is Tint, Dawn's: the tests validate WGSL with it.
WEBGPU_FLAGS = _HEADLESS + ["--enable-unsafe-webgpu", "--use-webgpu-adapter=swiftshader"]

CAMERAS = ("oblique", "grazing")
MODES = (("ours", 2), ("unfiltered", 0))


def chromium_path() -> str | None:
    """The Chromium executable: ``/usr/bin/chromium`` or ``chromium`` on the PATH."""
    if Path(CHROMIUM).exists():
        return CHROMIUM
    return shutil.which("chromium")


def missing() -> str | None:
    """Why the browser cannot be driven here (names the package to install), or None."""
    try:
        import playwright  # noqa: F401
    except ImportError:
        return "the Python package 'playwright' is missing: pip install playwright (never 'playwright install')"
    if chromium_path() is None:
        return "Debian package 'chromium' is missing: apt-get install chromium"
    return None


def launch(playwright):
    """A Chromium ``Browser`` with :data:`FLAGS`."""
    return playwright.chromium.launch(executable_path=chromium_path(), args=FLAGS, headless=True)


def open_viewer(browser, url: str, size: int, *, timeout_ms: int = 120_000):
    """A page of the viewer at ``url`` with a ``size``² canvas, once it has drawn its first
    frame; raises MicropatternsError with the page's message if it does not get there."""
    page = browser.new_page(viewport={"width": size + 320, "height": max(size, 600)})
    page.goto(f"{url}?size={size}x{size}")
    try:
        page.wait_for_function("() => window.mpViewer && (window.mpViewer.ready || "
                               "document.getElementById('error').textContent)", timeout=timeout_ms)
    except Exception:
        raise MicropatternsError(f"the viewer did not start within {timeout_ms // 1000} s") from None
    err = page.text_content("#error")
    if err:
        raise MicropatternsError(f"the viewer failed: {err}")
    return page


def run_browser_bench(*, quick: bool = False, progress: bool = True) -> dict:
    """Measure; returns the JSON-ready result (see the module docstring). ``progress``: a
    bar over the camera × mode settings on a terminal."""

    why = missing()
    if why:
        raise MicropatternsError(why)
    from playwright.sync_api import sync_playwright

    size, example, frames, warmup = (256, 128, 3, 1) if quick else (1024, 1024, 10, 2)
    rows = []
    with tempfile.TemporaryDirectory(prefix="micropatterns-bench-") as tmp:
        cache = Cache(tmp, preset_size=example)
        server = ViewerServer(cache, cache.preset("camo"), port=0).start()
        try:
            with sync_playwright() as p:
                browser = launch(p)
                try:
                    page = open_viewer(browser, server.url, size)
                    renderer = page.evaluate("mpViewer.renderer")
                    version = browser.version
                    with progress_bar(total=len(CAMERAS) * len(MODES), desc="bench", unit="setting",
                                      enabled=progress) as bar:
                        for cam in CAMERAS:
                            page.evaluate(f"mpViewer.set({{camera: '{cam}', scale: 1, split: false}})")
                            for name, mid in MODES:
                                bar.set_postfix_str(f"{cam} {name}")
                                ms = page.evaluate(f"mpViewer.bench({mid}, {frames}, {warmup})")
                                rows.append({"camera": cam, "mode": name, "frames": len(ms),
                                             "ms_median": statistics.median(ms), "ms_min": min(ms), "ms": ms})
                                bar.update()
                finally:
                    browser.close()
        finally:
            server.close()
    ratios = {}
    for cam in CAMERAS:
        t = {r["mode"]: r["ms_median"] for r in rows if r["camera"] == cam}
        ratios[cam] = t["ours"] / t["unfiltered"]
    return {
        "backend": "browser",
        "quick": bool(quick),
        "canvas": [size, size],
        "example_size": example,
        "preset": "camo",
        "probes": REALTIME.probes,
        "max_aniso": REALTIME.max_aniso,
        "renderer": renderer,
        "chromium": version,
        "flags": FLAGS,
        "timings": rows,
        "ours_over_unfiltered": ratios,
        "machine": machine(),
    }


def format_browser_bench(result: dict) -> str:
    """The result as a terminal report."""

    w, h = result["canvas"]
    lines = [
        f"browser: Chromium {result['chromium']}, WebGL2 renderer: {result['renderer']}",
        f"machine: {result['machine']['cpu']} ({result['machine']['cpu_count']} CPUs)",
        f"viewer frame {w}x{h}, preset {result['preset']} ({result['example_size']}² examples), "
        f"ours = probes {result['probes']}, aniso {result['max_aniso']}, mixture; "
        "full frame + canvas read back per frame",
        text_table(Table(["camera", "mode", "frames", "ms/frame (median)", "ms/frame (min)"], [
            [r["camera"], r["mode"], r["frames"], f"{r['ms_median']:.1f}", f"{r['ms_min']:.1f}"]
            for r in result["timings"]
        ])),
        "ours / unfiltered: " + ", ".join(f"{c} {v:.2f}x" for c, v in result["ours_over_unfiltered"].items()),
    ]
    return "\n".join(lines)
