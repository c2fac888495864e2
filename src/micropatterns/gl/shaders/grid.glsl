// grid.glsl — the Heitz–Neyret triangle grid of tiling and blending. Mirrors noise.triangle_grid.

const float MP_SQRT3 = 1.7320508075688772;
const float MP_GRID_SCALE = 3.4641016151377544;  // 2√3 (noise.GRID_SCALE)

// mp_triangle_grid — mirrors noise.triangle_grid.
//   uv         : position in example periods.
//   tile_scale : grid frequency multiplier (larger = smaller tiles).
//   w          : variance-preserving blend weights b / |b|₂ of the three tiles (Σ w² = 1).
//   v0, v1, v2 : vertex ids of the three tiles in the skewed grid, in the CPU's order.
void mp_triangle_grid(vec2 uv, float tile_scale, out vec3 w, out ivec2 v0, out ivec2 v1, out ivec2 v2)
{
    vec2 p = uv * (MP_GRID_SCALE * tile_scale);
    vec2 s = vec2(p.x - p.y / MP_SQRT3, p.y * (2.0 / MP_SQRT3));   // skew
    vec2 base = floor(s);
    vec2 f = s - base;
    float fz = 1.0 - f.x - f.y;
    ivec2 b = ivec2(base);
    vec3 bary;
    if (fz > 0.0) {            // lower triangle
        bary = vec3(fz, f.y, f.x);
        v0 = b;
        v1 = b + ivec2(0, 1);
        v2 = b + ivec2(1, 0);
    } else {                   // upper triangle
        bary = vec3(-fz, 1.0 - f.y, 1.0 - f.x);
        v0 = b + ivec2(1, 1);
        v1 = b + ivec2(1, 0);
        v2 = b + ivec2(0, 1);
    }
    w = bary * inversesqrt(dot(bary, bary));
}
