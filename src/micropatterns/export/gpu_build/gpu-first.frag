#include "gpu-head.glsl"
// Level 0, stored straight from the centred examples: never sharpened (it is the noise itself).
#include "gpu-examples.glsl"
#include "gpu-raw.glsl"
#include "gpu-stored.glsl"
void main() {
  vec2 c = centredAt(ivec2(gl_FragCoord.xy), k);
  store(rawA(c, k), rawX(c, k), vec4(0.0), 0.0);
}
