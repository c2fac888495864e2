// scene.glsl — which footprint of the texture plane a pixel sees. Mirrors
// micropatterns/scene.py (PerspectiveView.footprints, SweepView.footprints) from the
// uniforms of their uniforms() methods.
//
// Pixel (i, j): column i from the left, row j from the TOP; its centre is
// (i + ½, j + ½) = (gl_FragCoord.x, mp_view_size.y − gl_FragCoord.y).
// duv_dx: change of uv for one pixel right; duv_dy: for one pixel DOWN.
//
// Define MP_SCREEN_DERIVATIVES = 1 to replace the analytic derivatives by dFdx/dFdy of uv
// (what a user's own scene would give; 2×2-quad finite differences, less exact).

#ifndef MP_SCREEN_DERIVATIVES
#define MP_SCREEN_DERIVATIVES 0
#endif

uniform int mp_view_kind;          // 0 perspective (PerspectiveView), 1 sweep (SweepView)
uniform vec2 mp_view_size;         // image width, height, pixels
uniform vec3 mp_view_eye;          // camera position, world units
uniform vec3 mp_view_forward;      // Camera.basis()
uniform vec3 mp_view_right;
uniform vec3 mp_view_up;
uniform float mp_view_tan_half;    // tan(fov_y / 2)
uniform float mp_view_scale;       // example periods per world unit (sweep: 1 / side)
uniform float mp_view_far;         // farther intersections are sky, world units
// sweep: texels per pixel. scene.py calls this uniform "mp_view_footprint", the name of the
// function below; the host renames it (gpu.VIEW_UNIFORM_NAMES).
uniform float mp_view_footprint_texels;

// mp_view_ray — mirrors PerspectiveView.rays: the ray d through the pixel centre (forward +
// a·right + b·up, not unit) and its exact change per pixel right (ddx) and DOWN (ddy).
void mp_view_ray(vec2 frag_coord, out vec3 d, out vec3 ddx, out vec3 ddy)
{
    vec2 ij = vec2(frag_coord.x, mp_view_size.y - frag_coord.y);   // (i + ½, j + ½)
    float w = mp_view_size.x;
    float h = mp_view_size.y;
    float th = mp_view_tan_half;
    float a = (2.0 * ij.x / w - 1.0) * th * (w / h);
    float b = (1.0 - 2.0 * ij.y / h) * th;
    d = mp_view_forward + a * mp_view_right + b * mp_view_up;
    ddx = (2.0 / w) * th * (w / h) * mp_view_right;
    ddy = -(2.0 / h) * th * mp_view_up;
}

// mp_view_footprint — mirrors PerspectiveView.footprints / SweepView.footprints.
//   frag_coord : pixel centre in window coordinates (gl_FragCoord.xy, origin bottom left).
//   uv         : pixel centre on the plane, example periods.
//   duv_dx/dy  : footprint edges, example periods per pixel (right / down).
//   returns false for sky (the ray misses the plane or meets it beyond mp_view_far).
bool mp_view_footprint(vec2 frag_coord, out vec2 uv, out vec2 duv_dx, out vec2 duv_dy)
{
    vec2 ij = vec2(frag_coord.x, mp_view_size.y - frag_coord.y);   // (i + ½, j + ½)
    bool valid = true;
    if (mp_view_kind == 1) {
        float step = mp_view_footprint_texels * mp_view_scale;             // footprint / side
        uv = ij * step;
        duv_dx = vec2(step, 0.0);
        duv_dy = vec2(0.0, step);
    } else {
        vec3 d, ddx, ddy;
        mp_view_ray(frag_coord, d, ddx, ddy);
        float t = -mp_view_eye.z / d.z;
        valid = d.z < 0.0 && t * length(d) < mp_view_far;
        float dz = valid ? d.z : -1.0;
        t = valid ? t : 0.0;
        vec3 p = mp_view_eye + t * d;
        // Exact derivative of the intersection: ∂P/∂q = t (∂D/∂q − (∂D.z/∂q / D.z) D).
        vec3 jx = t * (ddx - (ddx.z / dz) * d);
        vec3 jy = t * (ddy - (ddy.z / dz) * d);
        uv = mp_view_scale * p.xy;
        duv_dx = mp_view_scale * jx.xy;
        duv_dy = mp_view_scale * jy.xy;
    }
#if MP_SCREEN_DERIVATIVES
    duv_dx = dFdx(uv);
    duv_dy = -dFdy(uv);   // window y grows upwards, pixel rows downwards
#endif
    return valid;
}
