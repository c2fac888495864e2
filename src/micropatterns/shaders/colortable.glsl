// colortable.glsl — the pre-filtered colour map S(μ, σ) (METHOD §5). Mirrors
// micropatterns/colorfilter.py (SigmaAxis.sigma_level, SigmaAxis.taps, ColorTable.lookup).
//
// The atlas texture holds ColorTable.atlas exactly as the CPU stores it (RGBA, alpha = 1):
//   1D map: ΣR × 1 texels, copy k at columns offsets[k] + [0, sizes[k]);
//   2D map: copy (i, j) at columns x.offsets[i] + [0, x.sizes[i]), rows y.offsets[j] + [0, y.sizes[j]).
// CLAMP_TO_EDGE, LINEAR, no mipmaps. A lookup clamps the texel coordinate to
// [0.5, size − 0.5] inside its copy (the CPU's clip), so the hardware bilinear tap never
// reads a neighbouring copy, and blends the 2 (1D) or 2×2 (2D) bracketing copies in σ².
//
// Defines: MP_K (1 or 2 axes), MP_MAX_COPIES (size of the per-axis uniform arrays).

#ifndef MP_MAX_COPIES
#error "MP_MAX_COPIES must be defined by the host (micropatterns.gpu)"
#endif

uniform sampler2D mp_table;
uniform vec2 mp_table_texel;                 // 1 / (atlas width, atlas height)
// Per axis a: (lo, 1 / (hi − lo), sigmas[1]², 0.5 / log2(ratio)) of SigmaAxis a.
uniform vec4 mp_table_axis[2];
uniform int mp_table_count[2];               // copies per axis, len(SigmaAxis.sigmas)
// Copy i of axis a at index a * MP_MAX_COPIES + i:
// (sigmas[i]², sizes[i], offsets[i], 1 / (sigmas[i+1]² − sigmas[i]²)), domain units / texels.
// One vec4 per copy, so a lookup reads two entries per axis.
uniform vec4 mp_table_copy[2 * MP_MAX_COPIES];

// mp_table_copy_of — the packed entry of copy i of axis a.
vec4 mp_table_copy_of(int axis, int i)
{
    return mp_table_copy[axis * MP_MAX_COPIES + i];
}

// mp_sigma_level_var — mirrors SigmaAxis.sigma_level, from the variance σ² (no square root:
// the level is log_ratio(σ / σ₁) = ½ log2(σ² / σ₁²) / log2(ratio), the blend is linear in σ²).
//   axis : 0 (x, noise 1) or 1 (y, noise 2).
//   var  : σ² along the axis (≥ 0), domain units².
//   k    : copy below σ (0 .. n − 2);  t : blend weight towards copy k + 1.
//   returns the packed entry of copy k (reused by the caller).
vec4 mp_sigma_level_var(int axis, float var, out int k, out float t)
{
    vec4 ax = mp_table_axis[axis];
    var = max(var, 0.0);
    k = 0;
    if (var >= ax.z) k = int(floor(log2(var / ax.z) * ax.w + 1e-6)) + 1;
    k = clamp(k, 0, mp_table_count[axis] - 2);
    vec4 c = mp_table_copy_of(axis, k);
    t = clamp((var - c.x) * c.w, 0.0, 1.0);
    return c;
}

// mp_sigma_level — mirrors SigmaAxis.sigma_level: σ (domain units) -> copy k, blend weight t.
void mp_sigma_level(int axis, float sigma, out int k, out float t)
{
    mp_sigma_level_var(axis, sigma * sigma, k, t);
}

// mp_copy_coord — the atlas coordinate (texels, along the axis) of a lookup at normalised
// position u (0..1 over the domain) inside a copy (its packed entry c):
// offset + clamp(u·size, ½, size − ½). Mirrors the clip of SigmaAxis.taps
// (x = clip(u·n − ½, 0, n − 1), coordinate = x + ½).
float mp_copy_coord(vec4 c, float u)
{
    return c.z + clamp(u * c.y, 0.5, c.y - 0.5);
}

// mp_table_u — normalised position of a value on an axis: (x − lo) / (hi − lo).
float mp_table_u(int axis, float x)
{
    vec4 ax = mp_table_axis[axis];
    return (x - ax.x) * ax.y;
}

// mp_table_fetch — one hardware bilinear tap of the atlas at texel coordinates (x, y).
vec3 mp_table_fetch(float x, float y)
{
    return textureLod(mp_table, vec2(x, y) * mp_table_texel, 0.0).rgb;
}

// mp_color_table_var — mirrors ColorTable.lookup from the variances: S(μ, diag σ²), linear RGB.
//   mean : footprint mean (.y unused when MP_K == 1), domain units.
//   var  : footprint variances σ² (≥ 0), domain units².
vec3 mp_color_table_var(vec2 mean, vec2 var)
{
    int kx; float tx;
    vec4 cx = mp_sigma_level_var(0, var.x, kx, tx);
    float ux = mp_table_u(0, mean.x);
    float x0 = mp_copy_coord(cx, ux);
    float x1 = mp_copy_coord(mp_table_copy_of(0, kx + 1), ux);
#if MP_K == 1
    return mix(mp_table_fetch(x0, 0.5), mp_table_fetch(x1, 0.5), tx);
#else
    int ky; float ty;
    vec4 cy = mp_sigma_level_var(1, var.y, ky, ty);
    float uy = mp_table_u(1, mean.y);
    float y0 = mp_copy_coord(cy, uy);
    float y1 = mp_copy_coord(mp_table_copy_of(1, ky + 1), uy);
    vec3 row0 = mix(mp_table_fetch(x0, y0), mp_table_fetch(x1, y0), tx);
    vec3 row1 = mix(mp_table_fetch(x0, y1), mp_table_fetch(x1, y1), tx);
    return mix(row0, row1, ty);
#endif
}

// mp_color_table — mirrors ColorTable.lookup: S(μ, diag σ²) from standard deviations σ ≥ 0.
vec3 mp_color_table(vec2 mean, vec2 sigma)
{
    return mp_color_table_var(mean, sigma * sigma);
}

// mp_color_map — mirrors Colormap.lookup of the pattern's field map: C(x), linear RGB.
// Copy 0 (σ = 0) of the atlas is the map itself at full resolution, so this is one
// bilinear, clamped tap of that copy.
//   x : field value (.y unused when MP_K == 1).
vec3 mp_color_map(vec2 x)
{
    float cx = mp_copy_coord(mp_table_copy_of(0, 0), mp_table_u(0, x.x));
#if MP_K == 1
    return mp_table_fetch(cx, 0.5);
#else
    return mp_table_fetch(cx, mp_copy_coord(mp_table_copy_of(1, 0), mp_table_u(1, x.y)));
#endif
}
