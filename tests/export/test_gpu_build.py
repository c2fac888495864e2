"""The GPU build (micropatterns/export/gpu_build/gpu-build.js) against Python's bake.

A page loads each preset's ``--gpu-build`` bake (the field's examples in field units and the
folded colour map, what only Python makes), builds its textures in WebGL2 with the bake's own
``gpu-build.js`` and reads every level back; each must match the ``.bin`` files ``write_bake``
wrote for the pattern that bake describes (:func:`gpu_build_pattern`; float32, uncompressed,
the covariance always) at >= 60 dB per level, the peak being the largest |value| of that
texture over its levels. Every preset, on llvmpipe and on SwiftShader. Fails, never skips,
without Chromium or Playwright.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from micropatterns.export.bake import write_bake
from micropatterns.export.encodings import DEFAULT
from micropatterns.export.gpu_inputs import gpu_build_pattern
from micropatterns.presets import PRESET_NAMES, load_preset

SIDE = 64
FLOOR_DB = 60.0
#: float32, raw .bin files, every texture: what the GPU build must give back.
SETTINGS = replace(DEFAULT, moments="float32", table="float32", compress=False, covariance="always")
GPU = replace(DEFAULT, gpu_build=True)
#: The compared GPU builds store the covariance too, so that it is built and checked on every preset.
GPU_COV = replace(GPU, covariance="always")
#: A default bake of a diagonal two-noise preset (no covariance stored): the build makes none.
NO_COV = "camo"

PAGE = """<!doctype html>
<meta charset="utf-8">
<canvas id="c" width="4" height="4"></canvas>
<script type="module">
const b64 = (a) => { const u = new Uint8Array(a.buffer); let s = '';
  for (let i = 0; i < u.length; i += 0x8000) s += String.fromCharCode(...u.subarray(i, i + 0x8000));
  return btoa(s); };
