"""Estimators of the noise statistics over texels and pixel footprints (METHOD §4)."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st
from hypothesis.extra import numpy as hnp

import micropatterns as mp
from micropatterns.core import estimate
from micropatterns.core.colormap import Colormap
from micropatterns.core.estimate import (
    CAPPED_PROBE_WIDTHS,
    collapse,
    footprint_estimate,
    probe_layout,
    texel_estimate,
)
from micropatterns.core.example import spectral_noise
from micropatterns.core.field import NoiseField
from micropatterns.core.settings import EstimatorSettings
from micropatterns.core.noise import tiling_and_blending
from micropatterns.core.pattern import Pattern
from micropatterns.core.reference import supersample
from micropatterns.core.texture import MipChain
from micropatterns.errors import MicropatternsError

W = 64


@pytest.fixture(scope="module")
def field2() -> NoiseField:
    """Two independent Gaussianised band-pass noises, 64², 4 cycles per period (wavelength
    16 texels)."""
    a = spectral_noise(W, kind="bandpass", frequency=4.0, bandwidth=0.5, seed=0)
    b = spectral_noise(W, kind="bandpass", frequency=4.0, bandwidth=0.5, seed=100)
    return NoiseField.from_arrays([a, b], seed=0)


def square(f: float, side: int = W, angle: float = 0.0):
    """Edges of a square footprint of f texels, rotated by angle."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([c, s]) * f / side, np.array([-s, c]) * f / side


def layout(dx, dy, probes, max_aniso=16, side=W):
    ns, nt, lod = probe_layout(np.atleast_2d(dx), np.atleast_2d(dy), side,
                               EstimatorSettings(probes=probes, max_aniso=max_aniso))
    return int(ns[0]), int(nt[0]), float(lod[0])


# --------------------------------------------------------------------------- probe layout


@pytest.mark.parametrize("f", [1.0, 2.0, 8.0, 32.0])
@pytest.mark.parametrize("angle", [0.0, 0.7, np.pi / 4])
def test_square_footprint_layout(f, angle):
    dx, dy = square(f, angle=angle)
    assert layout(dx, dy, 1) == (1, 1, pytest.approx(np.log2(f), abs=1e-9))
    ns, nt, lod = layout(dx, dy, 2)
    assert (ns, nt) == (2, 2)
    assert lod == pytest.approx(max(np.log2(f) - 1.0, 0.0), abs=1e-9)
    ns, nt, lod = layout(dx, dy, 4)
    assert (ns, nt) == (4, 4) and lod == pytest.approx(max(np.log2(f) - 2.0, 0.0), abs=1e-9)


@pytest.mark.parametrize("f", [1.0, 4.0, 16.0])
def test_rectangular_footprint_gets_probes_along_its_long_edge(f):
    long_x = (np.array([4.0 * f / W, 0.0]), np.array([0.0, f / W]))
    assert layout(*long_x, 1) == (4, 1, pytest.approx(np.log2(f), abs=1e-9))
    assert layout(*long_x, 2)[:2] == (8, 2)
    long_y = (np.array([f / W, 0.0]), np.array([0.0, 4.0 * f / W]))
    assert layout(*long_y, 1) == (1, 4, pytest.approx(np.log2(f), abs=1e-9))
    # Rotated by 30°: same counts.
    c, s = np.cos(np.pi / 6), np.sin(np.pi / 6)
    r = np.array([[c, -s], [s, c]])
    assert layout(r @ long_x[0], r @ long_x[1], 1)[:2] == (4, 1)
    # A slightly longer edge rounds up.
    assert layout(np.array([4.5 * f / W, 0.0]), np.array([0.0, f / W]), 1)[:2] == (5, 1)


