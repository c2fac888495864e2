#include "gpu-head.glsl"
// A blur's three planes (four outputs a texel: atlas columns for the x blur, rows of the y
// copies for the y blur, rows = 1) into RGBA texels.
uniform sampler2D red;
uniform sampler2D green;
uniform sampler2D blue;
uniform int rows;
layout(location = 0) out vec4 colour;
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy), q = rows == 1 ? ivec2(p.x, p.y / 4) : ivec2(p.x / 4, p.y);
  int j = rows == 1 ? p.y % 4 : p.x % 4;
  colour = vec4(texelFetch(red, q, 0)[j], texelFetch(green, q, 0)[j], texelFetch(blue, q, 0)[j], 1.0);
}
