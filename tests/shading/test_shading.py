"""Normal-map filtering (issue 6, METHOD §7): the slope-space Beckmann model, LEAN's exactness
for Gaussian slopes, the acceptance numbers at small sizes (correlated slopes, specular
energy at grazing), GPU ≡ CPU, the shaders and the commands.

GL tests never skip: without an EGL context or glslangValidator they fail with the fix.
"""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest
from scipy.stats import multivariate_normal

import micropatterns as mp
from micropatterns.cli.app import main
from micropatterns.core.metrics import psnr_srgb8
from micropatterns.core.settings import EstimatorSettings
from micropatterns.errors import MicropatternsError
from micropatterns.experiments import shading as experiments_shading
from micropatterns.gl import (
    context as gl_context,
    glsl as gl_glsl,
    pattern as gl_pattern,
    shading as gl_shading,
)
from micropatterns.scene import SweepView, make_view
from micropatterns.shading import cpu as shading_cpu, lean as shading_lean

L = shading_lean.Lighting()


@pytest.fixture(scope="module")
def ridges():
    return mp.load_preset("ridges", 128)


@pytest.fixture(scope="module")
def ridges256():
    return mp.load_preset("ridges", 256)


# ----------------------------------------------------------------------------- the model

def test_beckmann_slope_pdf_is_the_gaussian_density():
    rng = np.random.default_rng(1)
    cov = np.array([[0.05, 0.03], [0.03, 0.04]])
    mean = np.array([0.1, -0.2])
    s = rng.normal(size=(200, 2)) * 0.3
    ours = shading_lean.beckmann_slope_pdf(s, mean, np.broadcast_to(cov, (200, 2, 2)))
    np.testing.assert_allclose(ours, multivariate_normal(mean, cov).pdf(s), rtol=1e-10)


def test_slope_covariance_and_normal():
    cov = np.array([[[2.0, 1.9], [1.9, 1.0]]])       # |c| > √(v1 v2): clipped
    a = shading_lean.slope_covariance(cov, 0.5, 0.2)
    lim = 0.25 * np.sqrt(2.0)
    np.testing.assert_allclose(a[0], [[0.5 + 0.02, lim], [lim, 0.25 + 0.02]])
    assert shading_lean.slope_covariance(cov, 0.5, 0.2, full=False)[0, 0, 1] == 0.0
    n = shading_lean.slope_normal(np.array([0.3, -0.4]))
    np.testing.assert_allclose(n, np.array([-0.3, 0.4, 1.0]) / np.sqrt(1.25))
    # The facet whose normal is the half vector has exactly that normal's slope.
    h = shading_lean.half_vector(np.array(L.light), np.array(L.sweep_view))
    np.testing.assert_allclose(shading_lean.slope_normal(shading_lean.facet_slope(h)), h, atol=1e-12)


def test_lean_is_exact_for_gaussian_slopes():
    """Specular only (albedo 0): the average of the unfiltered radiance over Gaussian
    slopes (b̄, a²Σ) equals lean's radiance of (b̄, Σ) — a convolution of Gaussians — and
    dropping the cross term (lean-diag) does not."""
    lt = L.with_(albedo=0.0)
    rng = np.random.default_rng(2)
    cov = np.array([[1.0, 0.9], [0.9, 1.0]])
    mean = np.array([0.3, 0.1])
    vals = rng.multivariate_normal(mean, cov, size=400_000)
    view = np.array(lt.sweep_view)
    zero = np.zeros(2)
    mc = shading_lean.shade_values(vals, view, zero, lt).mean()
    lean = shading_lean.shade_moments(mean, cov, view, zero, lt, "lean")
    diag = shading_lean.shade_moments(mean, cov, view, zero, lt, "lean-diag")
    assert abs(lean / mc - 1) < 0.01, (lean, mc)
    assert abs(diag / mc - 1) > 0.1, (diag, mc)


def test_slope_preset_is_correlated(ridges):
    ex = ridges.field.examples.reshape(2, -1)
    rho = np.corrcoef(ex)[0, 1]
    assert rho > 0.8, rho
    assert ridges.field.k == 2