def test_max_aniso_cap_is_honoured():
    dx, dy = np.array([100.0 / W, 0.0]), np.array([0.0, 1.0 / W])
    ns, nt, lod = layout(dx, dy, 1, max_aniso=8)
    assert (ns, nt) == (8, 1)
    # Capped: the cells grow to long / max_aniso = 12.5 texels, but the probes stay at most
    # CAPPED_PROBE_WIDTHS footprint widths (1 texel) wide: gaps, not blur across the footprint.
    assert lod == pytest.approx(np.log2(CAPPED_PROBE_WIDTHS * 1.0), abs=1e-9)
    assert layout(dx, dy, 1, max_aniso=1)[:2] == (1, 1)
    assert layout(dx, dy, 1, max_aniso=1)[2] == pytest.approx(np.log2(CAPPED_PROBE_WIDTHS), abs=1e-9)
    # Below the largest cap (64, EstimatorSettings' bound) a 50:1 footprint is not capped.
    fifty = np.array([50.0 / W, 0.0])
    assert layout(fifty, dy, 1, max_aniso=64)[:2] == (50, 1)
    assert layout(fifty, dy, 1, max_aniso=64)[2] == pytest.approx(0.0, abs=1e-9)
    # A cap that leaves cells narrower than CAPPED_PROBE_WIDTHS widths changes nothing.
    wide = np.array([12.0 / W, 0.0]), np.array([0.0, 8.0 / W])
    assert layout(*wide, 1, max_aniso=1) == (1, 1, pytest.approx(np.log2(12.0), abs=1e-9))


@pytest.mark.parametrize("probes", [0, 1, 3])
@pytest.mark.parametrize("max_aniso", [1, 16])
def test_degenerate_footprints_give_finite_layouts(probes, max_aniso):
    z = np.zeros(2)
    cases = [
        (z, z),
        (np.array([5.0 / W, 0.0]), z),
        (z, np.array([0.0, 1e-9])),
        (np.array([3.0 / W, 3.0 / W]), np.array([-6.0 / W, -6.0 / W])),  # parallel
        (np.array([1e-30, 0.0]), np.array([0.0, 1e-30])),
        (np.array([1e3, 0.0]), np.array([0.0, 1e3])),
    ]
    dx = np.stack([c[0] for c in cases])
    dy = np.stack([c[1] for c in cases])
    ns, nt, lod = probe_layout(dx, dy, W, EstimatorSettings(probes=probes, max_aniso=max_aniso))
    assert np.all(np.isfinite(lod)) and np.all(lod >= 0.0)
    assert np.all(ns >= 1) and np.all(nt >= 1)
    assert np.all(ns * nt <= max(estimate.MAX_PROBES_PER_PIXEL, max(probes, 1) ** 2 * max_aniso))
    if probes == 0:
        assert np.all(ns * nt <= estimate.MAX_PROBES_PER_PIXEL)


@pytest.mark.parametrize("max_aniso", [1, 4, 16, 64])
def test_automatic_probe_counts(max_aniso):
    rng = np.random.default_rng(max_aniso)
    n = 4000
    size = 10.0 ** rng.uniform(-1.0, 3.5, n)  # short edge, texels
    aspect = 10.0 ** rng.uniform(0.0, 2.5, n)
    angle = rng.uniform(0, np.pi, n)
    skew = rng.uniform(-0.5, 0.5, n)
    c, s = np.cos(angle), np.sin(angle)
    dx = np.stack([c, s], -1) * (size * aspect / W)[:, None]
    dy = np.stack([-s + skew * c, c + skew * s], -1) * (size / W)[:, None]
    ns, nt, lod = probe_layout(dx, dy, W, EstimatorSettings(probes=0, max_aniso=max_aniso))
    assert np.all(ns * nt <= estimate.MAX_PROBES_PER_PIXEL)
    assert np.all(np.minimum(ns, nt) >= estimate.AUTO_MIN_PROBES)
    assert np.all(np.isfinite(lod)) and np.all(lod >= 0)
    # The long edge gets the most probes.
    long_x = np.hypot(*dx.T) >= np.hypot(*dy.T)
    assert np.all(np.where(long_x, ns >= nt, nt >= ns))
    # No probe covers more than AUTO_CELL_TEXELS texels, unless one more probe per side
    # would exceed the per-pixel budget.
    k = np.minimum(ns, nt)
    aniso = np.maximum(ns, nt) // k
    fine = 2.0**lod <= estimate.AUTO_CELL_TEXELS * (1 + 1e-9)
    at_budget = aniso * (k + 1) ** 2 > estimate.MAX_PROBES_PER_PIXEL
    assert np.all(fine | at_budget)
    assert fine.sum() > 0.2 * n and at_budget.sum() > 0.05 * n  # both regimes are exercised


# --------------------------------------------------------------------------- texel level


