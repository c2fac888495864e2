"""A mesh's supersampled truth (issue 27, render/truth.py): each pixel's sub-rays cast on the
mesh, on both backends; and the acceptance measured against it (the filter against the naive
MIP at three distances, faces seen edge-on against head-on), beside the texture-space
reference (``footprint``) that the filter itself can reach.

The acceptance's numbers were measured at 128 px, camo 128², scale 2, the real-time setting,
llvmpipe, 16 x 16 sub-rays (docs/engine.md, "Accuracy")."""

from __future__ import annotations

import numpy as np
import pytest

from micropatterns import cli
from micropatterns.core.metrics import psnr, rmse_srgb, srgb8
from micropatterns.errors import MicropatternsError
from micropatterns.mesh import COVERAGES, MeshView, builtin_mesh, place_camera
from micropatterns.render import SKY, render
from micropatterns.render.truth import mesh_truth
from micropatterns.scene import CAMERAS, PerspectiveView
from test_mesh_render import _view, camo, camo128  # noqa: F401 (fixtures)


@pytest.mark.parametrize("name, mapping", [("sphere", "uv"), ("sphere", "world"), ("rock", "triplanar")])
def test_cpu_and_gpu_truths_agree(camo, name, mapping):
    v = _view(name, mapping, 0.5, 64)
    c, g = (mesh_truth(camo, v, 64, b) for b in ("cpu", "gpu"))
    # The same 8 x 8 sub-rays per pixel on both: the GPU snaps vertices to 1/256 pixel, so a
    # sub-ray on the silhouette may fall on the other side (measured: none on the sphere, one
    # of the rock's 262144); the colours are the float32 unfiltered pattern against the float64
    # (measured 69.3, 66.9, 68.3 dB; the texture-space reference's jittered strata agree to 44).
    assert np.abs(c.coverage - g.coverage).sum() <= 4 / 64
    both = (c.coverage > 0) & (g.coverage > 0)
    assert psnr(srgb8(c.colour[both]), srgb8(g.colour[both])) >= 60.0
    # The outline is sub-pixel: pixels partly covered, and the image blends them with the sky.
    part = (c.coverage > 0) & (c.coverage < 1)
    assert part.sum() > 2 * v.width
    img = c.image()
    k = np.unravel_index(np.argmax(np.where(part, c.coverage, 0) * (c.coverage < 0.9)), part.shape)
    cov = float(c.coverage[k])
    assert np.allclose(img[k], cov * c.colour[k] + (1 - cov) * np.asarray(SKY), atol=1e-6)
    assert np.all(img[c.coverage == 0] == np.float32(SKY))


def test_the_truth_of_a_flat_mesh_is_its_footprint_reference(camo):
    # On a plane there is no curvature within a pixel: the sub-rays' mean is the footprint's
    # (up to the parallelogram against the exact projective preimage, and the sub-grid
    # against jittered strata: measured 56.0 dB on the covered pixels; 56.4 on the sphere, whose
    # curvature shows on its few edge-on pixels only).
    m = builtin_mesh("plane")
    v = MeshView(m, place_camera(m, 1.0, pitch=50.0), 64, 64, 2.0, "uv")
    t = mesh_truth(camo, v, 256, "cpu")
    f = render(camo, v, "footprint", spp=256, backend="cpu")
    inside = t.coverage == 1
    assert inside.mean() > 0.2
    assert psnr(srgb8(t.colour[inside]), srgb8(f[inside])) >= 50.0


def test_the_plane_keeps_its_reference(camo):
    # No mesh: reference and footprint are the one texture-space reference.
    v = PerspectiveView(CAMERAS["oblique"], 32, 24, 1.0)
    a, b = (render(camo, v, mode, spp=16, backend="cpu") for mode in ("reference", "footprint"))
    assert np.array_equal(a, b)