def test_bad_inputs_are_one_line_errors():
    with pytest.raises(MicropatternsError):
        shading_lean.Lighting(roughness=0.0)
    with pytest.raises(MicropatternsError):
        shading_lean.Lighting(light=(0.0, 1.0, -0.5))
    with pytest.raises(MicropatternsError, match="two noises"):
        shading_cpu.render_shading_cpu(mp.load_preset("green", 32).field, SweepView(4, 4, 4, 32), "lean")
    with pytest.raises(MicropatternsError, match="unknown shading filter"):
        shading_lean.check_mode("naive")


# ----------------------------------------------------------------------------- acceptance

def test_correlated_slopes_acceptance(ridges256):
    """lean ≤ 0.5 × mean at every footprint ≥ 8, lean ≤ 0.8 × lean-diag averaged over 8–128."""
    rows = [experiments_shading.evaluate_shading_footprint(ridges256.field, 256, f, L,
                                                           EstimatorSettings(probes=0, max_aniso=4))[0]
            for f in (8, 16, 32, 64, 128)]
    err = {m: np.array([r["radiance_rmse"][m] for r in rows]) for m in shading_lean.FILTERS}
    assert np.all(err["lean"] <= 0.5 * err["mean"]), (err["lean"], err["mean"])
    assert err["lean"].mean() <= 0.8 * err["lean-diag"].mean(), (err["lean"], err["lean-diag"])
    assert np.all(err["lean"] < err["unfiltered"])


def test_grazing_specular_energy(ridges):
    """Far half of the grazing camera: lean's mean radiance within 5 % of the reference's;
    the mean slope's normal alone loses more than lean does."""
    r = experiments_shading.grazing_energy(ridges, size=64, spp=256, backend="cpu")
    assert abs(r["ratio"]["lean"] - 1.0) <= 0.05, r
    assert abs(r["ratio"]["mean"] - 1.0) > abs(r["ratio"]["lean"] - 1.0), r


# ----------------------------------------------------------------------------- GPU ≡ CPU

@pytest.fixture(scope="module")
def renderer(ctx, ridges):
    r = gl_shading.ShadingRenderer(gl_pattern.GPUPattern(ridges, ctx))
    yield r
    r.release()


@pytest.mark.parametrize("camera", ["grazing", "oblique", "sweep"])
def test_gpu_matches_cpu(renderer, ridges, camera):
    view = make_view(camera, 48, 48, side=ridges.field.side, footprint=8.0)
    valid = view.footprints()[3]
    cases = [(m, True) for m in ("unfiltered", "mean", "lean-diag", "lean")] + [("lean", False), ("lean-diag", False)]
    for mode, mixture in cases:
        g = renderer.render(view, mode, L, mixture=mixture)
        c = shading_cpu.render_shading_cpu(ridges.field, view, mode, L, mixture=mixture)
        assert g.shape == c.shape == (48, 48, 3)
        p = psnr_srgb8(g, c)
        assert p >= 40.0, f"{camera} {mode} mixture={mixture}: PSNR {p:.1f} dB"
        if mode != "unfiltered":       # a point sample near the horizon is float32-sensitive
            assert np.abs(g[valid] - c[valid]).max() < 1e-3
    # The references use different jitter (PCG2D / numpy): equal within Monte-Carlo noise.
    g = renderer.render(view, "reference", L, spp=256)
    c = shading_cpu.render_shading_cpu(ridges.field, view, "reference", L, spp=256)
    assert abs(g[valid].mean() / c[valid].mean() - 1) < 0.02


def _validator() -> str:
    exe = shutil.which("glslangValidator")
    if exe is None:
        pytest.fail("glslangValidator not found: apt-get install glslang-tools")
    return exe


