"""Tiling and blending (METHOD §2): the PCG2D hash, tile offsets, the triangle grid and the
variance-preserving noise built on them."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import ndtri

from micropatterns.core import example as example_module
from micropatterns.core.example import GaussianTransform, clear_caches, gaussianize, spectral_gaussian, spectral_noise
from micropatterns.core.field import NoiseField
from micropatterns.core.noise import GRID_SCALE, pcg2d, tile_offsets, tiling_and_blending, triangle_grid
from micropatterns.core.texture import MipChain, fetch_bilinear

MASK32 = 0xFFFFFFFF
SQRT3 = 3.0 ** 0.5


def pcg2d_reference(x: int, y: int) -> tuple[int, int]:
    """PCG2D of Jarzynski & Olano 2020 ("Hash functions for GPU rendering", JCGT 9(3)),
    written from the paper's GLSL with plain Python ints masked to 32 bits."""
    x = (x * 1664525 + 1013904223) & MASK32
    y = (y * 1664525 + 1013904223) & MASK32
    x = (x + y * 1664525) & MASK32
    y = (y + x * 1664525) & MASK32
    x ^= x >> 16
    y ^= y >> 16
    x = (x + y * 1664525) & MASK32
    y = (y + x * 1664525) & MASK32
    x ^= x >> 16
    y ^= y >> 16
    return x, y


def centred_chain(example: np.ndarray) -> tuple[MipChain, np.ndarray]:
    """Level 0 of a one-channel example, centred, as tiling_and_blending wants it."""
    mean = np.array([example.mean()])
    return MipChain.from_levels([(example - mean[0])[..., None]]), mean


def lattice_position(vertices: np.ndarray) -> np.ndarray:
    """Position (in grid units, before the 2√3 scale) of skewed-grid vertex ids (i, j):
    the inverse of the skew [[1, −1/√3], [0, 2/√3]] is [[1, 1/2], [0, √3/2]]."""
    i = vertices[..., 0].astype(np.float64)
    j = vertices[..., 1].astype(np.float64)
    return np.stack([i + 0.5 * j, j * SQRT3 / 2.0], axis=-1)


def skewed_to_uv(sx: np.ndarray, sy: np.ndarray, tile_scale: float = 1.0) -> np.ndarray:
    """uv of a point given by its skewed-grid coordinates."""
    p = np.stack([sx + 0.5 * sy, sy * SQRT3 / 2.0], axis=-1)
    return p / (GRID_SCALE * tile_scale)


@pytest.fixture(scope="module")
def gaussian_example() -> np.ndarray:
    """A 64² Gaussianised band-pass example (4 cycles per period: smooth at texel scale)."""
    g, _ = gaussianize(spectral_noise(64, kind="bandpass", frequency=4.0, bandwidth=0.5, seed=11))
    return g


def test_gaussianize_is_the_fitted_transform_at_every_texel():
    """T(E) from the ranks (one sort) has the bits of ``np.interp`` through T's knots, for a
    continuous example, an 8-bit one (256 tied levels) and one with a handful of levels."""
    e = spectral_noise(64, kind="bandpass", frequency=4.0, bandwidth=0.5, seed=3)
    for example in (e, np.round(e * 255.0) / 255.0, np.round(e * 3.0) / 3.0):
        g, t = gaussianize(example)
        want = GaussianTransform.fit(example)
        assert g.shape == example.shape
        assert g.tobytes() == want.forward(example).tobytes()
        assert t.values.tobytes() == want.values.tobytes() and t.gauss.tobytes() == want.gauss.tobytes()


def test_the_shared_quantiles_of_single_values_are_ndtri_s_bits():
    """Values of count 1 take their Gaussian value from the per-size table: the bits of ndtri
    of their own p, next to tied values (clipped ends, a few levels) that take ndtri."""
    e = spectral_noise(64, kind="bandpass", frequency=4.0, bandwidth=0.5, seed=5)
    e[:3] = 0.25                                      # a tied run among singles
    clear_caches()
    for example in (e, np.clip(e, 0.2, 0.8), np.round(e * 255.0) / 255.0):
        values, counts = np.unique(example, return_counts=True)
        below = np.cumsum(counts) - counts
        want = ndtri((below + 0.5 * counts) / example.size)
        assert GaussianTransform.fit(example).gauss.tobytes() == want.tobytes()
    assert example_module._cached_quantiles.cache_info().currsize == 1    # the singles' table was used


