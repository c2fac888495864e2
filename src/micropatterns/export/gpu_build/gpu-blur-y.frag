#include "gpu-head.glsl"
// The y blur (2D maps): along(x, m) = sum_n W(m, n) map(x, n), four y copies' rows 4g..4g+3 a
// fragment, of the map's column p.x.
#include "gpu-blur.glsl"
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  blur(p.y, ivec2(p.x, 0), ivec2(0, 1));
}
