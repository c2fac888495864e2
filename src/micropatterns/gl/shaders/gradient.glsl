// gradient.glsl — the gradient floor of the real-time estimator. Mirrors
// micropatterns/core/gradient.py (cell_covariance, floor_covariance, quad_derivatives).
//
// G = (gx gxᵀ / ns² + gy gyᵀ / nt²) / 12 is the covariance of a linear field over one probe's
// cell of an ns × nt grid, gx and gy the change of the noise one pixel right and one pixel up
// or down: this stage's dFdx / dFdy of the first probe's mean, which cost no fetch. Each
// probe's variance becomes max(V, G_ii) and its covariance cov + G_12, clamped to
// ±sqrt(var1 var2).

#include "estimate.glsl"

// mp_cell_covariance — mirrors gradient.cell_covariance for one footprint: G as an MpGauss
// (mean unused, var = the diagonal, cov = the cross term).
MpGauss mp_cell_covariance(vec2 gx, vec2 gy, int ns, int nt)
{
    vec2 ax = gx / float(ns);
    vec2 ay = gy / float(nt);
    MpGauss g;
    g.mean = vec2(0.0);
    g.var = (ax * ax + ay * ay) / 12.0;
    g.cov = (ax.x * ax.y + ay.x * ay.y) / 12.0;
    return g;
}

// mp_floor_gauss — mirrors gradient.floor_covariance for one probe.
MpGauss mp_floor_gauss(MpGauss probe, MpGauss g)
{
    MpGauss p = probe;   // a local, not the parameter: see mp_pcg2d (hash.glsl)
    p.var = max(p.var, g.var);
    float bound = sqrt(p.var.x * p.var.y);
    p.cov = clamp(p.cov + g.cov, -bound, bound);
    return p;
}

#ifndef MP_NO_DERIVATIVES   // dFdx/dFdy exist in fragment shaders only (library.glsl)
// mp_quad_derivatives — mirrors gradient.quad_derivatives: dFdx / dFdy of the first probe's
// mean, 0 along an axis where this pixel has no footprint (`grid` < 0: sky, outside the
// viewport) or its quad partner another probe grid or none. `grid` is the pixel's (ns, nt).
// Reach it in uniform control flow: every pixel of the quad must execute it.
void mp_quad_derivatives(vec2 mean, vec2 grid, out vec2 gx, out vec2 gy)
{
    gx = dFdx(mean);
    gy = dFdy(mean);
    if (grid.x < 0.0 || any(notEqual(dFdx(grid), vec2(0.0)))) gx = vec2(0.0);
    if (grid.x < 0.0 || any(notEqual(dFdy(grid), vec2(0.0)))) gy = vec2(0.0);
}
#endif
