"""Colour edits drawn in the page (viewer/static/live_table.js), in headless Debian Chromium.

* The page's port of a design's colour map (design_texels.js) gives Python's
  ``design_colormap`` texels on random stop and key designs (the drift test of the fold).
* A colour edit (a key, a brush stroke, a stop) is drawn on the GPU before the server answers;
  its live colour table matches the table of the server's bake of the same design (≥ 60 dB).
* The time from the release to the new pattern drawn (median of several edits, a 1024×768
  canvas at ½ resolution, 512² examples), its stages (the panel, the map's texels, the table's GPU
  passes waited for, the frame) and the same view's frame drawn again unchanged go to
  test-artifacts/design_live.json: a report, not a timed assertion. A brush stroke is drawn
  twice over: its moves back to back (the worst case) and paced as a pointer's events come,
  16 ms apart and the release 16 ms after the last move; for both, the release and the last dab
  to the stroke drawn. The frame counted is the one whose table is the committed map's.
* A colour edit's frame redraws only the colour lookups, on the probe moments the page kept of
  the view (colour_pass.js): the same image as the one-pass frame (≥ 60 dB, float target),
  for a 2D and a 1D map and with more probes a pixel than it keeps; a key's or a stop's colour
  edit is drawn from the frame and its key's response kept (key_edit.js), the one-pass frame of
  its table to float rounding (≥ 60 dB); the frames' times, alternating, go to
  test-artifacts/design_colour_pass.json.
* A noise edit (the server's bake) compiles no program and fetches no colour table (the last
  pattern's are the same); its parts, from the release to the first frame, at 512² and 1024²
  go to test-artifacts/design_noise.json.

Never skips: without Chromium or Playwright the ``browser`` fixture fails with the fix.
"""

from __future__ import annotations

import base64
import json
import statistics
import time

import browser as chromium
import numpy as np
import pytest
from test_design_browser import open_designer

from micropatterns.design.build import design_colormap
from micropatterns.design.spec import parse_design
from micropatterns.export.load import load_bake
from micropatterns.viewer.bundle import trim
from micropatterns.viewer.page import texel_names, texel_paths

FLOOR_DB = 60.0
W, H = 1024, 768
POINTER_S = 0.016   # a pointer's events at 60 Hz: the paced stroke's moves and its release


@pytest.fixture(scope="module")
def live(browser, tmp_path_factory):
    with open_designer(browser, tmp_path_factory.mktemp("design-live"), W, H, "&res=0.5") as (page, _, cache):
        yield page, cache


def settle(page, bakes: int) -> dict:
    page.wait_for_function("(b) => { const s = mpDesign.state; return s.bakes >= b && !s.baking && !s.queued; }",
                           arg=bakes, timeout=120_000)
    assert page.text_content("#error") == "", page.text_content("#error")
    return page.evaluate("mpDesign.state")


def _design_doc(colormap: dict, channels: int) -> dict:
    noise = {"generator": "spectral", "noise1": {"spectrum": "band", "scale": 8.0}}
    if channels == 2:
        noise["noise2"] = {"spectrum": "band", "scale": 8.0}
    return {"format": "micropatterns-design", "version": 1, "size": 64, "noise": noise, "colormap": colormap}


def _random_maps(rng) -> list[dict]:
    hexc = lambda: "#" + "".join(f"{v:02x}" for v in rng.integers(0, 256, 3))  # noqa: E731
    maps = []
    for smooth in (True, False):
        for n in (1, 2, 5):
            pos = np.sort(rng.choice(np.arange(1001), n, replace=False)) / 1000
            maps.append({"stops": [[float(p), hexc()] for p in pos], "smooth": smooth})
    for side, res, dabs in ((2, 128, 0), (3, 64, 7), (4, 32, 20)):
        maps.append({"keys": [[hexc() for _ in range(side)] for _ in range(side)], "resolution": res,
                     "paint": [[round(float(rng.random()), 3), round(float(rng.random()), 3),
                                round(float(rng.uniform(0.02, 0.3)), 3), hexc()] for _ in range(dabs)]})
    return maps