@pytest.mark.parametrize("target", ["gl330", "es300"])
def test_shading_shader_compiles(ctx, tmp_path, target):
    variants = [(m, i, 1) for m, i in shading_lean.MODE_IDS.items()] + [("lean", 3, 0), ("lean-diag", 2, 0)]
    for mode, i, mixture in variants:
        defines = dict(MP_K=2, MP_SHADING_MODE=i, MP_COVARIANCE=int(mode == "lean"), MP_MIXTURE=mixture)
        path = tmp_path / f"{target}_{i}_{mixture}.frag"
        path.write_text(gl_glsl.shader_source("shading.frag", target, defines))
        r = subprocess.run([_validator(), str(path)], capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, f"{mode}:\n{r.stdout}{r.stderr}"
        gl_context.build_program(ctx, "shading.frag", target=target, defines=defines).release()
    with pytest.raises(MicropatternsError, match="MP_K must be 2"):
        gl_context.build_program(ctx, "shading.frag", target=target, defines=dict(MP_K=1, MP_SHADING_MODE=3))


# ----------------------------------------------------------------------------- commands

def test_render_command(tmp_path, capsys):
    out = tmp_path / "lean.png"
    args = ["render", "--preset", "ridges", "--preset-size", "64", "--camera", "grazing", "--size", "32x32",
            "--shading", "specular"]
    assert main(args + ["--filter", "lean", "-o", str(out)]) == 0
    assert out.is_file()
    assert main(args + ["--compare", "--spp", "16", "--backend", "cpu", "-o", str(tmp_path / "c.png")]) == 0
    capsys.readouterr()
    for bad in (["--filter", "naive"], ["--preset", "green"]):
        a = list(args)
        if bad[0] == "--preset":
            a[a.index("ridges")] = "green"
            bad = []
        assert main(a + bad + ["-o", str(tmp_path / "bad.png")]) == 2
        err = capsys.readouterr().err
        assert err.startswith("micropatterns: error:") and err.count("\n") == 1, err
    assert main(args[:-2] + ["--filter", "lean", "-o", str(tmp_path / "bad.png")]) == 2
    assert "--shading specular" in capsys.readouterr().err
    assert not (tmp_path / "bad.png").exists()


def test_evaluate_command(tmp_path, capsys):
    out = tmp_path / "ev"
    assert main(["evaluate", "--shading", "specular", "--preset", "ridges", "--preset-size", "64", "--size", "32",
                 "--footprints", "4,8,16", "--spp", "64", "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert [r["footprint"] for r in m["rows"]] == [4, 8, 16]
    for r in m["rows"]:
        assert set(r["radiance_rmse"]) == {"unfiltered", "mean", "lean-diag", "lean"}
        assert all(np.isfinite(v) and v >= 0 for v in r["radiance_rmse"].values())
    assert m["lighting"]["light"] == list(L.light)
    for f in ("shading.png", "error_vs_footprint.svg", "index.html"):
        assert (out / f).is_file()
    assert "lean/mean" in capsys.readouterr().out


def test_evaluate_two_noise_files_without_colormap(tmp_path, capsys):
    from micropatterns.io.png import write_png

    a, b = shading_lean.slope_pair(mp.spectral_noise(32, kind="oriented", frequency=4, angle=0.6, seed=3))
    write_png(tmp_path / "a.png", a)
    write_png(tmp_path / "b.png", b)
    out = tmp_path / "ev"
    assert main(["evaluate", "--shading", "specular", "--noise", str(tmp_path / "a.png"), "--noise",
                 str(tmp_path / "b.png"), "--size", "32", "--footprints", "8,16", "--spp", "16",
                 "--out", str(out)]) == 0
    assert len(json.loads((out / "metrics.json").read_text())["rows"]) == 2
    capsys.readouterr()
    assert main(["evaluate", "--shading", "specular", "--noise", str(tmp_path / "a.png"), "--size", "32",
                 "--footprints", "8", "--out", str(tmp_path / "ev1")]) == 2
    assert "two slope noises" in capsys.readouterr().err
    assert not (tmp_path / "ev1").exists()


@pytest.mark.parametrize("name, value", [("amplitude", 1e308), ("amplitude", 1e5), ("roughness", 1e308),
                                         ("irradiance", 1e300), ("f0", float("inf")), ("amplitude", 0.0)])
def test_lighting_refuses_values_that_overflow(name, value):
    """Past its bound a setting is one line, not a black image and RuntimeWarnings (issue 16)."""
    with pytest.raises(MicropatternsError, match=f"shading {name}") as e:
        shading_lean.Lighting(**{name: value})
    assert "\n" not in str(e.value)


def test_shading_at_the_bounds_raises_no_warning():
    import warnings

    pattern = mp.load_preset("ridges", 32)
    view = make_view("oblique", 16, 16)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        for kw in ({"amplitude": 1e4}, {"roughness": 1e4}):
            img = shading_cpu.render_shading_cpu(pattern.field, view, "lean", shading_lean.Lighting(**kw))
            assert np.all(np.isfinite(img))
