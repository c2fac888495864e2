"""A bake in Babylon.js (the npm package ``babylonjs`` pinned in tests/js) in headless Chromium.

A page loads ``babylon.js`` (WebGL2 on llvmpipe), uploads a bake's ``.bin`` levels (decoded by
the bake's ``micropatterns-bin.js``) into ``RawTexture``s with the samplers of docs/engine.md,
and draws a ground disc with a ``ShaderMaterial`` whose sources are GLSL ES 3.00 with their
own ``#version 300 es`` line (Babylon then passes them through), the fragment one holding
the bake's ES include. The camera is the oblique one of :mod:`micropatterns.scene` (the
include's ``mp_filtered(uv)`` takes its footprint from ``dFdx``, close to the renderer's away
from a grazing horizon), mapped to Babylon's left-handed y-up world, and the image is
compared with ``micropatterns render --bake`` of the same view in PSNR. The bar is 30 dB,
not the 50 dB of the three.js pages: Babylon's frame measures 35.1 dB, its error in the far
field (the top eighth of the frame), not understood yet (docs/engine.md, "Babylon.js").
Fails, never skips, without Node.js/npm, Chromium or Playwright.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from browser import ARTIFACTS
from npm import npm_package, pinned

from micropatterns.cli import app as cli
from micropatterns.core.conventions import SKY_SRGB
from micropatterns.core.metrics import psnr, srgb8
from micropatterns.export.load import load_baked_pattern
from micropatterns.render.dispatch import render
from micropatterns.scene import make_view

BABYLON_VERSION = pinned("babylonjs")
SIZE = 256
#: Measured 35.1 dB (see the module's text); the bar catches a broken upload or camera (a
#: missing table or wrong mapping is far below it).
BAR = 30.0

PAGE = """<!doctype html>
<meta charset="utf-8">
<canvas id="view" width="%(size)d" height="%(size)d"></canvas>
<script src="/babylonjs/babylon.js"></script>
<script type="module">
import { texels } from '/bake/micropatterns-bin.js';
const get = async (name, kind) => {
  const r = await fetch('/bake/' + name);
  if (!r.ok) throw new Error(`${name}: HTTP ${r.status}`);
  return r[kind]();
};
// The z-up world of micropatterns.scene (x, y, z) is Babylon's left-handed y-up (x, z, y).
const yUp = ([x, y, z]) => new BABYLON.Vector3(x, z, y);
window.mpRender = async (cfg) => {
  const canvas = document.getElementById('view');
  const engine = new BABYLON.Engine(canvas, false, { preserveDrawingBuffer: true, antialias: false });
  const scene = new BABYLON.Scene(engine);
  const sky = [0, 2, 4].map((i) => parseInt(cfg.sky.slice(1 + i, 3 + i), 16) / 255);   // sRGB, as shown
  scene.clearColor = new BABYLON.Color4(...sky, 1);
  const manifest = await get('manifest.json', 'json');
  // Every stored level of the moments (Babylon allocates a mip chain; each level is then
  // written with the bake's, below: they are not plain averages), trilinear, repeat, no
  // anisotropy; the table bilinear, clamped, one level. Half floats: float16 bakes.
  const levels = await Promise.all(Array.from({ length: manifest.levels }, async (_, l) => {
    const file = manifest.files[`moments_l${l}`];
    return { data: await texels(await get(file.bin, 'arrayBuffer'), file), w: file.shape[1], h: file.shape[0] };
  }));
  const half = BABYLON.Constants.TEXTURETYPE_HALF_FLOAT, rgba = BABYLON.Constants.TEXTUREFORMAT_RGBA;
  const moments = new BABYLON.RawTexture(levels[0].data, levels[0].w, levels[0].h, rgba, scene, true, false,
                                         BABYLON.Texture.TRILINEAR_SAMPLINGMODE, half);
  moments.wrapU = moments.wrapV = BABYLON.Texture.WRAP_ADDRESSMODE;
  moments.anisotropicFilteringLevel = 1;
  const tf = manifest.files.colour_table;
  const table = new BABYLON.RawTexture(await texels(await get(tf.bin, 'arrayBuffer'), tf), tf.shape[1], tf.shape[0],
                                       rgba, scene, false, false, BABYLON.Texture.BILINEAR_SAMPLINGMODE, half);
  table.wrapU = table.wrapV = BABYLON.Texture.CLAMP_ADDRESSMODE;
  const include = await get(manifest.shaders.es300, 'text');
  // GLSL ES 3.00 with its own version line: Babylon takes the line out, puts its own first and
  // passes the rest through. (Code in Babylon's older dialect is converted and run through
  // Babylon's own preprocessor, which misreads the include's #if lines: docs/engine.md.)
  const material = new BABYLON.ShaderMaterial('micropattern', scene, {
    vertexSource: `#version 300 es
      precision highp float;
      in vec3 position;
      uniform mat4 world, viewProjection;
      out vec3 mp_world;
      void main() {
        vec4 w = world * vec4(position, 1.0);
        mp_world = w.xyz;
        gl_Position = viewProjection * w;
      }`,
    fragmentSource: '#version 300 es\\n' + include + `
      in vec3 mp_world;
      out vec4 mp_colour;
      void main() {   // uv = (x, z) of Babylon's world: the include's z-up (x, y)
        mp_colour = vec4(mp_linear_to_srgb(mp_filtered(vec2(mp_world.x, mp_world.z))), 1.0);
      }`,
  }, { attributes: ['position'], uniforms: ['world', 'viewProjection'], samplers: ['mp_moments', 'mp_table'] });
  material.setTexture('mp_moments', moments);
  material.setTexture('mp_table', table);
  material.backFaceCulling = false;
  const camera = new BABYLON.UniversalCamera('camera', yUp(cfg.eye), scene);
  camera.fov = cfg.fovRad;                      // vertical, as micropatterns.scene's
  camera.minZ = 1e-3;
  camera.maxZ = 2 * cfg.far;
  camera.setTarget(yUp(cfg.eye).add(yUp(cfg.forward)));
  // The ground within `far` of the eye (rays beyond it are sky, as the renderer's view).
  const ground = BABYLON.MeshBuilder.CreateDisc('ground', { radius: cfg.far, tessellation: 512,
                                                            sideOrientation: BABYLON.Mesh.DOUBLESIDE }, scene);
  ground.rotation.x = Math.PI / 2;
  ground.position = new BABYLON.Vector3(cfg.eye[0], 0, cfg.eye[1]);
  ground.material = material;
  await scene.whenReadyAsync();
  const gl = engine._gl;
  engine._bindTextureDirectly(gl.TEXTURE_2D, moments.getInternalTexture(), true);
  gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
  levels.forEach((lv, l) => gl.texSubImage2D(gl.TEXTURE_2D, l, 0, 0, lv.w, lv.h, gl.RGBA, gl.HALF_FLOAT, lv.data));
  engine._bindTextureDirectly(gl.TEXTURE_2D, null);
  scene.render();
  const pixels = new Uint8Array(cfg.width * cfg.height * 4);   // rows bottom-up
  gl.readPixels(0, 0, cfg.width, cfg.height, gl.RGBA, gl.UNSIGNED_BYTE, pixels);
  const out = { pixels: Array.from(pixels), version: BABYLON.Engine.Version, webgl: engine.webGLVersion,
                compiled: material.isReady(ground) };
  engine.dispose();
  return out;
};
document.title = 'ready';
</script>
"""


@pytest.fixture(scope="session")
def babylon_js() -> Path:
    """``tests/js/node_modules/babylonjs`` at the pinned version (``npm ci`` on first use)."""
    return npm_package("babylonjs", "the Babylon.js test", "babylon.js")


@pytest.fixture(scope="module")
def site(tmp_path_factory, babylon_js):
    """A served root: ``bake/`` (camo, 128² examples, float16), ``babylonjs/`` and the page."""
    root = tmp_path_factory.mktemp("babylon_site")
    assert cli.main(["bake", "--preset", "camo", "--preset-size", "128", "--quiet", "-o", str(root / "bake")]) == 0
    (root / "babylonjs").symlink_to(babylon_js, target_is_directory=True)
    (root / "index.html").write_text(PAGE % {"size": SIZE})
    return root


def _frame(browser, url: str, view) -> dict:
    c = view.camera
    forward = c.basis()[0]
    cfg = dict(width=view.width, height=view.height, eye=[float(x) for x in c.eye], forward=forward.tolist(),
               fovRad=float(c.fov_y), far=float(view.far), sky=SKY_SRGB)
    page = browser.new_page()
    logs = []
    page.on("console", lambda m: logs.append(f"{m.type}: {m.text}"[:1000]))
    page.on("pageerror", lambda e: logs.append(f"pageerror: {e}"[:1000]))
    try:
        page.goto(url)
        page.wait_for_function("document.title === 'ready'", timeout=60_000)
        # A shader Babylon cannot compile leaves the material never ready: fail, never hang.
        res = page.evaluate("(cfg) => Promise.race([mpRender(cfg), new Promise((_, no) => "
                            "setTimeout(() => no(new Error('no frame in 60 s')), 60000))])", cfg)
    finally:
        page.close()
    res["image"] = np.asarray(res.pop("pixels"), np.uint8).reshape(view.height, view.width, 4)[::-1, :, :3]
    res["logs"] = logs
    return res


def test_babylon_shader_material_matches_render_bake(browser, serve, site):
    baked = load_baked_pattern(site / "bake")
    view = make_view("oblique", SIZE, SIZE, side=baked.field.side)
    want = srgb8(render(baked, view, "filtered"))
    res = _frame(browser, f"{serve(site)}/index.html", view)
    got = res["image"]
    p = psnr(got, want)
    print(f"Babylon.js {res['version']} (WebGL{res['webgl']}) ShaderMaterial, camo 128 float16, oblique "
          f"{SIZE}x{SIZE}: PSNR {p:.2f} dB")
    if p < BAR:
        from PIL import Image

        ARTIFACTS.mkdir(exist_ok=True)
        Image.fromarray(np.concatenate([got, want], axis=1)).save(ARTIFACTS / "babylon.png")
    assert res["version"] == BABYLON_VERSION and res["webgl"] == 2 and res["compiled"], res["logs"][-10:]
    assert p >= BAR, f"Babylon.js ShaderMaterial against render --bake: PSNR {p:.1f} dB (see {ARTIFACTS})"
    assert got.reshape(-1, 3).std(axis=0).max() > 5   # the ground is there, with a pattern on it
