// The centred examples c = x - e at a texel: the examples come to the GPU as decoded (one R32F
// texture each, k = 1 binds its one as both), so no page loop centres or interleaves 2 x 1024^2
// texels; e (Python's float64 mean, rounded to float32) comes as its float bits in an int
// uniform, the only uniforms the WebGPU passes take (gpu-passes-webgpu.js).
uniform sampler2D ex1;
uniform sampler2D ex2;
uniform int mean1;
uniform int mean2;
vec2 centredAt(ivec2 p, int k) {
  float c1 = texelFetch(ex1, p, 0).x - intBitsToFloat(mean1);
  return vec2(c1, k == 2 ? texelFetch(ex2, p, 0).x - intBitsToFloat(mean2) : 0.0);
}
