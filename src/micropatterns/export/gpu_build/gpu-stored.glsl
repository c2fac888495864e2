// A stored texel from its raw moments a and x and, with sharpening, their Laplacians / 12.
uniform int k;
uniform int centred;
layout(location = 0) out vec4 moments;
layout(location = 1) out vec4 covariance;
void store(vec4 a, float x, vec4 la, float lb) {
  if (centred == 1) {
    if (k == 2) {
      vec2 e = a.xy;
      moments = vec4(e - la.xy, max(a.zw - e * e, 0.0));
      covariance = vec4(x - e.x * e.y, 0.0, 0.0, 0.0);
    } else {
      moments = vec4(a.x - la.x, max(a.y - a.x * a.x, 0.0), 0.0, 0.0);
      covariance = vec4(0.0);
    }
  } else {
    moments = k == 2 ? a - la : vec4(a.xy - la.xy, 0.0, 0.0);
    covariance = vec4(k == 2 ? x - lb : 0.0, 0.0, 0.0, 0.0);
  }
}
