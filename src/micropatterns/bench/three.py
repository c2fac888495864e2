"""``micropatterns bench --three DIR``: ms per frame of the three.js material in headless Chromium.

The package does not ship three.js: DIR is a three npm package folder (``npm install three``).
A small bake of shiny-stone (its slope pair: the shiny option's textures) is written into a
temporary folder next to a link to DIR and the bench page (``three_page/``, an ES module page
that imports ``three`` through an import map, as a user's page does), served on 127.0.0.1, and
Chromium with :data:`~micropatterns.bench.browser.FLAGS` (WebGL2 on llvmpipe) draws the
built-in rock and UV sphere (:mod:`micropatterns.mesh`) under one DirectionalLight with:

* ``standard``: a plain MeshStandardMaterial (rough, not metallic; the baseline);
* ``colour``: the same with the pattern's colour, world mapping (``mp.addTo``);
* ``triplanar``: the same, triplanar mapping;
* ``shiny``: the colour and the filtered normal and roughness (``shiny: true``);
* ``shiny-physical``: the same on a MeshPhysicalMaterial (the anisotropic lobe).

Every timed frame is ``renderer.render`` followed by a read back of the whole canvas (llvmpipe
draws only what is read). The settings are drawn in turn, one frame each, round after round
(as :func:`~micropatterns.bench.frames.interleaved`), so their ratios come from one run under
the same load; each row is the median over the rounds, each ratio is over ``standard`` on the
same mesh. Each row also gives the share of the canvas that one more, untimed frame covered (not the black
background): the mesh is in view and every setting draws it.
"""

from __future__ import annotations

import functools
import json
import statistics
import tempfile
import threading
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from pathlib import Path

import numpy as np

from ..core.settings import REALTIME
from ..errors import MicropatternsError
from ..export.bake import write_bake
from ..figures.pages import Table, text_table
from ..mesh import MeshView, builtin_mesh, place_camera
from ..presets import load_preset
from .browser import FLAGS, launch, missing
from .machine import machine

PRESET = "shiny-stone"
MESHES = ("rock", "sphere")
#: The settings in the page's order: name -> (base material, addTo's options or None for none).
SETTINGS = {
    "standard": ("standard", None),
    "colour": ("standard", {"mapping": "world"}),
    "triplanar": ("standard", {"mapping": "triplanar"}),
    "shiny": ("standard", {"mapping": "world", "shiny": True}),
    "shiny-physical": ("physical", {"mapping": "world", "shiny": True}),
}
BASELINE = "standard"
COVERAGE = 1.0
SCALE = 2.0
_FIX = "npm install three, then pass its folder (node_modules/three)"


def three_version(folder) -> str:
    """The version of the three npm package in ``folder``; raises MicropatternsError naming the
    fix when it is not one (no folder, no build/three.module.js, no version in package.json)."""
    root = Path(folder)
    if not root.is_dir():
        raise MicropatternsError(f"--three {folder}: no such folder; {_FIX}")
    if not (root / "build" / "three.module.js").is_file():
        raise MicropatternsError(f"--three {folder}: no build/three.module.js, not a three npm package; {_FIX}")
    try:
        version = json.loads((root / "package.json").read_text(encoding="utf-8")).get("version")
    except (OSError, ValueError, AttributeError):
        version = None
    if not isinstance(version, str) or not version:
        raise MicropatternsError(f"--three {folder}: package.json gives no version of three; {_FIX}")
    return version


class _Quiet(SimpleHTTPRequestHandler):
    def log_message(self, *args):   # the bench prints its table, not a line per request
        pass


def _serve(root: Path) -> ThreadingHTTPServer:
    srv = ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_Quiet, directory=str(root)))
    threading.Thread(target=srv.serve_forever, daemon=True).start()
    return srv


def mesh_scene(name: str, size: int) -> dict:
    """The page's cfg of one mesh: its triangles and its camera (:func:`place_camera`), z-up."""
    mesh = builtin_mesh(name)
    view = MeshView(mesh, place_camera(mesh, COVERAGE), size, size, SCALE, "world")
    forward, _, up = view.camera.basis()
    near, far = view.clip_range()
    return {"name": name, "positions": mesh.positions.tolist(), "normals": mesh.normals.tolist(),
            "indices": mesh.indices.tolist(), "eye": [float(x) for x in view.camera.eye],
            "forward": forward.tolist(), "up": up.tolist(), "fovDeg": float(np.degrees(view.camera.fov_y)),
            "near": near, "far": far}


