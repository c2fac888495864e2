"""The GPU build on WebGPU (gpu_build/gpu-build-webgpu.js) against Python's bake.

The passes' WGSL is derived at bake time from their GLSL ES files
(:mod:`micropatterns.export.gpu_wgsl`); Chromium's WebGPU (Tint, on SwiftShader) compiles each,
and a page with no WebGL2 context builds each preset's ``--gpu-build --targets ...,wgsl`` bake
with it and reads every level back: each must match the ``.bin`` files ``write_bake`` wrote
for the pattern that bake describes at >= 60 dB per level (test_gpu_build.py's measure). Fails,
never skips, without Chromium, Playwright or the WGSL tools.
"""

from __future__ import annotations

import json

import browser
import numpy as np
import pytest
from test_bake_example_page import _query
from test_bake_targets import _tool
from test_bake_webgpu_page import _open
from test_gpu_build import GPU, GPU_COV, NO_COV, SETTINGS, SIDE, every_preset_matches_the_bake
from webgpu import assert_valid_wgsl

from micropatterns.bench.browser import WEBGPU_FLAGS
from micropatterns.core.metrics import psnr
from micropatterns.core.settings import EstimatorSettings
from micropatterns.errors import MicropatternsError
from micropatterns.export import gpu_wgsl
from micropatterns.export.bake import write_bake
from micropatterns.export.gpu_inputs import gpu_build_pattern
from micropatterns.presets import PRESET_NAMES, load_preset
from micropatterns.scene import make_view

TARGETS = ("glsl", "es300", "wgsl")