def test_a_mesh_truth_takes_a_square_spp(camo, tmp_path, capsys):
    v = _view("sphere", "uv", 1.0, 16)
    with pytest.raises(MicropatternsError, match="not a square"):
        render(camo, v, "reference", spp=50, backend="cpu")
    out = tmp_path / "m.png"
    args = ["render", "--preset", "camo", "--preset-size", "32", "--size", "16x16", "-q", "--mesh", "sphere",
            "--filter", "reference", "--spp", "50", "-o", str(out)]
    assert cli.main(args) == 2
    err = capsys.readouterr().err.strip()
    assert "not a square" in err and "--spp" in err and len(err.splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()


@pytest.fixture(scope="module")
def truths(camo128):
    """The 128 px views of the acceptance and their 16 x 16 sub-ray truths (GPU), each
    computed once for the tests below."""
    done = {}

    def get(name, mapping, coverage):
        key = (name, mapping, coverage)
        if key not in done:
            v = _view(name, mapping, coverage, 128)
            done[key] = v, mesh_truth(camo128, v, 256, "gpu")
        return done[key]
    return get


@pytest.mark.parametrize("name, mapping", [("sphere", "uv"), ("rock", "triplanar")])
def test_filtered_beats_naive_against_the_truth(camo128, truths, name, mapping):
    ratios = []
    for coverage in COVERAGES:
        v, t = truths(name, mapping, coverage)
        valid = v.lookups().valid
        err = {m: rmse_srgb(render(camo128, v, m)[valid], t.colour[valid]) for m in ("naive", "ours")}
        ratios.append(err["ours"] / err["naive"])
    # Measured: sphere uv 0.37, 0.28, 0.32; rock triplanar 0.27, 0.31, 0.35 (against the
    # texture-space reference, test_mesh_render: 0.19, 0.24, 0.28; 0.25, 0.30, 0.35).
    assert max(ratios) <= 0.5, ratios


# Measured (edge-on / head-on against the truth): the UV sphere 8.5x, 4.0x, 2.1x at coverage 1,
# 1/4, 1/16 (3.2x, 1.7x, 0.9x against the texture-space reference); the triplanar rock 1.6x,
# 1.0x, 0.6x (0.9x, 0.6x, 0.5x). The sphere's head-on error is the same against both (0.19,
# 0.70, 2.2 of 255); its edge-on error doubles or more (0.60 -> 1.62, 1.21 -> 2.78, 1.93 ->
# 4.61): what the truth adds there is the surface's curvature within the pixel, which no single
# footprint per lookup sees (scripts/silhouette_study.py: an oracle footprint with the true
# sub-rays' uv covariance still gets 5.6x). That is geometric aliasing, MSAA's or TAA's job, not
# a texture filter's. strict: the test says so when that changes.
_GEOMETRIC = pytest.mark.xfail(strict=True, reason="the sphere's edge-on pixels see its curvature within the pixel: "
                               "geometric aliasing, beyond one footprint per lookup (measured 8.5x, 4.0x, 2.1x)")


@pytest.mark.parametrize("name, mapping, coverage", [
    pytest.param("sphere", "uv", 1.0, marks=_GEOMETRIC), pytest.param("sphere", "uv", 0.25, marks=_GEOMETRIC),
    pytest.param("sphere", "uv", 0.0625, marks=_GEOMETRIC),
    ("rock", "triplanar", 1.0), ("rock", "triplanar", 0.25), ("rock", "triplanar", 0.0625)])
def test_faces_seen_edge_on_against_the_truth(camo128, truths, name, mapping, coverage):
    v, t = truths(name, mapping, coverage)
    err = np.sqrt(np.mean((srgb8(render(camo128, v, "ours")).astype(np.float64)
                           - srgb8(t.colour).astype(np.float64)) ** 2, axis=-1))
    f, valid = v.facing(), v.lookups().valid
    edge, head = err[valid & (f < 0.3)].mean(), err[valid & (f > 0.8)].mean()
    assert edge <= 2.0 * head, (edge, head)
