// The blur of both axes, four outputs a fragment: texel (n, g) of the weights holds outputs
// 4g..4g+3's weights of source texel n, so one weight fetch and one fetch of the source serve
// four outputs (2 fetches per 4 taps: llvmpipe spends its time on fetches, so a tap of one
// output a fragment cost 1.25 with its weights four to a texel). Group g's band (first, last)
// is the union of its four outputs' own (the weights outside an output's band are 0). The
// four outputs' R, G and B go to three planes (one RGBA texel: the four outputs), which
// gpu-unpack turns into RGBA texels.
uniform sampler2D src;
uniform sampler2D weights;
uniform sampler2D band;
layout(location = 0) out vec4 red;
layout(location = 1) out vec4 green;
layout(location = 2) out vec4 blue;
// Group g's outputs from source texels at + n step (n in its band).
void blur(int g, ivec2 at, ivec2 step) {
  vec2 b = texelFetch(band, ivec2(0, g), 0).xy;
  vec4 r = vec4(0.0), gr = vec4(0.0), bl = vec4(0.0);
  for (int n = int(b.x); n <= int(b.y); n++) {
    vec4 w = texelFetch(weights, ivec2(n, g), 0);
    vec3 c = texelFetch(src, at + n * step, 0).rgb;
    r += w * c.r;
    gr += w * c.g;
    bl += w * c.b;
  }
  red = r;
  green = gr;
  blue = bl;
}
