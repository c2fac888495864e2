"""Procedural complex Gabor noise (micropatterns.gabor, shaders/gabor.glsl): unit variance,
the closed-form footprint mean against dense Gaussian quadrature, the covariance model
against dense sampling, and GPU ≡ CPU."""

from __future__ import annotations

import numpy as np
import pytest

from micropatterns.errors import MicropatternsError
from micropatterns.gl import context as gl_context, glsl as gl_glsl
from micropatterns.procedural.gabor import GaborNoise, gabor_noise
from micropatterns.procedural.gabor_moments import (
    QUADRANTS,
    footprint_covariance,
    footprint_mixture,
    footprint_moments,
)
from micropatterns.procedural.gabor_pattern import GaborField, GaborPattern, gabor_preset


def _points(n, extent, seed=0):
    return np.random.default_rng(seed).random((n, 2)) * extent


@pytest.mark.parametrize("kw", [dict(), dict(impulses=1, bandwidth=0.3),
                                dict(orientation_gradient=(3.0, -2.0), impulses=6)])
def test_unit_variance_per_component(kw):
    # Points spread over 400 periods² see nearly independent impulses (R ≈ 0.08 periods).
    noise = GaborNoise(frequency=32.0, seed=3, **kw)
    v = gabor_noise(noise, _points(60000, 20.0))
    assert np.all(np.abs(v.mean(axis=0)) < 0.03)
    assert np.all(np.abs(v.var(axis=0) - 1.0) < 0.05), v.var(axis=0)
    assert abs(np.mean(v[:, 0] * v[:, 1])) < 0.03


def test_deterministic_and_seeded():
    uv = _points(500, 3.0)
    a = gabor_noise(GaborNoise(seed=1), uv)
    assert np.array_equal(a, gabor_noise(GaborNoise(seed=1), uv))
    assert np.mean(np.abs(a - gabor_noise(GaborNoise(seed=2), uv))) > 0.3


def _gauss_hermite_mean(noise, uv, dx, dy, n=20):
    """Dense quadrature of E[N(uv + y)], y ~ N(0, Σ_F): an n × n Gauss–Hermite product rule."""
    z, w = np.polynomial.hermite_e.hermegauss(n)
    w = w / w.sum()
    zz = np.stack(np.meshgrid(z, z, indexing="ij"), -1).reshape(-1, 2)
    ww = np.outer(w, w).ravel()
    chol = np.linalg.cholesky(footprint_covariance(dx, dy) + 1e-18 * np.eye(2))
    pts = uv[:, None, :] + zz @ chol.T
    return np.einsum("s,nsk->nk", ww, gabor_noise(noise, pts))


@pytest.mark.parametrize("fp, skew", [(2, 0.0), (8, 0.0), (8, 0.7), (24, 0.3)])
def test_closed_form_mean_matches_dense_quadrature(fp, skew):
    # A tiny cutoff removes the kernel truncation, which the closed form does not model.
    noise = GaborNoise(frequency=32.0, impulses=2, cutoff=1e-7, seed=5)
    side = 1024
    uv = _points(64, 2.0, seed=1)
    dx = np.array([fp / side, skew * fp / side])
    dy = np.array([-0.4 * fp / side, 0.8 * fp / side])
    mean, _ = footprint_moments(noise, uv, dx, dy)
    dense = _gauss_hermite_mean(noise, uv, dx, dy)
    assert np.max(np.abs(mean - dense)) < 2e-3, np.max(np.abs(mean - dense))
    # The mean really is attenuated (the test is not comparing two near-zero arrays).
    assert np.sqrt(np.mean(dense ** 2)) > 0.05


def test_zero_footprint_mean_is_the_noise():
    noise = GaborNoise(seed=4, orientation_gradient=(1.0, 2.0))
    uv = _points(300, 2.0)
    mean, cov = footprint_moments(noise, uv, np.zeros(2), np.zeros(2))
    assert np.allclose(mean, gabor_noise(noise, uv), atol=1e-9)
    assert np.allclose(cov, 0.0, atol=1e-9)


def test_covariance_model_against_dense_sampling():
    """Per-pixel Σ against the Gaussian-weighted sample covariance of 1024 samples, and the
    Re/Im correlation inside small footprints (its sign and size)."""
    noise = GaborNoise(frequency=32.0, seed=7)
    side = 1024
    rng = np.random.default_rng(0)
    uv = _points(200, 3.0)
    for fp in (4, 16):
        dx, dy = np.array([fp / side, 0.0]), np.array([0.0, fp / side])
        _, cov = footprint_moments(noise, uv, dx, dy)
        chol = np.linalg.cholesky(footprint_covariance(dx, dy))
        v = gabor_noise(noise, uv[:, None, :] + rng.standard_normal((200, 1024, 2)) @ chol.T)
        d = v - v.mean(axis=1, keepdims=True)
        dense = np.einsum("nsi,nsj->nij", d, d) / 1024
        tr, tr_dense = np.trace(cov, axis1=1, axis2=2), np.trace(dense, axis1=1, axis2=2)
        assert abs(tr.mean() / tr_dense.mean() - 1.0) < 0.08
        assert np.corrcoef(cov[:, 0, 1], dense[:, 0, 1])[0, 1] > 0.8
    eig = np.linalg.eigvalsh(cov)
    assert np.all(eig > -1e-12)


