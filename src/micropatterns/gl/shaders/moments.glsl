// moments.glsl — the moment pyramid textures and how to read them. Mirrors
// micropatterns/core/moments.py (MomentPyramid.split) and texture.fetch_trilinear.
//
// Defines: MP_K (1 or 2 noise channels), MP_RAW_MOMENTS (0: centred E, V, C; 1: raw E, M, X),
//          MP_MOMENT_AFFINE (1: values are stored scaled/biased, e.g. RGBA8; undo after filtering).

#ifndef MP_K
#error "MP_K (1 or 2) must be defined by the host (micropatterns.gl)"
#endif

// The pyramid of the CENTRED examples (E0 − ē), uploaded level by level from the CPU chain:
//   MP_K == 2: RGBA = (E1, E2, V1, V2);   MP_K == 1: RG = (E, V).
// REPEAT, LINEAR_MIPMAP_LINEAR: textureLod at a fractional lod is texture.fetch_trilinear.
uniform sampler2D mp_moments;
// MP_K == 2: R = C12, the covariance pyramid (same levels); only read when MP_COVARIANCE.
uniform sampler2D mp_covariance;
// ē, the examples' global means (MomentPyramid.mean); .y unused when MP_K == 1.
uniform vec2 mp_field_mean;
// Stored value = (value − bias) / scale (MP_MOMENT_AFFINE only); filtering is linear, so the
// affine map is undone after the fetch.
uniform vec4 mp_moment_scale;
uniform vec4 mp_moment_bias;
uniform vec2 mp_cov_scale_bias;

// mp_fetch_moments — one trilinear fetch of the moment texture (texture.fetch_trilinear).
//   p   : position in example periods (wrapped by the sampler).
//   lod : mip level (fractional = blend of the two bracketing levels; clamped to [0, L]).
//   returns the stored channels, affine storage undone.
vec4 mp_fetch_moments(vec2 p, float lod)
{
    vec4 t = textureLod(mp_moments, p, lod);
#if MP_MOMENT_AFFINE
    t = t * mp_moment_scale + mp_moment_bias;
#endif
    return t;
}

// mp_moment_mean — the centred block means of a fetched texel (MomentPyramid.split, e).
vec2 mp_moment_mean(vec4 t)
{
#if MP_K == 2
    return t.xy;
#else
    return vec2(t.x, 0.0);
#endif
}

// mp_moment_var — the block variances of a fetched texel (MomentPyramid.split, second),
// converted from raw second moments (V = M − E²) in the raw form.
vec2 mp_moment_var(vec4 t)
{
#if MP_K == 2
    vec2 v = t.zw;
#else
    vec2 v = vec2(t.y, 0.0);
#endif
#if MP_RAW_MOMENTS
    vec2 e = mp_moment_mean(t);
    v -= e * e;
#endif
    return v;
}

// mp_fetch_cov — the block covariance C12 at (p, lod) (MomentPyramid.split, cross);
// t is the moment texel fetched at the same place (needed by the raw form, X − E1·E2).
float mp_fetch_cov(vec2 p, float lod, vec4 t)
{
    float c = textureLod(mp_covariance, p, lod).x;
#if MP_MOMENT_AFFINE
    c = c * mp_cov_scale_bias.x + mp_cov_scale_bias.y;
#endif
#if MP_RAW_MOMENTS
    c -= t.x * t.y;
#endif
    return c;
}
