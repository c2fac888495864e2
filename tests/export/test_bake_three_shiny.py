"""The three.js module's shiny option (mp-shiny.js) under three's own lights, in headless Chromium.

A bake with a slope pair (shiny-stone, shiny-bark) on a MeshStandardMaterial at the grazing
camera, lit by one DirectionalLight placed so that its mirror reflection falls in the far half
of the ground. Every image is radiance: linear RGB of a float render target. The truth is the
same material with the UNFILTERED normals (``shiny: 'unfiltered'``: the slope at the pixel's
point, the base roughness, the unfiltered colour), supersampled in the page: 256 frames, each
with a sub-pixel camera.setViewOffset jitter (stratified 16 x 16, seeded), accumulated in
JavaScript. Against it, over the ground pixels:

* ``shiny: true`` (the filtered mean normal and the covariance folded into the roughness) has at
  most RATIO_BAR x the radiance RMSE of ``shiny: 'mean'`` (the filtered mean normal alone);
* it keeps the far half's mean radiance (the highlight) within ENERGY_BAR of the truth's.

The same holds for MeshPhysicalMaterial with the anisotropic lobe. The issue's acceptance asks
for 0.3x and 5 %. Both materials replace BRDF_GGX's V * D by the sum over 3 x 3 cells of the
footprint's uniform slope spread, each cell its own widened lobe with the visibility at its facet
(mp-shiny.js's FACET_GLSL; docs/shading.md, "The cells"). Measured (128², r0 = 0.3, llvmpipe and
SwiftShader WebGL2 alike to 3 digits): RMSE ratio 0.156 (stone) and 0.146 (bark), physical
0.152 / 0.129; far-half energy 0.996 (stone) and 0.989 (bark), physical 0.991 / 0.970 (the mean
normal alone: 1.49 / 1.64; the one widened lobe before the cells: 0.941 / 1.037, physical
0.908 / 0.919). Both bars are met and asserted on every cell.
"""

from __future__ import annotations

import numpy as np
import pytest
from test_bake_three import SCENE_JS, three_js  # noqa: F401 (three_js: a fixture)

from micropatterns.cli import app as cli
from micropatterns.experiments.shading import far_half
from micropatterns.scene import make_view

SIZE = 128
FRAMES = 256           # 16 x 16 jittered sub-pixel offsets
ROUGHNESS = 0.3        # the material's own (base) roughness, as the CPU study's r0
RATIO_BAR = 0.3        # the acceptance's: filtered RMSE / mean-normal RMSE (measured 0.13-0.16)
ENERGY_BAR = 0.05      # the acceptance's: |far-half energy - 1| (measured 0.970-0.996)

# The light of both shiny pages (WebGL here, WebGPU in test_bake_three_webgpu_shiny.py): one
# DirectionalLight from cfg.light (z-up), irradiance 1 on a surface facing it; a black sky.
SUN_JS = """
function addSun(THREE, scene, camera, cfg) {
  scene.background = new THREE.Color(0, 0, 0);
  const y_up = ([x, y, z]) => new THREE.Vector3(x, z, -y);
  const sun = new THREE.DirectionalLight(0xffffff, 1.0);
  sun.position.copy(camera.position).add(y_up(cfg.light).multiplyScalar(100));
  sun.target.position.copy(camera.position);
  scene.add(sun, sun.target);
}
"""

# The supersample of both shiny pages (the ground here, meshes in test_bake_three_shiny_mesh.py):
# the mean radiance of `frames` renders into the float target rt (rows bottom-up), each jittered
# by a stratified, seeded sub-pixel camera.setViewOffset when frames > 1, and then the variance
# of that mean per pixel (the frames' spread over their number: the truth's own noise).
JITTER_JS = """
function jittered(renderer, scene, camera, rt, frames) {
  const w = rt.width, h = rt.height, n = w * h * 4, px = new Float32Array(n);
  const sum = new Float64Array(n), sq = new Float64Array(n), side = Math.round(Math.sqrt(frames));
  let seed = 12345;
  const rand = () => ((seed = (Math.imul(seed, 1664525) + 1013904223) >>> 0) / 4294967296);
  for (let k = 0; k < frames; k++) {
    if (frames > 1) {   // stratum (k % side, k / side), a seeded offset inside it
      const jx = ((k % side) + rand()) / side - 0.5, jy = (Math.floor(k / side) + rand()) / side - 0.5;
      camera.setViewOffset(w, h, jx, jy, w, h);
    }
    renderer.setRenderTarget(rt);
    renderer.render(scene, camera);
    renderer.readRenderTargetPixels(rt, 0, 0, w, h, px);
    for (let i = 0; i < n; i++) { sum[i] += px[i]; sq[i] += px[i] * px[i]; }
  }
  camera.clearViewOffset();
  const mean = Array.from(sum, (v) => v / frames);
  return { mean, noise: frames > 1 ? Array.from(sq, (v, i) => Math.max(v / frames - mean[i] ** 2, 0) / frames) : null };
}
"""

