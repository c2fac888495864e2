// library.glsl — the entry points for a user's own shader: the pattern at a uv, filtered over
// the pixel's footprint, with the footprint from screen derivatives or given explicitly.
// The standalone include of a bake (micropatterns.glsl) is this file with every #include
// flattened (micropatterns.export.include).
//
// uv is in example periods ([0, 1) = one example); a pixel covers uv + s·dx + t·dy,
// s, t ∈ [−½, ½]. The sign of dx or dy does not matter (the parallelogram is symmetric).
//
// Define MP_NO_DERIVATIVES to leave out the dFdx/dFdy overloads (shader stages other than
// fragment, where those built-ins do not exist); MP_GRADIENT must then be 0.

#include "pattern.glsl"
// mp_temporal, one jittered probe per frame for a renderer's own accumulation (TAA):
#include "temporal.glsl"
// mp_linear_to_srgb, for framebuffers that do not encode sRGB (WebGL2's default one):
#include "srgb.glsl"
// meshes: the ray's footprint on a triangle's plane, the mesh uv's change, triplanar:
#include "mapping.glsl"

// mp_filtered_grad — the filtered pattern over an explicit footprint (Pattern.filtered).
//   dx, dy : uv change for one pixel right / down (or up), example periods.
vec3 mp_filtered_grad(vec2 uv, vec2 dx, vec2 dy)
{
    return mp_filtered(uv, dx, dy);
}

// mp_naive_grad — the naive MIP C(μ̂) over an explicit footprint (Pattern.naive).
vec3 mp_naive_grad(vec2 uv, vec2 dx, vec2 dy)
{
    return mp_naive(uv, dx, dy);
}

#ifndef MP_NO_DERIVATIVES
// mp_filtered — the filtered pattern, footprint from the screen derivatives of uv (the
// 2×2-quad finite differences of a fragment shader: what any scene has for free).
vec3 mp_filtered(vec2 uv)
{
    return mp_filtered(uv, dFdx(uv), dFdy(uv));
}

// mp_naive — the naive MIP, footprint from the screen derivatives of uv.
vec3 mp_naive(vec2 uv)
{
    return mp_naive(uv, dFdx(uv), dFdy(uv));
}

// mp_temporal — frame `frame` of the temporal estimator (temporal.glsl), footprint from the
// screen derivatives, jitter rotated by the pixel and seed 0, level capped by mp_max_aniso:
// average the frames (TAA, or a static camera's accumulation).
vec3 mp_temporal(vec2 uv, uint frame)
{
    return mp_temporal(uv, dFdx(uv), dFdy(uv), uvec2(gl_FragCoord.xy), frame, 0u, mp_max_aniso);
}
#endif
