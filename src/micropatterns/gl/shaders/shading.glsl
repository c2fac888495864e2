// shading.glsl — normal-map filtering: LEAN mapping of the noise slopes (METHOD §7).
// Mirrors micropatterns/shading/ (lean.py, cpu.py) function for function; the derivation is in
// docs/shading.md. Radiance is a scalar, in units of the light's irradiance.
//
// Slope covariances are packed as vec3 (σxx, σyy, σxy).

#include "scene.glsl"
#include "estimate.glsl"
#include "strata.glsl"

uniform vec3 mp_shading_light;        // Lighting.light: unit vector towards the light
uniform vec3 mp_shading_sweep_view;   // Lighting.sweep_view: towards the viewer of the sweep
uniform float mp_shading_irradiance;  // Lighting.irradiance (E)
uniform float mp_shading_albedo;      // Lighting.albedo (ρ)
uniform float mp_shading_f0;          // Lighting.f0
uniform float mp_shading_roughness;   // Lighting.roughness (base Beckmann α)
uniform float mp_shading_amplitude;   // Lighting.amplitude (a)

// mp_slopes — mirrors shading.lean.slopes: b = a · (N − ē).
vec2 mp_slopes(vec2 values, float amplitude)
{
    return amplitude * (values - mp_field_mean);
}

// mp_slope_covariance — mirrors shading.lean.slope_covariance: a² Σ + (α²/2) I, the cross term
// clipped to |c| ≤ √(v1 v2) (dropped when !full).
vec3 mp_slope_covariance(vec2 var, float cov, float amplitude, float roughness, bool full)
{
    vec2 v = max(var, 0.0);
    float lim = sqrt(v.x * v.y);
    float c = full ? clamp(cov, -lim, lim) : 0.0;
    float base = 0.5 * roughness * roughness;
    float a2 = amplitude * amplitude;
    return vec3(a2 * v + base, a2 * c);
}

// mp_slope_normal — mirrors shading.lean.slope_normal: normalize(−b1, −b2, 1).
vec3 mp_slope_normal(vec2 b)
{
    return normalize(vec3(-b, 1.0));
}

// mp_half_vector — mirrors shading.lean.half_vector.
vec3 mp_half_vector(vec3 l, vec3 v)
{
    return normalize(l + v);
}

// mp_facet_slope — mirrors shading.lean.facet_slope: slope of the facet of normal h.
vec2 mp_facet_slope(vec3 h)
{
    return -h.xy / max(h.z, 1e-4);
}

// mp_beckmann_slope_pdf — mirrors shading.lean.beckmann_slope_pdf: the anisotropic Beckmann
// distribution of slopes (a Gaussian density, per unit slope area) at s.
float mp_beckmann_slope_pdf(vec2 s, vec2 mean, vec3 cov)
{
    vec2 d = s - mean;
    float det = max(cov.x * cov.y - cov.z * cov.z, 1e-30);
    float q = (cov.y * d.x * d.x - 2.0 * cov.z * d.x * d.y + cov.x * d.y * d.y) / det;
    return exp(-0.5 * q) / (6.283185307179586 * sqrt(det));
}

// mp_specular_scale — mirrors shading.lean.specular_scale: F0 · l_z / (4 (l·h)² h_z⁴).
float mp_specular_scale(vec3 l, vec3 v, float f0)
{
    vec3 h = mp_half_vector(l, v);
    float lh = max(dot(l, h), 1e-4);
    float hz = max(h.z, 1e-4);
    float hz2 = hz * hz;
    return f0 * max(l.z, 0.0) / (4.0 * lh * lh * hz2 * hz2);
}

// mp_diffuse — mirrors shading.lean.diffuse: (ρ/π) · max(n·l, 0).
float mp_diffuse(vec3 n, vec3 l, float albedo)
{
    return albedo / 3.141592653589793 * max(dot(n, l), 0.0);
}

// mp_shade — mirrors shading.lean.shade: radiance of a patch with Gaussian micro-slopes.
//   mean_slope, cov_slope : the slope distribution (base roughness included).
//   v : unit vector towards the viewer.
float mp_shade(vec2 mean_slope, vec3 cov_slope, vec3 v)
{
    vec3 l = mp_shading_light;
    vec2 s_h = mp_facet_slope(mp_half_vector(l, v));
    float spec = mp_specular_scale(l, v, mp_shading_f0) * mp_beckmann_slope_pdf(s_h, mean_slope, cov_slope);
    return mp_shading_irradiance * (mp_diffuse(mp_slope_normal(mean_slope), l, mp_shading_albedo) + spec);
}

// mp_shade_values — mirrors shading.lean.shade_values: the unfiltered radiance of noise values.
float mp_shade_values(vec2 values, vec3 v)
{
    vec3 base = mp_slope_covariance(vec2(0.0), 0.0, 1.0, mp_shading_roughness, true);
    return mp_shade(mp_slopes(values, mp_shading_amplitude), base, v);
}

// mp_shade_moments — mirrors shading.lean.shade_moments: the filtered radiance of footprint
// moments g. mode: 1 mean (base roughness only), 2 lean-diag (variances), 3 lean (full Σ).
float mp_shade_moments(MpGauss g, vec3 v, int mode)
{
    vec2 var = mode == 1 ? vec2(0.0) : g.var;
    float cov = mode == 3 ? g.cov : 0.0;
    vec3 a = mp_slope_covariance(var, cov, mp_shading_amplitude, mp_shading_roughness, mode == 3);
    return mp_shade(mp_slopes(g.mean, mp_shading_amplitude), a, v);
}

// mp_shade_probes — mirrors shading.cpu.shade_probes: the average over the footprint's probes of
// mp_shade_moments of each probe's own estimate (a mixture of slope Gaussians).
float mp_shade_probes(vec2 uv, vec2 dx, vec2 dy, vec3 v, int mode, int probes, int max_aniso)
{
    MpProbeGrid G = mp_probe_grid(uv, dx, dy, mp_probe_layout(dx, dy, mp_side, probes, max_aniso, 1));
    float sum = 0.0;
    int is = 0, it = 0;
    for (int n = G.ns * G.nt; n > 0; --n) {   // counted, not do-while: see mp_probe_next
        sum += mp_shade_moments(mp_texel_estimate(mp_probe_at(G, is, it), G.lod), v, mode);
        mp_probe_next(G, is, it);
    }
    return sum / float(G.ns * G.nt);
}

// mp_view_direction — mirrors shading.cpu.view_directions: towards the eye from the plane point
// (uv / scale, 0); the orthographic sweep has no eye and uses mp_shading_sweep_view.
vec3 mp_view_direction(vec2 uv)
{
    if (mp_view_kind == 1) return mp_shading_sweep_view;
    return normalize(mp_view_eye - vec3(uv / mp_view_scale, 0.0));
}

// mp_shading_reference — mirrors shading.cpu.reference_radiance: the average of mp_shade_values
// over an n × n jittered stratified grid of the footprint (mp_stratum_offset's jitter, not
// numpy's: equal to the CPU's within Monte-Carlo noise), at the pixel centre's view v.
float mp_shading_reference(vec2 uv, vec2 dx, vec2 dy, vec3 v, uvec2 pixel, int n, uint seed)
{
    float sum = 0.0;
    int s = 0;
    do {   // n ≥ 1, a uniform (the same for every pixel): do-while is safe here (see mp_probe_next)
        vec2 st = mp_stratum_offset(pixel, s, n, seed);
        sum += mp_shade_values(mp_tiling_and_blending(uv + st.x * dx + st.y * dy), v);
    } while (++s < n * n);
    return sum / float(n * n);
}
