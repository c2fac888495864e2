// plane.frag — the textured plane: per pixel, footprint -> mode -> LINEAR RGB (RGBA32F target).
// sRGB encoding is the host's job after readback (like the CPU backend).
//
// Define MP_MODE: 0 unfiltered, 1 naive, 2 ours (mp_filtered), 3 reference (one pass of
// strata), 4 debug: estimated footprint moments (mean.xy, var.xy), 5 debug: (cov, 0, 0, 0),
// 6 temporal (frame mp_frame of temporal.glsl, weighted by mp_frame_weight: the host sums
// frames by additive blending, like the reference's passes).

#include "scene.glsl"
#include "pattern.glsl"
#include "temporal.glsl"

#ifndef MP_MODE
#error "MP_MODE must be defined by the host (micropatterns.gl)"
#endif

uniform vec3 mp_sky;          // linear RGB of sky pixels (micropatterns.render.SKY)
uniform int mp_ref_n;         // reference: strata per side
uniform int mp_ref_first;     // reference: first stratum of this pass
uniform int mp_ref_count;     // reference: strata in this pass
uniform uint mp_ref_seed;     // reference and temporal: uint32(seed) * 0x9E3779B9
uniform uint mp_frame;        // temporal: frame number
uniform float mp_frame_weight; // temporal: weight of this frame in the host's sum (1 / frames)

out vec4 mp_frag;

void main()
{
    vec2 uv, dx, dy;
    bool on_plane = mp_view_footprint(gl_FragCoord.xy, uv, dx, dy);
#if MP_MODE == 2
    // Every pixel runs mp_filtered_masked (its gradient floor takes quad derivatives); a
    // helper pixel past the viewport's edge has no mean, as gradient.quad_derivatives says.
    bool inside = all(lessThan(gl_FragCoord.xy, mp_view_size));
    vec3 filtered = mp_filtered_masked(on_plane && inside, uv, dx, dy);
#endif
    if (!on_plane) {
#if MP_MODE == 3
        // Passes are summed by additive blending: the sky goes in once, scaled like a pass.
        mp_frag = vec4(mp_sky * (float(mp_ref_count) / float(mp_ref_n * mp_ref_n)), 1.0);
#elif MP_MODE == 6
        mp_frag = vec4(mp_sky * mp_frame_weight, 1.0);
#else
        mp_frag = vec4(mp_sky, 1.0);
#endif
        return;
    }
#if MP_MODE == 0
    mp_frag = vec4(mp_unfiltered(uv), 1.0);
#elif MP_MODE == 1
    mp_frag = vec4(mp_naive(uv, dx, dy), 1.0);
#elif MP_MODE == 2
    mp_frag = vec4(filtered, 1.0);
#elif MP_MODE == 3
    vec3 sum = mp_reference_strata(uv, dx, dy, uvec2(gl_FragCoord.xy), mp_ref_n, mp_ref_first,
                                   mp_ref_count, mp_ref_seed);
    mp_frag = vec4(sum / float(mp_ref_n * mp_ref_n), 1.0);
#elif MP_MODE == 4
    MpGauss g = mp_footprint_estimate(uv, dx, dy, mp_probes, mp_max_aniso, mp_split);
    mp_frag = vec4(g.mean, g.var);
#elif MP_MODE == 5
    MpGauss g = mp_footprint_estimate(uv, dx, dy, mp_probes, mp_max_aniso, mp_split);
    mp_frag = vec4(g.cov, 0.0, 0.0, 0.0);
#elif MP_MODE == 6
    mp_frag = vec4(mp_temporal(uv, dx, dy, uvec2(gl_FragCoord.xy), mp_frame, mp_ref_seed, mp_max_aniso)
                   * mp_frame_weight, 1.0);
#else
#error "MP_MODE must be 0..6"
#endif
}
