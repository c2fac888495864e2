// hash.glsl — integer hashes of the tiling. Mirrors micropatterns/core/noise.py.
//
// Everything here is 32-bit unsigned wrapping arithmetic, so the results are bit-exact with
// the CPU (numpy uint32) on every GLSL 3.30 / ESSL 3.00 implementation.

// mp_pcg2d — mirrors noise.pcg2d.
// PCG2D of Jarzynski & Olano 2020 ("Hash functions for GPU rendering", JCGT 9(3)).
//   key : two 32-bit words (any values).
//   returns two 32-bit hash words.
uvec2 mp_pcg2d(uvec2 key)
{
    // A local, not the parameter: a written parameter becomes `inout` in SPIR-V -> HLSL
    // (export.targets), which an rvalue argument cannot bind to.
    uvec2 v = key * 1664525u + 1013904223u;
    v.x += v.y * 1664525u;
    v.y += v.x * 1664525u;
    v ^= v >> 16u;
    v.x += v.y * 1664525u;
    v.y += v.x * 1664525u;
    v ^= v >> 16u;
    return v;
}

// mp_unit24 — the top 24 bits of two hash words as floats in [0, 1), exact in float32
// (the `(h >> 8) * 2^-24` of noise.tile_offsets).
vec2 mp_unit24(uvec2 h)
{
    return vec2(h >> 8u) * (1.0 / 16777216.0);
}

// mp_tile_offset — mirrors noise.tile_offsets.
//   vertex   : vertex id in the skewed triangle grid (any sign; reinterpreted as uint32 like
//              numpy's int64 -> uint32 cast).
//   seed_mix : uint32(seed) * 0x9E3779B9, computed once on the CPU (GPUPattern uniforms).
//   returns the tile's offset in example periods, in [0, 1)².
vec2 mp_tile_offset(ivec2 vertex, uint seed_mix)
{
    return mp_unit24(mp_pcg2d(uvec2(vertex) ^ uvec2(seed_mix)));
}
