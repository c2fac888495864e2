"""Moment pyramids (METHOD §3) and the CPU texture units they are read with."""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pytest

from micropatterns.core.moments import MomentPyramid
from micropatterns.core.texture import MipChain, fetch_bilinear, fetch_trilinear


def random_examples(k: int, w: int, seed: int) -> np.ndarray:
    """k correlated, non-zero-mean channels (so that centring and covariance matter)."""
    rng = np.random.default_rng(seed)
    base = rng.normal(size=(k, w, w))
    mix = np.eye(k) + 0.6 * rng.normal(size=(k, k))
    return 0.3 + 2.0 * np.einsum("ab,bij->aij", mix, base)


def brute_force_level(ex: np.ndarray, level: int):
    """E, V, C of each 2^l × 2^l block of the level-0 texels (eq. 50, 53, 57), by loops.

    Returns ``(s, s, k)`` means of the centred data, ``(s, s, k)`` variances and
    ``(s, s, p)`` covariances in ``combinations(range(k), 2)`` order."""
    k, w, _ = ex.shape
    c = ex - ex.reshape(k, -1).mean(axis=1)[:, None, None]
    b = 2**level
    s = w // b
    pairs = list(combinations(range(k), 2))
    E = np.zeros((s, s, k))
    V = np.zeros((s, s, k))
    C = np.zeros((s, s, len(pairs)))
    for y in range(s):
        for x in range(s):
            block = c[:, y * b : (y + 1) * b, x * b : (x + 1) * b].reshape(k, -1)
            m = block.mean(axis=1)
            E[y, x] = m
            V[y, x] = ((block - m[:, None]) ** 2).mean(axis=1)
            for j, (p, q) in enumerate(pairs):
                C[y, x, j] = ((block[p] - m[p]) * (block[q] - m[q])).mean()
    return E, V, C


def periodic_laplacian(x: np.ndarray) -> np.ndarray:
    s = x.shape[0]
    out = np.zeros_like(x)
    for i in range(s):
        for j in range(s):
            out[i, j] = x[(i + 1) % s, j] + x[(i - 1) % s, j] + x[i, (j + 1) % s] + x[i, (j - 1) % s] - 4 * x[i, j]
    return out


# --------------------------------------------------------------------------- centred form


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_centred_pyramid_matches_brute_force_block_statistics(seed):
    k, w = 2, 16
    ex = random_examples(k, w, seed)
    pyr = MomentPyramid.build(ex, form="centred", sharpen=False)
    assert pyr.k == k and pyr.side == w and pyr.form == "centred"
    assert pyr.chain.levels == 5 and pyr.chain.channels == 2 * k + 1
    np.testing.assert_allclose(pyr.mean, ex.reshape(k, -1).mean(1), rtol=1e-12)
    np.testing.assert_allclose(pyr.std, ex.reshape(k, -1).std(1), rtol=1e-12)
    scale = ex.std()
    for level in range(pyr.chain.levels):
        E, V, C = brute_force_level(ex, level)
        lv = pyr.chain.level(level).astype(np.float64)
        assert lv.shape == (w >> level, w >> level, 2 * k + 1)
        np.testing.assert_allclose(lv[..., :k], E, rtol=0, atol=2e-6 * scale, err_msg=f"E_{level}")
        np.testing.assert_allclose(lv[..., k : 2 * k], V, rtol=0, atol=4e-6 * scale**2, err_msg=f"V_{level}")
        np.testing.assert_allclose(lv[..., 2 * k :], C, rtol=0, atol=4e-6 * scale**2, err_msg=f"C_{level}")
    # The top level holds the global statistics: mean 0 (the data is centred), the variance
    # and the covariance of the whole example.
    top = pyr.chain.level(pyr.chain.levels - 1)[0, 0].astype(np.float64)
    cov = np.cov(ex.reshape(k, -1), bias=True)
    np.testing.assert_allclose(top[:k], 0.0, atol=1e-6 * scale)
    np.testing.assert_allclose(top[k : 2 * k], np.diag(cov), rtol=1e-6)
    np.testing.assert_allclose(top[2 * k], cov[0, 1], rtol=1e-5)


