"""The three.js module's shiny option on WebGPURenderer (mp-webgpu-shiny.js: TSL normalNode and
roughnessNode from one wgslFn) against the same option on WebGLRenderer (mp-shiny.js).

A shiny preset baked with ``--targets glsl,es300,wgsl`` at 128², the grazing camera at 128², the
ground and the light of tests/export/test_bake_three_shiny.py (the highlight in the far half),
``material({ lit: true, shiny })`` with roughness ROUGHNESS, one frame each into a float
render target (radiance, linear RGB): WebGPU on SwiftShader (WEBGPU_FLAGS) and WebGL2 on
SwiftShader (the same rasteriser). Over the ground pixels, as 8-bit sRGB:

* the WebGPU shiny frame matches the WebGL shiny frame at >= BAR dB, and in radiance (which
  8-bit sRGB clips in the highlight) within RADIANCE_BAR of the roughness's own effect;
* so does the anisotropic lobe (WebGPU ``material({ lit: true, shiny: true, physical: true })``,
  a MeshPhysicalNodeMaterial with anisotropyNode, against WebGL ``addTo`` on a
  MeshPhysicalMaterial), within RADIANCE_BAR of what the lobe changes (WebGL's isotropic fold);
* the bar is meaningful: WebGPU shiny against WebGL ``shiny: 'mean'`` (the mean normal at the base
  roughness: what a lost roughnessNode gives) and against the lit pattern without shiny (a lost
  normalNode too), and WebGPU physical against WebGL's isotropic shiny (the cells' isotropic
  lobes: the direct light sums the footprint's cells, each its own lobe, so three's anisotropyNode
  is divided out of it and shapes only the environment's light), are all below it by more than
  MARGIN dB.

The refusals (no shiny on an unlit material, on a mapping that is not world, uv or triplanar,
no physical without shiny, no shiny on colorNodeFor) are one line each. The meshes:
test_bake_three_webgpu_shiny_mesh.py.
"""

from __future__ import annotations

import base64

import browser
import numpy as np
import pytest
from test_bake_targets import _tool
from test_bake_three import SCENE_JS, three_js  # noqa: F401 (three_js: a fixture)
from test_bake_three_shiny import ROUGHNESS, SIZE, SUN_JS, _view_cfg
from test_bake_three_webgpu import B64_JS

from micropatterns.bench.browser import WEBGPU_FLAGS
from micropatterns.cli import app as cli
from micropatterns.core.metrics import psnr_srgb8
from micropatterns.scene import make_view

# WebGPU shiny against WebGL shiny, ground pixels, 8-bit sRGB. Measured (SwiftShader both, 128²):
# 69.8 dB (stone) and 67.5 dB (bark), the anisotropic lobe 69.4 / 67.3 dB, where the lit pattern
# WITHOUT shiny gives 69.0 / 66.7 dB: three's two renderers' own difference. The bar sits 7 dB under it; a lost node is far below.
BAR = 60.0
MARGIN = 10.0    # dB below BAR that the frames of a lost node must be (measured 26-32 dB, 14-15 dB; a lost lobe 34-35 dB)
# Radiance RMSE of WebGPU shiny against WebGL shiny, over that of WebGPU shiny against WebGL
# 'mean' (the roughnessNode lost): 8-bit sRGB clips the highlight (radiance up to 17), this does
# not. Measured 4e-5 (stone) and 7e-5 (bark): the bar is 1 % of what the roughness changes. The
# anisotropic lobe, against what it changes (WebGL's isotropic cells): 3e-5 / 0.031, 7e-5 / 0.055.
RADIANCE_BAR = 0.01
MODES = [{"name": "shiny", "shiny": True}, {"name": "mean", "shiny": "mean"}, {"name": "lit", "shiny": False},
         {"name": "physical", "shiny": True, "physical": True}]

# Both pages: the shiny frames of cfg.modes ({ name, shiny }) as base64 float32 RGBA, on `renderer`
# with the float render target `rt`; read(rt) gives its pixels.
FRAMES_JS = SCENE_JS + SUN_JS + B64_JS + """
async function frames(THREE, loadMicroPattern, renderer, rt, read, cfg) {
  const mp = await loadMicroPattern('/bake/', renderer);
  const { camera, scene, ground } = groundScene(THREE, cfg, null);
  addSun(THREE, scene, camera, cfg);
  const out = { frames: {}, refused: {} };
  for (const m of cfg.modes) {
    // Physical: the anisotropic lobe, WebGPU's material option; on WebGL the shiny option of a
    // MeshPhysicalMaterial of one's own.
    const material = !m.physical ? mp.material({ lit: true, shiny: m.shiny })
      : renderer.isWebGPURenderer ? mp.material({ lit: true, shiny: m.shiny, physical: true })
        : mp.addTo(new THREE.MeshPhysicalMaterial(), { shiny: m.shiny });
    material.roughness = cfg.roughness;
    material.metalness = 0;
    ground.material = material;
    renderer.setRenderTarget(rt);
    renderer.render(scene, camera);
    renderer.setRenderTarget(null);
    out.frames[m.name] = b64(new Uint8Array((await read(rt)).buffer));
  }
  const refusals = { unlit: () => mp.material({ shiny: true }), cube: () => mp.material({ lit: true, shiny: true, mapping: 'cube' }),
                     physical: () => mp.material({ lit: true, physical: true }),
                     bad: () => mp.material({ lit: true, shiny: 'bumpy' }), colour: () => mp.colorNodeFor?.({ shiny: true }) };
  for (const [name, f] of Object.entries(refusals)) try { f(); } catch (e) { out.refused[name] = e.message; }
  out.nodes = typeof mp.shinyNodesFor === 'function';
  mp.dispose();
  renderer.dispose();
  return out;
}
"""

