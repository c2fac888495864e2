// estimate.glsl — statistics of the noise over texels and pixel footprints (METHOD §4).
// Mirrors micropatterns/core/estimate.py function for function.
//
// Defines (from micropatterns.gl.glsl, whose values come from core/estimate.py — one source of truth):
//   MP_AUTO_MIN_PROBES, MP_AUTO_CELL_TEXELS, MP_MAX_PROBES_PER_PIXEL (automatic probes = 0),
//   MP_CAPPED_PROBE_WIDTHS (widest probe of a capped footprint, in footprint widths),
//   MP_SPLIT_CELL_TEXELS, MP_SPLIT_MAX_PROBES (the finer probes of wide cells, split > 1),
//   MP_SHEAR_EDGE_RATIO, MP_SHEARED_PROBES (the probes per side of a sheared footprint's cells),
//   MP_COVARIANCE (1: also estimate the covariance of the two noises; reads mp_covariance).

#include "tiling.glsl"

#if !defined(MP_AUTO_MIN_PROBES) || !defined(MP_AUTO_CELL_TEXELS) || !defined(MP_MAX_PROBES_PER_PIXEL) || !defined(MP_CAPPED_PROBE_WIDTHS)
#error "MP_AUTO_MIN_PROBES, MP_AUTO_CELL_TEXELS, MP_MAX_PROBES_PER_PIXEL and MP_CAPPED_PROBE_WIDTHS must come from the host"
#endif
#if !defined(MP_SPLIT_CELL_TEXELS) || !defined(MP_SPLIT_MAX_PROBES)
#error "MP_SPLIT_CELL_TEXELS and MP_SPLIT_MAX_PROBES must come from the host"
#endif
#if !defined(MP_SHEAR_EDGE_RATIO) || !defined(MP_SHEARED_PROBES)
#error "MP_SHEAR_EDGE_RATIO and MP_SHEARED_PROBES must come from the host"
#endif

uniform float mp_side;         // example side W in texels

// A Gaussian model of the noise over a region: mean, per-channel variance and (MP_K == 2,
// MP_COVARIANCE) covariance, field units.
struct MpGauss {
    vec2 mean;
    vec2 var;
    float cov;
};

// mp_texel_estimate — mirrors estimate.texel_estimate (the paper's supplement, eq. 51, 54, 58).
//   uv  : centre of the texel, example periods.
//   lod : its level (fractional = trilinear blend).
//   returns N̄ = ē + Σ w_i E_i,  σ̄² = Σ w_i² V_i,  cov = Σ w_i² C_i.
MpGauss mp_texel_estimate(vec2 uv, float lod)
{
    MpTiles t = mp_tile_positions(uv);
    vec4 a = mp_fetch_moments(t.p0, lod);
    vec4 b = mp_fetch_moments(t.p1, lod);
    vec4 c = mp_fetch_moments(t.p2, lod);
    vec3 w2 = t.w * t.w;
    MpGauss g;
    g.mean = mp_field_mean + t.w.x * mp_moment_mean(a) + t.w.y * mp_moment_mean(b) + t.w.z * mp_moment_mean(c);
    g.var = w2.x * mp_moment_var(a) + w2.y * mp_moment_var(b) + w2.z * mp_moment_var(c);
#if MP_COVARIANCE && MP_K == 2
    g.cov = w2.x * mp_fetch_cov(t.p0, lod, a) + w2.y * mp_fetch_cov(t.p1, lod, b) + w2.z * mp_fetch_cov(t.p2, lod, c);
#else
    g.cov = 0.0;
#endif
    return g;
}

// How a footprint is covered by probes: ns along dx, nt along dy, all at level lod.
struct MpProbes {
    int ns;
    int nt;
    float lod;
};

// mp_floor_sqrt_ratio — floor(sqrt(num / den)) for positive ints, exactly (no float sqrt
// rounding): the largest m with m² · den ≤ num.
int mp_floor_sqrt_ratio(int num, int den)
{
    int m = int(sqrt(float(num) / float(den)));
    if ((m + 1) * (m + 1) * den <= num) m += 1;
    if (m * m * den > num) m -= 1;
    return m;
}

// mp_probe_layout — mirrors estimate.probe_layout.
//   dx, dy    : footprint edges (uv change per pixel right / down), example periods.
//   side      : example side W, texels.
//   probes    : probes per side of a cell (≥ 1), or 0 = automatic.
//   max_aniso : cap on the number of cells along the long edge.
//   split     : 1, or finer probes (K · split per side) for cells wider than
//               MP_SPLIT_CELL_TEXELS · K texels, within MP_SPLIT_MAX_PROBES per pixel.
// A sheared footprint (|dx| · |dy| > MP_SHEAR_EDGE_RATIO · |det J|) gets at least
// MP_SHEARED_PROBES per side of a cell: see estimate.probe_layout.
MpProbes mp_probe_layout(vec2 dx, vec2 dy, float side, int probes, int max_aniso, int split)
{
    float ex = length(dx) * side;
    float ey = length(dy) * side;
    float area = abs(dx.x * dy.y - dx.y * dy.x) * side * side;
    float long_edge = max(ex, ey);
    float h = long_edge > 0.0 ? area / long_edge : 0.0;                 // width across the long edge
    float ratio = h > 0.0 ? long_edge / h : (long_edge > 0.0 ? 1e6 : 1.0);
    int aniso = clamp(int(ceil(min(ratio, 1e6) - 1e-6)), 1, max_aniso);
    float cell = max(h, long_edge / float(aniso));
    int k = probes;
    if (probes < 1) {
        k = max(MP_AUTO_MIN_PROBES, int(ceil(cell / MP_AUTO_CELL_TEXELS - 1e-6)));
        k = min(k, mp_floor_sqrt_ratio(MP_MAX_PROBES_PER_PIXEL, aniso));
        k = max(k, 1);
    }
    if (split > 1 && probes >= 1) {
        int finer = probes * split;
        if (cell > MP_SPLIT_CELL_TEXELS * float(probes) && aniso * finer * finer <= MP_SPLIT_MAX_PROBES) k = finer;
    }
    if (ex * ey > MP_SHEAR_EDGE_RATIO * area) k = max(k, MP_SHEARED_PROBES);
    MpProbes P;
    // A capped footprint's probes stay at most MP_CAPPED_PROBE_WIDTHS · h wide.
    float width = h > 0.0 ? min(cell, MP_CAPPED_PROBE_WIDTHS * h) : cell;
    P.lod = max(log2(max(width / float(k), 1e-30)), 0.0);
    bool x_long = ex >= ey;
    P.ns = x_long ? aniso * k : k;
    P.nt = x_long ? k : aniso * k;
    return P;
}