def test_kept_grids_and_phases_give_the_same_noise():
    """A second noise of a size and seed reuses its grids and phases: the same bits as a first."""
    kw = dict(kind="oriented", frequency=6.0, bandwidth=0.4, angle=0.3, seed=4)
    clear_caches()
    first = spectral_noise(64, **kw)
    again = spectral_noise(64, **kw)
    other = spectral_noise(64, **{**kw, "angle": 1.1})
    clear_caches()
    assert again.tobytes() == first.tobytes() and spectral_noise(64, **kw).tobytes() == first.tobytes()
    assert other.tobytes() == spectral_noise(64, **{**kw, "angle": 1.1}).tobytes() != first.tobytes()


@pytest.mark.parametrize("threads", ["1", "2", "3"])
def test_the_banded_fft_has_the_bits_of_numpy_s(threads, monkeypatch):
    """From 128² a noise's spectrum and FFT are made in row bands on the pool's threads (three:
    uneven bands): the bits of the whole-array expressions and of ``np.fft.ifft2``."""
    monkeypatch.setenv("MICROPATTERNS_THREADS", threads)
    clear_caches()
    for n in (64, 128, 256):
        phases = example_module._phases(n, 5)
        r, theta = example_module._grids(n)[2:]
        f, bw, angle, aniso = n / 9.5, 0.4, 0.7, 6.0
        for kind in ("bandpass", "oriented", "power"):
            if kind == "power":
                amp = np.where(r > 0, np.maximum(r, 1.0) ** (-2.3 / 2.0), 0.0)
            else:
                amp = np.exp(-0.5 * ((r - f) / (bw * f)) ** 2)
                if kind == "oriented":
                    amp = amp * np.exp(-aniso * np.sin(theta - angle) ** 2)
            amp[0, 0] = 0.0
            want = np.real(np.fft.ifft2(amp * phases))
            got = spectral_gaussian(n, kind=kind, frequency=f, bandwidth=bw, angle=angle, anisotropy=aniso,
                                    beta=2.3, seed=5)
            assert got.tobytes() == want.tobytes(), (n, kind)


# --------------------------------------------------------------------------- PCG2D


def test_pcg2d_matches_independent_reimplementation():
    # One value computed by hand (and with shell arithmetic), pinned as a literal so that a
    # change of constants in both implementations at once is still caught.
    assert pcg2d_reference(1, 2) == (45825804, 214070181)
    got = pcg2d(np.array([[1, 2]], dtype=np.uint32))
    assert got.dtype == np.uint32
    assert tuple(int(v) for v in got[0]) == (45825804, 214070181)

    rng = np.random.default_rng(0)
    v = rng.integers(0, 2**32, size=(200, 2), dtype=np.uint64).astype(np.uint32)
    v[:4] = [[0, 0], [MASK32, MASK32], [0, MASK32], [12345, 0]]
    with np.errstate(over="ignore"):
        got = pcg2d(v)
    want = np.array([pcg2d_reference(int(a), int(b)) for a, b in v], dtype=np.uint64)
    np.testing.assert_array_equal(got.astype(np.uint64), want)


def test_pcg2d_is_deterministic_and_shape_preserving():
    v = np.arange(24, dtype=np.uint32).reshape(3, 4, 2)
    a, b = pcg2d(v), pcg2d(v.copy())
    assert a.shape == (3, 4, 2)
    np.testing.assert_array_equal(a, b)