def _site(root: Path, three_dir: Path, preset_size: int) -> None:
    write_bake(load_preset(PRESET, preset_size, estimator=REALTIME), root / "bake",
               inputs={"preset": PRESET, "preset_size": preset_size})
    (root / "three").symlink_to(three_dir.resolve(), target_is_directory=True)
    page = resources.files(__package__) / "three_page"
    for f in page.iterdir():
        if f.is_file():
            (root / f.name).write_bytes(f.read_bytes())


def run_three_bench(three_dir, *, quick: bool = False, progress=print) -> dict:
    """Measure (see the module docstring); returns the JSON-ready result. ``quick``: 96²
    frames, a 64² preset, 3 rounds (for tests; the numbers are not comparable)."""
    version = three_version(three_dir)
    why = missing()
    if why:
        raise MicropatternsError(why)
    from playwright.sync_api import sync_playwright

    size, preset_size, rounds, warmup = (96, 64, 3, 1) if quick else (256, 256, 15, 2)
    cfg = {"width": size, "height": size, "rounds": rounds, "warmup": warmup, "scale": SCALE,
           "settings": [{"name": k, "base": b, "options": o} for k, (b, o) in SETTINGS.items()],
           "meshes": [mesh_scene(m, size) for m in MESHES]}
    with tempfile.TemporaryDirectory(prefix="micropatterns-bench-three-") as tmp:
        root = Path(tmp)
        if progress:
            progress(f"  baking {PRESET} ({preset_size}² examples)")
        _site(root, Path(three_dir), preset_size)
        srv = _serve(root)
        try:
            with sync_playwright() as p:
                browser = launch(p)
                try:
                    page = browser.new_page()
                    page.goto(f"http://127.0.0.1:{srv.server_port}/index.html")
                    page.wait_for_function("document.title === 'ready' || document.title.startsWith('error')",
                                           timeout=60_000)
                    if page.title() != "ready":
                        raise MicropatternsError(f"the three.js bench page failed: {page.title()}")
                    if progress:
                        progress(f"  timing {len(SETTINGS)} settings x {len(MESHES)} meshes, {rounds} rounds")
                    res = page.evaluate("(cfg) => mpBench(cfg)", cfg)
                    chromium = browser.version
                finally:
                    browser.close()
        finally:
            srv.shutdown()
            srv.server_close()
    if res.get("error"):
        raise MicropatternsError(f"the three.js bench page failed: {res['error']}")
    rows = []
    for mesh in MESHES:
        times = res["ms"][mesh]
        base = statistics.median(times[BASELINE])
        for name in SETTINGS:
            ms = times[name]
            med = statistics.median(ms)
            rows.append({"mesh": mesh, "setting": name, "frames": len(ms), "ms_median": med, "ms_min": min(ms),
                         "over_standard": med / base, "covered": res["covered"][mesh][name], "ms": ms})
    return {"backend": "three", "quick": bool(quick), "three": version, "chromium": chromium,
            "renderer": res["renderer"], "flags": FLAGS, "canvas": [size, size], "preset": PRESET,
            "example_size": preset_size, "coverage": COVERAGE, "scale": SCALE, "rounds": rounds,
            "warmup_rounds": warmup, "settings": {k: {"base": b, "options": o} for k, (b, o) in SETTINGS.items()},
            "timings": rows, "machine": machine()}


def format_three_bench(result: dict) -> str:
    """The result as a terminal report."""
    w, h = result["canvas"]
    head = ["mesh", "setting", "frames", "ms/frame (median)", "ms/frame (min)", f"/ {BASELINE}", "mesh pixels"]
    table = Table(head, [
        [r["mesh"], r["setting"], r["frames"], f"{r['ms_median']:.2f}", f"{r['ms_min']:.2f}",
         f"{r['over_standard']:.2f}x", f"{100 * r['covered']:.0f} %"] for r in result["timings"]])
    return "\n".join([
        f"three.js {result['three']} in Chromium {result['chromium']}, WebGL2 renderer: {result['renderer']}",
        f"machine: {result['machine']['cpu']} ({result['machine']['cpu_count']} CPUs)",
        f"{w}x{h}, preset {result['preset']} ({result['example_size']}² examples), meshes at coverage "
        f"{result['coverage']:g}, scale {result['scale']:g}, one DirectionalLight; render + canvas read back "
        f"per frame, settings in turn over {result['rounds']} rounds",
        text_table(table),
    ])
