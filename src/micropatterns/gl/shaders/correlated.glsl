// correlated.glsl — S(μ, Σ) with the full 2×2 covariance, from the diagonal table.
// Mirrors micropatterns/core/correlated.py (split_covariance, correlated_lookup); the derivation
// and the measured choice of the rule are in docs/correlated.md.
//
//   Σ = (1 − |ρ|)·diag(σ²) + |ρ|·v vᵀ,  v = (σ1, sign(ρ)·σ2),  so
//   S(μ, Σ) = E_z[ S_diag(μ + z·√|ρ|·v ; (1 − |ρ|)·σ²) ],  z ~ N(0, 1),
// taken with the host's n-point rule (mp_corr_node: z_i, w_i; correlated.node_rule).
//
// Defines: MP_CORR_NODES (nodes of the rule, from correlated.DEFAULT_NODES).

#include "colortable.glsl"

#ifndef MP_CORR_NODES
#error "MP_CORR_NODES must be defined by the host (micropatterns.gl)"
#endif

uniform vec2 mp_corr_node[MP_CORR_NODES];   // (z_i, w_i) of the rule

// mp_split_covariance — mirrors correlated.split_covariance.
//   var  : variances σ² (negative estimates count as 0), field units².
//   cov  : Σ12, field units²; |ρ| is clipped to 1.
//   rvar : residual variances (1 − |ρ|)·σ², for the diagonal table.
//   returns the step √|ρ|·v of one standard deviation of z.
vec2 mp_split_covariance(vec2 var, float cov, out vec2 rvar)
{
    vec2 v = max(var, 0.0);
    vec2 sd = sqrt(v);
    float prod = sd.x * sd.y;
    float rho = prod > 0.0 ? clamp(cov / prod, -1.0, 1.0) : 0.0;
    float a = abs(rho);
    rvar = v * (1.0 - a);
    return sqrt(a) * vec2(sd.x, rho < 0.0 ? -sd.y : sd.y);
}

// mp_color_table_full — mirrors correlated.correlated_lookup for a 2D table (a 1D table has
// no cross term: the diagonal lookup). Linear RGB.
//   mean : footprint mean, field units;  var : σ²;  cov : Σ12.
vec3 mp_color_table_full(vec2 mean, vec2 var, float cov)
{
#if MP_K == 1
    return mp_color_table_var(mean, max(var, 0.0));
#else
    vec2 rvar;
    vec2 step = mp_split_covariance(var, cov, rvar);
    vec3 sum = vec3(0.0);
    int i = 0;
    do {
        vec2 node = mp_corr_node[i];
        sum += node.y * mp_color_table_var(mean + node.x * step, rvar);
    } while (++i < MP_CORR_NODES);
    return sum;
#endif
}
