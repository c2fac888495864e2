// srgb.glsl — display encoding. Mirrors micropatterns/core/colormap.py (linear_to_srgb).

// mp_linear_to_srgb — mirrors colormap.linear_to_srgb: IEC 61966-2-1, input clipped to [0, 1].
vec3 mp_linear_to_srgb(vec3 colour)
{
    // A local, not the parameter: see mp_pcg2d (hash.glsl).
    vec3 c = clamp(colour, 0.0, 1.0);
    vec3 lo = c * 12.92;
    vec3 hi = 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055;
    return mix(hi, lo, vec3(lessThanEqual(c, vec3(0.0031308))));
}
