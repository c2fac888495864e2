// colortable.glsl — the pre-filtered colour map S(μ, σ) (METHOD §5). Mirrors
// micropatterns/core/colorfilter.py (SigmaAxis.sigma_level, SigmaAxis.taps, ColorTable.lookup).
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
#error "MP_MAX_COPIES must be defined by the host (micropatterns.gl)"
#endif

uniform sampler2D mp_table;
uniform vec2 mp_table_texel;                 // 1 / (atlas width, atlas height)
// Per axis a: (lo, 1 / (hi − lo), sigmas[1]², 0.5 / log2(ratio)) of SigmaAxis a.
uniform vec4 mp_table_axis[2];
// Per axis a: (1 / (ratio² − 1), len(sigmas) − 2): the rest of the σ ladder, which is
// geometric (SigmaAxis.make: sigmas[k]² = sigmas[1]² · ratio^(2(k − 1)) for k ≥ 1), so
// the blend weight needs no per-copy data.
uniform vec2 mp_table_ladder[2];
// Where copy k of axis a and the copy after it sit, at index a * MP_MAX_COPIES + k:
// (offsets[k], sizes[k], offsets[k + 1], sizes[k + 1]), texels. One entry per lookup and
// axis: a dynamically indexed uniform read costs a gather per lane on SIMD
// implementations (llvmpipe measured ~1 ms per read per 1024² frame).
uniform vec4 mp_table_copy[2 * MP_MAX_COPIES];

// mp_table_copy_of — the packed entry of copy k of axis a (copy k in .xy, copy k + 1 in .zw).
vec4 mp_table_copy_of(int axis, int k)
{
    return mp_table_copy[axis * MP_MAX_COPIES + k];
}

// mp_sigma_level_var — mirrors SigmaAxis.sigma_level, from the variance σ² (no square root:
// the level is log_ratio(σ / σ₁) = ½ log2(σ² / σ₁²) / log2(ratio), the blend is linear in σ²).
//   axis : 0 (x, noise 1) or 1 (y, noise 2).
//   variance : σ² along the axis (≥ 0), domain units².
//   t    : blend weight towards the copy above σ.
//   returns the packed entry of the copy below σ (k = 0 .. n − 2) and the next one.
vec4 mp_sigma_level_var(int axis, float variance, out float t)
{
    vec4 ax = mp_table_axis[axis];
    vec2 ladder = mp_table_ladder[axis];
    float var = max(variance, 0.0);   // a local, not the parameter: see mp_pcg2d (hash.glsl)
    int k = 0;
    if (var >= ax.z) k = int(floor(log2(var / ax.z) * ax.w + 1e-6)) + 1;
    k = clamp(k, 0, int(ladder.y));
    // (σ² − σk²) / (σk+1² − σk²), with σ0 = 0 and σk+1² = ratio² σk² above it.
    float s2 = k == 0 ? 0.0 : ax.z * exp2(float(k - 1) / ax.w);
    t = clamp(k == 0 ? var / ax.z : (var / s2 - 1.0) * ladder.x, 0.0, 1.0);
    return mp_table_copy_of(axis, k);
}

// mp_sigma_level — mirrors SigmaAxis.sigma_level: σ (domain units) -> blend weight t and the
// packed entry of the copies around σ.
vec4 mp_sigma_level(int axis, float sigma, out float t)
{
    return mp_sigma_level_var(axis, sigma * sigma, t);
}

// mp_copy_coord — the atlas coordinate (texels, along the axis) of a lookup at normalised
// position u (0..1 over the domain) inside a copy at `offset` with `size` texels:
// offset + clamp(u·size, ½, size − ½). Mirrors the clip of SigmaAxis.taps
// (x = clip(u·n − ½, 0, n − 1), coordinate = x + ½).
float mp_copy_coord(float offset, float size, float u)
{
    return offset + clamp(u * size, 0.5, size - 0.5);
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
    float tx;
    vec4 cx = mp_sigma_level_var(0, var.x, tx);
    float ux = mp_table_u(0, mean.x);
    float x0 = mp_copy_coord(cx.x, cx.y, ux);
    float x1 = mp_copy_coord(cx.z, cx.w, ux);
#if MP_K == 1
    return mix(mp_table_fetch(x0, 0.5), mp_table_fetch(x1, 0.5), tx);
#else
    float ty;
    vec4 cy = mp_sigma_level_var(1, var.y, ty);
    float uy = mp_table_u(1, mean.y);
    float y0 = mp_copy_coord(cy.x, cy.y, uy);
    float y1 = mp_copy_coord(cy.z, cy.w, uy);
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
    vec4 c0 = mp_table_copy_of(0, 0);
    float cx = mp_copy_coord(c0.x, c0.y, mp_table_u(0, x.x));
#if MP_K == 1
    return mp_table_fetch(cx, 0.5);
#else
    vec4 c1 = mp_table_copy_of(1, 0);
    return mp_table_fetch(cx, mp_copy_coord(c1.x, c1.y, mp_table_u(1, x.y)));
#endif
}
