// view_footprint.frag — the viewer's footprint probe: what scene.glsl computes for one pixel,
// written out so the page reads it back instead of re-deriving the camera maths in JS.
// Output: (uv.x, uv.y, |duv_dx|, |duv_dy|) in example periods; (0, 0, -1, -1) for sky.
// Multiply the lengths by the example side for texels.

#include "scene.glsl"

out vec4 mp_frag;

void main()
{
    vec2 uv, dx, dy;
    if (!mp_view_footprint(gl_FragCoord.xy, uv, dx, dy)) {
        mp_frag = vec4(0.0, 0.0, -1.0, -1.0);
        return;
    }
    mp_frag = vec4(uv, length(dx), length(dy));
}