def test_pcg2d_differs_for_neighbouring_vertices():
    i, j = np.meshgrid(np.arange(-8, 9), np.arange(-8, 9), indexing="ij")
    v = np.stack([i, j], -1).astype(np.int64).astype(np.uint32)
    h = pcg2d(v).astype(np.int64)
    # Both components change between horizontal and vertical neighbours.
    assert np.all(h[1:, :, 0] != h[:-1, :, 0]) and np.all(h[1:, :, 1] != h[:-1, :, 1])
    assert np.all(h[:, 1:, 0] != h[:, :-1, 0]) and np.all(h[:, 1:, 1] != h[:, :-1, 1])
    # And no two of these 289 vertices share a hash.
    flat = h[..., 0] * 2**32 + h[..., 1]
    assert len(np.unique(flat)) == flat.size


# --------------------------------------------------------------------------- offsets


def test_tile_offsets_range_and_24_bit_grid():
    i, j = np.meshgrid(np.arange(-20, 21), np.arange(-20, 21), indexing="ij")
    vert = np.stack([i, j], -1)
    o = tile_offsets(vert, seed=7)
    assert o.shape == vert.shape and o.dtype == np.float64
    assert np.all(o >= 0.0) and np.all(o < 1.0)
    scaled = o * 2.0**24
    np.testing.assert_array_equal(scaled, np.floor(scaled))  # exact multiples of 2^-24
    np.testing.assert_array_equal(o.astype(np.float32).astype(np.float64), o)  # exact in float32
    # Roughly uniform: 1681 vertices, the mean of U[0, 1) has s.e. 0.29 / 41 = 0.007.
    assert abs(o.mean() - 0.5) < 0.03
    assert 0.07 < o.var() < 0.097  # 1/12 = 0.0833
    # Neighbours get different offsets.
    assert np.all(np.any(o[1:] != o[:-1], axis=-1)) and np.all(np.any(o[:, 1:] != o[:, :-1], axis=-1))


def test_tile_offsets_are_the_top_24_bits_of_pcg2d_for_seed_zero():
    verts = [(0, 0), (1, 0), (0, 1), (-1, 0), (-3, 5), (1000, -2000), (2**31 - 1, -(2**31))]
    o = tile_offsets(np.array(verts, dtype=np.int64), seed=0)
    for (a, b), got in zip(verts, o):
        hx, hy = pcg2d_reference(a & MASK32, b & MASK32)  # negative ids wrap like a GLSL uint()
        assert tuple(got) == ((hx >> 8) / 2.0**24, (hy >> 8) / 2.0**24)


def test_tile_offsets_depend_on_seed_deterministically():
    vert = np.stack(np.meshgrid(np.arange(-5, 5), np.arange(-5, 5), indexing="ij"), -1)
    a, a2 = tile_offsets(vert, 1), tile_offsets(vert, 1)
    b, c = tile_offsets(vert, 2), tile_offsets(vert, 2**32 + 1)
    np.testing.assert_array_equal(a, a2)
    assert np.mean(a != b) > 0.99
    # The seed is used modulo 2^32 (as a uint in the shader).
    np.testing.assert_array_equal(a, c)


# --------------------------------------------------------------------------- the grid


@pytest.mark.parametrize("origin", [0.0, -3.3, 1.0e4])
@pytest.mark.parametrize("tile_scale", [1.0, 2.5])
def test_triangle_grid_weights_and_vertices(origin, tile_scale):
    rng = np.random.default_rng(3)
    uv = origin + rng.uniform(-2.0, 2.0, size=(5000, 2))
    w, v = triangle_grid(uv, tile_scale)
    assert w.shape == (5000, 3) and v.shape == (5000, 3, 2)
    np.testing.assert_allclose(np.sum(w * w, axis=-1), 1.0, rtol=0, atol=1e-12)
    assert np.all(w >= 0.0)
    # Three distinct vertices, pairwise adjacent on the triangular lattice: in skewed ids
    # neighbours differ by ±(1, 0), ±(0, 1) or ±(1, −1).
    neighbour = {(1, 0), (-1, 0), (0, 1), (0, -1), (1, -1), (-1, 1)}
    for a, b in ((0, 1), (0, 2), (1, 2)):
        d = v[:, a] - v[:, b]
        assert {tuple(x) for x in np.unique(d, axis=0)} <= neighbour
    # The weights are b/‖b‖ with b the barycentric coordinates of uv in that triangle:
    # Σ b_i P(v_i) reproduces the point.
    b = w / w.sum(axis=-1, keepdims=True)
    p = np.einsum("ni,nik->nk", b, lattice_position(v))
    np.testing.assert_allclose(p, uv * GRID_SCALE * tile_scale, rtol=0, atol=1e-8 * max(1.0, abs(origin)))


