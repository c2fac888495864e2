// mesh.frag — a mesh under the camera of scene.glsl: per pixel, the lookups of the mapping
// (mapping.glsl) -> mode -> LINEAR RGB, alpha = coverage (the host puts the sky where it is 0).
// Mirrors micropatterns.mesh.view.MeshView.lookups and render.dispatch.render_cpu.
//
// Defines: MP_MODE 0 unfiltered, 1 naive, 2 ours, 3 reference (one pass of strata), 6 temporal
// (as plane.frag); MP_MAPPING 0 the mesh's uv, 1 world planar (uv = scale · (x, y)), 2 triplanar.
//
// The footprint is exact: the pixel centre's ray meets the triangle's plane (mp_ray_plane
// with the camera's ray derivatives); the uv mapping takes the uv's change over it from the
// quad differences of the interpolated world position and uv (mp_uv_delta), which is exact
// because uv is affine in the position on a triangle. Only where the plane is seen edge-on
// does the footprint fall back to the quad differences of the world position.

#include "scene.glsl"
#include "pattern.glsl"
#include "temporal.glsl"
#include "mapping.glsl"

#if !defined(MP_MODE) || !defined(MP_MAPPING)
#error "MP_MODE and MP_MAPPING must be defined by the host (micropatterns.gl)"
#endif
#if MP_MAPPING == 2
#define MP_LOOKUPS 3
#else
#define MP_LOOKUPS 1
#endif

uniform int mp_ref_n;         // reference: strata per side
uniform int mp_ref_first;     // reference: first stratum of this pass
uniform int mp_ref_count;     // reference: strata in this pass
uniform uint mp_ref_seed;     // reference and temporal: uint32(seed) * 0x9E3779B9
uniform uint mp_frame;        // temporal: frame number
uniform float mp_frame_weight; // temporal: weight of this frame in the host's sum (1 / frames)

in vec3 mp_v_world;
in vec3 mp_v_normal;
in vec2 mp_v_uv;
flat in vec3 mp_v_face;

out vec4 mp_frag;

void main()
{
    vec3 d, ddx, ddy;
    mp_view_ray(gl_FragCoord.xy, d, ddx, ddy);
    vec3 px = dFdx(mp_v_world);
    vec3 py = -dFdy(mp_v_world);    // window y grows upwards, pixel rows downwards
    vec3 hit, dpx, dpy;
    if (!mp_ray_plane(mp_view_eye, d, ddx, ddy, mp_v_face, mp_v_world, hit, dpx, dpy)) {
        dpx = px;
        dpy = py;
    }
    vec3 w = vec3(1.0, 0.0, 0.0);
    vec2 uv[3], dx[3], dy[3];
#if MP_MAPPING == 0
    vec2 ux = dFdx(mp_v_uv);
    vec2 uy = -dFdy(mp_v_uv);
    // The uv at the ray's hit (the interpolated one moved by its tiny offset from the hit).
    uv[0] = mp_view_scale * (mp_v_uv + mp_uv_delta(hit - mp_v_world, px, py, ux, uy));
    dx[0] = mp_view_scale * mp_uv_delta(dpx, px, py, ux, uy);
    dy[0] = mp_view_scale * mp_uv_delta(dpy, px, py, ux, uy);
#elif MP_MAPPING == 1
    uv[0] = mp_view_scale * hit.xy;
    dx[0] = mp_view_scale * dpx.xy;
    dy[0] = mp_view_scale * dpy.xy;
#else
    w = mp_triplanar_weights(mp_v_normal);
    for (int i = 0; i < 3; ++i) {
        uv[i] = mp_view_scale * mp_triplanar_project(hit, i);
        dx[i] = mp_view_scale * mp_triplanar_project(dpx, i);
        dy[i] = mp_view_scale * mp_triplanar_project(dpy, i);
    }
#endif
    vec3 c = vec3(0.0);
    float alpha = 1.0;
#if MP_MODE == 2
    // Every lookup in uniform control flow (the gradient floor's quad derivatives): a zero
    // weight, or a helper pixel past the viewport, skips its probes (mapping.glsl).
    bool inside = all(lessThan(gl_FragCoord.xy, mp_view_size));
    for (int i = 0; i < MP_LOOKUPS; ++i) c += w[i] * mp_filtered_masked(inside && w[i] > 0.0, uv[i], dx[i], dy[i]);
#else
    for (int i = 0; i < MP_LOOKUPS; ++i) {
        if (w[i] > 0.0) {
#if MP_MODE == 0
            c += w[i] * mp_unfiltered(uv[i]);
#elif MP_MODE == 1
            c += w[i] * mp_naive(uv[i], dx[i], dy[i]);
#elif MP_MODE == 3
            c += w[i] * mp_reference_strata(uv[i], dx[i], dy[i], uvec2(gl_FragCoord.xy), mp_ref_n, mp_ref_first,
                                            mp_ref_count, mp_ref_seed);
#elif MP_MODE == 6
            c += w[i] * mp_temporal(uv[i], dx[i], dy[i], uvec2(gl_FragCoord.xy), mp_frame, mp_ref_seed, mp_max_aniso);
#else
#error "a mesh's MP_MODE is 0, 1, 2, 3 or 6"
#endif
        }
    }
#endif
#if MP_MODE == 3
    // Passes are summed by additive blending: each adds its share of the strata.
    alpha = float(mp_ref_count) / float(mp_ref_n * mp_ref_n);
    c /= float(mp_ref_n * mp_ref_n);
#elif MP_MODE == 6
    alpha = mp_frame_weight;
    c *= mp_frame_weight;
#endif
    mp_frag = vec4(c, alpha);
}