@pytest.mark.parametrize("grad", [(0.0, 0.0), (4.0, 1.0)])
def test_quadrant_mixture_is_the_quadrants_moments(grad):
    """One pass over the impulses gives each quadrant's own footprint moments."""
    noise = GaborNoise(orientation_gradient=grad, seed=9)
    uv = _points(400, 2.0)
    dx, dy = np.array([6 / 1024, 1 / 1024]), np.array([-2 / 1024, 5 / 1024])
    mean4, cov4 = footprint_mixture(noise, uv, dx, dy)
    for k, (s, t) in enumerate(QUADRANTS):
        mean, cov = footprint_moments(noise, uv + s * dx + t * dy, 0.5 * dx, 0.5 * dy)
        assert np.allclose(mean4[:, k], mean, atol=1e-9)
        # The covariance constants read the orientation field at the pixel centre.
        assert np.allclose(cov4[:, k], cov, atol=1e-9 if not any(grad) else 2e-3)


def test_bad_parameters_are_one_clear_error():
    for kw in (dict(frequency=0.0), dict(bandwidth=-1.0), dict(impulses=0), dict(impulses=2.5),
               dict(cutoff=1.5), dict(orientation_gradient=(1.0,)), dict(frequency=float("nan"))):
        with pytest.raises(MicropatternsError) as e:
            GaborNoise(**kw)
        assert "\n" not in str(e.value)


# ---------------------------------------------------------------------------------- GPU

PHASOR_VARIANTS = [dict(MP_MODE=m, MP_GABOR_FIELD=f, MP_CORRELATED=c, MP_MIXTURE=x, MP_CORR_NODES=3)
                   for m in (0, 1, 2, 4, 5) for f in (0, 1) for c in (0, 1) for x in (0, 1)
                   if m == 2 or c == x == 0]


@pytest.mark.parametrize("target", ("gl330", "es300"))
def test_phasor_shader_validates_and_links(ctx, tmp_path, target):
    import shutil
    import subprocess

    exe = shutil.which("glslangValidator")
    if exe is None:
        pytest.fail("glslangValidator not found: apt-get install glslang-tools")
    for i, d in enumerate(PHASOR_VARIANTS):
        path = tmp_path / f"phasor_{i}.frag"
        path.write_text(gl_glsl.shader_source("phasor.frag", target, d))
        r = subprocess.run([exe, str(path)], capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, f"{d}:\n{r.stdout}{r.stderr}"
        gl_context.build_program(ctx, "phasor.frag", target=target, defines=d).release()


@pytest.mark.parametrize("grad, colour_filter", [((0.0, 0.0), "diagonal"), ((2.0, -1.5), "correlated")])
def test_gpu_matches_cpu(ctx, grad, colour_filter):
    from micropatterns.core.colormap import builtin
    from micropatterns.core.metrics import rmse_srgb
    from micropatterns.core.settings import EstimatorSettings
    from micropatterns.gl.gabor import GaborGPU
    from micropatterns.gl.renderer import GPURenderer
    from micropatterns.render.dispatch import render_cpu
    from micropatterns.scene import make_view

    noise = GaborNoise(frequency=32.0, orientation_gradient=grad, seed=2)
    pat = GaborPattern(GaborField(noise, 1024), builtin("phasor-square"),
                       estimator=EstimatorSettings(colour_filter=colour_filter))
    r = GPURenderer(GaborGPU(pat, ctx))
    try:
        for camera, fp in (("sweep", 6.0), ("oblique", 8.0)):
            view = make_view(camera, 48, 48, side=1024, footprint=fp)
            for mode, mixture in (("unfiltered", True), ("naive", True), ("filtered", True), ("filtered", False)):
                g = r.render(view, mode, mixture=mixture)
                c = render_cpu(pat, view, mode, mixture=mixture)
                assert rmse_srgb(g, c) < 2e-3, (camera, mode, mixture, rmse_srgb(g, c))
            mean, var, cov = r.moments(view, covariance=True)
            uv, dx, dy, valid = view.footprints()
            m_cpu, c_cpu = footprint_moments(noise, uv[valid], dx[valid], dy[valid])
            assert np.max(np.abs(mean[valid] - m_cpu)) < 2e-3
            assert np.max(np.abs(var[valid] - np.diagonal(c_cpu, axis1=1, axis2=2))) < 2e-3
            assert np.max(np.abs(cov[valid] - c_cpu[:, 0, 1])) < 2e-3
        with pytest.raises(MicropatternsError) as e:
            r.render(make_view("sweep", 8, 8, side=1024), "reference")
        assert "cpu" in str(e.value)
    finally:
        r.release()


def test_preset_pattern_routes_through_render(ctx):
    from micropatterns.render.dispatch import render
    from micropatterns.scene import make_view

    pat = gabor_preset("sine", side=256)
    img = render(pat, make_view("sweep", 16, 16, side=256, footprint=64.0), "filtered", backend="gpu")
    assert img.shape == (16, 16, 3) and np.all(np.isfinite(img))