def test_texel_estimate_at_lod0_is_the_noise_itself(field2):
    rng = np.random.default_rng(1)
    uv = rng.uniform(-4.0, 4.0, size=(500, 2))
    mean, cov = texel_estimate(field2.pyramid, field2.geometry, uv, 0.0)
    level0 = MipChain.from_levels([np.moveaxis(field2.examples - field2.mean[:, None, None], 0, -1)])
    n = tiling_and_blending(level0, field2.mean, uv, field2.seed, field2.tile_scale)
    np.testing.assert_allclose(mean, n, rtol=0, atol=1e-6)
    np.testing.assert_allclose(field2.sample(uv), n, rtol=0, atol=1e-6)
    assert cov.shape == (500, 2, 2)
    np.testing.assert_array_equal(cov, 0.0)  # V_0 = C_0 = 0
    m2, c2 = field2.texel_moments(uv, np.zeros(500))
    np.testing.assert_allclose(m2, mean, atol=1e-12)


@pytest.mark.parametrize("probes", [0, 1, 2])
def test_zero_footprint_estimate_is_the_noise_value(field2, probes):
    rng = np.random.default_rng(2)
    uv = rng.uniform(0.0, 3.0, size=(200, 2))
    z = np.zeros_like(uv)
    mean, cov = footprint_estimate(field2.pyramid, field2.geometry, uv, z, z, EstimatorSettings(probes=probes))
    np.testing.assert_allclose(mean, field2.sample(uv), atol=1e-6)
    np.testing.assert_allclose(cov, 0.0, atol=1e-9)


def test_texel_variance_grows_with_level(field2):
    rng = np.random.default_rng(3)
    uv = rng.random((2000, 2))
    vars_ = [np.diagonal(texel_estimate(field2.pyramid, field2.geometry, uv, l)[1], axis1=1, axis2=2).mean()
             for l in range(7)]
    # Wavelength 16 texels: blocks up to 16² texels hold more and more of the variance.
    assert np.all(np.diff(vars_[:5]) > 0) and vars_[1] > 0.02
    # The top level holds the whole example's variance (and the mean the global mean).
    assert vars_[-1] == pytest.approx(np.mean(field2.std**2), rel=1e-3)


# --------------------------------------------------------------------------- footprints


@pytest.fixture(scope="module")
def footprint_truth(field2):
    """200 square footprints of 8 texels and their exact moments (32² stratified samples)."""
    rng = np.random.default_rng(10)
    uv = rng.uniform(-2.0, 2.0, size=(200, 2))
    dx, dy = square(8.0)
    cmap = Colormap(np.random.default_rng(0).random((8, 8, 3)), ((-4.0, 4.0), (-4.0, 4.0)))
    ref = supersample(Pattern(field2, cmap), uv, dx, dy, spp=32 * 32, seed=1)
    return uv, dx, dy, ref


def rmse(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)))


def test_footprint_estimate_matches_exact_moments(field2, footprint_truth):
    uv, dx, dy, ref = footprint_truth
    sigma = float(np.mean(field2.std))
    ref_sd = np.sqrt(np.diagonal(ref.cov, axis1=-2, axis2=-1))
    spread_mean = float(ref.mean.std(axis=0).mean())
    spread_sd = float(ref_sd.std(axis=0).mean())
    # The footprint statistics vary a lot between pixels (wavelength 16 texels, footprint
    # 8): a constant guess would score ~0.6 σ on the mean and ~0.25 σ on σ.
    assert spread_mean > 0.4 * sigma and spread_sd > 0.15 * sigma

    errs = {}
    for probes in (1, 0):
        mean, cov = footprint_estimate(field2.pyramid, field2.geometry, uv, dx, dy, EstimatorSettings(probes=probes))
        assert mean.shape == (200, 2) and cov.shape == (200, 2, 2)
        np.testing.assert_allclose(cov, np.swapaxes(cov, -1, -2), atol=1e-12)
        assert np.all(np.diagonal(cov, axis1=-2, axis2=-1) >= 0)
        sd = np.sqrt(np.diagonal(cov, axis1=-2, axis2=-1))
        errs[probes] = (rmse(mean, ref.mean) / sigma, rmse(sd, ref_sd) / sigma,
                        rmse(cov[:, 0, 1], ref.cov[:, 0, 1]) / sigma**2)
    # Measured (3 seeds): probes=1 (the paper's estimator) mean 0.36-0.40 σ, σ 0.21-0.23 σ;
    # automatic probes (2×2 at level 2) mean 0.08-0.09 σ, σ 0.10 σ, cov 0.09-0.12 σ².
    mean1, sd1, _ = errs[1]
    mean0, sd0, cov0 = errs[0]
    assert mean1 < 0.55
    assert sd1 < 0.35
    assert mean0 < 0.15 and mean0 < 0.3 * spread_mean / sigma
    assert sd0 < 0.16
    assert cov0 < 0.2
    # Sub-probes remove most of the mean error at footprint 8 (METHOD §4.2).
    assert mean0 < 0.5 * mean1


