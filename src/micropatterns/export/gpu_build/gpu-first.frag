#include "gpu-head.glsl"
// Level 0, stored straight from the centred examples: never sharpened (it is the noise itself).
uniform sampler2D ex;
#include "gpu-raw.glsl"
#include "gpu-stored.glsl"
void main() {
  vec2 c = texelFetch(ex, ivec2(gl_FragCoord.xy), 0).xy;
  store(rawA(c, k), rawX(c, k), vec4(0.0), 0.0);
}
