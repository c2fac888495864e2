// temporal.glsl — the temporal estimator: one jittered probe per frame, averaged over frames
// by the host (a static camera's accumulation, or TAA). Mirrors micropatterns/core/temporal.py.
//
// Defines: none of its own (pattern.glsl's; the probe's level is estimate.glsl's automatic
// layout, probes = 0).

#include "pattern.glsl"

// mp_temporal_offset — mirrors temporal.temporal_offsets: (s, t) ∈ [−½, ½)² of the pixel's
// probe in `frame`, the R2 sequence (1/φ₂, 1/φ₂²) in 32-bit fixed point, rotated per pixel by
// PCG2D (bit 31 of x set: never a reference stratum's key).
//   pixel : window coordinates (gl_FragCoord);  seed : uint32(seed) * 0x9E3779B9.
vec2 mp_temporal_offset(uvec2 pixel, uint frame, uint seed)
{
    uvec2 h = mp_pcg2d(uvec2(pixel.x | 0x80000000u, pixel.y ^ seed)) + frame * uvec2(0xC13FA9A9u, 0x91E10DA5u);
    return mp_unit24(h) - 0.5;
}

// mp_temporal — mirrors temporal.temporal_frame: frame `frame` of the pixel's footprint
// uv + s·dx + t·dy, one probe at the automatic estimator's level (cap max_aniso), LINEAR RGB.
vec3 mp_temporal(vec2 uv, vec2 dx, vec2 dy, uvec2 pixel, uint frame, uint seed, int max_aniso)
{
    float lod = mp_probe_layout(dx, dy, mp_side, 0, max_aniso, 1).lod;
    vec2 st = mp_temporal_offset(pixel, frame, seed);
    return mp_colour_of_moments(mp_texel_estimate(uv + st.x * dx + st.y * dy, lod));
}