def test_page_colour_map_is_pythons(live):
    page, _ = live
    rng = np.random.default_rng(31)
    for cm in _random_maps(rng):
        doc = _design_doc(cm, 1 if "stops" in cm else 2)
        want = design_colormap(parse_design(json.dumps(doc)))
        res = list(want.resolution)
        got = page.evaluate("""async ([cm, res]) => {
            const { designTexels } = await import('/design_texels.js');
            const t = designTexels(cm, res), u = new Uint8Array(t.buffer); let s = '';
            for (let i = 0; i < u.length; i += 0x8000) s += String.fromCharCode(...u.subarray(i, i + 0x8000));
            return btoa(s); }""", [cm, res])
        texels = np.frombuffer(base64.b64decode(got), np.float64).reshape(want.texels.shape)
        np.testing.assert_allclose(texels, want.texels, rtol=0, atol=1e-12, err_msg=json.dumps(cm))


def _db(got, want) -> float:
    err = float(np.sqrt(np.mean((got.astype(np.float64) - want) ** 2)))
    return float("inf") if err == 0 else 20.0 * np.log10(float(np.abs(want).max()) / err)


def _server_table(cache, page) -> np.ndarray:
    pid = page.evaluate("mpViewer.state.pattern")
    cache.live.settle(pid)      # drawn from memory: its entry is written after the page's frame
    _, blobs = load_bake(cache.bake_dir(pid), check_ktx2=False)
    return blobs["colour_table"]


def _live_table(page) -> np.ndarray:
    t = page.evaluate("mpDesign.liveTable()")
    assert t is not None, "no colour table was drawn live"
    return np.frombuffer(base64.b64decode(t["rgba"]), np.float32).reshape(t["height"], t["width"], 4)


