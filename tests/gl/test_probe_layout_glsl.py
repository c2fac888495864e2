"""mp_probe_layout (estimate.glsl) and its Python twin, estimate.probe_layout, lay out the same
probes on random footprints: square, long, and sheared past SHEAR_EDGE_RATIO (the silhouette of
a curved mesh, which no plane view of the GPU-vs-CPU tests has), float32 GPU against float64."""

from __future__ import annotations

import numpy as np
import pytest

from micropatterns.core.estimate import SHEAR_EDGE_RATIO, SHEARED_PROBES, probe_layout
from micropatterns.core.settings import EstimatorSettings
from micropatterns.gl import context as gl_context
from micropatterns.gl.glsl import ESTIMATOR_CONSTANTS, LIBRARY_DEFINES

SIDE = 64
_PROGRAM = """
#define MP_K 2
#include "estimate.glsl"
uniform sampler2D mp_in;
uniform int mp_test_probes;
uniform int mp_test_max_aniso;
uniform int mp_test_split;
out vec4 mp_out;
void main()
{
    vec4 e = texelFetch(mp_in, ivec2(gl_FragCoord.xy), 0);
    MpProbes P = mp_probe_layout(e.xy, e.zw, float(%d), mp_test_probes, mp_test_max_aniso, mp_test_split);
    mp_out = vec4(float(P.ns), float(P.nt), P.lod, 0.0);
}
""" % SIDE


def _footprints(n: int = 4096):
    """dx, dy ``(n, 2)`` float32 in example periods: 0.3-40 texels, aspect 1-20, the angle
    between the edges 8-90°; none within 1e-3 of the shear threshold, where float32 and
    float64 may round to different sides."""
    rng = np.random.default_rng(11)
    size = 10.0 ** rng.uniform(-0.5, 1.6, n)
    aspect = 10.0 ** rng.uniform(0.0, 1.3, n)
    angle = rng.uniform(0.0, np.pi, n)
    between = np.where(rng.random(n) < 0.5, np.pi / 2, rng.uniform(np.radians(8), np.pi / 2, n))
    dx = np.stack([np.cos(angle), np.sin(angle)], -1) * (size * aspect)[:, None]
    dy = np.stack([np.cos(angle + between), np.sin(angle + between)], -1) * size[:, None]
    dx, dy = (dx / SIDE).astype(np.float32), (dy / SIDE).astype(np.float32)
    shear = 1.0 / np.sin(between)
    keep = np.abs(shear / SHEAR_EDGE_RATIO - 1.0) > 1e-3
    return dx[keep], dy[keep], shear[keep]


def _gpu(ctx, dx, dy, s: EstimatorSettings):
    w = 64
    n = len(dx) // w * w
    data = np.concatenate([dx[:n], dy[:n]], -1).reshape(-1, w, 4)
    prog = gl_context.build_program(ctx, fragment_source=_PROGRAM, name="layout_check.frag")
    tex = ctx.texture((w, data.shape[0]), 4, np.ascontiguousarray(data).tobytes(), dtype="f4")
    out = ctx.texture((w, data.shape[0]), 4, dtype="f4")
    fbo = ctx.framebuffer(color_attachments=[out])
    vao = ctx.vertex_array(prog, [])
    try:
        tex.use(0)
        for name, value in (("mp_in", 0), ("mp_test_probes", s.probes), ("mp_test_max_aniso", s.max_aniso),
                            ("mp_test_split", s.split)):
            prog[name].value = value
        fbo.use()
        ctx.viewport = (0, 0, w, data.shape[0])
        vao.render(vertices=3)
        return np.frombuffer(fbo.read(components=4, dtype="f4"), np.float32).reshape(-1, 4)[:, :3], n
    finally:
        for o in (vao, fbo, out, tex, prog):
            o.release()


@pytest.mark.parametrize("settings", [EstimatorSettings(probes=1, max_aniso=4, split=2),
                                      EstimatorSettings(probes=1, max_aniso=16, split=1),
                                      EstimatorSettings(probes=0, max_aniso=4)])
def test_the_glsl_layout_is_the_python_one(ctx, settings):
    dx, dy, shear = _footprints()
    gpu, n = _gpu(ctx, dx, dy, settings)
    ns, nt, lod = probe_layout(dx[:n].astype(np.float64), dy[:n].astype(np.float64), SIDE, settings)
    assert np.array_equal(gpu[:, 0], ns) and np.array_equal(gpu[:, 1], nt)
    assert np.abs(gpu[:, 2] - lod).max() < 1e-4
    if settings.probes == 1:
        # The sheared footprints are there, and each has at least SHEARED_PROBES per side of a cell.
        sheared = shear[:n] > SHEAR_EDGE_RATIO
        assert 0.2 < sheared.mean() < 0.8
        assert np.all(np.minimum(ns, nt)[sheared] >= SHEARED_PROBES)


def test_the_shear_defines_come_from_the_one_table():
    assert ESTIMATOR_CONSTANTS["shear_edge_ratio"] == ("MP_SHEAR_EDGE_RATIO", SHEAR_EDGE_RATIO)
    assert ESTIMATOR_CONSTANTS["sheared_probes"] == ("MP_SHEARED_PROBES", SHEARED_PROBES)
    assert LIBRARY_DEFINES["MP_SHEAR_EDGE_RATIO"] == SHEAR_EDGE_RATIO
    assert LIBRARY_DEFINES["MP_SHEARED_PROBES"] == SHEARED_PROBES