window.build = async (name) => {
  const { loadGpuBuild } = await import(`./${name}/gpu/gpu-build.js`);
  const manifest = await (await fetch(`${name}/gpu/manifest.json`)).json();
  const gl = document.getElementById('c').getContext('webgl2');
  const side = manifest.example_side;
  const built = await loadGpuBuild(gl, manifest, async (f) => (await fetch(`${name}/gpu/${f}`)).arrayBuffer());
  const info = gl.getExtension('WEBGL_debug_renderer_info');
  const out = { renderer: gl.getParameter(info.UNMASKED_RENDERER_WEBGL), moments: [], covariance: [], mean: built.mean };
  for (let l = 0; l < built.levels; l++) {
    const s = side >> l;
    out.moments.push(b64(built.px.read(built.moments, l, s, s)));
    if (built.covariance) out.covariance.push(b64(built.px.read(built.covariance, l, s, s)));
  }
  const [w, h] = manifest.colour_table.atlas_size;
  out.table = b64(built.px.read(built.table, 0, w, h));
  return out;
};
window.ready = true;
</script>
"""


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    """The page and, per preset, its --gpu-build bake and the reference bake of its pattern."""
    root = tmp_path_factory.mktemp("gpu_build")
    (root / "index.html").write_text(PAGE)
    for name in PRESET_NAMES:
        pattern = load_preset(name, SIDE)
        gpu = write_bake(pattern, root / name / "gpu", settings=GPU_COV)
        assert not any(f.startswith(("moments", "covariance", "colour_table")) for f in gpu.files), gpu.files
        write_bake(gpu_build_pattern(pattern)[0], root / name / "bake", settings=SETTINGS)
    auto = write_bake(load_preset(NO_COV, SIDE), root / "auto" / "gpu", settings=GPU)
    assert auto.manifest["channels"] == 2 and "covariance" not in auto.manifest["layout"]
    return root


def _texels(text: str, shape) -> np.ndarray:
    import base64

    return np.frombuffer(base64.b64decode(text), np.float32).reshape(shape)


def _db(got: np.ndarray, want: np.ndarray, peak: float) -> float:
    err = float(np.sqrt(np.mean((got.astype(np.float64) - want) ** 2)))
    return float("inf") if err == 0 else 20.0 * np.log10(peak / err)


def _bin(bake: Path, entry: dict) -> np.ndarray:
    return np.fromfile(bake / entry["bin"], np.float32).reshape(entry["shape"])


def assert_matches_the_bake(res: dict, bake: Path, name: str, worst: dict,
                            textures=("moments", "covariance")) -> None:
    """A page's built textures (``res``: base64 float32 RGBA levels, as the pages here read
    them back) against the reference bake's ``.bin`` files, each level >= FLOOR_DB; ``worst``
    gets the lowest dB per (preset, texture)."""
    manifest = json.loads((bake / "manifest.json").read_text())
    files = manifest["files"]
    # The page's examples are float32: ē to their rounding, against the noise's spread.
    np.testing.assert_allclose(res["mean"], manifest["noise"]["mean"], rtol=0,
                               atol=1e-6 * max(manifest["noise"]["std"]))
    for tex in textures:
        want = [_bin(bake, files[f"{tex}_l{lv}"]) for lv in range(manifest["levels"]) if f"{tex}_l{lv}" in files]
        assert len(res[tex]) == len(want), (name, tex)
        if not want:   # one noise: no covariance
            continue
        peak = max(float(np.abs(w).max()) for w in want)
        for lv, (text, w) in enumerate(zip(res[tex], want)):
            s = w.shape[0]
            db = _db(_texels(text, (s, s, 4))[..., : w.shape[-1]], w, peak)
            worst[(name, tex)] = min(worst.get((name, tex), np.inf), db)
            assert db >= FLOOR_DB, f"{name} {tex} level {lv}: {db:.1f} dB"
    want = _bin(bake, files["colour_table"])
    db = _db(_texels(res["table"], want.shape), want, float(np.abs(want).max()))
    worst[(name, "colour_table")] = db
    assert db >= FLOOR_DB, f"{name} colour table: {db:.1f} dB"



def every_preset_matches_the_bake(page, site, label: str, check) -> None:
    """Every preset built by the page's ``window.build`` against its bake (assert_matches_the_bake),
    after ``check(name, res)``; prints the worst level per texture under ``label``."""
    worst = {}
    for name in PRESET_NAMES:
        res = page.evaluate("(n) => window.build(n)", name)
        check(name, res)
        assert_matches_the_bake(res, site / name / "bake", name, worst)
    # A bake that stores no covariance: the build draws none, and the same moments and table.
    res = page.evaluate("(n) => window.build(n)", "auto")
    check(NO_COV, res)
    assert res["covariance"] == [], "a bake without a covariance pyramid built one"
    assert_matches_the_bake(res, site / NO_COV / "bake", f"{NO_COV} (no covariance)", worst, textures=("moments",))
    print(f"GPU build on {label}, {SIDE}² examples, worst level per texture (dB): "
          + ", ".join(f"{n}/{t} {d:.1f}" for (n, t), d in worst.items()))

@pytest.mark.parametrize("rasteriser", ["llvmpipe", "swiftshader"])
def test_gpu_build_matches_the_bake(rasteriser, request, serve, site):
    chrome = request.getfixturevalue("browser" if rasteriser == "llvmpipe" else "swiftshader")
    page = chrome.new_page()
    try:
        page.goto(f"{serve(site)}/index.html")
        page.wait_for_function("window.ready === true")
        def on_this_rasteriser(name, res):
            assert rasteriser in res["renderer"].lower(), res["renderer"]

        every_preset_matches_the_bake(page, site, rasteriser, on_this_rasteriser)
    finally:
        page.close()


def test_camo_gpu_build_bake_is_small(tmp_path):
    """Camo at 1024² as ``bake --web --gpu-build`` writes it: at most 1.5 MB on disk, with no
    texture file; its examples' codes decode (Python's mirror of the page's predictor) to the
    values of the pattern the bake describes."""
    from micropatterns.cli import app as cli
    from micropatterns.export.gpu_inputs import EXAMPLE_BITS, dequantise

    out = tmp_path / "camo"
    assert cli.main(["bake", "--preset", "camo", "--preset-size", "1024", "--web", "--gpu-build", "--quiet",
                     "-o", str(out)]) == 0
    files = [p for p in out.rglob("*") if p.is_file() and not p.name.startswith(".")]
    total = sum(p.stat().st_size for p in files)
    print(f"camo 1024² --web --gpu-build: {total:,d} bytes in {len(files)} files")
    assert total <= 1_500_000, total
    assert not any(p.name.startswith(("moments", "covariance", "colour_table")) for p in files)
    block = json.loads((out / "manifest.json").read_text())["gpu_build"]
    import zlib

    e = block["examples"][0]
    w = e["shape"][0]
    planes = np.frombuffer(zlib.decompress((out / e["bin"]).read_bytes()), np.uint8).reshape(2, -1)
    r = (planes[0].astype(np.int64) | (planes[1].astype(np.int64) << 8)).reshape(w, w)
    q = np.cumsum(np.cumsum(r, axis=0), axis=1) & 0xFFFF   # the gradient predictor's inverse
    assert e["bits"] == EXAMPLE_BITS and q.max() < 1 << EXAMPLE_BITS
    x = dequantise(q, e["lo"], e["hi"])
    assert abs(x.min() - e["lo"]) < 1e-12 and abs(x.max() - e["hi"]) < 1e-12
    assert abs(x.std() - 1.0) < 0.01   # Gaussianised: the field's units


def test_gpu_build_settings_and_loading_say_what_to_do(tmp_path, capsys):
    """A GPU-build bake is .bin files only, and Python cannot render one: one line each."""
    from micropatterns.cli import app as cli
    from micropatterns.errors import MicropatternsError
    from micropatterns.export.load import load_bake

    with pytest.raises(MicropatternsError, match="drop --formats ktx2"):
        replace(DEFAULT, formats=("ktx2", "bin"), gpu_build=True)
    rc = cli.main(["bake", "--preset", "green", "--preset-size", "16", "--gpu-build", "--formats", "ktx2",
                   "-o", str(tmp_path / "k")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "--gpu-build" in err, err
    write_bake(load_preset("green", 16), tmp_path / "g", settings=GPU)
    with pytest.raises(MicropatternsError, match="is a --gpu-build bake"):
        load_bake(tmp_path / "g")
