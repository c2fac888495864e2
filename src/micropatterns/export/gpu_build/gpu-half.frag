#include "gpu-head.glsl"
// The next raw level: the mean over each 2x2 block.
uniform sampler2D srcA;
uniform sampler2D srcB;
#include "gpu-raw-out.glsl"
void main() {
  ivec2 p = 2 * ivec2(gl_FragCoord.xy);
  a = 0.25 * (texelFetch(srcA, p, 0) + texelFetch(srcA, p + ivec2(1, 0), 0)
            + texelFetch(srcA, p + ivec2(0, 1), 0) + texelFetch(srcA, p + ivec2(1, 1), 0));
  b = vec4(0.25 * (texelFetch(srcB, p, 0).x + texelFetch(srcB, p + ivec2(1, 0), 0).x
                 + texelFetch(srcB, p + ivec2(0, 1), 0).x + texelFetch(srcB, p + ivec2(1, 1), 0).x), 0.0, 0.0, 0.0);
}
