#include "gpu-head.glsl"
// A stored level >= 1 from its raw moments.
uniform sampler2D srcA;
uniform sampler2D srcB;
uniform int sharpen;
#include "gpu-stored.glsl"
// Vector operands throughout (naga's WGSL has no vector % scalar); q + s >= 0.
ivec2 wrap(ivec2 q, int s) { return (q + ivec2(s)) % ivec2(s); }
// The 5-point periodic Laplacian of texture t at p, a macro: a sampler cannot be a function's
// argument once WGSL's texture and sampler are separate (the derived WGSL, gpu_wgsl.py).
#define lap(t, p, s) (texelFetch(t, wrap(p + ivec2(1, 0), s), 0) + texelFetch(t, wrap(p - ivec2(1, 0), s), 0) \
  + texelFetch(t, wrap(p + ivec2(0, 1), s), 0) + texelFetch(t, wrap(p - ivec2(0, 1), s), 0) - 4.0 * texelFetch(t, p, 0))
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  int s = textureSize(srcA, 0).x;
  bool sharp = sharpen == 1;
  store(texelFetch(srcA, p, 0), texelFetch(srcB, p, 0).x, sharp ? lap(srcA, p, s) / 12.0 : vec4(0.0),
        sharp && centred == 0 ? lap(srcB, p, s).x / 12.0 : 0.0);
}
