// gabor.glsl — procedural complex Gabor noise and its closed-form footprint moments.
// Mirrors micropatterns/procedural/gabor.py and gabor_moments.py function for function (GaborNoise uniforms from
// GaborGPU.uniforms). Positions in example periods, frequencies in cycles per period.
//
// Defines: MP_GABOR_FIELD (1: orientation ω(x) = ω₀ + ∇ω·x read per impulse; 0: constant
// orientation, the frequency vector is a uniform).

#include "hash.glsl"

#ifndef MP_GABOR_FIELD
#define MP_GABOR_FIELD 0
#endif

uniform vec2 mp_gabor_f0;            // F (cos ω₀, sin ω₀)
uniform vec3 mp_gabor_orient;        // (F, ω₀, unused) for MP_GABOR_FIELD
uniform vec2 mp_gabor_orient_grad;   // ∇ω, radians per period
uniform float mp_gabor_pb2;          // π b²
uniform float mp_gabor_g;            // envelope variance g = 1 / (2π b²), periods²
uniform float mp_gabor_radius;       // R = cell side, periods
uniform float mp_gabor_scale;        // s (unit variance per component)
uniform int mp_gabor_impulses;       // impulses per cell
uniform uint mp_gabor_seed_word;     // GaborNoise.seed_word

const float MP_TWO_PI = 6.283185307179586;
const float MP_PI2 = 9.869604401089358;   // π²

// mp_gabor_frequency_at — mirrors GaborNoise.frequency_at.
vec2 mp_gabor_frequency_at(vec2 pos)
{
#if MP_GABOR_FIELD
    float w = mp_gabor_orient.y + dot(pos, mp_gabor_orient_grad);
    return mp_gabor_orient.x * vec2(cos(w), sin(w));
#else
    return mp_gabor_f0;
#endif
}

// mp_inv2 — mirrors gabor_moments._inv2: inverse of a 2×2 matrix and its determinant.
mat2 mp_inv2(mat2 a, out float det)
{
    det = a[0][0] * a[1][1] - a[1][0] * a[0][1];
    return mat2(a[1][1], -a[0][1], -a[1][0], a[0][0]) / det;
}

// mp_gabor_filtered_kernel — mirrors gabor_moments.filtered_kernel (Lagae et al. 2009, eq. 10):
// exp(−|y|²/(2g)) e^{2πi f·y} convolved with N(0, cov) is exp(la − ½ yᵀ P⁻¹ y) e^{2πi m·y}.
//   returns la; prec = P⁻¹; m = g P⁻¹ f.
float mp_gabor_filtered_kernel(vec2 f, float g, mat2 cov, out mat2 prec, out vec2 m)
{
    float det;
    prec = mp_inv2(mat2(g) + cov, det);
    m = g * (prec * f);
    float c = g * dot(f, (prec * cov) * f);
    return log(g) - 0.5 * log(det) - 2.0 * MP_PI2 * c;
}

// mp_gabor_local — the point in cell units: returns its position in its cell ([0, 1)²) and
// sets that cell (as gabor.impulses_around).
vec2 mp_gabor_local(vec2 uv, out vec2 cell0)
{
    vec2 gcell = uv / mp_gabor_radius;
    cell0 = floor(gcell);
    return gcell - cell0;
}

// mp_gabor_cell_seed — cell c9 (0..8, the order of gabor.impulses_around: rows of offsets
// −1..1) of the 3 × 3 around cell0: its offset, the cell, and the start of its impulse chain.
uvec2 mp_gabor_cell_seed(vec2 cell0, int c9, out vec2 off, out vec2 cell)
{
    off = vec2(float(c9 % 3 - 1), float(c9 / 3 - 1));
    cell = cell0 + off;
    return mp_pcg2d(uvec2(ivec2(cell)) ^ uvec2(mp_gabor_seed_word));
}

// mp_gabor_next_impulse — one step of gabor.impulses_around: advances the chain h; returns
// the impulse's position in its cell ([0, 1)², cell units) and sets its phase φ / 2π.
vec2 mp_gabor_next_impulse(inout uvec2 h, out float phase)
{
    h = mp_pcg2d(h);
    phase = float(((h.x & 255u) << 8u) | (h.y & 255u)) * (1.0 / 65536.0);
    return mp_unit24(h);
}