def test_colour_edits_are_drawn_live(live):
    """Each colour edit is drawn before the server's bake (``lives`` counts them), its table
    matches the server's for the same design, and the latencies go to the artifact."""
    page, cache = live
    page.click("#d-new")
    st = settle(page, 1)
    page.evaluate("mpViewer.set({camera: 'oblique', split: false, modeL: 2})")
    rows = {"key": [], "brush": [], "brush_paced": [], "stop": []}
    gaps = []   # the paced strokes' event intervals as sent (s)
    worst = np.inf

    def edit(kind, action):
        nonlocal st, worst
        lives, bakes, ahead = st["lives"], st["bakes"], st["ahead"]
        # A user's edit follows a still view: the page has kept its probes (colour_pass.js).
        page.wait_for_function("() => mpViewer.colourPass.ready", timeout=10_000)
        drawn = page.evaluate("mpViewer.colourPass.drawn")
        action()
        page.wait_for_function("(n) => mpDesign.state.lives > n", arg=lives, timeout=10_000)
        got = page.evaluate("mpDesign.state")
        # The bakes the page had shown when it drew the edit (not when this test asks: under
        # load the server's bake may answer between the page's draw and the test's question).
        assert got["liveBakes"] == bakes, "the live draw came after the server's bake"
        # A key edit drawn from the keys' responses builds its table after its frame.
        page.wait_for_function("() => mpDesign.state.liveStages.table !== null", timeout=10_000)
        got["liveStages"] = page.evaluate("mpDesign.state.liveStages")
        assert page.evaluate("mpViewer.colourPass.drawn") == drawn + 1, f"{kind} edit: not drawn from the kept probes"
        st = settle(page, bakes + 1)
        # The frame counted sampled the table of the map committed, not a stroke's dabs so far.
        assert got["liveMap"] == st["design"]["colormap"], f"{kind} edit: its frame is not the committed map's"
        extra = {}
        if kind.startswith("brush"):
            extra = {"last_dab_ms": round(got["lastDabMs"], 1),
                     "builds_before_release": got["ahead"]["builds"] - ahead["builds"],
                     "build_ms_before_release": round(got["ahead"]["ms"] - ahead["ms"], 1)}
        assert st["shown"]["colormap"] == st["design"]["colormap"]
        db = _db(_live_table(page)[..., :3], _server_table(cache, page)[..., :3])
        worst = min(worst, db)
        assert db >= FLOOR_DB, f"{kind} edit: the live table is {db:.1f} dB from the server's"
        # The same view drawn again, nothing changed: what any frame of this pattern costs.
        plain = page.evaluate("mpViewer.bench(mpViewer.state.modeL, 1, 0)[0]")
        # Whether the edit is the first of its kind: the first key and the first stop edit are
        # the first live tables their patterns' programs sample.
        rows[kind].append({"first": not rows[kind], "from_keys": got["lastLiveFromKeys"],
                           "live_ms": round(got["lastLiveMs"], 1), "server_ms": round(st["lastBakeMs"]),
                           **{f"{k}_ms": round(v, 1) for k, v in got["liveStages"].items()},
                           "plain_frame_ms": round(plain, 1), **extra})

    for colour in ("#00a0ff", "#ff2040", "#30c050", "#e0e0a0"):
        edit("key", lambda c=colour: page.fill("#d-key-1-1", c))
    page.locator("#d-paint").scroll_into_view_if_needed()
    box = page.locator("#d-paint").bounding_box()
    for dy in (30, 80):
        def stroke(dy=dy):
            page.fill("#d-brush-colour", "#ffd000")
            page.mouse.move(box["x"] + 20, box["y"] + dy)
            page.mouse.down()
            page.mouse.move(box["x"] + 100, box["y"] + dy + 10, steps=5)
            page.mouse.up()
        edit("brush", stroke)
    for dy in (55, 105):
        def paced(dy=dy):
            # The same stroke's five moves and its release, each POINTER_S after the one before
            # (on a clock: a late event does not delay the next ones).
            page.fill("#d-brush-colour", "#40ff80")
            page.mouse.move(box["x"] + 20, box["y"] + dy)
            page.mouse.down()
            t = sent = time.perf_counter()
            for i in range(1, 7):
                t += POINTER_S
                time.sleep(max(0.0, t - time.perf_counter()))
                gaps.append(time.perf_counter() - sent)
                sent = time.perf_counter()
                if i < 6:
                    page.mouse.move(box["x"] + 20 + 16 * i, box["y"] + dy + 2 * i)
                else:
                    page.mouse.up()
        edit("brush_paced", paced)
    # Each paced stroke's table was built, dab by dab, before its release (stroke_ahead.js).
    assert all(r["builds_before_release"] >= 1 for r in rows["brush_paced"]), rows["brush_paced"]
    page.select_option("#d-count", "1")       # a noise edit: the server draws it
    st = settle(page, st["bakes"] + 1)
    page.click("#d-bar .stop >> nth=1")
    for colour in ("#20c040", "#c04020", "#4060e0", "#a0a0a0"):
        edit("stop", lambda c=colour: page.fill("#d-stop-colour", c))

    res = page.evaluate("mpViewer.state.resolution")
    # A key or stop edit finds the responses of its map's colours kept (key_edit.js); a brush
    # stroke (new dabs: new responses) does not.
    assert all(r["from_keys"] for r in rows["key"] + rows["stop"]), rows
    assert not any(r["from_keys"] for r in rows["brush"] + rows["brush_paced"])
    report = {"canvas": f"{W}x{H}", "drawn": f"{res['width']}x{res['height']}", "examples": "512²",
              "renderer": page.evaluate("mpViewer.renderer"),
              **{f"median_{c}_ms": {k: statistics.median(r[f"{c}_ms"] for r in v) for k, v in rows.items()}
                 for c in ("live", "panel", "texels", "table", "frame", "plain_frame")},
              **{f"first_{c}_ms": {k: v[0][f"{c}_ms"] for k, v in rows.items()} for c in ("live", "frame")},
              "median_last_dab_ms": {k: statistics.median(r["last_dab_ms"] for r in rows[k]) for k in ("brush", "brush_paced")},
              "paced_gap_ms": [round(1000 * min(gaps), 1), round(1000 * statistics.median(gaps), 1), round(1000 * max(gaps), 1)],
              "worst_table_db": round(worst, 1), "edits": rows}
    chromium.ARTIFACTS.mkdir(exist_ok=True)
    (chromium.ARTIFACTS / "design_live.json").write_text(json.dumps(report, indent=1), encoding="utf-8")
    print(report)