def test_footprint_estimate_broadcasts_and_keeps_shapes(field2):
    uv = np.random.default_rng(4).random((3, 5, 2))
    dx, dy = square(4.0)
    mean, cov = footprint_estimate(field2.pyramid, field2.geometry, uv, dx, dy, EstimatorSettings())
    assert mean.shape == (3, 5, 2) and cov.shape == (3, 5, 2, 2)
    flat_mean, flat_cov = footprint_estimate(field2.pyramid, field2.geometry, uv.reshape(-1, 2), dx, dy,
                                             EstimatorSettings())
    np.testing.assert_allclose(mean.reshape(-1, 2), flat_mean, atol=1e-12)
    np.testing.assert_allclose(cov.reshape(-1, 2, 2), flat_cov, atol=1e-12)
    m2, c2 = field2.moments(uv, dx, dy)
    np.testing.assert_allclose(m2, mean, atol=1e-12)
    np.testing.assert_allclose(c2, cov, atol=1e-12)


# --------------------------------------------------------------------------- collapse


def test_collapse_is_the_moments_of_the_probe_mixture():
    rng = np.random.default_rng(6)
    n, p, k = 40, 9, 3
    means = rng.normal(size=(n, p, k))
    a = rng.normal(size=(n, p, k, k))
    covs = a @ np.swapaxes(a, -1, -2) * 0.3
    mean, cov = collapse(means, covs)
    assert mean.shape == (n, k) and cov.shape == (n, k, k)
    for i in range(n):
        # E[X] and Cov[X] of X drawn from an equal-weight mixture of N(m_p, Σ_p).
        np.testing.assert_allclose(mean[i], np.mean(means[i], axis=0), atol=1e-12)
        want = np.mean(covs[i], axis=0) + np.cov(means[i].T, bias=True)
        np.testing.assert_allclose(cov[i], want, atol=1e-12)
    # Monte-Carlo check of the mixture for one pixel.
    comp = rng.integers(0, p, 200000)
    chol = np.linalg.cholesky(covs[0])
    x = means[0][comp] + np.einsum("nij,nj->ni", chol[comp], rng.normal(size=(200000, k)))
    np.testing.assert_allclose(np.cov(x.T), cov[0], atol=0.05 * np.abs(cov[0]).max())


def test_collapse_of_one_probe_is_identity_and_clamps_negative_variance():
    rng = np.random.default_rng(7)
    means = rng.normal(size=(5, 1, 2))
    covs = np.tile(np.array([[0.5, 0.1], [0.1, 0.2]]), (5, 1, 1, 1))
    mean, cov = collapse(means, covs)
    np.testing.assert_allclose(mean, means[:, 0])
    np.testing.assert_allclose(cov, covs[:, 0], atol=1e-12)
    bad = np.zeros((1, 2, 1, 1))
    bad[0, :, 0, 0] = -1.0
    _, c = collapse(np.zeros((1, 2, 1)), bad)
    assert c[0, 0, 0] == 0.0


# --------------------------------------------------------------------------- robustness

SPECIAL = [0.0, -0.0, 1e-30, -1e-30, 1e-3, -0.25, 0.5, 3.7, -17.0, 1e4, -1e5, 1e6, -1e6, 1e30, -1e30,
           np.nan, np.inf, -np.inf]
ORDINARY = st.one_of(st.floats(-3.0, 3.0), st.floats(-0.05, 0.05), st.sampled_from([0.0, 1e-30, -1e-30, 0.25]))


