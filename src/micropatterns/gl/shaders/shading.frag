// shading.frag — the shaded plane: per pixel, footprint -> slope moments -> radiance
// (LINEAR, grey, RGBA32F target; display encoding is the host's job).
//
// Define MP_SHADING_MODE (shading.lean.MODE_IDS): 0 unfiltered, 1 mean, 2 lean-diag, 3 lean,
// 4 reference (one pass of mp_ref_n² strata). lean needs MP_COVARIANCE = 1. MP_MIXTURE: lean
// and lean-diag average over the probes (1) or shade the collapsed moments (0).

#include "scene.glsl"
#include "shading.glsl"

#ifndef MP_SHADING_MODE
#error "MP_SHADING_MODE must be defined by the host (micropatterns.shading)"
#endif
#if MP_K != 2
#error "shading reads two noises as slopes: MP_K must be 2"
#endif

uniform vec3 mp_sky;          // linear RGB of sky pixels (micropatterns.render.SKY)
uniform int mp_probes;        // probes per side, 0 = automatic
uniform int mp_max_aniso;     // cap on probes along the long footprint edge
uniform int mp_ref_n;         // reference: strata per side
uniform uint mp_ref_seed;     // reference: uint32(seed) * 0x9E3779B9

out vec4 mp_frag;

void main()
{
    vec2 uv, dx, dy;
    if (!mp_view_footprint(gl_FragCoord.xy, uv, dx, dy)) {
        mp_frag = vec4(mp_sky, 1.0);
        return;
    }
    vec3 v = mp_view_direction(uv);
#if MP_SHADING_MODE == 0
    float r = mp_shade_values(mp_tiling_and_blending(uv), v);
#elif MP_SHADING_MODE == 4
    float r = mp_shading_reference(uv, dx, dy, v, uvec2(gl_FragCoord.xy), mp_ref_n, mp_ref_seed);
#elif MP_SHADING_MODE >= 2 && MP_SHADING_MODE <= 3 && MP_MIXTURE
    float r = mp_shade_probes(uv, dx, dy, v, MP_SHADING_MODE, mp_probes, mp_max_aniso);
#elif MP_SHADING_MODE >= 1 && MP_SHADING_MODE <= 3
    float r = mp_shade_moments(mp_footprint_estimate(uv, dx, dy, mp_probes, mp_max_aniso, 1), v, MP_SHADING_MODE);
#else
#error "MP_SHADING_MODE must be 0..4"
#endif
    mp_frag = vec4(vec3(r), 1.0);
}
