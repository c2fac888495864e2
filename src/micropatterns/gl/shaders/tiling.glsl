// tiling.glsl — tiling and blending (T&B): where the three tiles read the example, and the
// unfiltered noise. Mirrors noise.tile_positions and noise.tiling_and_blending.

#include "hash.glsl"
#include "grid.glsl"
#include "moments.glsl"

uniform float mp_tile_scale;   // NoiseField.tile_scale
uniform uint mp_seed_mix;      // uint32(NoiseField.seed) * 0x9E3779B9 (see mp_tile_offset)

// The three tiles over a point: blend weights and the positions they read.
struct MpTiles {
    vec3 w;         // b / |b|, Σ w² = 1
    vec2 p0;        // uv + o(v0), example periods
    vec2 p1;
    vec2 p2;
};

// mp_tile_positions — mirrors noise.tile_positions.
//   uv : position in example periods.
MpTiles mp_tile_positions(vec2 uv)
{
    MpTiles t;
    ivec2 v0, v1, v2;
    mp_triangle_grid(uv, mp_tile_scale, t.w, v0, v1, v2);
    t.p0 = uv + mp_tile_offset(v0, mp_seed_mix);
    t.p1 = uv + mp_tile_offset(v1, mp_seed_mix);
    t.p2 = uv + mp_tile_offset(v2, mp_seed_mix);
    return t;
}

// mp_tiling_and_blending — mirrors noise.tiling_and_blending (bilinear level-0 fetches).
//   uv : position in example periods.
//   returns N(uv) in field units (.y unused when MP_K == 1).
vec2 mp_tiling_and_blending(vec2 uv)
{
    MpTiles t = mp_tile_positions(uv);
    vec2 n = t.w.x * mp_moment_mean(mp_fetch_moments(t.p0, 0.0))
           + t.w.y * mp_moment_mean(mp_fetch_moments(t.p1, 0.0))
           + t.w.z * mp_moment_mean(mp_fetch_moments(t.p2, 0.0));
    return mp_field_mean + n;
}
