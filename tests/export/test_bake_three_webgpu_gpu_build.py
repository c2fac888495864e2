"""A ``--gpu-build`` bake in three's WebGPURenderer: its textures built on the renderer's device.

The three.js module hands the renderer's own ``GPUDevice`` to the bake's ``gpu-build-webgpu.js``
and binds the GPUTextures it builds as three's ``ExternalTexture``s: no WebGL2 context, no
read-back. A page (Chromium's WebGPU on SwiftShader) draws the grazing ground of
test_bake_three_webgpu.py with a ``--gpu-build --targets glsl,es300,wgsl`` bake and with the
bake of the same pattern with its textures (``gpu_build_pattern``, float32), each into a float
render target; the two frames must agree (sRGB 8-bit PSNR) and no WebGL2 context may have been
asked for. A renderer made without the 48 colour attachment bytes the passes need gets one
error line naming the ``requiredLimits`` to pass. Fails, never skips, without Node.js/npm,
Chromium, Playwright or the WGSL tools.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_bake_targets import _tool
from test_bake_three import SCENE_JS, scene_cfg, three_js  # noqa: F401 (three_js: a fixture)
from test_bake_three_webgpu import B64_JS, _image, _webgpu
from test_gpu_build import GPU
from test_gpu_build_webgpu import TARGETS

from micropatterns.core.metrics import psnr_srgb8, srgb8
from micropatterns.core.settings import EstimatorSettings
from micropatterns.export.bake import write_bake
from micropatterns.export.gpu_inputs import gpu_build_pattern
from micropatterns.presets import load_preset
from micropatterns.scene import make_view

# The GPU-built textures match Python's at >= 136 dB (test_gpu_build_webgpu.py); the frames
# differ by the float32 build's rounding only, through the same WGSL on the same rasteriser.
BAR = 60.0

PAGE = """<!doctype html>
<meta charset="utf-8">
<script type="importmap">{"imports": {"three": "/three/build/three.webgpu.js"}}</script>
<script type="module">
import * as THREE from 'three';
// Every context the page asks for: a 'webgl2' one would be the read-back path (buildTexels).
const contexts = [];
for (const C of [HTMLCanvasElement, OffscreenCanvas]) {
  const getContext = C.prototype.getContext;
  C.prototype.getContext = function (type, ...rest) { contexts.push(type); return getContext.call(this, type, ...rest); };
}
new OffscreenCanvas(1, 1).getContext('2d');   // the hook's probe: contexts[0]
const LIMITS = { requiredLimits: { maxColorAttachmentBytesPerSample: 48 } };
""" + SCENE_JS + B64_JS + """async function frame(cfg, bake, params) {
  const { loadMicroPattern } = await import(`/${bake}/three/micropatterns-three.js`);
  const renderer = new THREE.WebGPURenderer({ canvas: document.createElement('canvas'), antialias: false, ...params });
  renderer.setPixelRatio(1);
  renderer.setSize(cfg.width, cfg.height, false);
  await renderer.init();
  try {
    const mp = await loadMicroPattern(`/${bake}/`, renderer);
    const { camera, scene } = groundScene(THREE, cfg, mp.material());
    const rt = new THREE.RenderTarget(cfg.width, cfg.height, { type: THREE.FloatType, depthBuffer: true });
    renderer.setRenderTarget(rt);
    renderer.render(scene, camera);
    renderer.setRenderTarget(null);
    const linear = b64(new Uint8Array((await renderer.readRenderTargetPixelsAsync(rt, 0, 0, cfg.width, cfg.height)).buffer));
    const t = mp.textures;
    const textures = Object.fromEntries(Object.entries(t).map(([k, v]) => [k, { external: v.isExternalTexture === true,
      format: v.sourceTexture?.format ?? null, levels: v.sourceTexture?.mipLevelCount ?? v.mipmaps.length }]));
    mp.dispose();
    return { linear, textures, backend: renderer.backend.isWebGPUBackend === true };
  } finally {
    renderer.dispose();
  }
}
async function run(cfg) {
  const out = { gpu: await frame(cfg, 'gpu', LIMITS), contexts: [...contexts] };
  out.ref = await frame(cfg, 'ref', {});
  try { await frame(cfg, 'gpu', {}); } catch (e) { out.noLimit = e.message; }
  return out;
}
window.mpRun = (cfg) => run(cfg).then((r) => ({ ok: r }), (e) => ({ error: String((e && e.stack) || e) }));
document.title = 'ready';
</script>
"""


@pytest.mark.parametrize("preset,colour_filter", [("camo", "correlated"), ("green", "diagonal")])
def test_three_webgpu_builds_a_gpu_build_bake_on_its_device(preset, colour_filter, tmp_path, serve,
                                                            playwright_session, three_js):  # noqa: F811
    for tool in ("glslangValidator", "naga"):
        _tool(tool)
    pattern = load_preset(preset, 64, estimator=EstimatorSettings(colour_filter=colour_filter))
    gpu = write_bake(pattern, tmp_path / "gpu", settings=GPU, targets=TARGETS)
    write_bake(gpu_build_pattern(pattern)[0], tmp_path / "ref", dtype="float32", targets=TARGETS)
    (tmp_path / "three").symlink_to(three_js, target_is_directory=True)
    (tmp_path / "index.html").write_text(PAGE)
    view = make_view("grazing", 192, 128, side=pattern.field.side)
    res = _webgpu(f"{serve(tmp_path)}/index.html", playwright_session, scene_cfg(view))
    assert res["gpu"]["backend"], "WebGPURenderer fell back to WebGL: the test needs WebGPU (SwiftShader)"
    assert res["contexts"][0] == "2d" and "webgl2" not in res["contexts"], res["contexts"]
    names = {"moments", "table", "covariance"} if colour_filter == "correlated" else {"moments", "table"}
    assert set(res["gpu"]["textures"]) == names
    levels = gpu.manifest["levels"]
    for name, t in res["gpu"]["textures"].items():
        assert t["external"] and t["format"].endswith("float"), (name, t)
        assert t["levels"] == (1 if name == "table" else levels), (name, t)
    got, want = (_image(res[k]["linear"], np.float32, view) for k in ("gpu", "ref"))
    same = psnr_srgb8(got, want)
    print(f"three WebGPURenderer, {preset} {colour_filter} 64², --gpu-build built on the renderer's device: "
          f"{same:.2f} dB against the bake with its textures")
    assert same >= BAR, same
    assert srgb8(got).reshape(-1, 3).std(axis=0).max() > 5   # the ground is there, with a pattern on it
    assert "requiredLimits: { maxColorAttachmentBytesPerSample: 48 }" in res["noLimit"], res["noLimit"]