def test_variance_is_of_level0_texels_not_of_child_means():
    """Eq. 53: V_l is the spread of the 4^l level-0 texels, which differs from (and is larger
    than) the spread of the four level-(l−1) means."""
    ex = random_examples(1, 16, 4)
    pyr = MomentPyramid.build(ex, form="centred", sharpen=False)
    v2 = pyr.chain.level(2)[..., 1].astype(np.float64)
    e1 = pyr.chain.level(1)[..., 0].astype(np.float64)
    child = e1.reshape(4, 2, 4, 2).transpose(0, 2, 1, 3).reshape(4, 4, 4)
    spread_of_means = child.var(axis=-1)
    _, V, _ = brute_force_level(ex, 2)
    np.testing.assert_allclose(v2, V[..., 0], rtol=1e-5)
    assert np.all(v2 > spread_of_means + 1e-3)


def test_three_channels_store_every_pair():
    ex = random_examples(3, 8, 9)
    pyr = MomentPyramid.build(ex, form="centred", sharpen=False)
    assert pyr.chain.channels == 3 + 3 + 3
    for level in range(pyr.chain.levels):
        _, V, C = brute_force_level(ex, level)
        lv = pyr.chain.level(level).astype(np.float64)
        np.testing.assert_allclose(lv[..., 3:6], V, atol=3e-5)
        np.testing.assert_allclose(lv[..., 6:], C, atol=3e-5)


# --------------------------------------------------------------------------- raw form


@pytest.mark.parametrize("seed", [0, 5])
def test_raw_form_splits_to_the_centred_moments(seed):
    k = 2
    ex = random_examples(k, 16, seed)
    centred = MomentPyramid.build(ex, form="centred", sharpen=False)
    raw = MomentPyramid.build(ex, form="raw", sharpen=False)
    assert raw.form == "raw" and raw.chain.channels == centred.chain.channels
    scale = ex.var()
    for level in range(raw.chain.levels):
        # Raw M_l = mean of c² (not a variance): it differs from V_l except at the top.
        e_r, v_r, c_r = raw.split(raw.chain.level(level).astype(np.float64))
        e_c, v_c, c_c = centred.split(centred.chain.level(level).astype(np.float64))
        np.testing.assert_allclose(e_r, e_c, atol=1e-6 * np.sqrt(scale))
        # float32 storage of M and E, then M − E² in float64: ~1e-7 relative to E² ≤ ~10 σ².
        np.testing.assert_allclose(v_r, v_c, atol=5e-6 * scale, err_msg=f"V level {level}")
        np.testing.assert_allclose(c_r, c_c, atol=5e-6 * scale, err_msg=f"C level {level}")
    # Level 0 raw second moments are the squares themselves, so the split gives zero there.
    m0 = raw.chain.level(0)[..., k : 2 * k].astype(np.float64)
    c = np.moveaxis(ex - raw.mean[:, None, None], 0, -1)
    np.testing.assert_allclose(m0, c * c, rtol=1e-6)


def test_unknown_form_is_rejected():
    with pytest.raises(ValueError):
        MomentPyramid.build(random_examples(1, 8, 0), form="squared")


# --------------------------------------------------------------------------- sharpening


@pytest.mark.parametrize("k", [1, 2])
def test_sharpen_changes_only_mean_channels_of_upper_levels(k):
    ex = random_examples(k, 16, 3)
    plain = MomentPyramid.build(ex, form="centred", sharpen=False)
    sharp = MomentPyramid.build(ex, form="centred", sharpen=True)
    assert sharp.sharpen and not plain.sharpen
    np.testing.assert_array_equal(sharp.chain.level(0), plain.chain.level(0))
    biggest = 0.0
    for level in range(1, plain.chain.levels):
        p = plain.chain.level(level).astype(np.float64)
        s = sharp.chain.level(level).astype(np.float64)
        np.testing.assert_array_equal(s[..., k:], p[..., k:])  # V and C untouched
        want = p[..., :k] - periodic_laplacian(p[..., :k]) / 12.0
        np.testing.assert_allclose(s[..., :k], want, rtol=0, atol=1e-5 * ex.std())
        biggest = max(biggest, np.abs(s[..., :k] - p[..., :k]).max())
    assert biggest > 1e-2 * ex.std()  # the correction is really applied


