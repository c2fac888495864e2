#include "gpu-head.glsl"
// The y blur (2D maps): along(x, m) = sum_n W(m, n) map(x, n). The weights come four to a texel
// (RGBA32F, a row padded with zeros to a multiple of 4): 1.25 fetches a tap, not 2, which is
// what llvmpipe spends its time on. A block of four reads from the multiple of 4 at or below
// the row's first weight (the weights outside its band are 0); only a block that runs past
// the map's last texel clamps its reads (its padding, times 0, reads the last texel).
uniform sampler2D src;
uniform sampler2D weights;
uniform sampler2D band;
layout(location = 0) out vec4 colour;
vec3 tap(ivec2 p, int n) { return texelFetch(src, ivec2(p.x, n), 0).rgb; }
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  int last = textureSize(src, 0).y - 1;
  vec2 b = texelFetch(band, ivec2(0, p.y), 0).xy;
  int n = int(b.x) / 4 * 4, end = int(b.y);
  vec3 acc = vec3(0.0);
  for (; n <= end && n + 3 <= last; n += 4) {
    vec4 w = texelFetch(weights, ivec2(n / 4, p.y), 0);
    acc += w.x * tap(p, n) + w.y * tap(p, n + 1) + w.z * tap(p, n + 2) + w.w * tap(p, n + 3);
  }
  if (n <= end) {   // the row's last block past the map's edge
    vec4 w = texelFetch(weights, ivec2(n / 4, p.y), 0);
    acc += w.x * tap(p, n) + w.y * tap(p, min(n + 1, last)) + w.z * tap(p, min(n + 2, last)) + w.w * tap(p, last);
  }
  colour = vec4(acc, 1.0);
}
