"""core.slopes: a pattern's slope pair from two slope images or a height's gradient, tiled with
the colour noises' own tiles, and its moment and covariance pyramids."""

from __future__ import annotations

import numpy as np
import pytest

from micropatterns.core.colormap import builtin
from micropatterns.core.field import NoiseField
from micropatterns.core.pattern import Pattern
from micropatterns.core.slopes import SlopePair, SlopeSettings, height_slopes
from micropatterns.errors import MicropatternsError


def _noise(w, seed):
    rng = np.random.default_rng(seed)
    f = np.fft.fft2(rng.standard_normal((w, w)))
    k = np.hypot(*np.meshgrid(np.fft.fftfreq(w), np.fft.fftfreq(w)))
    a = np.real(np.fft.ifft2(f * np.exp(-(k * w / 6.0) ** 2)))
    return (a - a.min()) / np.ptp(a)


def _colour(w=64, seed=1, **kw):
    return NoiseField.from_arrays([_noise(w, 10), _noise(w, 11)], seed=seed, **kw)


def test_height_gradient_matches_finite_differences():
    w, relief = 256, 3.0
    y, x = np.mgrid[0:w, 0:w] / w                  # rows = y, columns = x
    h = 0.5 + 0.5 * np.sin(2 * np.pi * (2 * x + 3 * y))
    sx, sy = height_slopes(h, relief)
    # d/d(texel) of the analytic height: 1/w per texel.
    c = np.cos(2 * np.pi * (2 * x + 3 * y)) * np.pi / w * relief
    np.testing.assert_allclose(sx, 2 * c, atol=2e-3 * np.abs(2 * c).max())
    np.testing.assert_allclose(sy, 3 * c, atol=2e-3 * np.abs(3 * c).max())
    # A pair built from the height stores exactly these slopes (centred, not Gaussianised).
    col = NoiseField.from_arrays([h, _noise(w, 4)], gaussianize_examples=False)
    pair = SlopePair.build([h], SlopeSettings("height", relief), col)
    np.testing.assert_allclose(pair.field.examples[0], sx - sx.mean(), atol=1e-12)
    np.testing.assert_allclose(pair.field.examples[1], sy - sy.mean(), atol=1e-12)
    assert not pair.field.gaussianized


def test_slope_images_are_scaled_and_centred():
    col = _colour()
    a, b = _noise(64, 20), _noise(64, 21)
    pair = SlopePair.build([a, b], SlopeSettings("images", 0.5), col)
    np.testing.assert_allclose(pair.field.examples[0], 0.5 * (a - a.mean()), atol=1e-12)
    np.testing.assert_allclose(pair.field.examples[1], 0.5 * (b - b.mean()), atol=1e-12)
    np.testing.assert_allclose(pair.mean, 0.0, atol=1e-12)


@pytest.mark.parametrize("seed,tile_scale", [(0, 1.0), (7, 1.7)])
def test_same_tiles_as_the_colour(seed, tile_scale):
    """Slopes made of the colour's own (non-Gaussianised) examples blend exactly like the colour
    noises: the same offsets and weights at every uv. Other tiles (another seed) do not."""
    ex = [_noise(64, 10), _noise(64, 11)]
    col = NoiseField.from_arrays(ex, seed=seed, tile_scale=tile_scale, gaussianize_examples=False)
    pair = SlopePair.build(ex, SlopeSettings("images", 2.0), col)
    assert pair.same_tiles(col)
    uv = np.random.default_rng(3).uniform(-5, 5, (500, 2))
    want = 2.0 * (col.sample(uv) - col.mean)
    np.testing.assert_allclose(pair.sample(uv), want, atol=1e-5)
    # The same check fails for a pair on other tiles: the test sees offsets that differ.
    other = NoiseField.from_arrays(ex, seed=seed + 1, tile_scale=tile_scale, gaussianize_examples=False)
    moved = SlopePair.build(ex, SlopeSettings("images", 2.0), other)
    assert np.abs(moved.sample(uv) - want).max() > 0.05
    assert not moved.same_tiles(col)
    with pytest.raises(MicropatternsError, match="same seed, tile scale and size"):
        Pattern(col, builtin("cells"), slopes=moved)


def test_moments_are_the_slopes_own():
    """The pair's moment pyramid holds the means and variances of its slopes and its
    covariance pyramid their cross term; the footprint estimate over a whole period is the
    slopes' global moments."""
    col = _colour(seed=2)
    pair = SlopePair.build([_noise(64, 10)], SlopeSettings("height", 4.0), col)
    ex = pair.field.examples
    pyr = pair.field.pyramid
    assert pyr.k == 2 and pyr.chain.data.shape[-1] == 5
    top = pyr.chain.level(pyr.chain.levels - 1)[0, 0]
    var = ex.reshape(2, -1).var(axis=1)
    cross = np.mean(ex[0] * ex[1])
    np.testing.assert_allclose(top[2:4], var, rtol=1e-5)
    np.testing.assert_allclose(top[4], cross, rtol=1e-4, atol=1e-9)
    # Level 1: the 2x2 block statistics of level 0.
    lv1 = pyr.chain.level(1)
    blk = ex[:, :2, :2]
    assert np.isclose(lv1[0, 0, 4], np.mean((blk[0] - blk[0].mean()) * (blk[1] - blk[1].mean())), rtol=1e-4)
    mean, cov = pair.moments(np.array([[0.3, 0.6]]), np.array([[8.0, 0.0]]), np.array([[0.0, 8.0]]))
    assert np.abs(mean).max() < 0.05 * np.sqrt(var.max())
    assert cov.shape == (1, 2, 2) and np.all(np.linalg.eigvalsh(cov[0]) > 0)
    # The tiles' blend (weights w, sum w^2 = 1) keeps the variance of a whole period.
    np.testing.assert_allclose(np.diag(cov[0]), var, rtol=0.35)


@pytest.mark.parametrize("args,message", [
    (dict(arrays=[np.zeros((64, 64))], settings=SlopeSettings("height")), "constant"),
    (dict(arrays=[_noise(32, 1)], settings=SlopeSettings("height")), "colour noises' size"),
    (dict(arrays=[_noise(64, 1)], settings=SlopeSettings("images")), "takes 2 image"),
    (dict(arrays=[_noise(64, 1), _noise(32, 2)], settings=SlopeSettings("images")), "differ in size"),
    (dict(arrays=[_noise(64, 1)], settings="height"), "give a SlopeSettings"),
])
def test_bad_pairs(args, message):
    with pytest.raises(MicropatternsError, match=message) as e:
        SlopePair.build(colour=_colour(), **args)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("kw,message", [
    (dict(source="normal"), "slope source 'normal' is unknown"),
    (dict(relief=0.0), "relief 0.0 must be a positive number"),
    (dict(relief=float("nan")), "must be a positive number"),
    (dict(relief=1e9), "up to"),
])
def test_bad_settings(kw, message):
    with pytest.raises(MicropatternsError, match=message):
        SlopeSettings(**kw)