def test_cancelled_stroke_leaves_the_table(live):
    """A stroke's table built while it is drawn (stroke_ahead.js) goes back to the design's map
    when the stroke is cancelled: no commit, the same table bit for bit, its map on screen."""
    page, _ = live
    design = page.evaluate("mpDesign.state.design")
    if design is None or "keys" not in design["colormap"] or page.evaluate("mpDesign.liveTable()") is None:
        page.click("#d-new")
        settle(page, page.evaluate("mpDesign.state.bakes") + 1)
        page.fill("#d-key-1-1", "#2080c0")      # a live table on screen
        settle(page, page.evaluate("mpDesign.state.bakes") + 1)
    before, st = _live_table(page), page.evaluate("mpDesign.state")
    page.locator("#d-paint").scroll_into_view_if_needed()
    box = page.locator("#d-paint").bounding_box()
    page.fill("#d-brush-colour", "#ff00ff")
    page.mouse.move(box["x"] + 30, box["y"] + 40)
    page.mouse.down()
    for i in range(1, 4):
        page.mouse.move(box["x"] + 30 + 20 * i, box["y"] + 40)
    builds = st["ahead"]["builds"]
    page.wait_for_function("(n) => mpDesign.state.ahead.builds > n", arg=builds, timeout=10_000)
    assert np.any(_live_table(page) != before), "the stroke was not built before its release"
    builds = page.evaluate("mpDesign.state.ahead.builds")
    page.dispatch_event("#d-paint", "pointercancel")
    page.wait_for_function("(n) => mpDesign.state.ahead.builds > n", arg=builds, timeout=10_000)
    page.mouse.up()
    got = page.evaluate("mpDesign.state")
    assert got["history"] == st["history"] and got["design"] == st["design"], "a cancelled stroke was committed"
    on_screen = page.evaluate("async () => (await import('/live_table.js')).mapOnScreen()")
    assert on_screen == st["design"]["colormap"]
    np.testing.assert_array_equal(_live_table(page), before)


# The page's float target read back as base64 of RGBA float32 (read(), in the scripts below).
_READ_TARGET = """
    const g = await import('/gl.js'), gl = g.gl;
    const read = () => {
        const t = g.target, a = new Float32Array(t.w * t.h * 4);
        gl.bindFramebuffer(gl.FRAMEBUFFER, t.fbo);
        gl.readPixels(0, 0, t.w, t.h, gl.RGBA, gl.FLOAT, a);
        gl.bindFramebuffer(gl.FRAMEBUFFER, null);
        const u = new Uint8Array(a.buffer); let s = '';
        for (let i = 0; i < u.length; i += 0x8000) s += String.fromCharCode(...u.subarray(i, i + 0x8000));
        return btoa(s);
    };"""

# The float target after a colour-only frame (from the kept probes) and after the one-pass
# frame of the same view, and how many frames the kept probes drew meanwhile.
_TWO_FRAMES = """async () => {""" + _READ_TARGET + """
    const r = await import('/renderer.js');
    const n = mpViewer.colourPass.drawn;
    r.frame(null, true);
    const kept = read(), used = mpViewer.colourPass.drawn - n;
    r.frame(null, false);
    const full = read(), ms = { colour_pass: [], full: [] };
    // Their times, alternating: what a colour edit's frame costs, and what it cost before.
    for (let i = 0; i < 5; i++) {
        ms.colour_pass.push(r.frame(null, true));
        ms.full.push(r.frame(null, false));
    }
    return { used, kept, full, w: g.target.w, h: g.target.h, ms };
}"""


