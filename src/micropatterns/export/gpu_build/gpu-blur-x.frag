#include "gpu-head.glsl"
// The x blur, the costly pass (it writes the whole atlas: 760^2 texels for camo, most of the
// table's taps), four atlas columns 4g..4g+3 a fragment: texel (n, g) of its weights holds
// those four columns' weights of map texel n, so one weight fetch and one fetch of the source
// serve four outputs (2 fetches per 4 taps, not 5). The four outputs' R, G and B go to three
// planes (one RGBA texel: the four columns), which gpu-unpack turns into the RGBA atlas.
uniform sampler2D src;
uniform sampler2D weights;
uniform sampler2D band;
layout(location = 0) out vec4 red;
layout(location = 1) out vec4 green;
layout(location = 2) out vec4 blue;
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  vec2 b = texelFetch(band, ivec2(0, p.x), 0).xy;
  vec4 r = vec4(0.0), g = vec4(0.0), bl = vec4(0.0);
  for (int n = int(b.x); n <= int(b.y); n++) {
    vec4 w = texelFetch(weights, ivec2(n, p.x), 0);
    vec3 c = texelFetch(src, ivec2(n, p.y), 0).rgb;
    r += w * c.r;
    g += w * c.g;
    bl += w * c.b;
  }
  red = r;
  green = g;
  blue = bl;
}
