#include "gpu-head.glsl"
// The x blur's three planes (four atlas columns a texel) into the RGBA atlas.
uniform sampler2D red;
uniform sampler2D green;
uniform sampler2D blue;
layout(location = 0) out vec4 colour;
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy), q = ivec2(p.x / 4, p.y);
  int j = p.x % 4;
  colour = vec4(texelFetch(red, q, 0)[j], texelFetch(green, q, 0)[j], texelFetch(blue, q, 0)[j], 1.0);
}
