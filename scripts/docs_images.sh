#!/usr/bin/env bash
# Regenerate the images of docs/ with the tool itself (`make docs-images`; a few minutes on
# two cores). `make docs` only builds the site from the committed images.
set -euo pipefail
cd "$(dirname "$0")/.."
MP=${MP:-.venv/bin/micropatterns}
PY=${PY:-.venv/bin/python}
IMG=docs/images
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
mkdir -p "$IMG/evaluate"

# User guide: one preset, aliased and filtered, on the grazing camera; other presets.
$MP render --preset camo --camera grazing --size 512x320 --filter unfiltered -o "$IMG/guide_unfiltered.png"
$MP render --preset camo --camera grazing --size 512x320 --filter ours -o "$IMG/guide_filtered.png"
$MP render --preset bark --camera oblique --size 384x256 -o "$IMG/guide_bark.png"
$MP render --preset rings --camera oblique --size 384x256 -o "$IMG/guide_rings.png"
$MP render --preset green --camera sweep --footprint 16 --size 256x128 -o "$IMG/guide_sweep.png"

# Engine integration, meshes and mappings: the commands written under each picture of
# docs/engine.md (tests/render/test_mapping_pictures.py runs them against these files).
for m in "sphere uv" "sphere world" "rock triplanar"; do
  set -- $m
  $MP render --preset camo --preset-size 128 --mesh "$1" --mapping "$2" --scale 2 --size 192x192 -q -o "$IMG/mapping_$2.png"
done

# How it works: the evaluate figures of preset camo (512² examples, a 256² region).
$MP evaluate --preset camo --preset-size 512 --size 256 --footprints 1,4,16,64 --out "$TMP/eval" > /dev/null
cp "$TMP"/eval/fig0*.png "$TMP/eval/error_vs_footprint.svg" "$IMG/evaluate/"

# Engine integration: the bake's own example page, in headless Chromium.
$MP bake --preset camo --preset-size 512 -o "$TMP/bake" > /dev/null
$PY - "$TMP/bake" "$IMG/example_page.png" <<'PYEOF'
import functools, sys, threading
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from playwright.sync_api import sync_playwright
from micropatterns.bench.browser import launch

class Quiet(SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass

srv = ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(Quiet, directory=sys.argv[1]))
threading.Thread(target=srv.serve_forever, daemon=True).start()
with sync_playwright() as p:
    browser = launch(p)
    page = browser.new_page(viewport={"width": 512, "height": 320})
    page.goto(f"http://127.0.0.1:{srv.server_port}/example/index.html?size=512,320&probes=2")
    page.wait_for_function("document.title === 'ready' || document.title === 'error'", timeout=300_000)
    err = page.evaluate("window.mpError || null")
    if err:
        sys.exit(f"example page: {err}")
    page.locator("canvas").screenshot(path=sys.argv[2])
    browser.close()
srv.shutdown()
PYEOF
# The viewer's design panel (docs/viewer.md, "Designing a pattern"): docs/designs/stone.json, served
# by the viewer and drawn in headless Chromium.
$PY - "$TMP/viewcache" docs/designs/stone.json "$IMG/viewer_design.png" <<'PYEOF'
import sys
from playwright.sync_api import sync_playwright
from micropatterns.bench.browser import launch
from micropatterns.design.spec import load_design
from micropatterns.viewer.cache import Cache
from micropatterns.viewer.designs import bake_design
from micropatterns.viewer.server import ViewerServer

cache = Cache(sys.argv[1], preset_size=128)
srv = ViewerServer(cache, bake_design(cache, load_design(sys.argv[2]).canonical()), port=0).start()
with sync_playwright() as p:
    browser = launch(p)
    page = browser.new_page(viewport={"width": 980, "height": 1180})
    page.goto(f"{srv.url}?size=660x500")
    page.wait_for_function("() => (window.mpViewer && mpViewer.ready) || document.getElementById('error').textContent",
                           timeout=300_000)
    if page.text_content("#error"):
        sys.exit(f"viewer: {page.text_content('#error')}")
    page.evaluate("mpViewer.set({camera: 'oblique', scale: 1.5})")
    page.wait_for_function("() => document.querySelectorAll('#inputs canvas.hist[data-bins]').length === 2")
    page.screenshot(path=sys.argv[3])
    browser.close()
srv.close()
PYEOF
echo "wrote $IMG"
