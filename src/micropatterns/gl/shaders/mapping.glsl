// mapping.glsl — how a mesh's pixel becomes lookups of the pattern: the exact footprint of
// the pixel's ray on the hit triangle's plane, the mesh uv's change over it, and the three
// planar projections of triplanar mapping. Mirrors micropatterns/core/mapping.py statement
// for statement (tests/gl/test_mapping.py compares them).
//
// World frame: z-up (micropatterns.scene); a y-up host (three.js) passes (x, -z, y).
// Per pixel DOWN: dpy / ddy are the change for one pixel down (rows from the top); a host
// whose window y grows upwards negates (the parallelogram does not change).
//
// Defines (from micropatterns.gl.glsl.MAPPING_CONSTANTS, whose values come from
// core/mapping.py — one source of truth):
//   MP_RAY_EDGE_ON          |n.d| <= this · |n| |d|: the plane is seen edge-on
//   MP_TRIPLANAR_SHARPNESS  exponent of |n_i| in the triplanar blend
//   MP_TRIPLANAR_SKIP       blend weights are lowered by this and clamped at 0 (a lookup of
//                           weight 0 is skipped)

#include "pattern.glsl"

#if !defined(MP_RAY_EDGE_ON) || !defined(MP_TRIPLANAR_SHARPNESS) || !defined(MP_TRIPLANAR_SKIP)
#error "MP_RAY_EDGE_ON, MP_TRIPLANAR_SHARPNESS and MP_TRIPLANAR_SKIP must come from the host"
#endif

// mp_ray_plane — mirrors mapping.ray_plane: the pixel's ray eye + t d meeting the plane
// through p with normal n (any lengths), and the exact change of that point per pixel right
// (ddx = the ray's change per pixel right) and down (ddy):
//   dP/dq = t (dd/dq − (n.dd/dq / n.d) d).
// The ray is affine in the pixel, so ddx / ddy are exact from the camera (never dFdx of a
// varying). false where the plane is seen edge-on or behind the eye: hit = p, dpx = dpy = 0,
// and the caller falls back to quad differences.
bool mp_ray_plane(vec3 eye, vec3 d, vec3 ddx, vec3 ddy, vec3 n, vec3 p,
                  out vec3 hit, out vec3 dpx, out vec3 dpy)
{
    float nd = dot(n, d);
    bool facing = abs(nd) > MP_RAY_EDGE_ON * length(n) * length(d);
    float t = facing ? dot(n, p - eye) / nd : -1.0;
    if (!(t > 0.0)) {
        hit = p;
        dpx = vec3(0.0);
        dpy = vec3(0.0);
        return false;
    }
    hit = eye + t * d;
    dpx = t * (ddx - (dot(n, ddx) / nd) * d);
    dpy = t * (ddy - (dot(n, ddy) / nd) * d);
    return true;
}

// mp_uv_delta — mirrors mapping.uv_delta: the mesh uv's change for a world change dp in the
// triangle's plane. px, py: quad differences of the world position, ux, uy: of the uv, over
// the same pixel quad. uv is affine in the world position on a triangle, so solving
// dp = a px + b py (least squares in the plane) and returning a ux + b uy is exact.
// A degenerate quad (px, py parallel: the triangle edge-on) gives 0 (a point lookup).
vec2 mp_uv_delta(vec3 dp, vec3 px, vec3 py, vec2 ux, vec2 uy)
{
    float g00 = dot(px, px);
    float g01 = dot(px, py);
    float g11 = dot(py, py);
    float det = g00 * g11 - g01 * g01;
    if (!(det > 1e-12 * g00 * g11)) return vec2(0.0);
    float rx = dot(px, dp);
    float ry = dot(py, dp);
    float a = (g11 * rx - g01 * ry) / det;
    float b = (g00 * ry - g01 * rx) / det;
    return a * ux + b * uy;
}

// mp_triplanar_project — mirrors mapping.triplanar_project: the projection along world axis
// `axis`: 0 -> (p.y, p.z), 1 -> (p.x, p.z), 2 -> (p.x, p.y). Linear, so it also maps a
// footprint edge (dpx, dpy).
vec2 mp_triplanar_project(vec3 p, int axis)
{
    return axis == 0 ? p.yz : (axis == 1 ? p.xz : p.xy);
}

// mp_triplanar_weights — mirrors mapping.triplanar_weights: the blend of the three
// projections from the shading normal n: w_i = |n_i|^MP_TRIPLANAR_SHARPNESS normalised to
// sum 1, then lowered by MP_TRIPLANAR_SKIP, clamped at 0 and normalised again. A weight
// below the threshold so becomes 0 (its lookup is skipped), and the blend stays continuous
// across the normals where a lookup starts to be skipped (no seam).
vec3 mp_triplanar_weights(vec3 n)
{
    vec3 a = abs(n) / max(max(abs(n.x), abs(n.y)), max(abs(n.z), 1e-30));
    vec3 w = pow(a, vec3(MP_TRIPLANAR_SHARPNESS));
    w /= w.x + w.y + w.z;
    w = max(w - MP_TRIPLANAR_SKIP, 0.0);
    return w / (w.x + w.y + w.z);
}

// mp_triplanar_lookup — one projection's filtered lookup, skipped (no fetch) where its weight
// w is 0. A function, not a macro: Godot's preprocessor takes no macro call over two lines.
vec3 mp_triplanar_lookup(float w, vec2 uv, vec2 dx, vec2 dy)
{
#if MP_GRADIENT
    // With the gradient floor, mp_filtered takes dFdx/dFdy of a probe's mean: a lookup skipped
    // by one pixel of a 2x2 quad and taken by its neighbour would be non-uniform control flow.
    // So every lookup is reached by every pixel through mp_filtered_masked, whose `on` false
    // skips the probes (no fetch: the skipped lookup's cost is saved) and marks the pixel as
    // having no mean for its quad partners (as a sky pixel is): the CPU path pairs the same way
    // (its per-lookup valid mask). Call mp_filtered_triplanar in uniform control flow then.
    return mp_filtered_masked(w > 0.0, uv, dx, dy);
#else
    return w > 0.0 ? mp_filtered(uv, dx, dy) : vec3(0.0);
#endif
}

// mp_filtered_triplanar — the filtered pattern over a triplanar footprint: per axis, the
// projection of p and of its footprint edges (dpx, dpy: world change per pixel right /
// down, from mp_ray_plane where the host has the ray), scaled by `scale` (example periods
// per world unit), filtered, and blended by mp_triplanar_weights(n).
vec3 mp_filtered_triplanar(vec3 p, vec3 dpx, vec3 dpy, vec3 n, float scale)
{
    vec3 w = mp_triplanar_weights(n);
    vec3 c = vec3(0.0);
    for (int i = 0; i < 3; ++i) {
        c += w[i] * mp_triplanar_lookup(w[i], scale * mp_triplanar_project(p, i),
                                        scale * mp_triplanar_project(dpx, i), scale * mp_triplanar_project(dpy, i));
    }
    return c;
}

// mp_naive_triplanar — the naive MIP C(mean) per projection, blended the same way.
vec3 mp_naive_triplanar(vec3 p, vec3 dpx, vec3 dpy, vec3 n, float scale)
{
    vec3 w = mp_triplanar_weights(n);
    vec3 c = vec3(0.0);
    for (int i = 0; i < 3; ++i) {
        if (w[i] > 0.0) {
            c += w[i] * mp_naive(scale * mp_triplanar_project(p, i), scale * mp_triplanar_project(dpx, i),
                                 scale * mp_triplanar_project(dpy, i));
        }
    }
    return c;
}
