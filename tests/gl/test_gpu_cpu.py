"""GPU ≡ CPU: the GLSL library against the numpy reference path, function for function and
end to end, on llvmpipe (or any GL 3.3 driver). Never skipped: without an EGL context the
tests fail with the fix.

(a) function for function on SweepView footprints (exact footprints on both sides):
    unfiltered / naive / filtered colours and the estimated moments;
(b) end to end on perspective views: PSNR ≥ 40 dB on 8-bit sRGB;
(c) the GPU reference agrees with the CPU reference within Monte-Carlo noise;
(d) the PCG2D hash, tile offsets and triangle grid are bit-exact (or float-exact).
"""

from __future__ import annotations

import numpy as np
import pytest

import micropatterns as mp
from micropatterns.core import noise, noise as core_noise
from micropatterns.core.conventions import SKY
from micropatterns.core.metrics import psnr_srgb8
from micropatterns.errors import MicropatternsError
from micropatterns.gl import (
    context as gl_context,
    pattern as gl_pattern,
    renderer as gl_renderer,
    uniforms as gl_uniforms,
)
from micropatterns.render.dispatch import render, render_cpu
from micropatterns.scene import SweepView, make_view


@pytest.fixture(scope="module")
def patterns():
    return {"camo": mp.load_preset("camo", 128), "green": mp.load_preset("green", 64)}


@pytest.fixture(scope="module")
def exact(ctx, patterns):
    """f4 moments and f4 table: the closest mirror of the CPU's float32 data."""
    return {k: gl_renderer.GPURenderer(gl_pattern.GPUPattern(p, ctx, moment_dtype="f4", table_dtype="f4"))
            for k, p in patterns.items()}


@pytest.fixture(scope="module")
def default(ctx, patterns):
    return {k: gl_renderer.GPURenderer(gl_pattern.GPUPattern(p, ctx)) for k, p in patterns.items()}


def rmse(a, b) -> float:
    return float(np.sqrt(np.mean((np.asarray(a, np.float64) - b) ** 2)))


# ----------------------------------------------------------------------------- (a)

#: The real-time estimator (settings.REALTIME's kind of setting, spelled out so that a
#: change of the default does not change what these tests cover).
REALTIME = {"probes": 1, "max_aniso": 4, "split": 2, "gradient": True}

SWEEP = (0.5, 1.0, 3.0, 8.0, 24.0)


@pytest.mark.parametrize("name", ["camo", "green"])
def test_functions_match_on_sweep(exact, patterns, name):
    pat, r = patterns[name], exact[name]
    side = pat.field.side
    for f in SWEEP:
        view = SweepView(f, 12, 10, side)
        uv, dx, dy, _ = view.footprints()
        cases = [
            ("unfiltered", {}, lambda: pat.sample(uv)),
            ("naive", {"probes": 1}, lambda: pat.naive(uv, dx, dy, probes=1)),
            ("naive", {"probes": 0}, lambda: pat.naive(uv, dx, dy, probes=0)),
            ("filtered", {"probes": 1}, lambda: pat.filtered(uv, dx, dy, probes=1)),
            ("filtered", {"probes": 2}, lambda: pat.filtered(uv, dx, dy, probes=2)),
            ("filtered", {"probes": 0}, lambda: pat.filtered(uv, dx, dy, probes=0)),
            ("filtered", {"probes": 2, "mixture": False},
             lambda: pat.filtered(uv, dx, dy, probes=2, mixture=False)),
            # the full-covariance colour filter (shaders/correlated.glsl)
            ("filtered", {"probes": 2, "colour_filter": "correlated"},
             lambda: pat.filtered(uv, dx, dy, probes=2, colour_filter="correlated")),
            ("filtered", {"probes": 1, "mixture": False, "colour_filter": "correlated"},
             lambda: pat.filtered(uv, dx, dy, probes=1, mixture=False, colour_filter="correlated")),
            # the real-time estimator: finer probes of wide cells, the gradient floor with the
            # derivatives the GPU takes on this pixel grid (core/gradient.py)
            ("naive", {"probes": 1, "split": 2}, lambda: pat.naive(uv, dx, dy, probes=1, split=2)),
            ("filtered", REALTIME, lambda: pat.filtered(uv, dx, dy, **REALTIME, derivatives="image")),
            ("filtered", dict(REALTIME, colour_filter="correlated"),
             lambda: pat.filtered(uv, dx, dy, **REALTIME, colour_filter="correlated", derivatives="image")),
        ]
        for mode, kw, cpu in cases:
            g = r.render(view, mode, **kw)
            assert g.shape == (10, 12, 3) and g.dtype == np.float32
            err = np.abs(g - cpu()).max()
            assert err < 2e-4, f"{name} footprint {f} {mode} {kw}: max |GPU − CPU| = {err:.2e}"