PAGE = """<!doctype html>
<meta charset="utf-8">
<script type="importmap">{"imports": {"three": "/three/build/three.module.js"}}</script>
<script type="module">
import * as THREE from 'three';
import { loadMicroPattern } from '/bake/three/micropatterns-three.js';
""" + SCENE_JS + SUN_JS + JITTER_JS + """
// Radiance frames of the ground (linear RGB, float target, rows bottom-up): one per cfg.modes
// entry { name, shiny, filter, physical, frames }; frames > 1 accumulates that many jittered
// sub-pixel views in the page.
window.mpShiny = async (cfg) => {
  const canvas = document.createElement('canvas');
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: false });
  renderer.setPixelRatio(1);
  renderer.setSize(cfg.width, cfg.height, false);
  const mp = await loadMicroPattern('/bake/', renderer);
  const { camera, scene, ground } = groundScene(THREE, cfg, null);
  addSun(THREE, scene, camera, cfg);
  const rt = new THREE.WebGLRenderTarget(cfg.width, cfg.height, { type: THREE.FloatType });
  const out = { frames: {} };
  for (const m of cfg.modes) {
    const base = m.physical ? new THREE.MeshPhysicalMaterial({ roughness: cfg.roughness, metalness: 0 })
      : new THREE.MeshStandardMaterial({ roughness: cfg.roughness, metalness: 0 });
    ground.material = mp.addTo(base, { shiny: m.shiny, filter: m.filter });
    out.frames[m.name] = jittered(renderer, scene, camera, rt, m.frames).mean;
    base.dispose();
  }
  const gl = renderer.getContext(), info = gl.getExtension('WEBGL_debug_renderer_info');
  out.renderer = gl.getParameter(info ? info.UNMASKED_RENDERER_WEBGL : gl.RENDERER);
  try { mp.addTo(new THREE.MeshStandardMaterial(), { shiny: 'bumpy' }); } catch (e) { out.bad = e.message; }
  rt.dispose();
  mp.dispose();
  renderer.dispose();
  return out;
};
document.title = 'ready';
</script>
"""

MODES = [
    {"name": "reference", "shiny": "unfiltered", "filter": "unfiltered", "frames": FRAMES},
    {"name": "mean", "shiny": "mean", "filter": "filtered", "frames": 1},
    {"name": "filtered", "shiny": True, "filter": "filtered", "frames": 1},
    {"name": "physical", "shiny": True, "filter": "filtered", "physical": True, "frames": 1},
]


@pytest.fixture(scope="module", params=["shiny-stone", "shiny-bark"])
def site(request, tmp_path_factory, three_js):  # noqa: F811 (the imported fixture)
    """``bake/`` (the shiny preset, 128² examples), ``three/`` (the npm package) and the page."""
    root = tmp_path_factory.mktemp(request.param)
    assert cli.main(["bake", "--preset", request.param, "--preset-size", "128", "--quiet", "-o", str(root / "bake")]) == 0
    (root / "three").symlink_to(three_js, target_is_directory=True)
    (root / "index.html").write_text(PAGE)
    return request.param, root


