#include "gpu-head.glsl"
// The x blur, the costly pass (it writes the whole atlas: 760^2 texels for camo, most of the
// table's taps): four atlas columns 4g..4g+3 a fragment, of the source's row p.y (the map, or
// the y blur's copies of a 2D map).
#include "gpu-blur.glsl"
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  blur(p.x, ivec2(0, p.y), ivec2(1, 0));
}
