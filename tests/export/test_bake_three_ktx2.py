"""A KTX2 bake loaded by three's own ``KTX2Loader`` (three 0.187.0) in headless Chromium.

The page runs the loader code of docs/engine.md (section "KTX2Loader") as it stands: a bake
written with ``--formats ktx2`` (Zstandard levels, no ``.bin`` files), its two textures read by
``KTX2Loader`` (through its zstd decoder), given the documented samplers and drawn by a
``ShaderMaterial`` over the bake's ES include on the ground of the scene of
tests/export/test_bake_three.py. The image must match ``micropatterns render --bake``
(moderngl) of the same view at PSNR >= 50 dB; the moments as KTX2Loader gives them (nearest,
clamped) must not, so the test sees the samplers. Fails, never skips, without Node.js/npm,
Chromium or Playwright.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from browser import ARTIFACTS
from test_bake_three import SCENE_JS, SIZE, _frame, three_js  # noqa: F401 (three_js: a fixture)

from micropatterns.cli import app as cli
from micropatterns.core.metrics import psnr, srgb8
from micropatterns.export.load import load_bake, load_baked_pattern
from micropatterns.render.dispatch import render
from micropatterns.scene import make_view

DOCS = Path(__file__).resolve().parents[2] / "docs" / "engine.md"
#: The view: dFdx footprints (the include's mp_filtered(uv)) are the renderer's away from a
#: grazing horizon.
CAMERA = "oblique"
BAR = 50.0


def doc_code() -> str:
    """The js block of docs/engine.md's "KTX2Loader" section."""
    text = DOCS.read_text(encoding="utf-8")
    section = text.split("\n### KTX2Loader\n", 1)[1].split("\n## ", 1)[0].split("\n### ", 1)[0]
    return re.search(r"```js\n(.*?)```", section, re.S).group(1)


def page(code: str) -> str:
    """The test page: the doc's imports at the top of the module, the rest in a function of
    ``renderer`` and ``bake`` that returns its ``material``."""
    lines = code.splitlines()
    imports = "\n".join(ln for ln in lines if ln.startswith("import "))
    body = "\n".join(ln for ln in lines if not ln.startswith("import "))
    return """<!doctype html>
<meta charset="utf-8">
<script type="importmap">{"imports": {"three": "/three/build/three.module.js",
                                      "three/addons/": "/three/examples/jsm/"}}</script>
<script type="module">
import * as THREE from 'three';
""" + imports + "\n" + SCENE_JS + """
async function docMaterial(renderer, bake) {
""" + body + """
  return material;
}
const fields = (t) => ({ min: t.minFilter, mag: t.magFilter, wrapS: t.wrapS, wrapT: t.wrapT, type: t.type,
  levels: t.mipmaps.length, generateMipmaps: t.generateMipmaps, colorSpace: t.colorSpace });
const read = (gl, cfg) => {
  const v = new Uint8Array(cfg.width * cfg.height * 4);   // rows bottom-up
  gl.readPixels(0, 0, cfg.width, cfg.height, gl.RGBA, gl.UNSIGNED_BYTE, v);
  return Array.from(v);
};
window.mpRender = async (cfg) => {
  const canvas = document.createElement('canvas');
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
  renderer.setPixelRatio(1);
  renderer.setSize(cfg.width, cfg.height, false);
  const material = await docMaterial(renderer, '/bake/');
  const { camera, scene } = groundScene(THREE, cfg, material);
  renderer.render(scene, camera);
  const gl = renderer.getContext();
  const out = { pixels: read(gl, cfg), variants: {}, revision: THREE.REVISION,
                moments: fields(material.uniforms.mp_moments.value), table: fields(material.uniforms.mp_table.value),
                constants: { LinearMipmapLinearFilter: THREE.LinearMipmapLinearFilter, LinearFilter: THREE.LinearFilter,
                             NearestMipmapNearestFilter: THREE.NearestMipmapNearestFilter,
                             NearestFilter: THREE.NearestFilter, RepeatWrapping: THREE.RepeatWrapping,
                             ClampToEdgeWrapping: THREE.ClampToEdgeWrapping, HalfFloatType: THREE.HalfFloatType } };
  // The moments as KTX2Loader gives them, in the same material.
  const raw = await new KTX2Loader().detectSupport(renderer).loadAsync('/bake/moments.ktx2');
  out.loaderMoments = fields(raw);
  material.uniforms.mp_moments.value = raw;
  renderer.render(scene, camera);
  out.variants.loader = read(gl, cfg);
  renderer.dispose();
  return out;
};
document.title = 'ready';
</script>
"""


@pytest.fixture(scope="module")
def site(tmp_path_factory, three_js):
    """A served root: ``bake/`` (camo, 128² examples, float16, ``--formats ktx2``),
    ``three/`` (the npm package) and the page."""
    root = tmp_path_factory.mktemp("ktx2_site")
    bake = root / "bake"
    assert cli.main(["bake", "--preset", "camo", "--preset-size", "128", "--formats", "ktx2", "--quiet",
                     "-o", str(bake)]) == 0
    (root / "three").symlink_to(three_js, target_is_directory=True)
    (root / "index.html").write_text(page(doc_code()))
    return root


def test_ktx2loader_reads_a_zstd_bake_and_matches_render_bake(browser, serve, site):
    bake = site / "bake"
    manifest, _ = load_bake(bake)
    assert not list(bake.glob("*.bin*")) and {i["compression"] for i in manifest["ktx2"].values()} == {"zstd"}
    baked = load_baked_pattern(bake)   # render --bake of a KTX2-only bake reads the KTX2 levels
    view = make_view(CAMERA, SIZE, SIZE, side=baked.field.side)
    want = srgb8(render(baked, view, "filtered"))
    res = _frame(browser, f"{serve(site)}/index.html", view)
    got = res["image"]
    p = psnr(got, want)
    bad = psnr(res["variants"]["loader"], want)
    print(f"three r{res['revision']} KTX2Loader, camo 128 float16 zstd, {CAMERA} {SIZE}x{SIZE}: PSNR {p:.2f} dB; "
          f"with KTX2Loader's own samplers {bad:.2f} dB")
    if p < BAR:
        from PIL import Image

        ARTIFACTS.mkdir(exist_ok=True)
        Image.fromarray(np.concatenate([got, want], axis=1)).save(ARTIFACTS / "three_ktx2.png")
    assert p >= BAR, f"KTX2Loader + the include against render --bake: PSNR {p:.1f} dB (see {ARTIFACTS})"
    assert got.reshape(-1, 3).std(axis=0).max() > 5   # the ground is there, with a pattern on it
    assert bad < p - 10.0, (bad, p)
    k, m, t, raw = res["constants"], res["moments"], res["table"], res["loaderMoments"]
    nlev = manifest["levels"]
    assert (raw["min"], raw["mag"], raw["wrapS"]) == (k["NearestMipmapNearestFilter"], k["NearestFilter"],
                                                      k["ClampToEdgeWrapping"])   # what the docs warn of
    assert (m["min"], m["mag"], m["wrapS"], m["wrapT"]) == (k["LinearMipmapLinearFilter"], k["LinearFilter"],
                                                          k["RepeatWrapping"], k["RepeatWrapping"])
    assert m["levels"] == nlev and m["type"] == k["HalfFloatType"] and m["generateMipmaps"] is False
    assert (t["min"], t["mag"], t["wrapS"], t["wrapT"]) == (k["LinearFilter"], k["LinearFilter"],
                                                          k["ClampToEdgeWrapping"], k["ClampToEdgeWrapping"])
    assert t["levels"] == 1 and t["generateMipmaps"] is False