# The two pages of a FRAMES_JS-like script: its `frames(THREE, loadMicroPattern, renderer, rt,
# read, cfg)` on WebGPURenderer and on WebGLRenderer (whose rows come bottom-up: flipped in Python).
PAGE = """<!doctype html>
<meta charset="utf-8">
<script type="importmap">{"imports": {"three": "/three/build/%(build)s"}}</script>
<script type="module">
import * as THREE from 'three';
import { loadMicroPattern } from '/bake/three/micropatterns-three.js';
%(frames)s%(run)s
window.mpFrames = (cfg) => run(cfg).then((r) => ({ ok: r }), (e) => ({ error: String((e && e.stack) || e) }));
document.title = 'ready';
</script>
"""

WEBGPU_RUN = """async function run(cfg) {
  const renderer = new THREE.WebGPURenderer({ canvas: document.createElement('canvas'), antialias: false });
  renderer.setPixelRatio(1);
  renderer.setSize(cfg.width, cfg.height, false);
  await renderer.init();
  if (renderer.backend.isWebGPUBackend !== true) throw new Error('WebGPURenderer fell back to WebGL');
  const rt = new THREE.RenderTarget(cfg.width, cfg.height, { type: THREE.FloatType, depthBuffer: true });
  return frames(THREE, loadMicroPattern, renderer, rt,
                (t) => renderer.readRenderTargetPixelsAsync(t, 0, 0, cfg.width, cfg.height), cfg);
}"""

WEBGL_RUN = """async function run(cfg) {
  const renderer = new THREE.WebGLRenderer({ canvas: document.createElement('canvas'), antialias: false });
  renderer.setPixelRatio(1);
  renderer.setSize(cfg.width, cfg.height, false);
  const rt = new THREE.WebGLRenderTarget(cfg.width, cfg.height, { type: THREE.FloatType });
  const read = async (t) => {
    const px = new Float32Array(cfg.width * cfg.height * 4);
    renderer.readRenderTargetPixels(t, 0, 0, cfg.width, cfg.height, px);
    return px;
  };
  const gl = renderer.getContext(), info = gl.getExtension('WEBGL_debug_renderer_info');
  const name = gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER);
  return { ...(await frames(THREE, loadMicroPattern, renderer, rt, read, cfg)), renderer: name };
}"""


def write_pages(root, frames_js: str) -> None:
    """``root/webgpu.html`` and ``root/webgl.html`` over ``frames_js``."""
    (root / "webgpu.html").write_text(PAGE % {"build": "three.webgpu.js", "frames": frames_js, "run": WEBGPU_RUN})
    (root / "webgl.html").write_text(PAGE % {"build": "three.module.js", "frames": frames_js, "run": WEBGL_RUN})


@pytest.fixture(scope="module", params=["shiny-stone", "shiny-bark"])
def site(request, tmp_path_factory, three_js):  # noqa: F811 (the imported fixture)
    """``bake/`` (the shiny preset, 128² examples, targets glsl, es300, wgsl), ``three/`` (the
    npm package), ``webgpu.html`` and ``webgl.html``."""
    for tool in ("glslangValidator", "naga"):
        _tool(tool)
    root = tmp_path_factory.mktemp(f"webgpu_{request.param}")
    assert cli.main(["bake", "--preset", request.param, "--preset-size", "128", "--quiet", "--targets",
                     "glsl,es300,wgsl", "-o", str(root / "bake")]) == 0
    (root / "three").symlink_to(three_js, target_is_directory=True)
    write_pages(root, FRAMES_JS)
    return request.param, root


def _frames(chrome, url: str, cfg: dict) -> dict:
    page = chrome.new_page()
    logs = []
    page.on("console", lambda m: logs.append(f"{m.type}: {m.text}"[:2000]))
    try:
        page.goto(url)
        page.wait_for_function("document.title === 'ready'", timeout=60_000)
        res = page.evaluate("(cfg) => mpFrames(cfg)", cfg)
    finally:
        page.close()
    assert "error" not in res, f"{url} failed:\n{res.get('error')}\n" + "\n".join(logs[-20:])
    return res["ok"]


