// slopes.glsl — a shiny pattern's slope pair: the footprint's mean slope and slope covariance,
// the filtered normal, and the roughness its covariance adds, mapped onto an engine's GGX.
// Mirrors micropatterns/core/slopes.py (the pair) and micropatterns/shading/ggx.py (the mapping)
// statement for statement; the derivation and its measured error are in docs/shading.md.
//
// The slope pair is two more channels of the pattern's noise vector field: read through the
// colour noises' own tiles (mp_tile_positions: the same offsets and blending weights) and over
// the colour estimator's probes (mp_probes, mp_max_aniso, mp_split). Its values are slopes
// (rise over run, never Gaussianised), stored centred. Slope covariances are packed as vec3
// (sxx, syy, sxy); a tangent-space normal has x along the texture's u, y along v, z up.

#include "pattern.glsl"

// The slope pair's moment pyramid, RGBA = (E1, E2, V1, V2) of the centred slopes (raw form:
// M1, M2 instead of V1, V2), every level; sampled as mp_moments (REPEAT, LINEAR_MIPMAP_LINEAR).
uniform sampler2D mp_slope_moments;
// Its covariance pyramid, R = C12 (raw form: X12), same levels and sampler.
uniform sampler2D mp_slope_covariance;
// The slope pair's global mean (SlopePair.mean: 0 up to rounding, the slopes are centred).
uniform vec2 mp_slope_mean;

// mp_slope_var — the block variances of a fetched slope texel (MomentPyramid.split).
vec2 mp_slope_var(vec4 t)
{
    vec2 v = t.zw;
#if MP_RAW_MOMENTS
    v -= t.xy * t.xy;
#endif
    return v;
}

// mp_slope_cov — the block covariance of the slopes at (p, lod); t the slope texel fetched there.
float mp_slope_cov(vec2 p, float lod, vec4 t)
{
    float c = textureLod(mp_slope_covariance, p, lod).x;
#if MP_RAW_MOMENTS
    c -= t.x * t.y;
#endif
    return c;
}

// mp_slope_texel_estimate — mirrors estimate.texel_estimate for the slope pair (eq. 51, 54, 58)
// with the colour noises' tiles.
MpGauss mp_slope_texel_estimate(vec2 uv, float lod)
{
    MpTiles t = mp_tile_positions(uv);
    vec4 a = textureLod(mp_slope_moments, t.p0, lod);
    vec4 b = textureLod(mp_slope_moments, t.p1, lod);
    vec4 c = textureLod(mp_slope_moments, t.p2, lod);
    vec3 w2 = t.w * t.w;
    MpGauss g;
    g.mean = mp_slope_mean + t.w.x * a.xy + t.w.y * b.xy + t.w.z * c.xy;
    g.var = w2.x * mp_slope_var(a) + w2.y * mp_slope_var(b) + w2.z * mp_slope_var(c);
    g.cov = w2.x * mp_slope_cov(t.p0, lod, a) + w2.y * mp_slope_cov(t.p1, lod, b) + w2.z * mp_slope_cov(t.p2, lod, c);
    return g;
}

// mp_filtered_slopes — mirrors SlopePair.moments: the footprint's mean slope and slope
// covariance (sxx, syy, sxy), collapsed over the colour estimator's probes (eq. 52, 55, 56).
void mp_filtered_slopes(vec2 uv, vec2 dx, vec2 dy, out vec2 mean, out vec3 cov)
{
    MpProbeGrid G = mp_probe_grid(uv, dx, dy, mp_probe_layout(dx, dy, mp_side, mp_probes, mp_max_aniso, mp_split));
    MpCollapse c = mp_collapse_begin();
    int is = 0, it = 0;
    for (int n = G.ns * G.nt; n > 0; --n) {   // counted, not do-while: see mp_probe_next
        mp_collapse_add(c, mp_slope_texel_estimate(mp_probe_at(G, is, it), G.lod));
        mp_probe_next(G, is, it);
    }
    MpGauss g = mp_collapse_end(c);
    mean = g.mean;
    cov = vec3(g.var, g.cov);
}

