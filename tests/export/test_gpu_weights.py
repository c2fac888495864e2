"""The GPU build's colour-table blur weights (gpu_build/gpu-weights.js, run by node through
``tests/js/gpu_weights.mjs``) against Python's :func:`micropatterns.core.colorfilter.blur_matrix`.

Every preset's table, as its ``--gpu-build`` bake's manifest describes it, in the passes' two
layouts (x: four atlas columns a texel; y: four atlas rows a texel), and their bands: each
weight within float32 rounding of Python's, and every weight left out of a band below the band's
cut. The page's textures built from them are tested in test_gpu_build.py.
"""

from __future__ import annotations

import base64
import json
import shutil
import subprocess
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from npm import JS_DIR

from micropatterns.core.colorfilter import blur_matrix
from micropatterns.export.bake import write_bake
from micropatterns.export.encodings import DEFAULT
from micropatterns.presets import PRESET_NAMES, load_preset

MODULE = Path(__file__).resolve().parents[2] / "src/micropatterns/export/gpu_build/gpu-weights.js"
#: gpu-weights.js's BAND: weights below it are left out of a row.
BAND = 1e-6


def _f32(text: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(text), np.float32)


def _rows(axis: dict, n_in: int) -> np.ndarray:
    """Python's weights of one axis, every atlas row in order: (total, n_in) float64."""
    rows = []
    for sigma, n in zip(axis["sigmas"], axis["sizes"]):
        rows.append(np.eye(n_in) if sigma == 0 else blur_matrix(n_in, axis["lo"], axis["hi"], sigma, n))
    return np.concatenate(rows)


def _check(name: str, want: np.ndarray, got: np.ndarray, first: np.ndarray, last: np.ndarray):
    """Rows `got` (float32) against `want`, each row's weights inside its band [first, last]."""
    n = np.arange(want.shape[1])
    inside = (n >= first[:, None]) & (n <= last[:, None])
    assert np.all(got[~inside] == 0), name
    # Inside a group's band, a row's weights outside its own band are 0 too (left out).
    kept = inside & (got != 0)
    left_out = np.abs(want[~kept])
    assert left_out.size == 0 or left_out.max() <= BAND, (name, left_out.max())
    err = np.abs(got[kept].astype(np.float64) - want[kept])
    assert err.max() <= 2e-7 * max(1.0, np.abs(want).max()), (name, err.max())


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    """Every preset's colour_table block and map resolution, from its --gpu-build bake (16²)."""
    root = tmp_path_factory.mktemp("gpu_weights")
    out = {}
    for name in PRESET_NAMES:
        bake = write_bake(load_preset(name, 16), root / name, settings=replace(DEFAULT, gpu_build=True))
        m = json.loads((bake.path / "manifest.json").read_text())
        out[name] = {"table": m["colour_table"], "resolution": m["colormap"]["resolution"]}
    return out


def test_gpu_weights_match_blur_matrix(tables):
    node = shutil.which("node")
    if node is None:
        pytest.fail("node not found: the GPU build's weights test needs Node.js (Debian package nodejs)")
    r = subprocess.run([node, str(JS_DIR / "gpu_weights.mjs"), str(MODULE)], input=json.dumps(tables),
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout)
    for name, t in tables.items():
        table, resolution = t["table"], t["resolution"]
        wx = _rows(table["axes"][0], resolution[0])
        _check_grouped(f"{name} x", wx, res[name]["x"], resolution[0])
        if table["ndim"] != 2:
            assert res[name]["y"] is None, name
            continue
        _check_grouped(f"{name} y", _rows(table["axes"][1], resolution[1]), res[name]["y"], resolution[1])


def _check_grouped(name: str, want: np.ndarray, got: dict, n_in: int):
    """One axis's weights in the blur's layout (texel (n, g) holds atlas rows 4g..4g+3 of map
    texel n) against Python's rows ``want``, and each group's band the union of its rows' own."""
    total, groups = want.shape[0], got["groups"]
    assert (got["total"], groups) == (total, -(-total // 4)), name
    # (groups, n_in, 4) -> (4 groups, n_in)
    w = _f32(got["weights"]).reshape(groups, n_in, 4).transpose(0, 2, 1).reshape(4 * groups, n_in)
    assert np.all(w[total:] == 0), name
    band = _f32(got["band"]).reshape(groups, 2)
    _check(name, want, w[:total], np.repeat(band[:, 0], 4)[:total], np.repeat(band[:, 1], 4)[:total])
    # The group's band is the union of its rows' own: its ends are some row's ends.
    for g in range(groups):
        nz = np.flatnonzero(np.abs(want[4 * g: 4 * g + 4]).max(axis=0) > BAND)
        assert (band[g, 0], band[g, 1]) == ((nz[0], nz[-1]) if nz.size else (n_in, -1)), (name, g)


def test_gpu_weights_ndtr_and_psi_match_scipy():
    """gpu-weights.js's Φ (Cody's erfc) and Ψ(z) = zΦ(z) + φ(z) against scipy's ndtr, to about a
    double's rounding: the weights' second differences multiply Ψ's error by σ / h (up to 256)."""
    from scipy.special import ndtr

    node = shutil.which("node")
    if node is None:
        pytest.fail("node not found: the GPU build's weights test needs Node.js (Debian package nodejs)")
    x = np.concatenate([np.linspace(-9.0, 9.0, 18001) + 1e-7, [-0.46875 * np.sqrt(2), 4 * np.sqrt(2), 0.0]])
    script = (f"const m = await import({json.dumps(MODULE.as_uri())});"
              "const x = JSON.parse((await import('node:fs')).readFileSync(0, 'utf8'));"
              "process.stdout.write(JSON.stringify(x.map((v) => [m.ndtr(v), m.psi(v)])));")
    r = subprocess.run([node, "--input-type=module", "-e", script], input=json.dumps(x.tolist()),
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    got = np.array(json.loads(r.stdout))
    phi = ndtr(x)
    assert np.abs(got[:, 0] - phi).max() <= 5e-16
    psi = np.where(x < -8.5, 0.0, np.where(x > 8.5, x, x * phi + np.exp(-0.5 * x * x) / np.sqrt(2 * np.pi)))
    # Ψ(z) ≈ z for large z: a few ulps of 9.
    assert np.abs(got[:, 1] - psi).max() <= 4e-15
