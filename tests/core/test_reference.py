"""Ground truth (METHOD §8): stratified supersampling of the unfiltered pattern."""

from __future__ import annotations

import numpy as np
import pytest

from micropatterns.core.reference import default_spp, supersample
from micropatterns.errors import MicropatternsError
from micropatterns.presets import load_preset

W = 64


@pytest.fixture(scope="module")
def rgb_pattern():
    """The paper's saturated RGB map (sharp colour changes) on a 64² band-pass noise."""
    return load_preset("rgb", W)


@pytest.fixture(scope="module")
def camo_pattern():
    """A 2-noise pattern (for the covariance)."""
    return load_preset("camo", 32)


def square(f: float, side: int = W):
    return np.array([f / side, 0.0]), np.array([0.0, f / side])


def rmse(a, b) -> float:
    return float(np.sqrt(np.mean((np.asarray(a) - np.asarray(b)) ** 2)))


def test_supersample_is_deterministic_for_a_seed(rgb_pattern):
    rng = np.random.default_rng(0)
    uv = rng.uniform(-1.0, 1.0, (50, 2))
    dx, dy = square(4.0)
    a = supersample(rgb_pattern, uv, dx, dy, spp=64, seed=3)
    b = supersample(rgb_pattern, uv, dx, dy, spp=64, seed=3)
    for name in ("colour", "mean", "cov"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    c = supersample(rgb_pattern, uv, dx, dy, spp=64, seed=4)
    assert not np.array_equal(a.colour, c.colour)
    assert rmse(a.colour, c.colour) < 0.1  # other jitter, same footprints
    # Chunking does not change the samples (one random stream, consumed in order).
    d = supersample(rgb_pattern, uv, dx, dy, spp=64, seed=3, chunk_samples=64 * 7)
    np.testing.assert_array_equal(a.colour, d.colour)
    np.testing.assert_array_equal(a.cov, d.cov)


def test_supersample_shapes_spp_and_progress(camo_pattern):
    uv = np.random.default_rng(1).random((3, 4, 2))
    dx, dy = square(2.0, 32)
    done = []
    r = supersample(camo_pattern, uv, dx, dy, spp=50, progress=done.append, chunk_samples=49 * 5)
    assert r.spp == 49  # rounded to a square: 7 × 7 strata
    assert r.colour.shape == (3, 4, 3) and r.mean.shape == (3, 4, 2) and r.cov.shape == (3, 4, 2, 2)
    assert sum(done) == 12 and len(done) == 3
    np.testing.assert_allclose(r.cov, np.swapaxes(r.cov, -1, -2), atol=1e-12)
    # Default spp: n = clip(⌈4 √area⌉, 8, 64) strata per side.
    for f, n in ((0.5, 8), (1.0, 8), (4.0, 16), (8.0, 32), (16.0, 64), (100.0, 64)):
        ddx, ddy = square(f)
        assert default_spp(ddx[None], ddy[None], W) == n * n
    with pytest.raises(MicropatternsError):
        supersample(camo_pattern, uv, dx, dy, spp=257 * 257)


def test_exact_moments_are_those_of_the_samples(camo_pattern, monkeypatch):
    field = camo_pattern.field
    rng = np.random.default_rng(2)
    uv = rng.uniform(-2.0, 2.0, (20, 2))
    dx = np.array([3.0, 1.0]) / 32
    dy = np.array([-0.5, 2.0]) / 32
    seen = []
    original = field.sample

    def recording_sample(pos):
        values = original(pos)
        seen.append((np.array(pos), values))
        return values

    monkeypatch.setattr(field, "sample", recording_sample)
    n = 8
    r = supersample(camo_pattern, uv, dx, dy, spp=n * n, seed=5)
    monkeypatch.undo()
    assert len(seen) == 1
    pos, v = seen[0]
    assert pos.shape == (20, n * n, 2) and v.shape == (20, n * n, 2)
    for p in range(20):
        np.testing.assert_allclose(r.mean[p], v[p].mean(axis=0), atol=1e-12)
        np.testing.assert_allclose(r.cov[p], np.cov(v[p].T, bias=True), atol=1e-12)
        np.testing.assert_allclose(r.colour[p], camo_pattern.colour(v[p]).mean(axis=0), atol=1e-12)
    # The samples are stratified over the footprint: one per cell of an n × n grid in (s, t).
    J = np.stack([dx, dy], -1)  # columns dx, dy
    st = np.einsum("ij,pnj->pni", np.linalg.inv(J), pos - uv[:, None, :])
    assert np.all(np.abs(st) <= 0.5 + 1e-12)
    cell = np.floor((st + 0.5) * n).astype(int)
    cell = np.clip(cell, 0, n - 1)
    ids = cell[..., 0] * n + cell[..., 1]
    for p in range(20):
        assert len(np.unique(ids[p])) == n * n


@pytest.mark.parametrize("f, pixels, max_ratio", [(4.0, 100, 0.25), (16.0, 64, 0.1)])
def test_reference_converges_when_doubling_spp(rgb_pattern, f, pixels, max_ratio):
    """The reference is good enough to judge the filter: doubling the strata per side changes
    the filtered-vs-reference colour RMSE by < 10 %.

    Measured (preset rgb at 64², two pixel sets): at footprint 4 (16² vs 32² spp) the RMSE
    moves by 0.2-1.6 % and the two references differ by 11-12 % of it; at footprint 16 (64²
    vs 128²) by 0.1-0.3 % and 4 %. The RMSE moves much less than the references differ because
    independent noise adds in quadrature: (1 + r²)^½ − 1 ≈ r²/2."""
    rng = np.random.default_rng(int(f))
    uv = rng.uniform(0.0, 4.0, (pixels, 2))
    dx, dy = square(f)
    n = int(np.sqrt(default_spp(dx[None], dy[None], W)))
    filtered = rgb_pattern.filtered(uv, dx, dy)
    ref = supersample(rgb_pattern, uv, dx, dy, spp=n * n, seed=1)
    ref2 = supersample(rgb_pattern, uv, dx, dy, spp=(2 * n) ** 2, seed=2)
    assert ref2.spp == 4 * ref.spp
    e1 = rmse(filtered, ref.colour)
    e2 = rmse(filtered, ref2.colour)
    assert e2 > 0.005  # the filter is not exact on this map: the comparison means something
    assert abs(e1 - e2) / e2 < 0.1
    assert rmse(ref.colour, ref2.colour) / e2 < max_ratio
    sigma = float(rgb_pattern.field.std[0])
    # Moments converge too (measured 0.0002-0.001 σ).
    assert rmse(ref.mean, ref2.mean) < 0.005 * sigma
    assert rmse(np.sqrt(ref.cov[..., 0, 0]), np.sqrt(ref2.cov[..., 0, 0])) < 0.005 * sigma


def test_reference_error_shrinks_with_strata(rgb_pattern):
    rng = np.random.default_rng(9)
    uv = rng.uniform(0.0, 4.0, (100, 2))
    dx, dy = square(4.0)
    truth = supersample(rgb_pattern, uv, dx, dy, spp=64 * 64, seed=0).colour
    errs = [rmse(supersample(rgb_pattern, uv, dx, dy, spp=n * n, seed=1).colour, truth) for n in (4, 8, 16)]
    # Stratified jitter converges faster than 1/n per side here (measured ratios 3.2, 2.5).
    assert errs[0] > 1.6 * errs[1] > 1.6**2 * errs[2]