@st.composite
def footprint_inputs(draw):
    """uv, dx, dy: usually one valid common shape (..., 2) with ordinary values, sometimes
    a wrong shape ((), (..., 3), (..., 1), leading dims that do not broadcast), a valid
    broadcast (one footprint for every point) or special values (NaN, inf, 1e30, 1e6, tiny)."""
    lead = draw(st.sampled_from([(), (1,), (3,), (2, 2), (1, 3), (0,), (2, 0)]))
    shapes = [lead + (2,)] * 3
    kind = draw(st.sampled_from(["ok"] * 6 + ["scalar", "last3", "last1", "mismatch", "broadcast"]))
    which = draw(st.integers(0, 2))
    wrong = {"scalar": (), "last3": lead + (3,), "last1": lead + (1,),
             "mismatch": (int(np.prod(lead)) + 2, 2), "broadcast": (2,)}.get(kind)
    if wrong is not None:
        shapes[which] = wrong
    out = []
    for shape in shapes:
        a = draw(hnp.arrays(np.float64, shape, elements=ORDINARY))
        if a.size and draw(st.integers(0, 7)) == 0:
            a.flat[draw(st.integers(0, a.size - 1))] = draw(st.one_of(st.sampled_from(SPECIAL), st.floats()))
        out.append(a)
    return tuple(out)


# Valid counts three times out of four; then the limits (64), just beyond them and absurd ones.
PROBES = st.one_of(st.integers(0, 4), st.integers(0, 4), st.integers(0, 4),
                   st.sampled_from([16, 64, 65, -1, 10**9, -(10**9)]))
MAX_ANISO = st.one_of(st.integers(1, 16), st.integers(1, 16), st.integers(1, 16),
                      st.sampled_from([0, 64, 65, -1, 10**9, -(10**9)]))


@pytest.fixture(scope="module")
def small_pattern() -> Pattern:
    a = spectral_noise(16, frequency=2.0, seed=1)
    b = spectral_noise(16, frequency=3.0, seed=2)
    field = NoiseField.from_arrays([a, b], seed=3)
    cmap = Colormap(np.random.default_rng(2).random((8, 8, 3)), ((0.0, 1.0), (0.0, 1.0)))
    return Pattern(field, cmap)


def check_moments(field, mean, cov, lead):
    assert mean.shape == lead + (field.k,)
    assert cov.shape == lead + (field.k, field.k)
    assert np.all(np.isfinite(mean)) and np.all(np.isfinite(cov))
    np.testing.assert_allclose(cov, np.swapaxes(cov, -1, -2), atol=1e-9)
    assert np.all(np.diagonal(cov, axis1=-2, axis2=-1) >= 0)


def lead_shape(uv, dx, dy):
    try:
        return np.broadcast_shapes(uv.shape, dx.shape, dy.shape)[:-1]
    except ValueError:
        return None


ROBUST = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                  HealthCheck.function_scoped_fixture])


@ROBUST
@given(inputs=footprint_inputs(), probes=PROBES, max_aniso=MAX_ANISO)
def test_moments_return_finite_or_raise_micropatterns_error(small_pattern, inputs, probes, max_aniso):
    uv, dx, dy = inputs
    field = small_pattern.field
    try:
        mean, cov = field.moments(uv, dx, dy, probes=probes, max_aniso=max_aniso)
    except MicropatternsError:
        return
    lead = lead_shape(uv, dx, dy)
    assert lead is not None, "inputs that do not broadcast must raise MicropatternsError"
    check_moments(field, mean, cov, lead)


@ROBUST
@given(inputs=footprint_inputs(), probes=PROBES, max_aniso=MAX_ANISO, mixture=st.booleans())
def test_filtered_returns_finite_or_raises_micropatterns_error(small_pattern, inputs, probes, max_aniso, mixture):
    uv, dx, dy = inputs
    try:
        out = small_pattern.filtered(uv, dx, dy, probes=probes, max_aniso=max_aniso, mixture=mixture)
    except MicropatternsError:
        return
    lead = lead_shape(uv, dx, dy)
    assert lead is not None, "inputs that do not broadcast must raise MicropatternsError"
    assert out.shape == lead + (3,)
    assert np.all(np.isfinite(out))


# Regression cases found by the property tests above (each one is a specific contract point).