// mp_gabor_sum — mirrors gabor.impulse_sum with, when `filtered`, the kernel of
// gabor_moments._normalised_mean (filtered_kernel under cov, its log amplitude shifted by
// −la_shift) and otherwise gabor._gabor_kernel. Impulses of the 3 × 3 cells around uv, in
// the order of gabor.impulses_around. Returns s · Σ (Re, Im).
vec2 mp_gabor_sum(vec2 uv, bool filtered, mat2 cov, float la_shift)
{
    float r = mp_gabor_radius;
    vec2 cell0;
    vec2 local = mp_gabor_local(uv, cell0);
    float g = mp_gabor_g;
    // Constant orientation: the filtered kernel is the same for every impulse.
    mat2 prec = mat2(0.0);
    vec2 m = vec2(0.0);
    float la = 0.0;
    if (filtered) la = mp_gabor_filtered_kernel(mp_gabor_f0, g, cov, prec, m);
    vec2 acc = vec2(0.0);
    for (int c9 = 0; c9 < 9; ++c9) {
        vec2 off, cell;
        uvec2 h = mp_gabor_cell_seed(cell0, c9, off, cell);
        for (int k = 0; k < mp_gabor_impulses; ++k) {
            float phase;
            vec2 u = mp_gabor_next_impulse(h, phase);
            vec2 d = (local - off - u) * r;
            float d2 = dot(d, d);
            if (d2 >= r * r) continue;
            vec2 f = mp_gabor_frequency_at((cell + u) * r);
            float env, arg;
            if (filtered) {
#if MP_GABOR_FIELD
                la = mp_gabor_filtered_kernel(f, g, cov, prec, m);
#endif
                env = exp(la - la_shift - 0.5 * dot(d, prec * d));
                arg = MP_TWO_PI * dot(m, d);
            } else {
                env = exp(-mp_gabor_pb2 * d2);
                arg = MP_TWO_PI * dot(f, d);
            }
            float a = MP_TWO_PI * phase + arg;
            acc += env * vec2(cos(a), sin(a));
        }
    }
    return mp_gabor_scale * acc;
}

// mp_gabor_noise — mirrors gabor.gabor_noise: (Re N, Im N) at uv, unit variance each.
vec2 mp_gabor_noise(vec2 uv)
{
    return mp_gabor_sum(uv, false, mat2(0.0), 0.0);
}

// mp_gabor_mean_statistics — mirrors gabor_moments.mean_statistics: la_v = log(E|μ|² / 2),
// r1 = E_F|C|² / v, r2 = E_F C² / v of the footprint covariance cov (periods²).
void mp_gabor_mean_statistics(vec2 uv, mat2 cov, out float la_v, out float r1, out float r2)
{
    vec2 f = mp_gabor_frequency_at(uv);
    float g2 = 2.0 * mp_gabor_g;
    mat2 prec_v, prec;
    vec2 m_v, m;
    la_v = mp_gabor_filtered_kernel(f, g2, 2.0 * cov, prec_v, m_v);
    float la_c = mp_gabor_filtered_kernel(f, g2, cov, prec, m);
    float det_b;
    mat2 binv = mp_inv2(mat2(1.0) + 2.0 * (cov * prec), det_b);
    vec2 t = 2.0 * MP_TWO_PI * m;
    r1 = 2.0 * exp(2.0 * la_c - la_v) / sqrt(det_b);
    r2 = r1 * exp(-0.5 * dot(t, (binv * cov) * t));
}

// Footprint moments of (Re, Im): mean, and covariance (var.x, var.y, cov).
struct MpGaborMoments {
    vec2 mean;
    vec2 var;
    float cov;
};

// mp_gabor_moments_of_mean — mirrors gabor_moments.moments_of_mean: the moments from the
// normalised mean z = μ / √v (as (Re, Im)) and the constants of mp_gabor_mean_statistics.
MpGaborMoments mp_gabor_moments_of_mean(vec2 z, float la_v, float r1, float r2)
{
    vec2 mu = 1.4142135623730951 * exp(0.5 * la_v) * z;
    float e_abs = max(2.0 - r1 + r1 * dot(z, z), dot(mu, mu));
    vec2 e_sq = r2 * vec2(z.x * z.x - z.y * z.y, 2.0 * z.x * z.y);
    MpGaborMoments o;
    o.mean = mu;
    o.var = max(0.5 * vec2(e_abs + e_sq.x, e_abs - e_sq.x) - mu * mu, 0.0);
    float lim = sqrt(o.var.x * o.var.y);
    o.cov = clamp(0.5 * e_sq.y - mu.x * mu.y, -lim, lim);
    return o;
}