// mp_mean_normal — mirrors ggx.mean_normal: normalize(-bx, -by, 1).
vec3 mp_mean_normal(vec2 mean)
{
    return normalize(vec3(-mean, 1.0));
}

// mp_slope_lobe — mirrors ggx.slope_lobe: A = cov + (a0^2 / 2) I, a0 = base_roughness^2, the
// variances clipped at 0 and the cross term to |c| <= sqrt(vx vy).
vec3 mp_slope_lobe(vec3 cov, float base_roughness)
{
    float vx = max(cov.x, 0.0);
    float vy = max(cov.y, 0.0);
    float lim = sqrt(vx * vy);
    float c = clamp(cov.z, -lim, lim);
    float a0 = base_roughness * base_roughness;
    float base = 0.5 * a0 * a0;
    return vec3(vx + base, vy + base, c);
}

// mp_ggx_anisotropic — mirrors ggx.ggx_anisotropic: (alpha_t, alpha_b, cos theta, sin theta),
// alpha = sqrt(2 lambda) per axis of A (at most 1), theta the t axis's angle from tangent x.
vec4 mp_ggx_anisotropic(vec3 cov, float base_roughness)
{
    vec3 a = mp_slope_lobe(cov, base_roughness);
    float m = 0.5 * (a.x + a.y);
    float d = 0.5 * (a.x - a.y);
    float r = sqrt(d * d + a.z * a.z);
    float l1 = m + r;
    float l2 = max(m - r, 0.0);
    // atan(0, 0) is undefined in GLSL: an isotropic lobe has no axis, any theta is right.
    float theta = (a.z == 0.0 && a.x == a.y) ? 0.0 : 0.5 * atan(2.0 * a.z, a.x - a.y);
    float at = min(sqrt(2.0 * l1), 1.0);
    float ab = min(sqrt(2.0 * l2), 1.0);
    return vec4(at, ab, cos(theta), sin(theta));
}

// mp_ggx_isotropic — mirrors ggx.ggx_isotropic: one GGX alpha, sqrt(Axx + Ayy), at most 1.
float mp_ggx_isotropic(vec3 cov, float base_roughness)
{
    vec3 a = mp_slope_lobe(cov, base_roughness);
    return min(sqrt(a.x + a.y), 1.0);
}

// mp_engine_roughness — mirrors ggx.engine_roughness: the perceptual roughness sqrt(alpha).
float mp_engine_roughness(float alpha)
{
    return sqrt(alpha);
}

// mp_three_anisotropy — mirrors ggx.three_anisotropy: MeshPhysicalMaterial's (roughness,
// anisotropy, anisotropyRotation) of mp_ggx_anisotropic's vec4.
vec3 mp_three_anisotropy(vec4 aniso)
{
    float strength = sqrt(clamp((aniso.x - aniso.y) / max(1.0 - aniso.y, 1e-6), 0.0, 1.0));
    return vec3(sqrt(aniso.y), strength, atan(aniso.w, aniso.z));
}

// mp_filtered_normal — the tangent-space normal of the footprint's mean slope.
vec3 mp_filtered_normal(vec2 uv, vec2 dx, vec2 dy)
{
    vec2 mean;
    vec3 cov;
    mp_filtered_slopes(uv, dx, dy, mean, cov);
    return mp_mean_normal(mean);
}

// mp_filtered_roughness — MeshStandardMaterial's roughness over the footprint: the engine
// roughness of the isotropic fold of the slope covariance, from the base roughness.
float mp_filtered_roughness(vec2 uv, vec2 dx, vec2 dy, float base_roughness)
{
    vec2 mean;
    vec3 cov;
    mp_filtered_slopes(uv, dx, dy, mean, cov);
    return mp_engine_roughness(mp_ggx_isotropic(cov, base_roughness));
}
