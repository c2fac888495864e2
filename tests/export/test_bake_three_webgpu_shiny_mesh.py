"""The three.js module's shiny option on WebGPURenderer meshes (mp-webgpu-shiny.js: the uv and
triplanar slope frames in the wgslFn) against the same option on WebGLRenderer (mp-shiny.js).

shiny-stone baked with ``--targets glsl,es300,wgsl`` at 128², the meshes, cameras, light, scale
and base roughness of tests/export/test_bake_three_shiny_mesh.py (the UV sphere filling the
view, ``mapping: 'uv'``; the triplanar rock at a quarter of it) at SIZE², one frame per mode into
a float render target (radiance, linear RGB): WebGPU on SwiftShader (WEBGPU_FLAGS) and WebGL2 on
SwiftShader (the same rasteriser). Modes: a black material (three's specular GGX alone, as that
test's) with ``shiny: true``, ``'mean'`` and the anisotropic lobe (WebGPU:
``shinyNodesFor({ physical: true })`` on a MeshPhysicalNodeMaterial; WebGL: ``addTo`` on a
MeshPhysicalMaterial), and ``material({ lit: true, shiny: true })``, the pattern's colour lit
(the triplanar colour's weights then come from the geometry's normal, not the tilted one).
Over the mesh's pixels less a one-pixel rim, as 8-bit sRGB:

* each WebGPU frame matches the WebGL frame of its mode at >= BAR dB, and in radiance within
  RADIANCE_BAR of what the roughness changes (WebGPU shiny against WebGL 'mean');
* the bar is meaningful: WebGPU shiny against WebGL 'mean' (a lost roughnessNode) is below it by
  more than MARGIN dB. (WebGPU physical against WebGL shiny is printed, not asserted: the direct
  light sums the footprint's cells, whose own lobes are all that the anisotropic lobe changes
  there, 51 and 53 dB on the sphere and the rock; the ground's test, wider footprints, asserts it.)
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.ndimage import binary_erosion
from test_bake_targets import _tool
from test_bake_three import three_js  # noqa: F401 (a fixture)
from test_bake_three_mesh import mesh_cfg
from test_bake_three_shiny_mesh import CASES, ROUGHNESS, SUN_MESH_JS
from test_bake_three_webgpu import B64_JS
from test_bake_three_webgpu_shiny import MARGIN, both_frames, write_pages

from micropatterns.cli import app as cli
from micropatterns.core.metrics import psnr_srgb8
from micropatterns.mesh import MeshView, builtin_mesh, place_camera

SIZE = 96   # small: the WebGPU frames are slow on SwiftShader on a loaded 2-core machine
# WebGPU against WebGL, mesh pixels, 8-bit sRGB. Measured (SwiftShader both, 96²): sphere 73.9 /
# 78.0 / 71.7 / 60.9 dB (shiny, mean, physical, colour), rock 69.0 / 73.0 / 70.0 / 66.6 dB; the
# bar sits 6 dB under the lowest (the lit colour, three's two renderers' own difference).
BAR = 55.0
# RMSE of a mode against its WebGL frame over RMSE of WebGPU shiny against WebGL 'mean' (what the
# roughness changes). Measured at most 0.00016 / 0.0128 = 1.3 % (the sphere's colour), else <= 0.2 %.
RADIANCE_BAR = 0.02
MODES = [{"name": "filtered", "shiny": True}, {"name": "mean", "shiny": "mean"},
         {"name": "physical", "shiny": True, "physical": True}, {"name": "colour", "shiny": True, "colour": True}]

# Both pages: one radiance frame (base64 float32 RGBA) per cfg.modes entry { name, shiny,
# physical, colour } of the mesh on `renderer`, through the float target `rt` (read(rt): its pixels).
FRAMES_JS = SUN_MESH_JS + B64_JS + """
async function frames(THREE, loadMicroPattern, renderer, rt, read, cfg) {
  const mp = await loadMicroPattern('/bake/', renderer, { scale: cfg.scale, mapping: cfg.mapping });
  const { scene, camera, mesh } = sunMeshScene(THREE, cfg);
  const gpu = renderer.isWebGPURenderer === true;
  const out = { frames: {} };
  for (const m of cfg.modes) {
    // Black: the specular alone. WebGPU: the nodes on a node material of one's own.
    const look = { color: 0x000000, roughness: cfg.roughness, metalness: 0 };
    let material;
    if (m.colour) material = mp.material({ lit: true, shiny: m.shiny });
    else if (gpu) {
      material = new (m.physical ? THREE.MeshPhysicalNodeMaterial : THREE.MeshStandardNodeMaterial)(look);
      Object.assign(material, mp.shinyNodesFor({ shiny: m.shiny, physical: !!m.physical }));
    } else material = mp.addTo(new (m.physical ? THREE.MeshPhysicalMaterial : THREE.MeshStandardMaterial)(look), { shiny: m.shiny });
    material.roughness = cfg.roughness;
    material.side = THREE.DoubleSide;
    mesh.material = material;
    renderer.setRenderTarget(rt);
    renderer.render(scene, camera);
    renderer.setRenderTarget(null);
    out.frames[m.name] = b64(new Uint8Array((await read(rt)).buffer));
    material.dispose();
  }
  mp.dispose();
  renderer.dispose();
  return out;
}
"""

@pytest.fixture(scope="module")
def site(tmp_path_factory, three_js):  # noqa: F811 (the imported fixture)
    """``bake/`` (shiny-stone, 128² examples, targets glsl, es300, wgsl), ``three/`` (the npm
    package), ``webgpu.html`` and ``webgl.html``."""
    for tool in ("glslangValidator", "naga"):
        _tool(tool)
    root = tmp_path_factory.mktemp("webgpu_shiny_mesh")
    assert cli.main(["bake", "--preset", "shiny-stone", "--preset-size", "128", "--quiet", "--targets",
                     "glsl,es300,wgsl", "-o", str(root / "bake")]) == 0
    (root / "three").symlink_to(three_js, target_is_directory=True)
    write_pages(root, FRAMES_JS)
    return root


@pytest.mark.parametrize(("name", "mapping", "coverage", "scale"), CASES)
def test_webgpu_shiny_mesh_matches_webgl(name, mapping, coverage, scale, site, serve, playwright_session, swiftshader):
    mesh = builtin_mesh(name)
    view = MeshView(mesh, place_camera(mesh, coverage), SIZE, SIZE, scale, mapping)
    forward, right, up = view.camera.basis()
    light = -forward + 0.6 * up + 0.4 * right   # test_bake_three_shiny_mesh.py's
    cfg = mesh_cfg(view, modes=MODES, roughness=ROUGHNESS, light=(light / np.linalg.norm(light)).tolist())
    gpu, gl = both_frames(serve(site), playwright_session, swiftshader, cfg)
    a, b = gpu["frames"], gl["frames"]
    # The mesh's pixels (the black sky is 0 in both; the black material's unlit side is 0 too,
    # so: lit in either frame of the colour mode), less a one-pixel rim.
    inside = binary_erosion((a["colour"].max(axis=-1) > 0) | (b["colour"].max(axis=-1) > 0), iterations=1)
    assert inside.mean() > 0.05 * coverage, inside.mean()
    p = {m: psnr_srgb8(a[m][inside], b[m][inside]) for m in a}
    lost_roughness = psnr_srgb8(a["filtered"][inside], b["mean"][inside])
    lost_lobe = psnr_srgb8(a["physical"][inside], b["filtered"][inside])
    rmse = {m: float(np.sqrt(np.mean((a[m][inside] - b[m][inside]) ** 2))) for m in a}
    span = float(np.sqrt(np.mean((a["filtered"][inside] - b["mean"][inside]) ** 2)))
    print(f"three WebGPURenderer shiny-stone {name} ({mapping}, coverage {coverage}, scale {scale}) {SIZE}^2 "
          f"r0={ROUGHNESS} (SwiftShader) against WebGL (SwiftShader): "
          + ", ".join(f"{m} {p[m]:.2f} dB" for m in p)
          + f"; WebGPU shiny against WebGL mean {lost_roughness:.2f} dB, physical against WebGL shiny {lost_lobe:.2f} dB; "
          f"radiance RMSE " + ", ".join(f"{m} {rmse[m]:.5f}" for m in rmse) + f" (shiny against WebGL mean {span:.4f})")
    for m in p:
        assert p[m] >= BAR, f"{name} {mapping} {m}: WebGPU against WebGL {p[m]:.1f} dB < {BAR}"
        assert rmse[m] <= RADIANCE_BAR * span, (m, rmse[m], span)
    assert lost_roughness <= BAR - MARGIN, lost_roughness
