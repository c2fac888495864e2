"""Colour filtering with the full 2×2 covariance (METHOD §5.2, "an open improvement").

The pre-filtered table :class:`~micropatterns.core.colorfilter.ColorTable` answers
S_diag(μ; σ1, σ2) = E[C(X)] for X ~ N(μ, diag(σ1², σ2²)) only: it ignores the
cross-covariance. Inside a footprint the two noises are often strongly correlated (the
authors' camouflage pair: |ρ| ≈ 0.6 at footprints ≤ 8; their phasor pair: 0.8), and a
diagonal Gaussian then spreads the colour over a box where the noise values only cover a
thin ellipse.

Split, exact in distribution. With ρ = Σ12 / (σ1 σ2) and v = (σ1, sign(ρ) σ2),

    Σ = (1 − |ρ|) · diag(σ1², σ2²)  +  |ρ| · v vᵀ ,

both terms positive semi-definite for |ρ| ≤ 1. So X = μ + Y + z·√|ρ|·v with
Y ~ N(0, (1 − |ρ|) diag(σ1², σ2²)) and z ~ N(0, 1) independent has exactly the law
N(μ, Σ), and

    S_full(μ, Σ) = E_z[ S_diag(μ + z √|ρ| v ; √(1 − |ρ|) σ1, √(1 − |ρ|) σ2) ] ,

a 1D Gaussian expectation along the correlation direction of lookups in the SAME diagonal
table with less blur: no new table, no rotated copies. It is taken with a symmetric
n-point rule of unit variance (:func:`strata_rule` by default, :func:`hermite_rule` as
the alternative); any such rule is exact when z ↦ S_diag(μ + z·a; …) is a polynomial of
degree ≤ 3, which it is for every colour map of degree ≤ 3 (S_diag of a polynomial is a
polynomial of the same degree in μ): linear and quadratic maps are exact for n ≥ 2.
At ρ = 0 every node sits at μ with the full σ and the weights sum to 1: the rule is the
diagonal lookup. At |ρ| = 1 the residual blur is zero and the Gaussian is degenerate on
the line μ + z v: the nodes are then point samples of the unblurred map along that line,
a coarse line quadrature (the weak spot of small n).

Measured choice (docs/correlated.md, ``scripts/correlated_study.py``): against the
supersampled reference, equal-weight strata means beat Gauss–Hermite at equal node count,
and 3 nodes (0, ±√(3/2)) already bring the exact-moment error on the authors' inputs to
0.35–0.60 of the diagonal filter's at footprints 1–8 (512² evaluation); 4 nodes gain
another ~10 % at 4/3 the cost.

Cost: one diagonal lookup of a 2D table is 4 bilinear fetches of the atlas (2 σ1 copies ×
2 σ2 copies, each bilinear in position); the correlated one is n such lookups (12 for the
default n = 3) plus a few flops for the split.

Alternatives measured and not kept: the eigenbasis split Σ = λ_min·I + (λ_max − λ_min) e eᵀ
(also diagonal + rank one; the same as the split above when σ1 = σ2, worse otherwise with
the same 3-node rule) and
the shear (conditional) split X1 = μ1 + σ1 z, X2 | z ~ N(μ2 + ρ σ2 z, (1 − ρ²) σ2²), which
leaves no blur at all along x1 and fails as ρ → 0.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..errors import MicropatternsError

#: Nodes of the default rule (chosen by measurement, docs/correlated.md).
DEFAULT_NODES = 3
#: Largest node count accepted.
MAX_NODES = 16
FILTERS = ("diagonal", "correlated")


@lru_cache(maxsize=None)
def hermite_rule(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights of E[f(z)], z ~ N(0, 1), by n-point Gauss–Hermite quadrature.

    Parameters
    ----------
    n : int
        Number of nodes, 1 … :data:`MAX_NODES`.

    Returns
    -------
    z : (n,) float64
        Nodes, in standard deviations, symmetric about 0 (odd n has z = 0).
    w : (n,) float64
        Weights, positive, summing to 1. Exact for polynomials of degree ≤ 2n − 1.
    """
    n = _check_nodes(n)
    z, w = np.polynomial.hermite_e.hermegauss(n)
    w = w / w.sum()  # the e^{−z²/2} weights integrate to √(2π): normalise to a probability
    return _frozen(z, w)