def test_sharpen_keeps_the_global_mean():
    # A periodic Laplacian sums to zero, so every sharpened level keeps the same average.
    ex = random_examples(2, 16, 6)
    sharp = MomentPyramid.build(ex, form="centred", sharpen=True)
    for level in range(sharp.chain.levels):
        m = sharp.chain.level(level)[..., :2].astype(np.float64).mean(axis=(0, 1))
        np.testing.assert_allclose(m, 0.0, atol=1e-6)


# --------------------------------------------------------------------------- texture units


def random_chain(w: int = 8, c: int = 3, seed: int = 0) -> MipChain:
    rng = np.random.default_rng(seed)
    levels = [rng.normal(size=(w, w, c))]
    while levels[-1].shape[0] > 1:
        p = levels[-1]
        s = p.shape[0] // 2
        levels.append(p.reshape(s, 2, s, 2, c).mean(axis=(1, 3)))
    return MipChain.from_levels(levels)


def test_mip_chain_layout():
    chain = random_chain(8, 3)
    assert chain.levels == 4 and chain.channels == 3
    np.testing.assert_array_equal(chain.side, [8, 4, 2, 1])
    np.testing.assert_array_equal(chain.offset, [0, 64, 80, 84])
    assert chain.data.shape == (85, 3) and chain.data.dtype == np.float32
    assert chain.level(2).shape == (2, 2, 3)


def test_fetch_bilinear_at_texel_centres_is_exact():
    chain = random_chain(8, 3, seed=1)
    for level in range(chain.levels):
        s = int(chain.side[level])
        j, i = np.meshgrid(np.arange(s), np.arange(s), indexing="ij")  # j = row (y), i = column (x)
        uv = np.stack([(i + 0.5) / s, (j + 0.5) / s], -1)
        got = fetch_bilinear(chain, uv, level)
        np.testing.assert_array_equal(got, chain.level(level))


def test_fetch_bilinear_interpolates_and_wraps():
    chain = random_chain(8, 2, seed=2)
    t = chain.level(0).astype(np.float64)
    s = 8
    # Halfway between columns 2 and 3 of row 5, and a quarter of the way to row 6.
    uv = np.array([[3.0 / s, (5.5 + 0.25) / s]])
    want = 0.75 * (t[5, 2] + t[5, 3]) / 2 + 0.25 * (t[6, 2] + t[6, 3]) / 2
    np.testing.assert_allclose(fetch_bilinear(chain, uv, 0)[0], want, rtol=1e-6)
    # u = 0 sits between the last column and the first one (REPEAT).
    uv = np.array([[0.0, 0.5 / s], [0.5 / s, 0.0], [0.0, 0.0]])
    got = fetch_bilinear(chain, uv, 0)
    np.testing.assert_allclose(got[0], 0.5 * (t[0, 7] + t[0, 0]), rtol=1e-6)
    np.testing.assert_allclose(got[1], 0.5 * (t[7, 0] + t[0, 0]), rtol=1e-6)
    np.testing.assert_allclose(got[2], 0.25 * (t[0, 0] + t[0, 7] + t[7, 0] + t[7, 7]), rtol=1e-6)
    # Whole periods in any direction change nothing.
    rng = np.random.default_rng(3)
    uv = rng.random((100, 2))
    base = fetch_bilinear(chain, uv, 0)
    for shift in ([1.0, 0.0], [-3.0, 2.0], [0.0, -1.0], [64.0, -128.0]):
        np.testing.assert_allclose(fetch_bilinear(chain, uv + np.array(shift), 0), base, atol=1e-5)


def test_fetch_trilinear_integer_and_half_lods():
    chain = random_chain(16, 3, seed=4)
    rng = np.random.default_rng(5)
    uv = rng.uniform(-2.0, 2.0, size=(300, 2))
    for level in range(chain.levels):
        np.testing.assert_array_equal(fetch_trilinear(chain, uv, float(level)), fetch_bilinear(chain, uv, level))
    for level in range(chain.levels - 1):
        a = fetch_bilinear(chain, uv, level).astype(np.float64)
        b = fetch_bilinear(chain, uv, level + 1).astype(np.float64)
        np.testing.assert_allclose(fetch_trilinear(chain, uv, level + 0.5), 0.5 * (a + b), atol=1e-6)
        np.testing.assert_allclose(fetch_trilinear(chain, uv, level + 0.25), 0.75 * a + 0.25 * b, atol=1e-6)
    # lod is clamped to [0, L].
    top = chain.levels - 1
    np.testing.assert_array_equal(fetch_trilinear(chain, uv, -3.0), fetch_bilinear(chain, uv, 0))
    np.testing.assert_array_equal(fetch_trilinear(chain, uv, top + 7.5), fetch_bilinear(chain, uv, top))


