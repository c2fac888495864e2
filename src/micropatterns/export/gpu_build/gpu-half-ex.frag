#include "gpu-head.glsl"
// Raw level 1 straight from the centred examples: the mean over each 2x2 block of the texels'
// raw moments. Raw level 0 is never a texture (level 0 is stored from the examples, gpu-first):
// at 1024^2 it was two RGBA32F targets and a full-size pass.
uniform int k;
#include "gpu-examples.glsl"
#include "gpu-raw.glsl"
#include "gpu-raw-out.glsl"
void main() {
  ivec2 p = 2 * ivec2(gl_FragCoord.xy);
  vec2 c00 = centredAt(p, k), c10 = centredAt(p + ivec2(1, 0), k);
  vec2 c01 = centredAt(p + ivec2(0, 1), k), c11 = centredAt(p + ivec2(1, 1), k);
  a = 0.25 * (rawA(c00, k) + rawA(c10, k) + rawA(c01, k) + rawA(c11, k));
  b = vec4(0.25 * (rawX(c00, k) + rawX(c10, k) + rawX(c01, k) + rawX(c11, k)), 0.0, 0.0, 0.0);
}