PAGE = """<!doctype html>
<meta charset="utf-8">
<script type="module">
const b64 = (a) => { const u = new Uint8Array(a.buffer); let s = '';
  for (let i = 0; i < u.length; i += 0x8000) s += String.fromCharCode(...u.subarray(i, i + 0x8000));
  return btoa(s); };
const adapter = await navigator.gpu.requestAdapter();
let device = null;
window.build = async (name) => {
  const { loadGpuBuildWebGPU, requestGpuBuildDevice } = await import(`./${name}/gpu/gpu-build-webgpu.js`);
  device ??= await requestGpuBuildDevice(adapter);
  const manifest = await (await fetch(`${name}/gpu/manifest.json`)).json();
  const side = manifest.example_side;
  device.pushErrorScope('validation');
  const built = await loadGpuBuildWebGPU(device, manifest, async (f) => (await fetch(`${name}/gpu/${f}`)).arrayBuffer());
  const out = { adapter: adapter.info?.description || adapter.info?.vendor || '', moments: [], covariance: [],
                mean: built.mean };
  for (let l = 0; l < built.levels; l++) {
    const s = side >> l;
    out.moments.push(b64(await built.px.read(built.moments, l, s, s)));
    if (built.covariance) out.covariance.push(b64(await built.px.read(built.covariance, l, s, s)));
  }
  const [w, h] = manifest.colour_table.atlas_size;
  out.table = b64(await built.px.read(built.table, 0, w, h));
  const scope = await device.popErrorScope();
  out.error = scope ? scope.message : null;
  return out;
};
window.ready = true;
</script>
"""


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The page and, per preset, its --gpu-build bake with the wgsl target and the reference bake."""
    for tool in ("glslangValidator", "naga"):
        _tool(tool)
    root = tmp_path_factory.mktemp("gpu_build_webgpu")
    (root / "index.html").write_text(PAGE)
    for name in PRESET_NAMES:
        pattern = load_preset(name, SIDE)
        write_bake(pattern, root / name / "gpu", settings=GPU_COV, targets=TARGETS)
        write_bake(gpu_build_pattern(pattern)[0], root / name / "bake", settings=SETTINGS)
    write_bake(load_preset(NO_COV, SIDE), root / "auto" / "gpu", settings=GPU, targets=TARGETS)
    return root


def test_every_pass_translates_and_tint_compiles_it(playwright_session, serve, tmp_path):
    """Each pass's WGSL, and the full-screen triangle's, compile in Chromium's WebGPU; each
    binds the textures its GLSL declares, in order, and writes as many targets as it has outputs."""
    for tool in ("glslangValidator", "naga"):
        _tool(tool)
    derived = gpu_wgsl.wgsl_passes()
    assert set(derived["passes"]) == set(gpu_wgsl.PASSES)
    for name, p in derived["passes"].items():
        source = gpu_wgsl.pass_source(name)
        assert p["textures"] == [ln.split()[2].rstrip(";") for ln in source.splitlines()
                                 if ln.startswith("uniform sampler2D ")], name
        assert p["targets"] == source.count("out vec4 "), name
    assert derived["passes"]["blur-x"]["targets"] == 3 and derived["passes"]["store"]["ints"] == ["sharpen", "k", "centred"]
    assert_valid_wgsl(playwright_session, serve, tmp_path,
                      {"vertex": derived["vertex"], **{n: p["wgsl"] for n, p in derived["passes"].items()}})


def test_unknown_pass_says_which_there_are():
    with pytest.raises(MicropatternsError, match="use one of first, half-ex"):
        gpu_wgsl.pass_source("nope")


def test_webgpu_build_matches_the_bake(playwright_session, serve, site):
    chrome = playwright_session.chromium.launch(executable_path=browser.CHROMIUM, args=WEBGPU_FLAGS, headless=True)
    try:
        page = chrome.new_page()
        page.goto(f"{serve(site)}/index.html")
        page.wait_for_function("window.ready === true", timeout=120_000)
        def valid_webgpu(name, res):
            gpu = json.loads((site / name / "gpu" / "manifest.json").read_text())
            assert gpu["gpu_build"]["wgsl"] == gpu_wgsl.WGSL_FILE
            assert res["error"] is None, f"{name}: WebGPU validation: {res['error']}"

        every_preset_matches_the_bake(page, site, "WebGPU", valid_webgpu)
    finally:
        chrome.close()


def test_a_bake_without_wgsl_has_no_webgpu_passes(tmp_path):
    """Without the wgsl target the GPU-build bake names no WGSL and holds no WebGPU modules
    (the WebGPU page says to add the target)."""
    out = write_bake(load_preset("green", 16), tmp_path / "g", settings=GPU)
    assert "wgsl" not in out.manifest["gpu_build"] and gpu_wgsl.WGSL_FILE not in out.files
    assert gpu_wgsl.WEBGPU_MODULE not in out.files and "gpu-sources.js" in out.files


@pytest.mark.parametrize("preset,colour_filter", [("green", "diagonal"), ("camo", "correlated")])
def test_webgpu_page_builds_a_gpu_build_bake(playwright_session, serve, tmp_path, preset, colour_filter):
    """The raw WebGPU page (example/webgpu.html) of a --gpu-build bake builds its textures on its
    own device (GPUTextures, no WebGL2) and draws what it draws of a bake of the same pattern
    with its textures; the correlated filter binds the built covariance."""
    for tool in ("glslangValidator", "naga"):
        _tool(tool)
    pattern = load_preset(preset, 64, estimator=EstimatorSettings(colour_filter=colour_filter))
    gpu = write_bake(pattern, tmp_path / "gpu", settings=GPU, targets=TARGETS)
    assert gpu.manifest["gpu_build"]["webgpu_module"] in gpu.files and gpu_wgsl.WGSL_FILE in gpu.files
    baked = write_bake(gpu_build_pattern(pattern)[0], tmp_path / "bake", dtype="float32", targets=TARGETS).path
    view = make_view("oblique", 160, 120, side=pattern.field.side, scale=4.0)
    images = {}
    for name, root in (("gpu", gpu.path), ("bake", baked)):
        err, res = _open(f"{serve(root)}/example/webgpu.html?{_query(view, 1)}", playwright_session)
        assert err is None, f"the WebGPU page of the {name} bake failed: {err}"
        images[name] = np.asarray(res["pixels"], np.uint8).reshape(view.height, view.width, 4)[..., :3]
    same = psnr(images["gpu"], images["bake"])
    print(f"{preset} {colour_filter} WebGPU page, GPU build: {same:.2f} dB against the page of the baked textures")
    assert same >= 45.0, same
    assert images["gpu"].reshape(-1, 3).std(axis=0).max() > 5
