// strata.glsl — jittered stratified sampling of a pixel footprint, shared by every
// supersampled reference (pattern.glsl's colour reference, shading.glsl's radiance one).

#include "hash.glsl"

// mp_stratum_offset — footprint coordinates (s, t) ∈ [−½, ½]² of stratum s of an n × n
// jittered grid (cell (s mod n, s div n)); the jitter is the top 24 bits of mp_pcg2d of
// (pixel, stratum, seed).
//   pixel : integer pixel coordinates;  seed : uint32(seed) * 0x9E3779B9.
vec2 mp_stratum_offset(uvec2 pixel, int s, int n, uint seed)
{
    vec2 jitter = mp_unit24(mp_pcg2d(uvec2(pixel.x | (uint(s) << 16u), pixel.y ^ seed)));
    return (vec2(float(s % n), float(s / n)) + jitter) * (1.0 / float(n)) - 0.5;
}