// mp_gabor_moments — mirrors gabor_moments._moments_flat (gabor.footprint_moments).
//   uv, dx, dy : pixel centre and parallelogram edges, periods.
MpGaborMoments mp_gabor_moments(vec2 uv, vec2 dx, vec2 dy)
{
    mat2 cov = (outerProduct(dx, dx) + outerProduct(dy, dy)) / 12.0;   // footprint_covariance
    float la_v, r1, r2;
    mp_gabor_mean_statistics(uv, cov, la_v, r1, r2);
    vec2 z = mp_gabor_sum(uv, true, cov, 0.5 * la_v) * 0.7071067811865476;
    return mp_gabor_moments_of_mean(z, la_v, r1, r2);
}

// mp_cmul — complex product of (Re, Im) pairs.
vec2 mp_cmul(vec2 a, vec2 b)
{
    return vec2(a.x * b.x - a.y * b.y, a.x * b.y + a.y * b.x);
}

// mp_gabor_quadrant_factors — the per-quadrant constants exp(−½δᵀQδ) e^{2πi m·δ} of
// mp_gabor_mixture's factored kernel, as (Re, Im).
void mp_gabor_quadrant_factors(vec2 m, mat2 prec, vec2 delta[4], out vec2 c[4])
{
    for (int k = 0; k < 4; ++k) {
        float ang = MP_TWO_PI * dot(m, delta[k]);
        c[k] = exp(-0.5 * dot(delta[k], prec * delta[k])) * vec2(cos(ang), sin(ang));
    }
}

// mp_gabor_mixture — mirrors gabor_moments._mixture_flat (gabor.footprint_mixture): the moments of
// the four quadrant sub-footprints (centres uv + δ_k, δ = (∓¼dx ∓ ¼dy) in the order of
// gabor_moments.QUADRANTS, edges dx/2, dy/2) from ONE pass over the impulses, each quadrant with
// the impulses within R of its own centre. The CPU evaluates each quadrant's kernel at
// d + δ_k; here the same value is factored, exp(−½(d+δ)ᵀQ(d+δ)) e^{2πi m·(d+δ)} =
// [exp(−½dᵀQd) e^{2πi m·d}] · exp(−dᵀQδ) · [exp(−½δᵀQδ) e^{2πi m·δ}], so an impulse costs
// three exponentials and one sine/cosine for all four quadrants (the last bracket is per
// pixel under a constant orientation).
void mp_gabor_mixture(vec2 uv, vec2 dx, vec2 dy, out MpGaborMoments q[4])
{
    mat2 cov = (outerProduct(dx, dx) + outerProduct(dy, dy)) / 48.0;   // footprint_covariance(dx/2, dy/2)
    float la_v, r1, r2;
    mp_gabor_mean_statistics(uv, cov, la_v, r1, r2);
    vec2 a = 0.25 * dx;
    vec2 b = 0.25 * dy;
    vec2 delta[4] = vec2[4](-a - b, a - b, -a + b, a + b);
    float g = mp_gabor_g;
    mat2 prec;
    vec2 m;
    float la = mp_gabor_filtered_kernel(mp_gabor_f0, g, cov, prec, m);
    vec2 c[4];
    mp_gabor_quadrant_factors(m, prec, delta, c);
    float r = mp_gabor_radius;
    vec2 cell0;
    vec2 local = mp_gabor_local(uv, cell0);
    vec2 z[4] = vec2[4](vec2(0.0), vec2(0.0), vec2(0.0), vec2(0.0));
    for (int c9 = 0; c9 < 9; ++c9) {
        vec2 off, cell;
        uvec2 h = mp_gabor_cell_seed(cell0, c9, off, cell);
        for (int i = 0; i < mp_gabor_impulses; ++i) {
            float phase;
            vec2 u = mp_gabor_next_impulse(h, phase);
            vec2 d = (local - off - u) * r;
#if MP_GABOR_FIELD
            la = mp_gabor_filtered_kernel(mp_gabor_frequency_at((cell + u) * r), g, cov, prec, m);
            mp_gabor_quadrant_factors(m, prec, delta, c);
#endif
            vec2 pd = prec * d;
            float ang = MP_TWO_PI * (phase + dot(m, d));
            vec2 base = exp(la - 0.5 * la_v - 0.5 * dot(d, pd)) * vec2(cos(ang), sin(ang));
            float ea = exp(-dot(pd, a));
            float eb = exp(-dot(pd, b));
            float f[4] = float[4](1.0 / (ea * eb), ea / eb, eb / ea, ea * eb);   // exp(−dᵀQδ_k)
            for (int k = 0; k < 4; ++k) {
                vec2 dk = d + delta[k];
                if (dot(dk, dk) < r * r) z[k] += f[k] * mp_cmul(base, c[k]);
            }
        }
    }
    for (int k = 0; k < 4; ++k)
        q[k] = mp_gabor_moments_of_mean(z[k] * (mp_gabor_scale * 0.7071067811865476), la_v, r1, r2);
}
