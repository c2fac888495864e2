"""The temporal estimator (core/temporal.py): its jitter sequence, its convergence and its mirror
on the GPU (shaders/temporal.glsl)."""

from __future__ import annotations

import numpy as np
import pytest

import micropatterns as mp
from micropatterns.core import temporal
from micropatterns.core.estimate import texel_estimate
from micropatterns.core.metrics import rmse_srgb
from micropatterns.core.noise import seed_mix
from micropatterns.core.reference import supersample
from micropatterns.errors import MicropatternsError
from micropatterns.render.dispatch import render
from micropatterns.scene import SweepView, make_view


@pytest.fixture(scope="module")
def camo():
    return mp.load_preset("camo", 128)


def test_offsets_are_exact_in_float32_and_in_the_footprint():
    pixel = np.array([[0, 0], [5, 7], [1023, 1], [65535, 65535]])
    for f in (0, 1, 17, 2**32 - 1):
        st = temporal.temporal_offsets(pixel, f, seed_mix(3))
        assert st.shape == (4, 2) and np.all(st >= -0.5) and np.all(st < 0.5)
        assert np.array_equal(st, st.astype(np.float32).astype(np.float64))
        assert np.all(((st + 0.5) * 2**24) % 1 == 0)
    a = temporal.temporal_offsets(pixel, 9, seed_mix(3))
    assert np.array_equal(a, temporal.temporal_offsets(pixel, 9, seed_mix(3)))
    assert not np.array_equal(a, temporal.temporal_offsets(pixel, 9, seed_mix(4)))


def test_consecutive_frames_cover_the_footprint_evenly():
    # R2: any 16 consecutive frames put at most a few points in each cell of a 4 x 4 grid,
    # far fewer empty cells than independent draws would leave (about 16 · e^-1 ≈ 5.9).
    pixel = np.array([[3, 4]])
    for start in (0, 5, 1000):
        st = np.concatenate([temporal.temporal_offsets(pixel, f, 0) for f in range(start, start + 16)])
        cells = np.floor((st + 0.5) * 4).astype(int)
        counts = np.bincount(cells[:, 0] * 4 + cells[:, 1], minlength=16)
        assert (counts == 0).sum() <= 2 and counts.max() <= 3, counts
    # Its mean tends to the centre as 1/N, not 1/sqrt(N).
    st = np.concatenate([temporal.temporal_offsets(pixel, f, 0) for f in range(256)])
    assert np.all(np.abs(st.mean(axis=0)) < 0.01)


def test_a_frame_is_one_probe_at_the_automatic_level(camo):
    view = SweepView(8.0, 4, 4, camo.field.side)
    uv, dx, dy, _ = view.footprints()
    uv, dx, dy = uv.reshape(-1, 2), dx.reshape(-1, 2), dy.reshape(-1, 2)
    pixel = temporal.window_pixels(4, 4).reshape(-1, 2)
    got = temporal.temporal_frame(camo, uv, dx, dy, pixel, 5, camo.estimator.with_(max_aniso=4))
    st = temporal.temporal_offsets(pixel, 5, seed_mix(0))
    # A square 8-texel footprint: the automatic layout's probes are 2 per side, level 2.
    mean, cov = texel_estimate(camo.field.pyramid, camo.field.geometry, uv + st[:, :1] * dx + st[:, 1:] * dy,
                               np.full(16, 2.0))
    np.testing.assert_allclose(got, camo.colour_of_moments(mean, cov), rtol=0, atol=1e-12)


def test_a_constant_colour_map_gives_that_colour_every_frame(camo):
    grey = mp.Colormap.from_srgb_image(np.full((8, 8, 3), 0.5))
    pat = mp.Pattern(camo.field, grey)
    view = make_view("grazing", 32, 32, side=camo.field.side)
    uv, dx, dy, valid = view.footprints()
    pixel = temporal.window_pixels(32, 32)[valid]
    want = grey.lookup(np.zeros((1, 2)))[0]
    for f in (0, 3):
        got = temporal.temporal_frame(pat, uv[valid], dx[valid], dy[valid], pixel, f)
        np.testing.assert_allclose(got, np.broadcast_to(want, got.shape), rtol=0, atol=1e-6)  # float32 table


def test_the_average_converges_to_the_reference(camo):
    # Square footprints of 16 texels: 64 frames of one probe each are well under half the
    # error of the paper's one probe (measured on the authors' camouflage pair, 512²: 0.12×).
    side = camo.field.side
    view = SweepView(16.0, 8, 8, side)
    uv, dx, dy, _ = view.footprints()
    ref = supersample(camo, uv, dx, dy, spp=1024).colour
    one = camo.filtered(uv, dx, dy, probes=1, split=1, gradient=False)
    img = render(camo, view, "temporal", backend="cpu", frames=64, max_aniso=4)
    assert rmse_srgb(img, ref) < 0.5 * rmse_srgb(one, ref)
    # and a sub-texel footprint: the frames are jittered point samples, i.e. supersampling
    view = SweepView(0.5, 16, 16, side)
    uv, dx, dy, _ = view.footprints()
    ref = supersample(camo, uv, dx, dy, spp=256).colour
    img = render(camo, view, "temporal", backend="cpu", frames=64, max_aniso=4)
    assert rmse_srgb(img, ref) < 0.35 * rmse_srgb(camo.sample(uv), ref)


@pytest.mark.parametrize("camera", ["oblique", "grazing"])
def test_gpu_mirrors_cpu(ctx, camo, camera):
    from micropatterns.gl import pattern as gl_pattern, renderer as gl_renderer

    r = gl_renderer.GPURenderer(gl_pattern.GPUPattern(camo, ctx, moment_dtype="f4", table_dtype="f4"))
    try:
        view = make_view(camera, 48, 48, side=camo.field.side)
        for frames, first in ((1, 0), (1, 7), (3, 2**32 - 2)):
            g = r.render(view, "temporal", frames=frames, first_frame=first, max_aniso=4, seed=5)
            c = render(camo, view, "temporal", backend="cpu", frames=frames, first_frame=first, max_aniso=4, seed=5)
            assert np.abs(g - c).max() < 2e-4, (frames, first)
        # A frame is not the next one: the jitter moves.
        a = r.render(view, "temporal", frames=1, first_frame=0)
        b = r.render(view, "temporal", frames=1, first_frame=1)
        assert np.abs(a - b).max() > 1e-3
    finally:
        r.release()


@pytest.mark.parametrize("frames", [0, -1, 4097, True, 2.0, "8"])
def test_bad_frame_counts_are_one_line(frames):
    with pytest.raises(MicropatternsError, match="frames="):
        temporal.check_frames(frames)