# A key edit's frame from the keys' responses (key_edit.js) and the one-pass frame of the same
# edit's table, then both frames' times alternating; the map on screen is drawn back after.
_KEY_EDIT = """async ([key, colour]) => {""" + _READ_TARGET + """
    const r = await import('/renderer.js');
    const k = await import('/key_edit.js'), lt = await import('/live_table.js');
    const was = JSON.parse(JSON.stringify(lt.mapOnScreen())), cm = JSON.parse(JSON.stringify(was));
    if (cm.keys) cm.keys[Math.floor(key / cm.keys[0].length)][key % cm.keys[0].length] = colour;
    else cm.stops[key][1] = colour;
    const edit = k.keyEdit(cm);
    if (!edit) return null;
    const n = mpViewer.colourPass.drawn;
    r.frame(null, edit);
    const kept = read(), used = mpViewer.colourPass.drawn - n;
    lt.drawLive(cm);
    r.frame(null, false);
    const full = read(), ms = { key_edit: [], colour_pass: [] };
    for (let i = 0; i < 5; i++) {
        ms.key_edit.push(r.frame(null, edit));
        ms.colour_pass.push(r.frame(null, true));
    }
    lt.drawLive(was);
    r.frame(null, false);
    return { used, kept, full, w: g.target.w, h: g.target.h, ms };
}"""


def test_colour_pass_draws_the_full_frame(live):
    """A colour-only frame (colour_pass.frag's lookups on the kept probe moments) is the
    one-pass frame's image: a 2D map (keys), the same with 2 probes a cell (up to 16 a pixel,
    more than the 4 kept: those pixels walk their probes) and a 1D map (stops)."""
    page, _ = live
    page.click("#d-new")
    st = settle(page, page.evaluate("mpDesign.state.bakes") + 1)
    report = {}

    def check(name, script=_TWO_FRAMES, arg=None):
        page.wait_for_function("() => mpViewer.colourPass.ready", timeout=10_000)
        got = page.evaluate(script, arg)
        assert got is not None, f"{name}: the key edit was not drawn from the keys' responses"
        assert got["used"] == 1, f"{name}: the colour-only frame did not draw from the kept probes"
        shape = (got["h"], got["w"], 4)
        kept = np.frombuffer(base64.b64decode(got["kept"]), np.float32).reshape(shape)[..., :3]
        full = np.frombuffer(base64.b64decode(got["full"]), np.float32).reshape(shape)[..., :3]
        db = _db(kept, full.astype(np.float64))
        report[name] = {"db": round(db, 1) if np.isfinite(db) else "equal",
                        "max_abs": float(np.abs(kept - full).max()),
                        **{f"{k}_ms": [round(x, 1) for x in v] for k, v in got["ms"].items()},
                        **{f"median_{k}_ms": round(statistics.median(v), 1) for k, v in got["ms"].items()}}
        assert db >= FLOOR_DB, f"{name}: the colour-only frame is {db:.1f} dB from the full frame"

    page.evaluate("mpViewer.set({camera: 'oblique', split: false, modeL: 2})")
    check("keys, oblique")
    # A key edit drawn from the keys' responses: the one-pass frame of its table, to float
    # rounding; two keys, of the first and the second target of responses (three keys each).
    for k, colour in ((2, "#20d0f0"), (3, "#f02060")):
        check(f"key {k} edit, oblique", _KEY_EDIT, [k, colour])
    page.evaluate("mpViewer.set({probes: 2})")
    check("keys, oblique, probes 2")
    page.evaluate("mpViewer.set({probes: 1})")
    page.select_option("#d-count", "1")
    settle(page, st["bakes"] + 1)
    check("stops, oblique")
    check("stop 1 edit, oblique", _KEY_EDIT, [1, "#30f080"])
    chromium.ARTIFACTS.mkdir(exist_ok=True)
    (chromium.ARTIFACTS / "design_colour_pass.json").write_text(json.dumps(report, indent=1), encoding="utf-8")
    print(report)


