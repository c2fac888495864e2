"""mapping.glsl and its Python twin, micropatterns.core.mapping, agree: the same random and
edge cases (a plane seen edge-on, one behind the eye, a degenerate quad, axis normals whose
other projections are skipped) through both, float32 GPU against float64 numpy."""

from __future__ import annotations

import numpy as np
import pytest

from micropatterns.core import mapping
from micropatterns.gl import context as gl_context
from micropatterns.gl.glsl import LIBRARY_DEFINES, MAPPING_CONSTANTS

# One case per column; rows 0-5 hold eye, d, ddx, ddy, n, p and row 6 (ux, uy): the inputs.
# The program writes row r of its output from the functions (see OUTPUTS).
_PROGRAM = """
#include "mapping.glsl"
uniform sampler2D mp_in;
out vec4 mp_out;
vec3 arg(int i, int r) { return texelFetch(mp_in, ivec2(i, r), 0).xyz; }
void main()
{
    int i = int(gl_FragCoord.x);
    int row = int(gl_FragCoord.y);
    vec3 eye = arg(i, 0), d = arg(i, 1), ddx = arg(i, 2), ddy = arg(i, 3), n = arg(i, 4), p = arg(i, 5);
    vec4 uvs = texelFetch(mp_in, ivec2(i, 6), 0);
    vec3 hit, dpx, dpy;
    bool ok = mp_ray_plane(eye, d, ddx, ddy, n, p, hit, dpx, dpy);
    if (row == 0) mp_out = vec4(hit, ok ? 1.0 : 0.0);
    else if (row == 1) mp_out = vec4(dpx, 0.0);
    else if (row == 2) mp_out = vec4(dpy, 0.0);
    else if (row == 3) mp_out = vec4(mp_uv_delta(p, ddx, ddy, uvs.xy, uvs.zw), mp_triplanar_project(p, 0));
    else if (row == 4) mp_out = vec4(mp_triplanar_project(p, 1), mp_triplanar_project(p, 2));
    else mp_out = vec4(mp_triplanar_weights(n), 0.0);
}
"""
ROWS = 6


def _cases(n: int = 256):
    rng = np.random.default_rng(7)
    args = rng.normal(size=(7, n, 4))
    args[1, :, :3] += (0.0, 0.0, -2.0)          # most rays look down at the planes
    # Edge cases: a plane seen edge-on, one behind the eye, a degenerate quad (ddy = 2 ddx),
    # axis normals (two projections skipped), a normal in a blend zone.
    eye, d, n = args[0, :, :3], args[1, :, :3], args[4, :, :3]
    n[0] = np.cross(d[0], (0.3, 0.1, 0.9))
    args[5, 1, :3] = eye[1] - 2.0 * d[1]
    args[3, 2, :3] = 2.0 * args[2, 2, :3]
    n[3], n[4], n[5] = (0.0, 0.0, 2.0), (-0.3, 0.0, 0.0), (0.5, -0.5, 0.1)
    return args.astype(np.float32)


def _gpu(ctx, args):
    n = args.shape[1]
    prog = gl_context.build_program(ctx, fragment_source=_PROGRAM, name="mapping_check.frag")
    tex = ctx.texture((n, 7), 4, np.ascontiguousarray(args).tobytes(), dtype="f4")
    out = ctx.texture((n, ROWS), 4, dtype="f4")
    fbo = ctx.framebuffer(color_attachments=[out])
    vao = ctx.vertex_array(prog, [])
    try:
        tex.use(0)
        prog["mp_in"].value = 0
        fbo.use()
        ctx.viewport = (0, 0, n, ROWS)
        vao.render(vertices=3)
        return np.frombuffer(fbo.read(components=4, dtype="f4"), np.float32).reshape(ROWS, n, 4).astype(np.float64)
    finally:
        for o in (vao, fbo, out, tex, prog):
            o.release()


def _cpu(args):
    a = args.astype(np.float64)
    eye, d, ddx, ddy, n, p = (a[r, :, :3] for r in range(6))
    ok, hit, dpx, dpy = mapping.ray_plane(eye, d, ddx, ddy, n, p)
    uv = mapping.uv_delta(p, ddx, ddy, a[6, :, :2], a[6, :, 2:])
    proj = [mapping.triplanar_project(p, k) for k in range(3)]
    zero = np.zeros(len(ok))[:, None]
    return np.stack([np.concatenate([hit, ok[:, None]], 1), np.concatenate([dpx, zero], 1),
                     np.concatenate([dpy, zero], 1), np.concatenate([uv, proj[0]], 1),
                     np.concatenate([proj[1], proj[2]], 1),
                     np.concatenate([mapping.triplanar_weights(n), zero], 1)])


def test_the_python_twin_agrees_with_the_glsl(ctx):
    args = _cases()
    gpu, cpu = _gpu(ctx, args), _cpu(args)
    assert np.array_equal(gpu[0, :, 3], cpu[0, :, 3]), "mp_ray_plane and ray_plane disagree on which rays hit"
    assert cpu[0, :3, 3].tolist() == [0.0, 0.0, 1.0]     # edge-on and behind-the-eye planes: no hit
    assert not cpu[3, 2, :2].any()                      # the degenerate quad: no uv change
    assert np.count_nonzero(cpu[5, 3, :3]) == 1 and np.count_nonzero(cpu[5, 4, :3]) == 1
    assert np.allclose(cpu[5, 5, :3], (0.5, 0.5, 0.0))   # a blend of two projections, the third skipped
    # float32 against float64: relative to each quantity's own magnitude over the cases
    ok = cpu[0, :, 3] > 0
    for r in range(ROWS):
        g, c = gpu[r][ok], cpu[r][ok]
        scale = np.abs(c).max(axis=0) + 1e-12
        rel = np.abs(g - c) / scale
        # uv_delta solves a 2x2 system: float32 loses more on ill-conditioned quads
        tol = 5e-3 if r == 3 else 2e-4
        assert np.percentile(rel, 99) < tol and rel.max() < 20 * tol, (r, rel.max())
    assert np.allclose(gpu[5, :, :3].sum(axis=1), 1.0, atol=1e-5)


def test_the_defines_come_from_the_one_table():
    assert {d: v for d, v in MAPPING_CONSTANTS.values()} == {
        "MP_RAY_EDGE_ON": mapping.RAY_EDGE_ON, "MP_TRIPLANAR_SHARPNESS": mapping.TRIPLANAR_SHARPNESS,
        "MP_TRIPLANAR_SKIP": mapping.TRIPLANAR_SKIP}
    assert all(LIBRARY_DEFINES[d] == v for d, v in MAPPING_CONSTANTS.values())


@pytest.mark.parametrize("normal", [(1.0, 0.0, 0.0), (0.6, 0.8, 0.0), (0.5, 0.5, 0.7071)])
def test_triplanar_weights_are_continuous_where_a_lookup_is_skipped(normal):
    # Sweep the normal across the point where a weight reaches the threshold: no jump.
    t = np.linspace(0.0, 1.0, 2001)[:, None]
    n = (1 - t) * np.asarray(normal) + t * np.array([0.0, 0.0, 1.0])
    w = mapping.triplanar_weights(n)
    assert np.allclose(w.sum(axis=1), 1.0)
    assert np.abs(np.diff(w, axis=0)).max() < 0.01
    assert (w == 0).any()      # some lookups are skipped along the way
