"""shaders/slopes.glsl (and a bake's GLSL include of it) against its Python twins (core.slopes, shading.ggx), rendered with moderngl:
the filtered slopes, the normal and the GGX mappings agree footprint for footprint, and the
twins' functions are mirrored one for one (the drift check)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from micropatterns.core.settings import REALTIME
from micropatterns.export.bake import bake_arrays
from micropatterns.export.include import include_source
from micropatterns.gl.context import build_program
from micropatterns.gl.glsl import SHADER_DIR, shader_source
from micropatterns.gl.pattern import GPUPattern
from micropatterns.gl.slopes import GPUSlopes
from micropatterns.gl.uniforms import set_uniforms
from micropatterns.presets import load_preset
from micropatterns.shading import ggx

W, H = 32, 16
BASE = 0.35

_FRAG = """
uniform sampler2D mp_test_in0;   // uv, dx
uniform sampler2D mp_test_in1;   // dy, 0, 0
layout(location = 0) out vec4 o0;
layout(location = 1) out vec4 o1;
layout(location = 2) out vec4 o2;
layout(location = 3) out vec4 o3;
void main()
{
    ivec2 p = ivec2(gl_FragCoord.xy);
    vec4 a = texelFetch(mp_test_in0, p, 0);
    vec2 dy = texelFetch(mp_test_in1, p, 0).xy;
    vec2 mean;
    vec3 cov;
    mp_filtered_slopes(a.xy, a.zw, dy, mean, cov);
    vec4 an = mp_ggx_anisotropic(cov, mp_test_base);
    o0 = vec4(mean, cov.xy);
    o1 = vec4(cov.z, mp_filtered_roughness(a.xy, a.zw, dy, mp_test_base), mp_ggx_isotropic(cov, mp_test_base), 0.0);
    o2 = vec4(mp_filtered_normal(a.xy, a.zw, dy), 0.0);
    o3 = an;
}
"""


def _footprints(rng, n):
    uv = rng.uniform(-3.0, 3.0, (n, 2))
    # From sub-texel to a quarter period, anisotropic and rotated.
    size = 10.0 ** rng.uniform(-3.0, -0.6, n)
    ang = rng.uniform(0, np.pi, n)
    ratio = rng.uniform(1.0, 6.0, n)
    dx = np.stack([np.cos(ang), np.sin(ang)], -1) * size[:, None] * ratio[:, None]
    dy = np.stack([-np.sin(ang), np.cos(ang)], -1) * size[:, None]
    return uv, dx, dy


def _program(ctx, pattern, source):
    """The test stage on the library (``slopes.glsl``) or on a bake's flattened GLSL include."""
    head = "uniform float mp_test_base;\n"
    if source == "library":
        return build_program(ctx, fragment_source='#include "slopes.glsl"\n' + head + _FRAG, name="test_slopes.frag")
    inc = include_source(bake_arrays(pattern)[0], "glsl")
    return ctx.program(vertex_shader=shader_source("quad.vert"), fragment_shader="#version 330 core\n" + inc + head + _FRAG)


@pytest.mark.parametrize("preset,source", [("shiny-stone", "library"), ("shiny-bark", "library"),
                                           ("shiny-stone", "include")])