def test_triangle_grid_edge_length():
    # Vertex (0,0) and (1,0) lie one grid unit apart: 1 / (2√3) periods at tile_scale 1.
    d = lattice_position(np.array([1, 0])) - lattice_position(np.array([0, 0]))
    assert np.hypot(*d) / GRID_SCALE == pytest.approx(1.0 / (2.0 * SQRT3))
    # A point at the vertex has all of its weight on it.
    w, v = triangle_grid(np.array([[0.0, 0.0]]) + 1e-12)
    assert w.max() == pytest.approx(1.0, abs=1e-9)
    assert tuple(v[0, np.argmax(w[0])]) == (0, 0)


# --------------------------------------------------------------------------- continuity


def straddling_pairs(rng, n: int, origin_cells: float, eps: float):
    """Points 2ε apart (in skewed-grid units) on either side of random triangle edges.

    The three edge families of the skewed grid are sx = integer, sy = integer and
    sx + sy = integer."""
    pairs = []
    base = np.floor(origin_cells)
    for family in range(3):
        m = rng.integers(-3, 4, n) + base
        t = rng.uniform(0.05, 0.95, n) + rng.integers(-3, 4, n) + base
        if family == 0:  # sx = m, sy = t
            a = (m - eps, t)
            b = (m + eps, t)
        elif family == 1:  # sy = m
            a = (t, m - eps)
            b = (t, m + eps)
        else:  # sx + sy = m: move along (1, 1)/2
            m = m + base
            a = (t - eps / 2, m - t - eps / 2)
            b = (t + eps / 2, m - t + eps / 2)
        pairs.append((skewed_to_uv(*a), skewed_to_uv(*b)))
    return np.concatenate([p[0] for p in pairs]), np.concatenate([p[1] for p in pairs])


@pytest.mark.parametrize("origin", [0.0, 1.0e4])
def test_noise_is_continuous_across_triangle_edges(gaussian_example, origin):
    chain, mean = centred_chain(gaussian_example)
    rng = np.random.default_rng(5)
    # ε in grid units; 1e-7 periods ≈ 3.5e-7 grid units.
    eps = 0.5e-7 * GRID_SCALE
    ua, ub = straddling_pairs(rng, 200, origin * GRID_SCALE, eps)
    assert np.all(np.abs(ua - ub) < 1.2e-7)
    if origin:
        assert np.all(np.abs(ua) > 0.25 * origin)
    # The pairs really straddle an edge: the triangles differ.
    _, va = triangle_grid(ua)
    _, vb = triangle_grid(ub)
    assert np.all(np.any(np.sort(va.reshape(-1, 6), -1) != np.sort(vb.reshape(-1, 6), -1), axis=-1))
    na = tiling_and_blending(chain, mean, ua, seed=4)
    nb = tiling_and_blending(chain, mean, ub, seed=4)
    # The bilinear example changes by at most ~3 per texel = 192 per period and the weights
    # are Lipschitz, so 1e-7 periods apart moves N by ~1e-5; a discontinuity (a tile that
    # switches with non-zero weight) moves it by O(1).
    assert np.max(np.abs(na - nb)) < 1e-4
    # The noise itself is not flat (so the bound above is a real constraint).
    assert np.std(na) > 0.5


def test_noise_far_from_origin_keeps_its_statistics(gaussian_example):
    chain, mean = centred_chain(gaussian_example)
    rng = np.random.default_rng(8)
    u = rng.uniform(0.0, 10.0, size=(20000, 2))
    near = tiling_and_blending(chain, mean, u, seed=2)[..., 0]
    far = tiling_and_blending(chain, mean, u + 1.0e4, seed=2)[..., 0]
    assert np.all(np.isfinite(far))
    # Same distribution (s.e. of the mean ~0.02 from ~400 periods² of correlated noise)...
    assert abs(far.mean()) < 0.1 and abs(near.mean()) < 0.1
    assert abs(far.var() - near.var()) < 0.15
    # ... but not the same values: the tiles far away have their own offsets.
    assert np.corrcoef(near, far)[0, 1] < 0.1