def test_noise_edit_parts(live):
    """A noise edit (the second noise's scale) goes through the server: its parts from the
    release to the new pattern's first frame (the request, the server's bake and page JSON,
    the files, their decoding, the programs, the upload, the frame) at 512² and 1024² go to
    test-artifacts/design_noise.json, a report, not a timed assertion."""
    page, cache = live
    page.click("#d-new")
    st = settle(page, page.evaluate("mpDesign.state.bakes") + 1)
    page.evaluate("mpViewer.set({camera: 'oblique', split: false, modeL: 2})")
    report = {"canvas": f"{W}x{H}", "renderer": page.evaluate("mpViewer.renderer")}
    for size in (512, 1024):
        if st["design"]["size"] != size:
            page.select_option("#d-size", str(size))
            st = settle(page, st["bakes"] + 1)
        rows = []
        for _ in range(3):
            old = page.evaluate("mpViewer.state.pattern")
            page.focus("#d-noise2-scale")
            page.keyboard.press("ArrowRight")
            st = settle(page, st["bakes"] + 1)
            assert page.evaluate("mpViewer.state.pattern") != old, "the noise edit drew the old pattern"
            parts = st["bakeStages"]
            assert parts["drawn"] >= parts["request"] > 0 and parts["server_bake"] > 0, parts
            # The last pattern's programs, and its colour table (the map did not change).
            assert parts["compiled"] == 0, parts
            pid = page.evaluate("mpViewer.state.pattern")
            cache.live.settle(pid)      # the page drew it from memory; its entry is written after
            # The texels came with the answer, each file without its trailing zero channels.
            manifest = cache.manifest(pid)
            sent = [trim(p.read_bytes(), manifest["files"][n])[0]
                    for n, p in zip(texel_names(manifest, table=False), texel_paths(cache, pid, table=False))]
            assert parts["bundled"] and parts["bytes"] == sum(map(len, sent)), parts
            rows.append({k: round(v, 1) for k, v in parts.items()})
        report[f"{size}"] = {"median": {k: statistics.median(r[k] for r in rows) for k in rows[0]}, "edits": rows}
    chromium.ARTIFACTS.mkdir(exist_ok=True)
    (chromium.ARTIFACTS / "design_noise.json").write_text(json.dumps(report, indent=1), encoding="utf-8")
    print(json.dumps({k: v["median"] for k, v in report.items() if isinstance(v, dict)}))


def test_a_design_answer_gives_the_page_the_bake_files(live):
    """The texels of a design's answer (micropatterns.viewer.bundle), with upload.js's zeros put
    back: every file's SHA-256 is its manifest's (the files of the cache entry, byte for byte)."""
    page, _ = live
    if page.evaluate("mpDesign.state.design") is None:
        page.click("#d-new")
        settle(page, page.evaluate("mpDesign.state.bakes") + 1)
    got = page.evaluate("""async () => {
      const { withZeros } = await import('/upload.js');
      const { fetchAnswer } = await import('/state.js');
      const design = structuredClone(mpDesign.state.design);
      design.noise.noise2.scale += 0.25;
      const { body: info } = await fetchAnswer('/api/design', { method: 'POST', body: JSON.stringify(design),
        headers: { 'Content-Type': 'application/json', 'X-Page-Texels': '' } });
      const b = info.bundle, out = {};
      let at = b.at;
      for (const [i, name] of b.names.entries()) {
        const full = withZeros(b.data.slice(at, at + b.bytes[i]), info.bake_manifest.files[name], b.sent[i]);
        at += b.bytes[i];
        const digest = new Uint8Array(await crypto.subtle.digest('SHA-256', full));
        out[name] = [b.sent[i], Array.from(digest, (x) => x.toString(16).padStart(2, '0')).join('')];
      }
      return { out, files: info.bake_manifest.files };
    }""")
    assert set(got["out"]) >= {"moments_l0", "covariance_l0", "colour_table"}
    for name, (sent, digest) in got["out"].items():
        assert digest == got["files"][name]["sha256"], name
    assert got["out"]["moments_l0"][0] == 2 and got["out"]["covariance_l0"][0] == 0
    # Channels that share no word (3 of 4 float16, 1 of 3 float32, 3 of 4 sRGB8): byte by byte.
    for dtype, ch, sent in (("float16", 4, 3), ("float32", 3, 1), ("srgb8", 4, 3)):
        item = {"float16": 2, "float32": 4, "srgb8": 1}[dtype]
        full = np.arange(5 * 3 * ch * item, dtype=np.uint8).reshape(15, ch * item)
        full[:, sent * item:] = 0
        part = full[:, :sent * item].tobytes()
        back = page.evaluate("""async ([part, file, sent]) => {
          const { withZeros } = await import('/upload.js');
          return Array.from(new Uint8Array(withZeros(new Uint8Array(part).buffer, file, sent)));
        }""", [list(part), {"shape": [5, 3, ch], "dtype": dtype}, sent])
        assert bytes(back) == full.tobytes(), (dtype, ch, sent)