def test_empty_batches_give_empty_results(small_pattern):
    z = np.zeros((0, 2))
    mean, cov = small_pattern.field.moments(z, z, z)
    assert mean.shape == (0, 2) and cov.shape == (0, 2, 2)
    assert small_pattern.filtered(z, z, z).shape == (0, 3)


def test_mismatched_batches_raise_micropatterns_error(small_pattern):
    with pytest.raises(MicropatternsError):
        small_pattern.field.moments(np.zeros((3, 2)), np.zeros((4, 2)), np.zeros((3, 2)))


def test_largest_allowed_probe_grid_along_dy(small_pattern):
    # probes = max_aniso = 64 on a footprint whose long edge is dy: 64 × 4096 probes.
    uv = np.zeros((1, 2))
    dx = np.array([[1e-3, 0.0]])
    dy = np.array([[0.0, 1.0]])
    mean, cov = small_pattern.field.moments(uv, dx, dy, probes=64, max_aniso=64)
    check_moments(small_pattern.field, mean, cov, (1,))
    # dx and dy swapped describe the same parallelogram, covered by the same probes.
    mean_x, cov_x = small_pattern.field.moments(uv, dy, dx, probes=64, max_aniso=64)
    check_moments(small_pattern.field, mean_x, cov_x, (1,))
    np.testing.assert_allclose(mean, mean_x, atol=1e-9)
    np.testing.assert_allclose(cov, cov_x, atol=1e-9)


@pytest.mark.parametrize("bad, words", [
    (None, "uv is None"), (np.array([[1 + 1j, 0.5]]), "dtype complex"), ([[np.nan, 0.5]], "NaN or inf"),
    ([[1.0, 2.0, 3.0]], "expected (..., 2)"), ([[1e7, 0.0]], "beyond 1e6"), ([[1, 2], [3]], "float array"),
    ("a", "dtype <U1")])
def test_bad_coordinates_name_the_argument_and_the_problem(small_pattern, bad, words):
    """Issue 16: each argument's own message, not 'do not broadcast' for everything."""
    ok = np.zeros((1, 2))
    d = np.array([0.01, 0.0])
    calls = [lambda u, a, b: small_pattern.filtered(u, a, b), lambda u, a, b: small_pattern.naive(u, a, b),
             lambda u, a, b: small_pattern.field.moments(u, a, b),
             lambda u, a, b: small_pattern.reference(u, a, b, spp=4)]
    for call in calls:
        with pytest.raises(MicropatternsError, match=re.escape(words)) as e:
            call(bad, d, d)
        assert str(e.value).startswith("uv ")
        with pytest.raises(MicropatternsError, match=re.escape(words.replace("uv is", "duv_dx is"))) as e:
            call(ok, bad, d)
        assert str(e.value).startswith("duv_dx ")


@pytest.mark.parametrize("call, words", [
    (lambda p, uv, d: p.cmap.lookup(np.array([[np.nan, 0.5]])), "NaN or inf"),
    (lambda p, uv, d: p.colour_of_moments(np.zeros((1, 2)), np.full((1, 2, 2), np.nan)), "NaN or inf"),
    (lambda p, uv, d: p.reference(uv, d, d, spp=-5), "spp=-5"),
    (lambda p, uv, d: p.reference(uv, d, d, spp=4, seed=-1), "seed=-1"),
    (lambda p, uv, d: mp.NoiseField.from_images(["x.png"], seed="a"), "seed='a'"),
    (lambda p, uv, d: mp.NoiseField.from_images(None), "paths=None"),
    (lambda p, uv, d: mp.Colormap.from_palette([[0, "#000000"], [1, "#ffffff"]], resolution=10**10), "resolution"),
    (lambda p, uv, d: p.filtered(uv, d, d, probes=1.5), "probes=1.5"),
    (lambda p, uv, d: p.filtered(uv, d, d, probes="2"), "probes='2'"),
])
def test_public_functions_name_the_bad_argument(small_pattern, call, words):
    """Issue 16: MicropatternsError naming the argument, not IndexError, ValueError, MemoryError
    or a RuntimeWarning (warnings are errors here)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(MicropatternsError, match=re.escape(words)):
            call(small_pattern, np.zeros((2, 2)), np.array([0.01, 0.0]))
