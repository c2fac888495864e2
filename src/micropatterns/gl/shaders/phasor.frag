// phasor.frag — the procedural route: complex Gabor noise (gabor.glsl) through the phasor
// colour map, per pixel, no texture but the colour table. Mirrors gabor.GaborPattern
// (sample, naive, filtered); LINEAR RGB into an RGBA32F target like plane.frag.
//
// Define MP_MODE: 0 unfiltered C(N(uv)), 1 naive C(μ), 2 filtered: S averaged over the four
// quadrants' moments (MP_MIXTURE 1) or S(μ, Σ) of the whole footprint (0), 4 debug: moments
// (mean.xy, var.xy), 5 debug: (cov, 0, 0, 0). MP_CORRELATED: 1 = S with the full
// covariance (correlated.glsl; the renderer sets it from the colour filter), 0 = the
// diagonal table only (default). MP_CORR_NODES: see correlated.glsl.

#include "scene.glsl"
#include "gabor.glsl"
#include "correlated.glsl"

#ifndef MP_MODE
#error "MP_MODE must be defined by the host (micropatterns.gabor)"
#endif
#ifndef MP_CORRELATED
#define MP_CORRELATED 0
#endif

uniform vec3 mp_sky;          // linear RGB of sky pixels (micropatterns.render.SKY)

out vec4 mp_frag;

// mp_phasor_colour — mirrors Pattern.colour_of_moments with the pattern's colour filter.
vec3 mp_phasor_colour(MpGaborMoments g)
{
#if MP_CORRELATED
    return mp_color_table_full(g.mean, g.var, g.cov);
#else
    return mp_color_table_var(g.mean, g.var);
#endif
}

void main()
{
    vec2 uv, dx, dy;
    if (!mp_view_footprint(gl_FragCoord.xy, uv, dx, dy)) {
        mp_frag = vec4(mp_sky, 1.0);
        return;
    }
#if MP_MODE == 0
    mp_frag = vec4(mp_color_map(mp_gabor_noise(uv)), 1.0);
#elif MP_MODE == 1
    mp_frag = vec4(mp_color_map(mp_gabor_moments(uv, dx, dy).mean), 1.0);
#elif MP_MODE == 2
#if MP_MIXTURE
    MpGaborMoments q[4];
    mp_gabor_mixture(uv, dx, dy, q);
    vec3 sum = vec3(0.0);
    for (int k = 0; k < 4; ++k) sum += mp_phasor_colour(q[k]);
    mp_frag = vec4(0.25 * sum, 1.0);
#else
    mp_frag = vec4(mp_phasor_colour(mp_gabor_moments(uv, dx, dy)), 1.0);
#endif
#elif MP_MODE == 4
    MpGaborMoments g = mp_gabor_moments(uv, dx, dy);
    mp_frag = vec4(g.mean, g.var);
#elif MP_MODE == 5
    mp_frag = vec4(mp_gabor_moments(uv, dx, dy).cov, 0.0, 0.0, 0.0);
#else
#error "MP_MODE must be 0, 1, 2, 4 or 5 (the procedural route has no in-shader reference)"
#endif
}