@pytest.mark.parametrize("size", [(40, 24), (37, 23)])
@pytest.mark.parametrize("camera", ["oblique", "grazing"])
def test_gradient_floor_matches_on_perspective_views(exact, patterns, camera, size):
    """The gradient floor's quad derivatives on the GPU ≡ gradient.quad_derivatives on the CPU,
    with sky pixels, grid changes between neighbours and odd sizes (helper pixels past the
    edge): the same image to float32 rounding, and not the image without the floor."""
    pat, r = patterns["camo"], exact["camo"]
    view = make_view(camera, *size, side=pat.field.side)
    valid = view.footprints()[3]
    g = r.render(view, "filtered", **REALTIME)
    c = render_cpu(pat, view, "filtered", **REALTIME)
    assert np.abs(g - c).max() < 2e-4
    plain = render_cpu(pat, view, "filtered", probes=1, max_aniso=4, split=2)
    assert np.abs(c[valid] - plain[valid]).max() > 1e-3


@pytest.mark.parametrize("name", ["camo", "green"])
def test_moments_match(exact, patterns, name):
    """The debug path (MP_MODE 4/5): mp_footprint_estimate ≡ NoiseField.moments."""
    pat, r = patterns[name], exact[name]
    k = pat.field.k
    for view in (SweepView(6.0, 8, 8, pat.field.side), make_view("oblique", 40, 24)):
        uv, dx, dy, valid = view.footprints()
        for probes in (1, 2, 0):
            mean, var, cov = r.moments(view, r.settings(probes=probes), covariance=True)
            cm, cc = pat.field.moments(uv[valid], dx[valid], dy[valid], probes=probes)
            scale = pat.field.std
            assert np.abs(mean[valid] - cm).max() < 1e-4 * scale.max()
            cvar = np.diagonal(cc, axis1=-2, axis2=-1)
            assert np.abs(var[valid] - cvar).max() < 1e-4 * (scale.max() ** 2)
            if k == 2:
                assert cov is not None
                assert np.abs(cov[valid] - cc[:, 0, 1]).max() < 1e-4 * (scale.max() ** 2)
            else:
                assert cov is None


def test_raw_form_matches(ctx):
    pat = mp.load_preset("camo", 64, form="raw")
    r = gl_renderer.GPURenderer(gl_pattern.GPUPattern(pat, ctx, table_dtype="f4"))
    view = SweepView(5.0, 10, 8, 64)
    uv, dx, dy, _ = view.footprints()
    err = np.abs(r.render(view, "filtered", probes=2) - pat.filtered(uv, dx, dy, probes=2)).max()
    assert err < 2e-4


# ----------------------------------------------------------------------------- (b)

END_TO_END = [("unfiltered", {}), ("naive", {"probes": 1}), ("filtered", {"probes": 1}),
              ("filtered", {"probes": 2}), ("filtered", {"probes": 0}),
              ("filtered", {"probes": 2, "mixture": False}),
              ("filtered", {"probes": 2, "colour_filter": "correlated"}),
              ("filtered", REALTIME)]