def test_slopes_glsl_matches_python(ctx, preset, source):
    pattern = load_preset(preset, 64, 3, estimator=REALTIME)
    gpu, gs = GPUPattern(pattern, ctx), GPUSlopes(pattern.slopes, ctx)
    uv, dx, dy = _footprints(np.random.default_rng(5), W * H)
    prog = _program(ctx, pattern, source)
    ins = [ctx.texture((W, H), 4, np.concatenate(p, -1).astype("f4").tobytes(), dtype="f4")
           for p in ((uv, dx), (dy, np.zeros_like(dy)))]
    outs = [ctx.texture((W, H), 4, dtype="f4") for _ in range(4)]
    fbo = ctx.framebuffer(color_attachments=outs)
    fbo.use()
    gpu.bind(prog)
    gs.bind(prog)
    ins[0].use(5)
    ins[1].use(6)
    s = pattern.estimator
    set_uniforms(prog, {"mp_test_in0": 5, "mp_test_in1": 6, "mp_test_base": BASE, "mp_probes": s.probes,
                        "mp_max_aniso": s.max_aniso, "mp_split": s.split})
    ctx.vertex_array(prog, []).render(vertices=3)
    got = [np.frombuffer(o.read(), "f4").reshape(-1, 4).astype(np.float64) for o in outs]

    mean, cov = pattern.slopes.moments(uv, dx, dy, estimator=s)
    c = ggx.pack(cov)
    scale = float(np.sqrt(np.max(c[:, :2])))
    assert np.abs(got[0][:, :2] - mean).max() < 2e-4 * max(scale, 1.0)
    assert np.abs(got[0][:, 2:4] - c[:, :2]).max() < 1e-3 * scale ** 2
    assert np.abs(got[1][:, 0] - c[:, 2]).max() < 1e-3 * scale ** 2
    # The mappings of the GPU's own moments: the functions themselves, to float32 rounding.
    gc = np.concatenate([got[0][:, 2:4], got[1][:, :1]], -1)
    np.testing.assert_allclose(got[1][:, 2], ggx.ggx_isotropic(gc, BASE), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(got[1][:, 1], ggx.engine_roughness(ggx.ggx_isotropic(gc, BASE)), rtol=1e-4, atol=1e-5)
    np.testing.assert_allclose(got[2][:, :3], ggx.mean_normal(got[0][:, :2]), atol=1e-5)
    an = ggx.ggx_anisotropic(gc, BASE)
    np.testing.assert_allclose(got[3][:, :2], an[:, :2], rtol=1e-4, atol=1e-5)
    # The axis (cos, sin) is defined up to sign where the lobe is nearly round.
    dot = np.abs(np.sum(got[3][:, 2:] * an[:, 2:], -1))
    round_ = (an[:, 0] - an[:, 1]) < 1e-3 * an[:, 0]
    assert np.all(dot[~round_] > 1 - 1e-4)
    # The footprints span both ends: near-texel ones (little covariance) and wide ones.
    assert c[:, 0].min() < 0.1 * c[:, 0].max()
    for t in (*ins, *outs):
        t.release()
    fbo.release()
    prog.release()
    gs.release()


def _functions(text: str, pattern: str) -> set[str]:
    return set(re.findall(pattern, text, re.M))


def test_twins_mirror_each_other():
    """Every function of slopes.glsl's GGX part names the Python twin it mirrors, and every public
    function of shading.ggx's mapping has its GLSL twin."""
    src = (SHADER_DIR / "slopes.glsl").read_text()
    mirrors = dict(re.findall(r"^// (mp_\w+) — mirrors ggx\.(\w+)", src, re.M))
    twins = {"slope_lobe", "ggx_anisotropic", "ggx_isotropic", "engine_roughness", "three_anisotropy", "mean_normal"}
    assert set(mirrors.values()) == twins
    for fn, py in mirrors.items():
        assert fn == "mp_" + py, (fn, py)
        assert hasattr(ggx, py)
        assert re.search(rf"^\w+ {fn}\(", src, re.M), fn


def test_gpu_shades_a_slope_pair_like_the_cpu(ctx):
    """render --shading specular of a shiny pattern: the slope pair's own pattern on both
    backends (slope units: amplitude 1)."""
    from micropatterns.core.colormap import builtin
    from micropatterns.render.shading import render_shading
    from micropatterns.scene import make_view
    from micropatterns.shading.lean import Lighting

    shaded = load_preset("shiny-stone", 64).slope_pattern(builtin("stripes"))
    assert shaded.slope_units and not shaded.field.gaussianized
    view, light = make_view("grazing", 40, 40), Lighting(amplitude=1.0)
    gpu = render_shading(shaded, view, "lean", light, "gpu")
    cpu = render_shading(shaded, view, "lean", light, "cpu")
    assert np.abs(gpu - cpu).max() < 1e-4 * max(1.0, float(cpu.max()))