def _view_cfg(view) -> tuple[dict, np.ndarray, np.ndarray]:
    """The page's cfg for `view`, its ground pixels (those whose 3 x 3 neighbourhood is all
    ground: the jittered truth mixes sky into the rim) and their far half."""
    c = view.camera
    forward, _, up = c.basis()
    valid = view.footprints()[3]
    inner = valid.copy()
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            inner &= np.roll(np.roll(valid, dy, 0), dx, 1)
    # The light's direction is the mirror image of the ray through the middle of the far half.
    rows = np.nonzero(valid.any(axis=1))[0]
    d = view.rays()[0][rows[0] + rows.size // 4, view.width // 2]
    light = np.array([d[0], d[1], -d[2]]) / np.linalg.norm(d)
    cfg = dict(width=view.width, height=view.height, eye=[float(x) for x in c.eye], forward=forward.tolist(),
               up=up.tolist(), fovDeg=float(np.degrees(c.fov_y)), far=float(view.far), sky=[0, 0, 0],
               light=light.tolist(), roughness=ROUGHNESS)
    return cfg, inner, far_half(view) & inner


def _measure(chrome, url: str) -> dict:
    view = make_view("grazing", SIZE, SIZE)
    cfg, ground, far = _view_cfg(view)
    page = chrome.new_page()
    try:
        page.goto(url)
        page.wait_for_function("document.title === 'ready'", timeout=60_000)
        res = page.evaluate("(cfg) => mpShiny(cfg)", {**cfg, "modes": MODES})
    finally:
        page.close()
    img = {k: np.asarray(v, np.float64).reshape(SIZE, SIZE, 4)[::-1, :, :3] for k, v in res["frames"].items()}
    ref = img.pop("reference")
    rmse = {k: float(np.sqrt(np.mean((v[ground] - ref[ground]) ** 2))) for k, v in img.items()}
    energy = {k: float(v[far].mean() / ref[far].mean()) for k, v in img.items()}
    return {**res, "rmse": rmse, "energy": energy, "ref_far": float(ref[far].mean()),
            "ref_near": float(ref[ground & ~far].mean())}


_MEASURED: dict = {}   # (preset, rasteriser) -> _measure's result: the 256-frame truth once for both tests


def _measured(rasteriser, request, serve, site) -> dict:
    preset, root = site
    if (preset, rasteriser) not in _MEASURED:
        chrome = request.getfixturevalue("browser" if rasteriser == "llvmpipe" else "swiftshader")
        r = _MEASURED[preset, rasteriser] = _measure(chrome, f"{serve(root)}/index.html")
        print(f"shiny {preset} grazing {SIZE}^2 r0={ROUGHNESS} ({r['renderer']}): RMSE mean {r['rmse']['mean']:.4f} "
              f"filtered {r['rmse']['filtered']:.4f} physical {r['rmse']['physical']:.4f} ratio "
              f"{r['rmse']['filtered'] / r['rmse']['mean']:.3f} (physical {r['rmse']['physical'] / r['rmse']['mean']:.3f}); "
              f"far energy mean {r['energy']['mean']:.3f} filtered {r['energy']['filtered']:.3f} physical "
              f"{r['energy']['physical']:.3f}; reference far {r['ref_far']:.4f} near {r['ref_near']:.4f}")
    return _MEASURED[preset, rasteriser]


@pytest.mark.parametrize("rasteriser", ["llvmpipe", "swiftshader"])
def test_filtered_normal_and_roughness_against_supersampled(rasteriser, request, serve, site):
    preset = site[0]
    r = _measured(rasteriser, request, serve, site)
    assert rasteriser in r["renderer"].lower(), r["renderer"]
    # The highlight is in the far half (the light placed so), so the check can fail.
    assert r["ref_far"] > 1.5 * r["ref_near"], (r["ref_far"], r["ref_near"])
    for material in ("filtered", "physical"):
        ratio = r["rmse"][material] / r["rmse"]["mean"]
        assert ratio <= RATIO_BAR, f"{preset} {material}: RMSE / mean-normal RMSE {ratio:.3f} > {RATIO_BAR}"
    assert "shiny \"bumpy\"" in r["bad"], r["bad"]   # uv and triplanar take shiny too: test_bake_three_shiny_mesh.py


@pytest.mark.parametrize("material", ["filtered", "physical"])
@pytest.mark.parametrize("rasteriser", ["llvmpipe", "swiftshader"])
def test_far_half_highlight_energy(rasteriser, material, request, serve, site):
    preset = site[0]
    energy = _measured(rasteriser, request, serve, site)["energy"][material]
    assert abs(energy - 1) <= ENERGY_BAR, f"{preset} {material}: far-half energy {energy:.3f}, not within {ENERGY_BAR}"
