// The raw moments of one centred texel c: a = (c1, c2, c1^2, c2^2) (k = 1: (c, c^2, 0, 0)), and
// the cross moment c1 c2 (k = 1: 0).
vec4 rawA(vec2 c, int k) { return k == 2 ? vec4(c, c * c) : vec4(c.x, c.x * c.x, 0.0, 0.0); }
float rawX(vec2 c, int k) { return k == 2 ? c.x * c.y : 0.0; }