# The table of a map built again after a brush stroke, only where the stroke's change reaches
# (gpu-table.js's rectangles), against a table built whole; then both builds' times, alternating,
# for the first stroke.
_STROKE_TABLE = """async (strokes) => {
    const { passes } = await import('/gpu-passes.js');
    const { colourTableBuilder } = await import('/gpu-table.js');
    const { tableWeights } = await import('/gpu-weights.js');
    const { designTexels } = await import('/design_texels.js');
    const { gl } = await import('/gl.js');
    const { S } = await import('/state.js');
    const px = passes(gl), whole = { ...px, rects: false };
    const table = S.manifest.colour_table, res = S.manifest.colormap.resolution;
    const weights = tableWeights(table, res);
    const cm = structuredClone(mpDesign.state.design.colormap);
    const maps = [Float32Array.from(designTexels(cm, res))];
    for (const s of strokes) { cm.paint.push(...s); maps.push(Float32Array.from(designTexels(cm, res))); }
    const part = colourTableBuilder(px, table, res, weights), full = colourTableBuilder(whole, table, res, weights);
    const read = (b) => px.read(b.texture, 0, b.width, b.height);
    const diffs = [];
    part.build(maps[0]);
    for (const m of maps.slice(1)) {
        part.build(m);
        full.build(m);
        const a = read(part), b = read(full);
        diffs.push(a.reduce((d, v, i) => Math.max(d, Math.abs(v - b[i])), 0));
    }
    const again = read(part);
    part.build(maps[maps.length - 1]);   // the same map: nothing drawn
    const same = read(part).every((v, i) => v === again[i]);
    const ms = { part: [], full: [] };
    const time = (b, m) => { const t0 = performance.now(); b.build(m); px.read(b.texture, 0, 1, 1); return performance.now() - t0; };
    for (let i = 0; i < 5; i++) {
        const m = maps[i % 2];   // the first stroke painted, then taken off
        ms.part.push(time(part, m));
        ms.full.push(time(full, m));
    }
    part.dispose(); full.dispose();
    return { diffs, same, ms };
}"""


def test_brush_stroke_redraws_the_table_where_it_reaches(live):
    """A brush stroke's table is redrawn only in the rows and columns whose blur reads its
    dabs' texels (gpu-table.js), and it is the table built whole, bit for bit; the times of both
    builds, alternating, go to test-artifacts/design_stroke_table.json."""
    page, _ = live
    if page.evaluate("mpDesign.state.design") is None:
        page.click("#d-new")
        settle(page, page.evaluate("mpDesign.state.bakes") + 1)
    # The first stroke of the test above (its dabs as the page commits them), one lower down,
    # and one dab at the map's corner.
    line = lambda y: [[round(0.154 + 0.123 * i, 3), round(y - 0.0155 * i, 3), 0.06, "#ffd000"] for i in range(6)]  # noqa: E731
    strokes = [line(0.769), line(0.4), [[0.99, 0.02, 0.1, "#2040ff"]]]
    got = page.evaluate(_STROKE_TABLE, strokes)
    assert got["diffs"] == [0.0, 0.0, 0.0], got["diffs"]
    assert got["same"]
    report = {"renderer": page.evaluate("mpViewer.renderer"), "strokes": strokes,
              **{f"median_{k}_ms": statistics.median(v) for k, v in got["ms"].items()}, "ms": got["ms"]}
    chromium.ARTIFACTS.mkdir(exist_ok=True)
    (chromium.ARTIFACTS / "design_stroke_table.json").write_text(json.dumps(report, indent=1), encoding="utf-8")
    print(report)