def both_frames(base: str, playwright_session, swiftshader, cfg: dict) -> tuple[dict, dict]:
    """``mpFrames(cfg)`` of write_pages's pages served at ``base``: (WebGPU's result, WebGL's,
    each with its frames as float64 RGB images, rows top-down), both on SwiftShader."""
    gl = _frames(swiftshader, f"{base}/webgl.html", cfg)
    chrome = playwright_session.chromium.launch(executable_path=browser.CHROMIUM, args=WEBGPU_FLAGS, headless=True)
    try:
        gpu = _frames(chrome, f"{base}/webgpu.html", cfg)
    finally:
        chrome.close()
    assert "swiftshader" in gl["renderer"].lower(), gl["renderer"]
    for res, flip in ((gpu, False), (gl, True)):
        for name, data in res["frames"].items():
            img = np.frombuffer(base64.b64decode(data), np.float32).reshape(cfg["height"], cfg["width"], 4)
            res["frames"][name] = img[::-1 if flip else 1, :, :3].astype(np.float64)
    return gpu, gl


def test_webgpu_shiny_matches_webgl(site, serve, playwright_session, swiftshader):  # noqa: F811
    """The bar: both frames are the same per-pixel normal and roughness (the same include's
    slope functions, one in WGSL by naga, one in GLSL ES) lit by three's two GGX implementations,
    so they differ by what those differ by (the lit pattern without shiny: the 'lit' mode)."""
    preset, root = site
    view = make_view("grazing", SIZE, SIZE)
    cfg, ground, _ = _view_cfg(view)
    cfg = {**cfg, "modes": MODES}
    gpu, gl = both_frames(serve(root), playwright_session, swiftshader, cfg)
    a, b = gpu["frames"], gl["frames"]
    p = {m: psnr_srgb8(a[m][ground], b[m][ground]) for m in a}
    lost_roughness = psnr_srgb8(a["shiny"][ground], b["mean"][ground])
    lost_both = psnr_srgb8(a["shiny"][ground], b["lit"][ground])
    # The anisotropic lobe: WebGPU physical against WebGL physical, and against WebGL's isotropic
    # cells (what a physical branch lost in the cells would give).
    lost_lobe = psnr_srgb8(a["physical"][ground], b["shiny"][ground])
    rmse_physical = {m: float(np.sqrt(np.mean((a["physical"][ground] - b[m][ground]) ** 2))) for m in ("physical", "shiny")}
    print(f"three WebGPURenderer physical {preset}: against WebGL physical {p['physical']:.2f} dB, against WebGL "
          f"isotropic shiny {lost_lobe:.2f} dB; radiance RMSE {rmse_physical['physical']:.5f} / {rmse_physical['shiny']:.4f}")
    # Radiance itself (the highlight exceeds 1, which 8-bit sRGB clips).
    rmse = {m: float(np.sqrt(np.mean((a["shiny"][ground] - b[m][ground]) ** 2))) for m in b}
    print(f"three WebGPURenderer shiny {preset} grazing {SIZE}^2 r0={ROUGHNESS} (SwiftShader) against WebGL "
          f"(SwiftShader): shiny {p['shiny']:.2f} dB, mean {p['mean']:.2f} dB, lit without shiny {p['lit']:.2f} dB; "
          f"WebGPU shiny against WebGL mean {lost_roughness:.2f} dB, against WebGL lit {lost_both:.2f} dB; "
          f"highlight max {a['shiny'][ground].max():.3f} / {b['shiny'][ground].max():.3f}; radiance RMSE of WebGPU "
          f"shiny against WebGL shiny {rmse['shiny']:.5f}, mean {rmse['mean']:.4f}, lit {rmse['lit']:.4f}")
    assert p["shiny"] >= BAR, f"{preset}: WebGPU shiny against WebGL shiny {p['shiny']:.1f} dB < {BAR}"
    assert max(lost_roughness, lost_both) <= BAR - MARGIN, (lost_roughness, lost_both)
    assert rmse["shiny"] <= RADIANCE_BAR * rmse["mean"], rmse
    assert p["physical"] >= BAR, f"{preset}: WebGPU physical against WebGL physical {p['physical']:.1f} dB < {BAR}"
    assert lost_lobe <= BAR - MARGIN, lost_lobe
    assert rmse_physical["physical"] <= RADIANCE_BAR * rmse_physical["shiny"], rmse_physical
    r = gpu["refused"]
    assert gpu["nodes"] and "lit: true" in r["unlit"] and "mapping 'world', 'uv', 'triplanar'" in r["cube"], r
    assert 'shiny "bumpy"' in r["bad"] and "shiny: true, physical: true" in r["physical"], r
    assert "material({ lit: true, shiny })" in r["colour"], r
