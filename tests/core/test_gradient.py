"""The real-time estimator's pieces on the CPU: the gradient floor (core/gradient.py) and the
split of wide cells (estimate.probe_layout), where the answer is known."""

from __future__ import annotations

import numpy as np
import pytest

import micropatterns as mp
from micropatterns.core.estimate import SPLIT_CELL_TEXELS, SPLIT_MAX_PROBES, probe_layout
from micropatterns.core.gradient import cell_covariance, floor_covariance, point_derivatives, quad_derivatives
from micropatterns.core.reference import supersample
from micropatterns.core.settings import EstimatorSettings
from micropatterns.errors import MicropatternsError
from micropatterns.scene import SweepView


def _window_fine_derivatives(v: np.ndarray):
    """A GPU's fine dFdx / dFdy of an image given rows top to bottom, written out the GL way:
    window y = H − 1 − row, quads at even window coordinates, odd minus even."""
    h, w = v.shape[:2]
    win = v[::-1]                       # rows bottom to top: index = window y
    dx = np.full(win.shape, np.nan)
    dy = np.full(win.shape, np.nan)
    for y in range(h):
        for x in range(w):
            x0, y0 = x & ~1, y & ~1
            if x0 + 1 < w:
                dx[y, x] = win[y, x0 + 1] - win[y, x0]
            if y0 + 1 < h:
                dy[y, x] = win[y0 + 1, x] - win[y0, x]
    return dx[::-1], dy[::-1]


@pytest.mark.parametrize("shape", [(4, 6), (5, 7), (1, 3), (6, 1)])
def test_quad_derivatives_pair_pixels_as_a_gpu_quad(shape):
    rng = np.random.default_rng(1)
    v = rng.normal(size=shape + (2,))
    gx, gy = quad_derivatives(v, np.zeros(shape, np.int64))
    ex, ey = _window_fine_derivatives(v)
    # Up to sign (G squares them); 0 where the partner is outside the image.
    assert np.allclose(np.abs(gx), np.abs(np.nan_to_num(ex)))
    assert np.allclose(np.abs(gy), np.abs(np.nan_to_num(ey)))


def test_quad_derivatives_are_zero_across_sky_and_grid_changes():
    v = np.arange(16, dtype=np.float64).reshape(4, 4, 1) ** 2
    grid = np.zeros((4, 4), np.int64)
    grid[0, 0] = -1          # sky
    grid[3, 2] = 7           # another probe grid
    gx, gy = quad_derivatives(v, grid)
    assert gx[0, 0] == gx[0, 1] == 0 and gy[0, 0] == gy[1, 0] == 0
    assert gx[3, 2] == gx[3, 3] == 0 and gy[3, 2] == gy[2, 2] == 0
    assert gx[2, 2] != 0 and gy[3, 3] != 0


def test_cell_covariance_is_that_of_a_linear_field_over_the_cell():
    """N = μ + s·gx + t·gy over s ~ U(±1/(2 ns)), t ~ U(±1/(2 nt)): G is its covariance."""
    rng = np.random.default_rng(2)
    gx, gy = rng.normal(size=(1, 2)), rng.normal(size=(1, 2))
    ns, nt = np.array([3]), np.array([2])
    s = (rng.random(400_000) - 0.5) / ns[0]
    t = (rng.random(400_000) - 0.5) / nt[0]
    x = s[:, None] * gx + t[:, None] * gy
    g = cell_covariance(gx, gy, ns, nt)[0]
    assert np.allclose(g, np.cov(x.T), rtol=0.01, atol=1e-4)


def test_floor_covariance_keeps_larger_variances_and_stays_positive():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(50, 3, 2, 2))
    p = a @ np.swapaxes(a, -1, -2)                 # PSD probe covariances
    b = rng.normal(size=(50, 2, 2))
    g = b @ np.swapaxes(b, -1, -2)
    out = floor_covariance(p, g)
    idx = [0, 1]
    assert np.allclose(out[..., idx, idx], np.maximum(p[..., idx, idx], g[:, None, idx, idx]))
    assert np.all(np.linalg.eigvalsh(out) > -1e-12)
    assert np.array_equal(floor_covariance(p, np.zeros_like(g)), p)   # G = 0: unchanged


def test_point_derivatives_are_forward_differences_within_one_grid():
    m, mr, md = np.zeros((2, 1)), np.ones((2, 1)), np.full((2, 1), 2.0)
    gx, gy = point_derivatives(m, mr, md, np.array([5, 5]), np.array([5, 6]), np.array([5, 5]))
    assert gx[:, 0].tolist() == [1.0, 0.0] and gy[:, 0].tolist() == [2.0, 2.0]


