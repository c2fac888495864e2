// view_present.frag — the viewer's last pass: the LINEAR RGB frame that plane.frag rendered
// into a float target, encoded to sRGB for the canvas (the host's linear_to_srgb + 8-bit
// rounding of the Python renderers), with the split-screen divider drawn on top.
// Same pixel grid as the float target: no resampling, so canvas pixel = rendered pixel.

#include "srgb.glsl"

uniform sampler2D mp_present_frame;   // RGBA32F (or 16F) linear RGB, the canvas' size
uniform float mp_present_split;       // divider x in window pixels; < 0: no divider
uniform vec3 mp_present_line;         // divider colour, sRGB

out vec4 mp_frag;

void main()
{
    vec3 c = mp_linear_to_srgb(texelFetch(mp_present_frame, ivec2(gl_FragCoord.xy), 0).rgb);
    // The divider is a drawn line, not part of either rendering: one pixel either side.
    if (mp_present_split >= 0.0 && abs(gl_FragCoord.x - mp_present_split) < 1.0)
        c = mp_present_line;
    mp_frag = vec4(c, 1.0);
}
