"""``micropatterns bench --first-frame``: the example page's first frame, ``--web`` against
``--web --gpu-build``.

Camo (two 1024² examples, a 256² map; ``--preset``: another preset at 1024²; ``--quick``: 64²,
one load) is baked both ways into a temporary folder and served from 127.0.0.1; headless
Chromium (:data:`~.browser.FLAGS`, WebGL2 on llvmpipe here) opens each bake's
``example/index.html`` (768 × 512, ``probes=1``) 8 times, alternating, after one untimed load
of each. A load's time is navigation start to the first frame drawn and read back, as the page
stamps it (``window.mpReadyMs``); its bytes are those the page fetched. The GPU-build bake's
time includes decoding its examples and building the pyramids and the colour table on the GPU.

Each load is a fresh tab with its HTTP cache off (DevTools' ``Network.setCacheDisabled``; a
load that reads a cached response fails the bench) in one window that stays open for the run.
A fresh browser context per load opened a new headless window each time, and its browser UI
(the omnibox popup's WebUI renderer) spent 0.6-1.1 s of CPU during the load, on a 2-core
machine, beside the page measured; loads were 0.3-0.4 s slower for both bakes, and noisier
(docs/engine.md, "Measuring the first frame").

``link_mbit`` (``--link``): each tab's downloads throttled to that many megabits per second
(DevTools' ``Network.emulateNetworkConditions``, no added latency), for the first frame where
the download is not free, as it is from 127.0.0.1.
"""

from __future__ import annotations

import functools
import statistics
import tempfile
import threading
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path

from ..errors import MicropatternsError
from ..export.bake import write_bake
from ..export.encodings import WEB
from ..figures.pages import Table, text_table
from ..presets import load_preset
from .browser import launch, missing
from .machine import machine

LOADS = 8
QUERY = "size=768,512&probes=1"
BAKES = {"--web": WEB, "--web --gpu-build": WEB.with_(gpu_build=True)}


class _Quiet(SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


def _load(context, url: str, link_mbit: float | None = None) -> tuple[float, int]:
    """One load in a fresh tab of ``context``, its HTTP cache off (its downloads at ``link_mbit``
    Mbit/s when given): (seconds to the first frame, bytes fetched)."""
    page = context.new_page()
    try:
        cdp = context.new_cdp_session(page)
        cdp.send("Network.setCacheDisabled", {"cacheDisabled": True})
        if link_mbit is not None:   # (the throttle applies only with the Network domain on)
            cdp.send("Network.enable")
            cdp.send("Network.emulateNetworkConditions", {"offline": False, "latency": 0, "uploadThroughput": -1,
                                                          "downloadThroughput": link_mbit * 1e6 / 8})
        page.goto(url)
        page.wait_for_function("document.title === 'ready' || document.title === 'error'", timeout=300_000)
        err = page.evaluate("window.mpError || null")
        if err:
            raise MicropatternsError(f"the example page failed: {err}")
        ms, size, cached = page.evaluate("""() => {
          const all = performance.getEntriesByType('resource').concat(performance.getEntriesByType('navigation'));
          return [window.mpReadyMs, all.reduce((a, e) => a + (e.encodedBodySize || 0), 0),
                  all.filter((e) => e.transferSize === 0 && e.encodedBodySize > 0).map((e) => e.name)];
        }""")
        if cached:
            raise MicropatternsError(f"the first-frame bench read {cached[0]} from the HTTP cache: the load is not cold")
        return ms / 1000.0, int(size)
    finally:
        page.close()


def run_first_frame_bench(*, preset: str = "camo", quick: bool = False, link_mbit: float | None = None,
                          progress=None) -> dict:
    """Bake ``preset`` both ways, time LOADS loads of each example page; the results as a dict."""
    why = missing()
    if why:
        raise MicropatternsError(why)
    from playwright.sync_api import sync_playwright

    side, loads = (64, 1) if quick else (1024, LOADS)
    say = progress or (lambda _s: None)
    say(f"building {preset} at {side}²")
    pattern = load_preset(preset, side)
    result = {"machine": machine(), "preset": preset, "example_side": side, "loads": loads, "query": QUERY,
              "link_mbit": link_mbit, "bakes": {}}
    servers = []
    with tempfile.TemporaryDirectory(prefix="mp-first-frame-") as tmp, sync_playwright() as p:
        browser = launch(p)
        try:
            urls = {}
            for label, settings in BAKES.items():
                say(f"baking {label}")
                bake = write_bake(pattern, Path(tmp) / label.replace(" ", "_"), targets=("es300",), settings=settings)
                srv = ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_Quiet, directory=str(bake.path)))
                threading.Thread(target=srv.serve_forever, daemon=True).start()
                servers.append(srv)
                urls[label] = f"http://127.0.0.1:{srv.server_port}/example/index.html?{QUERY}"
                result["bakes"][label] = {"disk_bytes": sum(bake.files.values()), "seconds": []}
            context = browser.new_context()
            # The tab that keeps the window open: each load's tab opens and closes beside it.
            context.new_page()
            for label, url in urls.items():   # untimed: the window's and the GPU process's first-use costs
                say(f"{label}: untimed first load")
                _load(context, url, link_mbit)
            # The loads alternate, so a change in the machine's load falls on both bakes alike.
            for i in range(loads):
                for label, url in urls.items():
                    say(f"{label}: load {i + 1}/{loads}")
                    seconds, fetched = _load(context, url, link_mbit)
                    result["bakes"][label]["seconds"].append(seconds)
                    result["bakes"][label]["fetched_bytes"] = fetched
        finally:
            for srv in servers:
                srv.shutdown()
                srv.server_close()
            browser.close()
    for b in result["bakes"].values():
        b["median_s"] = statistics.median(b["seconds"])
    web, gpu = (result["bakes"][label]["median_s"] for label in BAKES)
    result["gpu_build_over_web"] = gpu / web
    return result


def format_first_frame_bench(result: dict) -> str:
    """The table ``bench --first-frame`` prints."""
    rows = [[label, f"{b['disk_bytes']:,d}", f"{b['fetched_bytes']:,d}", f"{min(b['seconds']):.2f}",
             f"{b['median_s']:.2f}", f"{max(b['seconds']):.2f}"] for label, b in result["bakes"].items()]
    table = Table(["bake", "on disk", "fetched", "min s", "median s", "max s"], rows)
    link = f"a {result['link_mbit']:g} Mbit/s link" if result.get("link_mbit") else "127.0.0.1, no throttling"
    return (f"first frame of the example page ({result['query']}), {result['preset']} {result['example_side']}², "
            f"{result['loads']} loads each over {link}, {result['machine']['cpu']} "
            f"({result['machine']['cpu_count']} CPUs)\n"
            + text_table(table)
            + f"\n--web --gpu-build / --web: {result['gpu_build_over_web']:.3f} (ratio of the medians)")