@pytest.mark.parametrize("name", ["camo", "green"])
@pytest.mark.parametrize("camera", ["oblique", "grazing"])
def test_end_to_end_psnr(default, patterns, name, camera):
    pat, r = patterns[name], default[name]
    view = make_view(camera, 96, 64)
    _, _, _, valid = view.footprints()
    assert 0 < valid.sum() < valid.size or camera == "oblique"
    for mode, kw in END_TO_END:
        g = r.render(view, mode, **kw)
        c = render_cpu(pat, view, mode, **kw)
        assert g.shape == c.shape == (64, 96, 3)
        p = psnr_srgb8(g, c)
        assert p >= 40.0, f"{name} {camera} {mode} {kw}: PSNR {p:.1f} dB"
        # Sky pixels are the one SKY constant on both backends.
        assert np.allclose(g[~valid], SKY.astype(np.float32)) and np.allclose(c[~valid], SKY)


def test_render_dispatch_and_es300(ctx, patterns):
    pat = patterns["green"]
    view = make_view("oblique", 32, 24)
    g = render(pat, view, "ours", probes=1)
    c = render(pat, view, "filtered", backend="cpu", probes=1)
    assert psnr_srgb8(g, c) >= 40.0
    es = gl_renderer.GPURenderer(gl_pattern.GPUPattern(pat, ctx), target="es300")
    assert np.abs(es.render(view, "filtered", probes=1) - g).max() < 1e-5
    with pytest.raises(MicropatternsError):
        render(pat, view, "bogus")
    with pytest.raises(MicropatternsError):
        render(pat, view, "filtered", backend="vulkan")


def test_screen_derivatives_option(default, patterns):
    """dFdx/dFdy of uv (MP_SCREEN_DERIVATIVES) gives nearly the analytic footprints."""
    r = default["green"]
    view = make_view("oblique", 64, 48)
    a = r.render(view, "filtered", probes=1)
    b = r.render(view, "filtered", probes=1, screen_derivatives=True)
    assert psnr_srgb8(a, b) >= 30.0


# ----------------------------------------------------------------------------- (c)

def test_reference_within_monte_carlo(exact, patterns):
    pat, r = patterns["camo"], exact["camo"]
    view = make_view("oblique", 40, 28)
    c0 = render_cpu(pat, view, "reference", spp=256, seed=0)
    c1 = render_cpu(pat, view, "reference", spp=256, seed=1)
    g0 = r.render(view, "reference", spp=256, seed=0)
    g1 = r.render(view, "reference", spp=256, seed=1)
    noise_cc = rmse(c0, c1)
    assert noise_cc > 0
    assert rmse(g0, g1) > 0                          # the seed changes the jitter
    assert 0.5 * noise_cc < rmse(g0, g1) < 2.0 * noise_cc
    assert rmse(g0, c0) < 1.5 * noise_cc
    assert rmse(g1, c1) < 1.5 * noise_cc
    # More samples on the GPU (4 passes of 64 strata → 16 passes) converge to the CPU's mean.
    g_hi = r.render(view, "reference", spp=1024, seed=2)
    assert rmse(g_hi, 0.5 * (c0 + c1)) < rmse(g0, 0.5 * (c0 + c1))
    with pytest.raises(MicropatternsError):
        r.render(view, "reference", spp=4096)


# ----------------------------------------------------------------------------- (d)

HASH_FRAG = """
#include "hash.glsl"
uniform ivec2 base;
uniform uint seed_mix;
out uvec4 o;
void main()
{
    ivec2 v = ivec2(gl_FragCoord.xy) + base;
    o = uvec4(mp_pcg2d(uvec2(v)), floatBitsToUint(mp_tile_offset(v, seed_mix)));
}
"""