@lru_cache(maxsize=None)
def strata_rule(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Equal-weight sigma points for E[f(z)], z ~ N(0, 1): the default rule.

    Cut N(0, 1) into n strata of probability 1/n, take each stratum's conditional mean
    m_i = n·(φ(a_i) − φ(a_{i+1})), and scale them by 1/√(Σ m_i²/n) so the rule has unit
    variance. Symmetric, so all odd moments vanish: exact for polynomials of degree ≤ 3
    (enough for quadratic colour maps at any n ≥ 2), where Gauss–Hermite reaches 2n − 1.
    Why then: the colour maps of interest have sharp edges, and once |ρ| → 1 leaves
    little residual blur the integrand along the line is nearly a step. Gauss–Hermite puts
    most of its weight on a few central nodes (n = 3: 2/3 on z = 0), so a step near μ
    moves the result by that much; here no node weighs more than 1/n. Against the
    supersampled reference of the camouflage inputs it has 0.53–0.73 of Gauss–Hermite's
    exact-moment error at n = 3 (docs/correlated.md).

    Returns
    -------
    z : (n,) float64
        Nodes in standard deviations, increasing; n = 3 gives 0, ±√(3/2).
    w : (n,) float64
        All 1/n.
    """
    # Lazy: scipy.stats takes about 1.8 s to import here (python -X importtime), and only
    # this rule needs it.
    from scipy.stats import norm

    n = _check_nodes(n)
    edges = norm.ppf(np.linspace(0.0, 1.0, n + 1))
    pdf = norm.pdf(edges)
    m = (pdf[:-1] - pdf[1:]) * n
    m = 0.5 * (m - m[::-1])  # exact symmetry (the middle node of odd n is exactly 0)
    w = np.full(n, 1.0 / n)
    var = float(np.sum(w * m * m))
    z = m / np.sqrt(var) if var > 0 else m
    return _frozen(z, w)


RULES = {"strata": strata_rule, "hermite": hermite_rule}
DEFAULT_RULE = "strata"


def _check_nodes(n) -> int:
    if int(n) != n or not 1 <= int(n) <= MAX_NODES:
        raise ValueError(f"nodes={n}: use an integer from 1 to {MAX_NODES}")
    return int(n)


def _frozen(z, w):
    z, w = np.array(z, dtype=np.float64), np.array(w, dtype=np.float64)
    z.setflags(write=False)
    w.setflags(write=False)
    return z, w


def node_rule(nodes: int = DEFAULT_NODES, rule: str = DEFAULT_RULE):
    """Nodes and weights ``(n,)``, ``(n,)`` of the named 1D rule (``"strata"`` or ``"hermite"``)."""
    if rule not in RULES:
        raise ValueError(f"rule {rule!r}: use one of {', '.join(RULES)}")
    return RULES[rule](nodes)


def split_covariance(cov: np.ndarray):
    """The split Σ = (1 − |ρ|)·diag(σ²) + |ρ|·v vᵀ of 2×2 covariances.

    Parameters
    ----------
    cov : (..., 2, 2) float
        Covariances, field units². Negative variances (rounding of estimates) count as 0,
        and |ρ| is clipped to 1 (an estimate may exceed Cauchy–Schwarz by rounding).

    Returns
    -------
    sigma : (..., 2) float64
        Residual per-axis standard deviations √(1 − |ρ|)·σ_i, for the diagonal table.
    step : (..., 2) float64
        √|ρ|·v = √|ρ|·(σ1, sign(ρ)·σ2): the displacement of one standard deviation of z.
    """
    cov = np.asarray(cov, dtype=np.float64)
    var = np.maximum(np.diagonal(cov, axis1=-2, axis2=-1), 0.0)
    sd = np.sqrt(var)
    prod = sd[..., 0] * sd[..., 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        rho = np.where(prod > 0, cov[..., 0, 1] / np.where(prod > 0, prod, 1.0), 0.0)
    rho = np.clip(rho, -1.0, 1.0)
    a = np.abs(rho)
    sigma = sd * np.sqrt(1.0 - a)[..., None]
    sign = np.where(rho < 0, -1.0, 1.0)
    step = np.sqrt(a)[..., None] * np.stack([sd[..., 0], sign * sd[..., 1]], -1)
    return sigma, step


def correlated_lookup(table, mean: np.ndarray, cov: np.ndarray, nodes: int = DEFAULT_NODES,
                      rule: str = DEFAULT_RULE) -> np.ndarray:
    """S(μ, Σ) = E[C(X)], X ~ N(μ, Σ), with the full covariance.

    Parameters
    ----------
    table : ColorTable
        The diagonal pre-filtered table of the map (1D or 2D).
    mean : (..., k) float
        Footprint means, field units (k = table.ndim).
    cov : (..., k, k) float
        Footprint covariances, field units².
    nodes : int
        Sigma points along the correlation direction (2D tables only). ``nodes=1`` keeps
        only the residual blur at μ and drops the correlated part: a test device, not a
        filter.
    rule : {"strata", "hermite"}
        Placement of the points: equal-weight strata means (default, :func:`strata_rule`)
        or Gauss–Hermite (:func:`hermite_rule`).

    Returns
    -------
    (..., 3) float64 linear RGB
        For a 1D table, and for ρ = 0, exactly the diagonal lookup
        ``table.lookup(mean, sqrt(diag cov))``.
    """
    mean = np.asarray(mean, dtype=np.float64)
    cov = np.asarray(cov, dtype=np.float64)
    if table.ndim == 1:
        var = np.diagonal(cov, axis1=-2, axis2=-1)
        return table.lookup(mean, np.sqrt(np.maximum(var, 0.0)))
    z, w = node_rule(nodes, rule)
    sigma, step = split_covariance(cov)
    # One lookup per node, all with the same residual σ, accumulated: the shader's loop, and
    # on the CPU about a fifth faster than one lookup of n× the points (the temporaries stay in
    # cache).
    out = None
    for zi, wi in zip(z, w):
        c = table.lookup(mean + zi * step, sigma)
        out = wi * c if out is None else out + wi * c
    return out


def check_filter(name) -> str:
    """``"diagonal"`` or ``"correlated"``; anything else is a one-line error."""

    if name not in FILTERS:
        raise MicropatternsError(f"colour filter {name!r} is unknown: use diagonal or correlated")
    return name


def colour_filter(table, mean: np.ndarray, cov: np.ndarray, name: str = "diagonal",
                  nodes: int | None = None, rule: str | None = None) -> np.ndarray:
    """S(μ, Σ) by the named filter: ``(..., k)``, ``(..., k, k)`` -> ``(..., 3)``.

    ``"diagonal"`` uses only the variances (the paper's and the authors' filter);
    ``"correlated"`` is :func:`correlated_lookup` with ``nodes`` and ``rule`` (default:
    :data:`DEFAULT_NODES`, :data:`DEFAULT_RULE`, read at call time).
    """
    if check_filter(name) == "correlated":
        return correlated_lookup(table, mean, cov, DEFAULT_NODES if nodes is None else nodes,
                                 DEFAULT_RULE if rule is None else rule)
    var = np.diagonal(np.asarray(cov, dtype=np.float64), axis1=-2, axis2=-1)
    return table.lookup(mean, np.sqrt(np.maximum(var, 0.0)))