// The probe grid of a footprint, ready to walk: probe (is, it) sits at
// origin + is·step_s + it·step_t (cell centres of the ns × nt grid over uv + s·dx + t·dy).
struct MpProbeGrid {
    vec2 origin;    // centre of probe (0, 0)
    vec2 step_s;    // dx / ns
    vec2 step_t;    // dy / nt
    int ns;
    int nt;
    float lod;
};

// mp_probe_grid — mirrors estimate.probe_grid and the positions of estimate.probe_estimates
// (s = (is + ½)/ns − ½, t = (it + ½)/nt − ½), factored so that a probe costs two MADs.
MpProbeGrid mp_probe_grid(vec2 uv, vec2 dx, vec2 dy, MpProbes P)
{
    MpProbeGrid G;
    G.step_s = dx / float(P.ns);
    G.step_t = dy / float(P.nt);
    G.origin = uv + (0.5 - 0.5 * float(P.ns)) * G.step_s + (0.5 - 0.5 * float(P.nt)) * G.step_t;
    G.ns = P.ns;
    G.nt = P.nt;
    G.lod = P.lod;
    return G;
}

// mp_probe_at — centre of probe (is, it), example periods.
vec2 mp_probe_at(MpProbeGrid G, int is, int it)
{
    return G.origin + float(is) * G.step_s + float(it) * G.step_t;
}

// mp_probe_next — step (is, it) to the next probe (row by row); false after the last one.
// Walk a grid with  `int is = 0, it = 0; for (int n = G.ns * G.nt; n > 0; --n) { ...;
// mp_probe_next(G, is, it); }`, a counted loop, not a do-while on the result (which costs
// llvmpipe no extra masked iteration): ANGLE's Vulkan back end on SwiftShader (Chromium's
// WebGL2 there) runs a do-while whose exit differs between the pixels of a SIMD group wrongly,
// a pixel of 3 probes beside one of 4 summing a 4th (measured: 239 pixels off by up to
// 31/255 on the grazing view, 46.5 dB against render --bake; the counted loop: none).
bool mp_probe_next(MpProbeGrid G, inout int is, inout int it)
{
    if (++is == G.ns) {
        is = 0;
        ++it;
    }
    return it < G.nt;
}

// Running sums of estimate.collapse (eq. 52, 55, 56), taken about a pivot (the first probe's
// mean) so that float32 does not cancel the variance away.
struct MpCollapse {
    vec2 pivot;
    vec2 sum;       // Σ (m − pivot)
    vec2 sum2;      // Σ (v + (m − pivot)²)
    float sumxy;    // Σ (cov + (m1 − p1)(m2 − p2))
    float n;
};

MpCollapse mp_collapse_begin()
{
    MpCollapse c;
    c.pivot = vec2(0.0);
    c.sum = vec2(0.0);
    c.sum2 = vec2(0.0);
    c.sumxy = 0.0;
    c.n = 0.0;
    return c;
}

// mp_collapse_add — add one equally weighted probe.
void mp_collapse_add(inout MpCollapse c, MpGauss g)
{
    if (c.n == 0.0) c.pivot = g.mean;
    vec2 d = g.mean - c.pivot;
    c.sum += d;
    c.sum2 += g.var + d * d;
    c.sumxy += g.cov + d.x * d.y;
    c.n += 1.0;
}

// mp_collapse_end — mirrors estimate.collapse: one mean and covariance, variance ≥ 0.
MpGauss mp_collapse_end(MpCollapse c)
{
    vec2 m = c.sum / c.n;
    MpGauss g;
    g.mean = c.pivot + m;
    g.var = max(c.sum2 / c.n - m * m, 0.0);
    g.cov = c.sumxy / c.n - m.x * m.y;
    return g;
}

// mp_footprint_estimate — mirrors estimate.footprint_estimate: the collapsed moments of the
// noise over the pixel footprint uv + s·dx + t·dy, s, t ∈ [−½, ½].
MpGauss mp_footprint_estimate(vec2 uv, vec2 dx, vec2 dy, int probes, int max_aniso, int split)
{
    MpProbeGrid G = mp_probe_grid(uv, dx, dy, mp_probe_layout(dx, dy, mp_side, probes, max_aniso, split));
    MpCollapse c = mp_collapse_begin();
    int is = 0, it = 0;
    for (int n = G.ns * G.nt; n > 0; --n) {   // counted, not do-while: see mp_probe_next
        mp_collapse_add(c, mp_texel_estimate(mp_probe_at(G, is, it), G.lod));
        mp_probe_next(G, is, it);
    }
    return mp_collapse_end(c);
}