# --------------------------------------------------------------------------- variance


def test_tiling_and_blending_preserves_mean_and_variance(gaussian_example):
    g = gaussian_example
    chain, mean = centred_chain(g)
    assert abs(g.mean()) < 1e-3 and abs(g.var() - 1.0) < 5e-3
    rng = np.random.default_rng(21)
    blocks = 10  # 10 × 10 blocks of 2 × 2 periods
    uv = rng.uniform(0.0, 2.0 * blocks, size=(40000, 2))
    n = tiling_and_blending(chain, mean, uv, seed=9)[..., 0]
    # The noise is correlated over ~1/4 period (4 cycles per period) and the tiles over
    # ~0.3 period, so 2 × 2-period blocks are nearly independent: the standard errors come
    # from the spread of the 100 block statistics.
    block = (np.floor(uv[:, 0] / 2) * blocks + np.floor(uv[:, 1] / 2)).astype(int)
    count = np.bincount(block)
    bmean = np.bincount(block, n) / count
    bvar = np.bincount(block, (n - n.mean()) ** 2) / count
    se_mean = bmean.std() / np.sqrt(blocks * blocks)
    se_var = bvar.std() / np.sqrt(blocks * blocks)
    assert se_mean < 0.02 and se_var < 0.03  # the sample is large enough to be a test
    assert abs(n.mean() - g.mean()) < 4.0 * se_mean
    # A bilinear fetch at a random point has a little less variance than the texels (it
    # averages neighbours): that is the variance T&B must preserve.
    fetched = fetch_bilinear(chain, rng.random((200000, 2)), 0)[..., 0].astype(np.float64)
    var_fetch = fetched.var()
    assert 0.93 < var_fetch < 1.0
    assert abs(n.var() - var_fetch) < 4.0 * se_var + 0.005
    # Without the ‖b‖₂ normalisation (plain barycentric blending) the variance would drop
    # to E[Σ b_i²] ≈ 0.5-0.67; check the test would see that.
    w, _ = triangle_grid(uv)
    b = w / w.sum(-1, keepdims=True)
    assert np.mean(np.sum(b * b, -1)) < 0.75


# --------------------------------------------------------------------------- channels


def test_channels_share_tile_offsets():
    a = spectral_noise(32, frequency=3.0, seed=1)
    b = spectral_noise(32, frequency=5.0, seed=2)
    rng = np.random.default_rng(0)
    uv = rng.uniform(-3.0, 3.0, size=(2000, 2))

    same = NoiseField.from_arrays([a, a], seed=5).sample(uv)
    np.testing.assert_array_equal(same[..., 0], same[..., 1])

    opposite = NoiseField.from_arrays([a, 1.0 - a], seed=5, gaussianize_examples=False).sample(uv)
    np.testing.assert_allclose(opposite[..., 0] - a.mean(), -(opposite[..., 1] - (1.0 - a).mean()), atol=1e-6)

    neg = NoiseField.from_arrays([a, -a], seed=5).sample(uv)  # Gaussianised: T(−A) = −T(A)
    np.testing.assert_allclose(neg[..., 0], -neg[..., 1], atol=1e-9)
    assert np.std(neg[..., 0]) > 0.5

    # A channel's noise does not depend on its partners: [A, B] channel 0 is [A] alone.
    pair = NoiseField.from_arrays([a, b], seed=5).sample(uv)
    alone = NoiseField.from_arrays([a], seed=5).sample(uv)
    np.testing.assert_allclose(pair[..., 0], alone[..., 0], atol=1e-12)
    # ... while another seed gives other tiles.
    other = NoiseField.from_arrays([a], seed=6).sample(uv)
    assert np.corrcoef(other[..., 0], alone[..., 0])[0, 1] < 0.5
