// pattern.glsl — the four ways to colour a pixel. Mirrors micropatterns/pattern.py
// (Pattern.sample, Pattern.naive, Pattern.filtered) and micropatterns/reference.py.
// All colours are LINEAR RGB.
//
// Defines: MP_MIXTURE (1: average S over the probes, Pattern.filtered(mixture=True);
//          0: collapse the probes first, mixture=False),
//          MP_CORRELATED (1: S with the full covariance, Pattern colour_filter="correlated";
//          needs MP_COVARIANCE; 0: the diagonal table).

#include "estimate.glsl"
#include "colortable.glsl"
#include "correlated.glsl"
#include "strata.glsl"

#ifndef MP_MIXTURE
#error "MP_MIXTURE must be defined by the host (micropatterns.gl)"
#endif
#ifndef MP_CORRELATED
#define MP_CORRELATED 0
#endif
#if MP_CORRELATED && !(MP_COVARIANCE && MP_K == 2)
#error "MP_CORRELATED needs MP_COVARIANCE and two noises"
#endif

uniform int mp_probes;        // probes per side, 0 = automatic (Pattern.filtered probes)
uniform int mp_max_aniso;     // Pattern.filtered max_aniso

// mp_unfiltered — mirrors Pattern.sample: C(N(uv)), one point.
vec3 mp_unfiltered(vec2 uv)
{
    return mp_color_map(mp_tiling_and_blending(uv));
}

// mp_naive — mirrors Pattern.naive: C(μ̂), the colour map of the estimated footprint mean.
vec3 mp_naive(vec2 uv, vec2 dx, vec2 dy)
{
    return mp_color_map(mp_footprint_estimate(uv, dx, dy, mp_probes, mp_max_aniso).mean);
}

// mp_colour_of_moments — mirrors Pattern.colour_of_moments: S of one Gaussian by the
// program's colour filter (the diagonal table, or the full covariance).
vec3 mp_colour_of_moments(MpGauss g)
{
#if MP_CORRELATED
    return mp_color_table_full(g.mean, g.var, g.cov);
#else
    return mp_color_table_var(g.mean, max(g.var, 0.0));
#endif
}

// mp_filtered — mirrors Pattern.filtered: S(μ̂_p, Σ̂_p) averaged over the probes (mixture) or
// S of the collapsed moments (MP_MIXTURE == 0).
vec3 mp_filtered(vec2 uv, vec2 dx, vec2 dy)
{
#if MP_MIXTURE
    MpProbeGrid G = mp_probe_grid(uv, dx, dy, mp_probe_layout(dx, dy, mp_side, mp_probes, mp_max_aniso));
    vec3 sum = vec3(0.0);
    int is = 0, it = 0;
    do {
        sum += mp_colour_of_moments(mp_texel_estimate(mp_probe_at(G, is, it), G.lod));
    } while (mp_probe_next(G, is, it));
    return sum / float(G.ns * G.nt);
#else
    return mp_colour_of_moments(mp_footprint_estimate(uv, dx, dy, mp_probes, mp_max_aniso));
#endif
}

// mp_reference_strata — part of reference.supersample: the SUM of mp_unfiltered over strata
// first .. first + count − 1 of an n × n jittered grid over the footprint (stratum s is cell
// (s mod n, s div n) along (dx, dy)). The host splits n² strata into passes and divides the
// total by n². Jitter: the top 24 bits of mp_pcg2d of (pixel, stratum, seed).
//   pixel : integer pixel coordinates;  seed : uint32(seed) * 0x9E3779B9.
vec3 mp_reference_strata(vec2 uv, vec2 dx, vec2 dy, uvec2 pixel, int n, int first, int count, uint seed)
{
    vec3 sum = vec3(0.0);
    int s = first;
    do {   // count ≥ 1; do-while: no extra masked iteration (see mp_probe_next)
        vec2 st = mp_stratum_offset(pixel, s, n, seed);
        sum += mp_unfiltered(uv + st.x * dx + st.y * dy);
    } while (++s < first + count);
    return sum;
}

// mp_reference — mirrors Pattern.reference (reference.supersample) in one pass: the average
// of mp_unfiltered over an n × n jittered stratified grid of the footprint parallelogram.
vec3 mp_reference(vec2 uv, vec2 dx, vec2 dy, uvec2 pixel, int n, uint pass_seed)
{
    return mp_reference_strata(uv, dx, dy, pixel, n, 0, n * n, pass_seed) / float(n * n);
}