def test_fetch_trilinear_per_point_lod():
    chain = random_chain(16, 2, seed=6)
    rng = np.random.default_rng(7)
    uv = rng.random((200, 2))
    lod = rng.uniform(-1.0, 5.5, 200)
    lod[:20] = np.round(lod[:20])
    got = fetch_trilinear(chain, uv, lod)
    for n in range(200):
        want = fetch_trilinear(chain, uv[n : n + 1], float(lod[n]))[0]
        np.testing.assert_allclose(got[n], want, atol=1e-6)


# --------------------------------------------------------------------------- bits of the build


def interleaved_build(ex: np.ndarray, form: str, sharpen: bool) -> np.ndarray:
    """The pyramid's float32 texels as the plain expressions over interleaved ``(s, s, c)``
    texels make them (the build before it worked on planes): numpy's 2×2 ``mean``, ``np.roll``
    Laplacian, new arrays throughout."""
    k, w, _ = ex.shape
    pairs = list(combinations(range(k), 2))
    c = np.moveaxis(ex, 0, -1) - ex.reshape(k, -1).mean(axis=1)
    # C order, as the build's were: numpy's mean sums a 2×2 block in an order that follows the
    # memory layout (this concatenation alone would come out channel-major).
    m = np.ascontiguousarray(np.concatenate([c, c * c] + [c[..., a:a + 1] * c[..., b:b + 1] for a, b in pairs],
                                            axis=-1))
    levels = []
    for lev in range(int(np.log2(w)) + 1):
        s = m.shape[0]
        nxt = m.reshape(s // 2, 2, s // 2, 2, -1).mean(axis=(1, 3)) if s > 1 else None
        out = m.copy()
        if form == "centred":
            e = m[..., :k]
            out[..., k:2 * k] = np.maximum(m[..., k:2 * k] - e * e, 0.0)
            for j, (a, b) in enumerate(pairs):
                out[..., 2 * k + j] = m[..., 2 * k + j] - e[..., a] * e[..., b]
        if sharpen and lev > 0:
            n = k if form == "centred" else m.shape[-1]
            x = out[..., :n]
            lap = (np.roll(x, 1, 0) + np.roll(x, -1, 0) + np.roll(x, 1, 1) + np.roll(x, -1, 1)) - 4.0 * x
            out[..., :n] = x - lap / 12.0
        levels.append(out.astype(np.float32).reshape(-1, m.shape[-1]))
        m = nxt
    return np.concatenate(levels)


@pytest.mark.parametrize("k", [1, 2, 3])
@pytest.mark.parametrize("kind", ["normal", "signs"])
@pytest.mark.parametrize("threads", ["1", "2", "3"])
def test_the_planar_build_has_the_bits_of_the_plain_expressions(k, kind, threads, monkeypatch):
    """Same float32 bits, level by level, as the interleaved arithmetic, for both forms with and
    without sharpening; "signs" holds exact zeros, whose products are -0.0 (a 2×2 block of them
    must still sum to +0.0, as numpy's mean does). From 64² the levels are built in row bands,
    one per thread (three: uneven bands), each band's Laplacian reading its neighbours' rows."""
    monkeypatch.setenv("MICROPATTERNS_THREADS", threads)
    rng = np.random.default_rng(k)
    for w in (1, 2, 8, 32, 64, 128):
        if kind == "normal":
            ex = 0.7 + 3.0 * rng.normal(size=(k, w, w))
        else:
            ex = rng.integers(-1, 2, size=(k, w, w)).astype(np.float64)
        for form in ("centred", "raw"):
            for sharpen in (True, False):
                got = MomentPyramid.build(ex, form, sharpen).chain.data
                want = interleaved_build(ex, form, sharpen)
                assert got.tobytes() == want.tobytes(), (w, form, sharpen)