def test_split_cuts_wide_near_square_cells_within_the_budget():
    side = 256
    for f, want in ((1.5, 1), (SPLIT_CELL_TEXELS, 1), (2.5, 2), (64.0, 2)):
        d = np.array([[f / side, 0.0]])
        ns, nt, lod = probe_layout(d, d[:, ::-1], side, EstimatorSettings(probes=1, max_aniso=4, split=2))
        assert (ns[0], nt[0]) == (want, want), f
        assert lod[0] == pytest.approx(max(np.log2(f / want), 0.0))
    # An elongated footprint keeps one probe per cell: aniso · 4 would pass the budget.
    ns, nt, _ = probe_layout(np.array([[8 / side, 0.0]]), np.array([[0.0, 3 / side]]), side,
                             EstimatorSettings(probes=1, max_aniso=4, split=2))
    assert ns[0] * nt[0] <= SPLIT_MAX_PROBES and (ns[0], nt[0]) == (3, 1)
    # split = 1 is today's layout.
    ns1, nt1, lod1 = probe_layout(np.array([[9 / side, 0.0]]), np.array([[0.0, 9 / side]]), side,
                                  EstimatorSettings(probes=1, max_aniso=4))
    assert (ns1[0], nt1[0]) == (1, 1) and lod1[0] == pytest.approx(np.log2(9))


def test_settings_validate_split_and_gradient():
    s = EstimatorSettings(probes=1, split=2, gradient=True)
    assert s.uniforms()["mp_split"] == 2 and s.defines() == {"MP_GRADIENT": 1}
    for bad in ({"split": 0}, {"split": 5}, {"split": 1.5}, {"split": True}, {"gradient": 2},
                {"gradient": True, "mixture": False}):
        with pytest.raises(MicropatternsError):
            EstimatorSettings(**bad)


def test_gradient_floor_recovers_the_subtexel_variance_of_a_smooth_field():
    """At footprints of a texel or less the pyramid has no variance (V_0 = 0); over a smooth
    field the floor is the footprint's exact variance to about 10 % (the quad's one-sided
    difference and the blend weights' own change across a pixel are what it misses)."""
    side = 64
    x = np.arange(side) / side
    a = 0.5 + 0.4 * np.sin(2 * np.pi * (x[None, :] + 0.3 * x[:, None]))
    b = 0.5 + 0.4 * np.cos(2 * np.pi * (x[:, None] - 0.2 * x[None, :]))
    field = mp.NoiseField.from_arrays([a, b], gaussianize_examples=False)
    view = SweepView(0.9, 16, 16, side)
    uv, dx, dy, _ = view.footprints()
    ramp = np.linspace(0.0, 1.0, 16)
    texels = np.stack(np.broadcast_arrays(ramp[None, :], ramp[:, None], 0.5 * np.ones((16, 16))), -1)
    pat = mp.Pattern(field, mp.Colormap(texels, ((0.0, 1.0), (0.0, 1.0)), "ramp"))
    ref = supersample(pat, uv, dx, dy, spp=1024)
    s = pat.estimator.with_(probes=1, max_aniso=4, gradient=True)
    gx, gy = pat.image_derivatives(uv, dx, dy, estimator=EstimatorSettings(probes=1, max_aniso=4))
    g = cell_covariance(gx.reshape(-1, 2), gy.reshape(-1, 2), np.ones(256, int), np.ones(256, int))
    exact = np.diagonal(ref.cov.reshape(-1, 2, 2), axis1=-2, axis2=-1)
    floor = np.diagonal(g, axis1=-2, axis2=-1)
    _, cov = field.moments(uv, dx, dy, probes=1, max_aniso=4)
    pyramid = np.diagonal(cov.reshape(-1, 2, 2), axis1=-2, axis2=-1)
    assert s.gradient and np.all(pyramid < 0.05 * exact)       # the pyramid sees almost none
    ratio = floor / exact
    assert np.median(np.abs(ratio - 1)) < 0.2 and 0.8 < np.median(ratio) < 1.25


def test_a_footprint_of_one_whole_period_has_the_field_mean():
    """Known answer: over a whole example period every tile averages to the field mean; the
    split's 2 x 2 probes at the level below the top read each texel of that level once
    (weights nearly constant: tiles far larger than the footprint)."""
    side = 64
    rng = np.random.default_rng(2)
    field = mp.NoiseField.from_arrays([rng.random((side, side)), rng.random((side, side))], tile_scale=1e-3)
    uv = rng.random((20, 2))
    d = np.array([1.0, 0.0])
    ns, nt, _ = probe_layout(d[None], d[None, ::-1], side, EstimatorSettings(probes=1, max_aniso=4, split=2))
    assert (ns[0], nt[0]) == (2, 2)
    mean, _ = field.moments(uv, d, d[::-1], probes=1, max_aniso=4, split=2)
    assert np.abs(mean - field.mean).max() < 1e-4 * field.std.max()
