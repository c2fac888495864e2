"""A colour edit's table on WebGPU, redrawn only where the edit reaches (scissor rectangles).

``loadGpuBuildWebGPU``'s ``rebuildTable`` runs gpu-table.js's passes again only in the rows and
columns whose blur reads the changed texels (``px.rects``: ``setScissorRect`` in each render
pass, the rest of the targets loaded). Chromium's WebGPU on SwiftShader builds a ``--gpu-build``
bake's table, edits its folded map (boxes of texels, one texel at a corner) and rebuilds it;
each table must be, bit for bit, the table a builder without rectangles draws whole from the
same map. The times of both builds, alternating, go to test-artifacts/gpu_table_webgpu.json.
Fails, never skips, without Chromium, Playwright or the WGSL tools.
"""

from __future__ import annotations

import json
import statistics

import browser
from browser import ARTIFACTS
from test_bake_targets import _tool
from test_gpu_build import GPU
from test_gpu_build_webgpu import TARGETS

from micropatterns.bench.browser import WEBGPU_FLAGS
from micropatterns.export.bake import write_bake
from micropatterns.presets import load_preset

PAGE = """<!doctype html>
<meta charset="utf-8">
<script type="module">
// The scissor rectangles the passes set: an edit's rebuild must set some (else it drew whole).
let scissors = 0;
const setScissorRect = GPURenderPassEncoder.prototype.setScissorRect;
GPURenderPassEncoder.prototype.setScissorRect = function (...r) { scissors++; return setScissorRect.apply(this, r); };
window.edit = async (name, boxes) => {
  const { loadGpuBuildWebGPU, requestGpuBuildDevice } = await import(`./${name}/gpu-build-webgpu.js`);
  const { gpuInputs, tableBuilderOf } = await import(`./${name}/gpu-build.js`);
  const device = await requestGpuBuildDevice(await navigator.gpu.requestAdapter());   // an adapter makes one device
  device.pushErrorScope('validation');
  const manifest = await (await fetch(`${name}/manifest.json`)).json();
  const get = async (f) => (await fetch(`${name}/${f}`)).arrayBuffer();
  const built = await loadGpuBuildWebGPU(device, manifest, get);
  const px = built.px, whole = tableBuilderOf({ ...px, rects: false }, manifest);
  const [rx, ry] = [manifest.colormap.resolution[0], manifest.colormap.resolution[1] ?? 1];
  const [w, h] = manifest.colour_table.atlas_size;
  const base = await gpuInputs(manifest, get).colormap;
  // Each box [x0, y0, x1, y1] (inclusive) of the map painted one colour, on top of the edits before it.
  const maps = [];
  let m = base;
  for (const [x0, y0, x1, y1, r, g, b] of boxes) {
    m = Float32Array.from(m);
    for (let j = y0; j <= y1; j++) for (let i = x0; i <= x1; i++) m.set([r, g, b], 3 * (j * rx + i));
    maps.push(m);
  }
  const diffs = [], rects = [];
  for (const map of maps) {
    scissors = 0;
    const a = await px.read(built.rebuildTable(map), 0, w, h);
    rects.push(scissors);
    const b = await px.read(whole.build(map), 0, w, h);
    diffs.push(a.reduce((d, v, i) => (v === b[i] ? d : d + 1), 0));
  }
  scissors = 0;
  await px.read(whole.build(base), 0, w, h);
  rects.push(scissors);   // the whole redraw: none
  const last = await px.read(built.table, 0, w, h);
  built.rebuildTable(maps[maps.length - 1]);   // the same map: nothing drawn
  const same = (await px.read(built.table, 0, w, h)).every((v, i) => v === last[i]);
  const ms = { part: [], full: [] };
  const time = async (build, map, t) => { const t0 = performance.now(); build(map); await px.read(t, 0, 1, 1); return performance.now() - t0; };
  for (let i = 0; i < 5; i++) {
    const map = i % 2 ? maps[0] : base;   // the first edit made, then taken off
    ms.part.push(await time(built.rebuildTable, map, built.table));
    ms.full.push(await time(whole.build, map, whole.texture));
  }
  const scope = await device.popErrorScope();
  device.destroy();
  return { diffs, rects, same, ms, rx, ry, error: scope ? scope.message : null };
};
window.ready = true;
</script>
"""


def test_webgpu_table_edit_redraws_where_it_reaches(tmp_path, serve, playwright_session):
    """Two --gpu-build bakes with the wgsl target: camo (a 2D map) and green (1D)."""
    for tool in ("glslangValidator", "naga"):
        _tool(tool)
    (tmp_path / "index.html").write_text(PAGE)
    for name in ("camo", "green"):
        write_bake(load_preset(name, 64), tmp_path / name, settings=GPU, targets=TARGETS)
    chrome = playwright_session.chromium.launch(executable_path=browser.CHROMIUM, args=WEBGPU_FLAGS, headless=True)
    report = {}
    try:
        page = chrome.new_page()
        page.goto(f"{serve(tmp_path)}/index.html")
        page.wait_for_function("window.ready === true", timeout=120_000)
        for name in ("camo", "green"):
            manifest = json.loads((tmp_path / name / "manifest.json").read_text())
            res = manifest["colormap"]["resolution"]
            rx, ry = res[0], res[1] if len(res) > 1 else 1
            # A box in the middle, one lower down over the first, one texel at the far corner.
            boxes = [[rx // 3, ry // 3, rx // 3 + 12, min(ry - 1, ry // 3 + 5), 0.9, 0.7, 0.0],
                     [rx // 4, ry // 2, rx // 4 + 20, min(ry - 1, ry // 2 + 3), 0.1, 0.2, 0.9],
                     [rx - 1, ry - 1, rx - 1, ry - 1, 1.0, 0.0, 1.0]]
            got = page.evaluate("([name, boxes]) => edit(name, boxes)", [name, boxes])
            assert got["error"] is None, f"{name}: WebGPU validation: {got['error']}"
            assert (got["rx"], got["ry"]) == (rx, ry)
            assert got["diffs"] == [0, 0, 0], f"{name}: texels unlike the whole redraw: {got['diffs']}"
            assert got["same"], name
            assert all(n > 0 for n in got["rects"][:3]) and got["rects"][3] == 0, got["rects"]
            report[name] = {"map": [rx, ry], "rects": got["rects"][:3], **{f"median_{k}_ms": statistics.median(v) for k, v in got["ms"].items()},
                            "ms": got["ms"]}
    finally:
        chrome.close()
    ARTIFACTS.mkdir(exist_ok=True)
    (ARTIFACTS / "gpu_table_webgpu.json").write_text(json.dumps(report, indent=1), encoding="utf-8")
    print(report)