GRID_FRAG = """
#include "grid.glsl"
uniform vec2 origin;
uniform float step_uv;
uniform float tile_scale;
out vec4 o;
void main()
{
    vec3 w; ivec2 v0, v1, v2;
    mp_triangle_grid(origin + (gl_FragCoord.xy - 0.5) * step_uv, tile_scale, w, v0, v1, v2);
    o = vec4(w.x, w.y, float(v0.x * 4096 + v0.y), float(v2.x * 4096 + v2.y));
}
"""


def _draw(ctx, prog, size, dtype, uniforms):
    import moderngl

    tex = ctx.texture(size, 4, dtype=dtype)
    fbo = ctx.framebuffer(color_attachments=[tex])
    fbo.use()
    ctx.viewport = (0, 0) + size
    gl_uniforms.set_uniforms(prog, uniforms)
    ctx.vertex_array(prog, []).render(moderngl.TRIANGLES, vertices=3)
    a = np.frombuffer(fbo.read(components=4, dtype=dtype), dtype=np.uint32 if dtype == "u4" else np.float32)
    fbo.release()
    tex.release()
    return a.reshape(size[1], size[0], 4)


@pytest.mark.parametrize("seed", [0, 12345, -1, 2 ** 31 + 7])
def test_hash_bit_exact(ctx, seed):
    prog = gl_context.build_program(ctx, fragment_source=HASH_FRAG, name="test_hash.frag")
    base = (-40, -100000)
    out = _draw(ctx, prog, (64, 32), "u4", {"base": base, "seed_mix": core_noise.seed_mix(seed)})
    y, x = np.mgrid[0:32, 0:64]
    v = np.stack([x + base[0], y + base[1]], -1).astype(np.int64)
    h = noise.pcg2d(v.astype(np.uint32))
    assert np.array_equal(out[..., :2], h)
    off = noise.tile_offsets(v, seed).astype(np.float32)
    assert np.array_equal(out[..., 2:].view(np.float32), off)       # 24-bit values: exact


def test_triangle_grid_matches(ctx):
    prog = gl_context.build_program(ctx, fragment_source=GRID_FRAG, name="test_grid.frag")
    origin, step, ts = (-3.3, 7.1), 0.0137, 1.5
    out = _draw(ctx, prog, (64, 48), "f4", {"origin": origin, "step_uv": step, "tile_scale": ts})
    y, x = np.mgrid[0:48, 0:64]
    uv = np.stack([origin[0] + x * step, origin[1] + y * step], -1)
    w, vert = noise.triangle_grid(uv.astype(np.float32).astype(np.float64), ts)
    ids = vert[..., 0] * 4096 + vert[..., 1]
    same = (out[..., 2] == ids[..., 0]) & (out[..., 3] == ids[..., 2])
    assert same.mean() > 0.99                       # float32 vs float64 only at triangle edges
    assert np.abs(out[..., :2][same] - w[..., :2][same]).max() < 1e-4


def test_a_constant_field_is_its_colour_on_both_paths(ctx):
    """Known answer: a constant field has no gradient and no variance, so the real-time
    estimator returns C(constant) exactly (to the float32 table) on the CPU and the GPU."""
    side = 64
    field = mp.NoiseField(np.full((2, side, side), 0.3), [None, None])
    cmap = mp.Colormap(np.random.default_rng(0).random((16, 16, 3)), ((0.0, 1.0), (0.0, 1.0)), "random")
    pat = mp.Pattern(field, cmap)
    want = cmap.lookup(np.array([0.3, 0.3]))
    view = SweepView(6.0, 10, 8, side)
    uv, dx, dy, _ = view.footprints()
    rt = {"probes": 1, "max_aniso": 4, "split": 2, "gradient": True}
    cpu = pat.filtered(uv, dx, dy, **rt, derivatives="image")
    assert np.abs(cpu - want).max() < 1e-6
    r = gl_renderer.GPURenderer(gl_pattern.GPUPattern(pat, ctx, moment_dtype="f4", table_dtype="f4"))
    assert np.abs(r.render(view, "filtered", **rt) - want).max() < 1e-5
