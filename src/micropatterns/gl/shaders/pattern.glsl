// pattern.glsl — the four ways to colour a pixel. Mirrors micropatterns/core/pattern.py
// (Pattern.sample, Pattern.naive, Pattern.filtered) and micropatterns/core/reference.py.
// All colours are LINEAR RGB.
//
// Defines: MP_MIXTURE (1: average S over the probes, Pattern.filtered(mixture=True);
//          0: collapse the probes first, mixture=False),
//          MP_CORRELATED (1: S with the full covariance, Pattern colour_filter="correlated";
//          needs MP_COVARIANCE; 0: the diagonal table),
//          MP_GRADIENT (1: the gradient floor, Pattern.filtered(gradient=True); needs
//          MP_MIXTURE, and mp_filtered must then be reached in uniform control flow).

#include "estimate.glsl"
#include "gradient.glsl"
#include "colortable.glsl"
#include "correlated.glsl"
#include "strata.glsl"

#ifndef MP_MIXTURE
#error "MP_MIXTURE must be defined by the host (micropatterns.gl)"
#endif
#ifndef MP_CORRELATED
#define MP_CORRELATED 0
#endif
#ifndef MP_GRADIENT
#define MP_GRADIENT 0
#endif
#if MP_GRADIENT && !MP_MIXTURE
#error "MP_GRADIENT needs MP_MIXTURE"
#endif
#if MP_GRADIENT && defined(MP_NO_DERIVATIVES)
#error "MP_GRADIENT takes dFdx/dFdy: define MP_GRADIENT 0 with MP_NO_DERIVATIVES"
#endif
#if MP_CORRELATED && !(MP_COVARIANCE && MP_K == 2)
#error "MP_CORRELATED needs MP_COVARIANCE and two noises"
#endif

uniform int mp_probes;        // probes per side, 0 = automatic (Pattern.filtered probes)
uniform int mp_max_aniso;     // Pattern.filtered max_aniso
uniform int mp_split;         // Pattern.filtered split (1 = none)

// mp_unfiltered — mirrors Pattern.sample: C(N(uv)), one point.
vec3 mp_unfiltered(vec2 uv)
{
    return mp_color_map(mp_tiling_and_blending(uv));
}

// mp_naive — mirrors Pattern.naive: C(μ̂), the colour map of the estimated footprint mean.
vec3 mp_naive(vec2 uv, vec2 dx, vec2 dy)
{
    return mp_color_map(mp_footprint_estimate(uv, dx, dy, mp_probes, mp_max_aniso, mp_split).mean);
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

// mp_filtered_masked — mirrors Pattern.filtered: S(μ̂_p, Σ̂_p) averaged over the probes
// (mixture), or S of the collapsed moments (MP_MIXTURE == 0). `on` false (a sky pixel, a
// helper pixel outside the viewport) skips the probes and returns black; with MP_GRADIENT
// such a pixel still takes part in its quad's derivatives, so call this in uniform control
// flow, for every pixel.
vec3 mp_filtered_masked(bool on, vec2 uv, vec2 dx, vec2 dy)
{
#if MP_GRADIENT
    // The first probe before the loop, so that its mean's derivatives (the floor's G) are
    // taken in uniform control flow; then the mixture with every probe floored by G.
    MpProbeGrid G;
    MpGauss first;
    first.mean = vec2(0.0);
    vec2 grid = vec2(-1.0);
    if (on) {
        G = mp_probe_grid(uv, dx, dy, mp_probe_layout(dx, dy, mp_side, mp_probes, mp_max_aniso, mp_split));
        first = mp_texel_estimate(mp_probe_at(G, 0, 0), G.lod);
        grid = vec2(float(G.ns), float(G.nt));   // explicit: Godot's shading language converts no int implicitly
    }
    vec2 gx, gy;
    mp_quad_derivatives(first.mean, grid, gx, gy);
    if (!on) return vec3(0.0);
    MpGauss cell = mp_cell_covariance(gx, gy, G.ns, G.nt);
    vec3 sum = mp_colour_of_moments(mp_floor_gauss(first, cell));
    int is = 0, it = 0;
    // Stepped, not indexed: an integer division per probe is scalar code on SIMD CPUs.
    for (int n = G.ns * G.nt - 1; n > 0; --n) {   // counted, not do-while: see mp_probe_next
        mp_probe_next(G, is, it);
        sum += mp_colour_of_moments(mp_floor_gauss(mp_texel_estimate(mp_probe_at(G, is, it), G.lod), cell));
    }
    return sum / float(G.ns * G.nt);
#elif MP_MIXTURE
    if (!on) return vec3(0.0);
    MpProbeGrid G = mp_probe_grid(uv, dx, dy, mp_probe_layout(dx, dy, mp_side, mp_probes, mp_max_aniso, mp_split));
    vec3 sum = vec3(0.0);
    int is = 0, it = 0;
    for (int n = G.ns * G.nt; n > 0; --n) {   // counted, not do-while: see mp_probe_next
        sum += mp_colour_of_moments(mp_texel_estimate(mp_probe_at(G, is, it), G.lod));
        mp_probe_next(G, is, it);
    }
    return sum / float(G.ns * G.nt);
#else
    if (!on) return vec3(0.0);
    return mp_colour_of_moments(mp_footprint_estimate(uv, dx, dy, mp_probes, mp_max_aniso, mp_split));
#endif
}

// mp_filtered — mirrors Pattern.filtered over one pixel's footprint (see mp_filtered_masked).
vec3 mp_filtered(vec2 uv, vec2 dx, vec2 dy)
{
    return mp_filtered_masked(true, uv, dx, dy);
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
    do {   // count ≥ 1, the same for every pixel (a uniform): do-while is safe here (see mp_probe_next)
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
