"""The correlated Gaussian colour filter S(μ, Σ) with the full 2×2 Σ (docs/correlated.md)."""

from __future__ import annotations

import numpy as np
import pytest

from micropatterns.core.colorfilter import ColorTable
from micropatterns.core.colormap import Colormap
from micropatterns.core.correlated import (
    DEFAULT_NODES,
    correlated_lookup,
    hermite_rule,
    node_rule,
    split_covariance,
    strata_rule,
)
from micropatterns.core.estimate import grid_corrected_covariance, grid_covariance
from micropatterns.core.settings import EstimatorSettings
from micropatterns.errors import MicropatternsError

RULES = [("strata", n) for n in (2, 3, 4, 6)] + [("hermite", n) for n in (2, 3, 5)]


def centres(n: int, lo: float, hi: float) -> np.ndarray:
    return lo + (np.arange(n) + 0.5) * (hi - lo) / n


def covariance(s1, s2, rho) -> np.ndarray:
    s1, s2, rho = np.broadcast_arrays(np.asarray(s1, float), np.asarray(s2, float), np.asarray(rho, float))
    c = np.empty(s1.shape + (2, 2))
    c[..., 0, 0] = s1 * s1
    c[..., 1, 1] = s2 * s2
    c[..., 0, 1] = c[..., 1, 0] = rho * s1 * s2
    return c


def brute(cmap: Colormap, mean, cov, m: int = 96, span: float = 5.5) -> np.ndarray:
    """E[C(μ + L z)], z ~ N(0, I₂), L = U√Λ (degenerate Σ allowed): midpoint rule on a
    whitened grid of m² nodes over [−span, span]² — independent of the table and the split."""
    mean = np.atleast_2d(mean)
    cov = np.asarray(cov).reshape(-1, 2, 2)
    lam, u = np.linalg.eigh(cov)
    L = u * np.sqrt(np.maximum(lam, 0.0))[:, None, :]
    g = -span + (np.arange(m) + 0.5) * (2 * span / m)
    w1 = np.exp(-0.5 * g * g)
    w = np.outer(w1, w1).ravel()
    w /= w.sum()
    zz = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    x = mean[:, None, :] + np.einsum("pij,sj->psi", L, zz)
    return np.einsum("psc,s->pc", cmap.lookup(x), w)


# --------------------------------------------------------------------------- the rules


@pytest.mark.parametrize("rule,n", RULES)
def test_rules_are_symmetric_probabilities_of_unit_variance(rule, n):
    z, w = node_rule(n, rule)
    assert z.shape == w.shape == (n,)
    assert np.all(w > 0)
    assert w.sum() == pytest.approx(1.0, abs=1e-14)
    np.testing.assert_allclose(z, -z[::-1], atol=1e-14)
    assert w @ z == pytest.approx(0.0, abs=1e-14)
    assert w @ z**2 == pytest.approx(1.0, abs=1e-13)  # the rule's variance: exact for quadratics
    assert w @ z**3 == pytest.approx(0.0, abs=1e-13)


def test_hermite_rule_reaches_degree_2n_minus_1_and_strata_weights_are_equal():
    for n in (2, 3, 4, 5):
        z, w = hermite_rule(n)
        for d in range(0, 2 * n):
            want = 0.0 if d % 2 else float(np.prod(np.arange(d - 1, 0, -2))) if d else 1.0  # (d−1)!!
            assert w @ z**d == pytest.approx(want, rel=1e-10, abs=1e-12), (n, d)
    z, w = strata_rule(3)
    np.testing.assert_allclose(z, [-np.sqrt(1.5), 0.0, np.sqrt(1.5)], atol=1e-14)
    np.testing.assert_allclose(w, 1 / 3)
    with pytest.raises(ValueError):
        strata_rule(0)
    with pytest.raises(ValueError):
        node_rule(3, "simpson")


def test_split_is_exact_in_distribution():
    rng = np.random.default_rng(0)
    s = rng.uniform(0.0, 2.0, (500, 2))
    rho = rng.uniform(-1.0, 1.0, 500)
    rho[:20] = [0, 1, -1, 0.5, -0.5] * 4
    s[20:30, 0] = 0.0
    cov = covariance(s[:, 0], s[:, 1], rho)
    sigma, step = split_covariance(cov)
    rebuilt = np.einsum("pi,pj->pij", step, step)
    rebuilt[:, 0, 0] += sigma[:, 0] ** 2
    rebuilt[:, 1, 1] += sigma[:, 1] ** 2
    np.testing.assert_allclose(rebuilt, cov, atol=1e-12)
    assert np.all(sigma >= 0)
    # Rounding beyond Cauchy–Schwarz and negative variances are clipped, not NaN.
    bad = np.array([[[1.0, 1.2], [1.2, 1.0]], [[-1e-9, 0.0], [0.0, 1.0]]])
    sg, st = split_covariance(bad)
    assert np.all(np.isfinite(sg)) and np.all(np.isfinite(st))
    np.testing.assert_allclose(sg[0], 0.0, atol=1e-12)


# --------------------------------------------------------------------------- exactness

LO, HI, RES = -8.0, 8.0, 256
H = (HI - LO) / RES
# R: linear; G: a full quadratic with a cross term; B: another sign pattern.
LIN = (np.array([0.05, 0.02, -0.03]), np.array([-0.04, 0.01, 0.06]), np.array([0.5, 0.4, 0.6]))
QA = np.array([0.0, 0.010, -0.006])  # x1²
QB = np.array([0.0, 0.030, 0.025])  # x1·x2
QC = np.array([0.0, -0.008, 0.012])  # x2²


def poly(x1, x2):
    x1, x2 = np.asarray(x1)[..., None], np.asarray(x2)[..., None]
    b1, b2, c0 = LIN
    return c0 + b1 * x1 + b2 * x2 + QA * x1 * x1 + QB * x1 * x2 + QC * x2 * x2


@pytest.fixture(scope="module")
def poly_table():
    c = centres(RES, LO, HI)
    xx, yy = np.meshgrid(c, c, indexing="xy")  # row = x2, column = x1
    cmap = Colormap(poly(xx, yy), ((LO, HI), (LO, HI)), "poly")
    return cmap, ColorTable.build(cmap, (1.0, 1.0))


def test_linear_and_quadratic_maps_are_exact(poly_table):
    """E[C(X)] = C(μ) + a Σ11 + b Σ12 + c Σ22 for C = linear + a x1² + b x1x2 + c x2².

    Kept to residual blurs √(1 − |ρ|)σ in (h, 2h): both bracketing copies (σ = h, 2h) are
    stored at full resolution and their σ² blend is exact for a quadratic, and the tabulation term of the
    piecewise-bilinear map is exactly (a h² + c h²)/6 (the bilinear x1·x2 has none). What
    remains is the linear interpolation of each node's position inside a copy, at most
    a·h²/4 per axis. The diagonal filter misses b Σ12 — about 100× that bound here."""
    cmap, table = poly_table
    rng = np.random.default_rng(1)
    n = 60
    rho = rng.choice([-1, 1], n) * rng.uniform(0.55, 0.93, n)
    resid = rng.uniform(1.05 * H, 1.95 * H, (n, 2))
    s = resid / np.sqrt(1 - np.abs(rho))[:, None]
    cov = covariance(s[:, 0], s[:, 1], rho)
    mu = rng.uniform(-4.0, 4.0, (n, 2))
    want = (poly(mu[:, 0], mu[:, 1]) + QA * cov[:, :1, 0] + QB * cov[:, :1, 1] + QC * cov[:, 1:, 1]
            + (QA + QC) * H * H / 6)
    bound = (np.abs(QA) + np.abs(QC)) * H * H / 4 + 2e-6
    for rule, nodes in RULES:
        got = correlated_lookup(table, mu, cov, nodes, rule)
        assert np.all(np.abs(got - want) <= bound), (rule, nodes, np.abs(got - want).max(axis=0))
    diag = table.lookup(mu, s)
    missed = np.abs(diag - want)[:, 1:].max()
    assert missed > 50 * bound.max()


def test_linear_map_is_reproduced_at_any_covariance(poly_table):
    cmap, table = poly_table
    rng = np.random.default_rng(2)
    mu = rng.uniform(-3.0, 3.0, (200, 2))
    cov = covariance(rng.uniform(0, 0.6, 200), rng.uniform(0, 0.6, 200), rng.uniform(-1, 1, 200))
    got = correlated_lookup(table, mu, cov)[:, 0]
    b1, b2, c0 = LIN
    np.testing.assert_allclose(got, c0[0] + b1[0] * mu[:, 0] + b2[0] * mu[:, 1], atol=1e-5)


# --------------------------------------------------------------------------- limits


def random_map(n: int, seed: int, smooth: float = 0.0, domain=((-1.0, 1.0), (-1.0, 1.0))) -> Colormap:
    rng = np.random.default_rng(seed)
    if smooth == 0.0:
        return Colormap(rng.random((n, n, 3)), domain)
    # A band-limited map: a few random sinusoids, values in [0, 1].
    x, y = np.meshgrid(centres(n, *domain[0]), centres(n, *domain[1]), indexing="xy")
    tex = np.zeros((n, n, 3)) + 0.5
    for _ in range(6):
        k = rng.normal(0, smooth, 2)
        ph = rng.uniform(0, 2 * np.pi, 3)
        tex += 0.08 * np.sin(k[0] * x[..., None] + k[1] * y[..., None] + ph)
    return Colormap(tex, domain)


@pytest.fixture(scope="module")
def white_map():
    cmap = random_map(32, 3)
    return cmap, ColorTable.build(cmap, (0.6, 0.6))


@pytest.fixture(scope="module")
def smooth_map():
    cmap = random_map(64, 4, smooth=6.0)
    return cmap, ColorTable.build(cmap, (0.6, 0.6))


def test_uncorrelated_is_the_diagonal_lookup(white_map):
    cmap, table = white_map
    rng = np.random.default_rng(5)
    mu = rng.uniform(-1.2, 1.2, (300, 2))
    s = rng.uniform(0.0, 0.5, (300, 2))
    s[:40, 0] = 0.0
    want = table.lookup(mu, s)
    for rule, n in RULES + [("strata", 1)]:
        got = correlated_lookup(table, mu, covariance(s[:, 0], s[:, 1], 0.0), n, rule)
        np.testing.assert_allclose(got, want, atol=2e-6)
    # ... and continuously so as ρ → 0 (the split moves the nodes by √|ρ|·σ).
    prev = None
    for r in (1e-2, 1e-4, 1e-6, 1e-8):
        err = np.abs(correlated_lookup(table, mu, covariance(s[:, 0], s[:, 1], r)) - want).max()
        assert prev is None or err <= prev + 1e-6
        prev = err
    assert prev < 1e-3


def test_one_dimensional_tables_are_the_ordinary_lookup():
    cmap = Colormap(np.random.default_rng(6).random((40, 3)), ((-1.0, 1.0),))
    table = ColorTable.build(cmap, 0.5)
    rng = np.random.default_rng(7)
    mu = rng.uniform(-1.5, 1.5, (100, 1))
    var = rng.uniform(0, 0.2, (100, 1, 1))
    np.testing.assert_array_equal(correlated_lookup(table, mu, var), table.lookup(mu, np.sqrt(var[..., 0])))


@pytest.mark.parametrize("rho", [1.0, -1.0])
def test_fully_correlated_is_finite_and_matches_brute_force(smooth_map, rho):
    """|ρ| = 1: no residual blur, the Gaussian lies on a line and the nodes are samples of
    the unblurred map along it — a line quadrature that converges with the node count.
    (Three nodes are a coarse one: on this map at ρ = −1 they are no better than the
    diagonal filter; docs/correlated.md has the measured |ρ| bins.)"""
    cmap, table = smooth_map
    rng = np.random.default_rng(8)
    n = 25
    mu = rng.uniform(-0.6, 0.6, (n, 2))
    s = rng.uniform(0.03, 0.12, (n, 2))
    cov = covariance(s[:, 0], s[:, 1], rho)
    truth = brute(cmap, mu, cov)
    diag_err = np.median(np.abs(table.lookup(mu, s) - truth).max(axis=-1))
    med = {}
    for nodes in (3, 6, 8):
        got = correlated_lookup(table, mu, cov, nodes)
        assert np.all(np.isfinite(got))
        err = np.abs(got - truth).max(axis=-1)
        med[nodes] = np.median(err)
        assert err.max() < {3: 0.05, 6: 0.02, 8: 0.015}[nodes]
    assert med[8] < med[6] < med[3]
    assert med[8] < 0.5 * diag_err
    # One variance 0 and the other not: ρ is undefined, taken as 0, no NaN.
    zero = covariance(np.zeros(n), s[:, 1], 0.0)
    zero[:, 0, 1] = zero[:, 1, 0] = 1e-12
    got = correlated_lookup(table, mu, zero)
    np.testing.assert_allclose(got, table.lookup(mu, np.stack([np.zeros(n), s[:, 1]], -1)), atol=2e-6)


def test_sign_of_rho_is_the_mirrored_map(white_map):
    """S(μ, Σ; C) = S((μ1, −μ2), Σ with −Σ12; C mirrored in x2): the mirrored map's table is
    built separately, so this checks the split's sign convention end to end."""
    cmap, table = white_map
    mirrored = Colormap(cmap.texels[::-1], cmap.domain)
    mtable = ColorTable.build(mirrored, (0.6, 0.6))
    rng = np.random.default_rng(9)
    mu = rng.uniform(-1.0, 1.0, (200, 2))
    cov = covariance(rng.uniform(0.0, 0.4, 200), rng.uniform(0.0, 0.4, 200), rng.uniform(-1, 1, 200))
    mcov = cov.copy()
    mcov[:, 0, 1] *= -1
    mcov[:, 1, 0] *= -1
    a = correlated_lookup(table, mu, cov)
    b = correlated_lookup(mtable, mu * [1, -1], mcov)
    np.testing.assert_allclose(a, b, atol=3e-6)
    # Not trivially: the result does depend on the sign.
    flipped = correlated_lookup(table, mu, mcov)
    assert np.abs(flipped - a).max() > 0.05


def test_brute_force_agreement_on_a_random_map(white_map):
    """Against E[C(X)] by dense whitened quadrature, on white noise (the worst case: no
    smoothness to exploit), σ of 1 to 5 map texels, |ρ| from 0.5 to 0.9: the default filter
    is closer than the diagonal one and converges with the node count (measured RMSE:
    diagonal 0.031; 3, 4, 6, 8 nodes 0.023, 0.015, 0.010, 0.008)."""
    cmap, table = white_map
    h = 2.0 / 32
    rng = np.random.default_rng(10)
    n = 60
    mu = rng.uniform(-0.8, 0.8, (n, 2))
    s = rng.uniform(1.0, 5.0, (n, 2)) * h
    rho = rng.choice([-1, 1], n) * rng.uniform(0.5, 0.9, n)
    cov = covariance(s[:, 0], s[:, 1], rho)
    truth = brute(cmap, mu, cov)

    def rms(x):
        return float(np.sqrt(np.mean(np.sum((x - truth) ** 2, -1))))

    diag = rms(table.lookup(mu, s))
    e = {nodes: rms(correlated_lookup(table, mu, cov, nodes)) for nodes in (3, 4, 6, 8)}
    assert e[DEFAULT_NODES] < 0.85 * diag
    assert e[8] < e[6] < e[4] < e[3]
    assert e[6] < 0.45 * diag


# --------------------------------------------------------------------------- sub-texel probes


def test_grid_covariance_of_a_linear_field_completes_the_footprint_covariance():
    """Probes of a linear field N = G·(s, t): the mixture of their cells (spread of the
    means + the per-cell covariance) has the covariance of N over the whole footprint."""
    g = np.array([[0.7, -0.3], [0.4, 0.9]])
    for ns, nt in ((2, 2), (4, 2), (3, 5)):
        s = (np.arange(ns) + 0.5) / ns - 0.5
        t = (np.arange(nt) + 0.5) / nt - 0.5
        ss, tt = np.meshgrid(s, t, indexing="ij")
        means = (np.stack([ss.ravel(), tt.ravel()], -1) @ g.T)[None]  # (1, P, 2)
        cell = grid_covariance(means, ns, nt)[0]
        d = means[0] - means[0].mean(0)
        total = d.T @ d / len(d) + cell.mean(0)
        # Over the unit square (s, t uniform in [−½, ½]²): Cov = G G ᵀ / 12.
        np.testing.assert_allclose(total, g @ g.T / 12, atol=1e-12)
    assert np.all(grid_covariance(np.zeros((3, 1, 2)), 1, 1) == 0)


def test_grid_corrected_covariance_takes_the_grid_correlation_and_the_larger_variances():
    rng = np.random.default_rng(12)
    m, p = 40, 4
    a = rng.normal(size=(m, p, 2, 3))
    pyr = a @ np.swapaxes(a, -1, -2) / 3          # PSD, arbitrary correlation
    b = rng.normal(size=(m, p, 2, 2))
    grid = b @ np.swapaxes(b, -1, -2) / 2
    lod = rng.uniform(0.0, 3.0, m)
    lod[:5] = 0.0
    out = grid_corrected_covariance(pyr, grid, lod)
    fade = np.clip(1 - lod, 0, 1)[:, None, None]
    base = pyr + fade[..., None] * grid
    for i in (0, 1):
        np.testing.assert_allclose(out[..., i, i], np.maximum(base[..., i, i], grid[..., i, i]))
    np.testing.assert_allclose(out[..., 0, 1], grid[..., 0, 1])   # the pyramid's Σ12 is dropped
    np.testing.assert_allclose(out, np.swapaxes(out, -1, -2))
    assert np.linalg.eigvalsh(out).min() > -1e-12                # G + a non-negative diagonal
    # Level 0, where the pyramid holds no variance: exactly the grid's cell covariance.
    np.testing.assert_allclose(grid_corrected_covariance(np.zeros_like(grid[:5]), grid[:5], lod[:5]), grid[:5])


def test_grid_covariance_is_used_only_with_a_grid(small_pattern_2d):
    """``subtexel`` with one probe per footprint has no neighbours to difference: the
    pyramid's estimate, unchanged."""
    pat = small_pattern_2d
    rng = np.random.default_rng(13)
    uv = rng.random((30, 2))
    d = np.array([8 / pat.field.side, 0.0]), np.array([0.0, 8 / pat.field.side])
    for filt in ("diagonal", "correlated"):
        np.testing.assert_array_equal(pat.filtered(uv, *d, probes=1, colour_filter=filt, subtexel=True),
                                      pat.filtered(uv, *d, probes=1, colour_filter=filt, subtexel=False))
    assert np.abs(pat.filtered(uv, *d, probes=2, subtexel=True) - pat.filtered(uv, *d, probes=2)).max() > 0


# --------------------------------------------------------------------------- the pipeline


def test_pattern_options_and_errors(small_pattern_2d):
    pat = small_pattern_2d
    rng = np.random.default_rng(11)
    uv = rng.random((50, 2))
    d = np.array([4 / pat.field.side, 0.0]), np.array([0.0, 4 / pat.field.side])
    a = pat.filtered(uv, *d)
    b = pat.filtered(uv, *d, colour_filter="diagonal")
    np.testing.assert_array_equal(a, b)  # the default is unchanged
    c = pat.filtered(uv, *d, colour_filter="correlated")
    assert c.shape == a.shape and np.all(np.isfinite(c)) and np.abs(c - a).max() > 0
    mean, cov = pat.field.moments(uv, *d)
    np.testing.assert_allclose(pat.colour_of_moments(mean, cov, "correlated"),
                               correlated_lookup(pat.table, mean, cov), atol=1e-12)
    with pytest.raises(MicropatternsError, match="colour filter"):
        pat.filtered(uv, *d, colour_filter="full")
    with pytest.raises(MicropatternsError, match="colour filter"):
        type(pat)(pat.field, pat.cmap, estimator=pat.estimator.with_(colour_filter="bogus"))


@pytest.fixture(scope="module")
def small_pattern_2d():
    from micropatterns.presets import load_preset

    return load_preset("camo", 64, 0)


@pytest.mark.authors
def test_evaluate_bound_on_the_camouflage_pair(authors_dir):
    """exact_exact with the full covariance ≤ 0.7 × the diagonal filter at footprints 1, 2, 4
    (measured at 512²: 0.43 / 0.51 / 0.55, docs/correlated.md)."""
    from micropatterns.core.colormap import Colormap
    from micropatterns.core.field import NoiseField
    from micropatterns.core.pattern import Pattern
    from micropatterns.experiments.evaluate import evaluate_footprint

    field = NoiseField.from_images([authors_dir / "noise_1024_2.png", authors_dir / "noise_1024_4.png"])
    pat = Pattern(field, Colormap.load(authors_dir / "colormap" / "cm1.png"))
    for f in (1, 2, 4):
        rows = {cf: evaluate_footprint(pat, 128, f, pat.estimator.with_(colour_filter=cf)).row
                for cf in ("diagonal", "correlated")}
        for metric in ("color_rmse_srgb", "color_rmse"):
            d = rows["diagonal"][metric]["exact_exact"]
            c = rows["correlated"][metric]["exact_exact"]
            assert c <= 0.7 * d, (f, metric, c, d)


@pytest.mark.authors
def test_approx_approx_gain_with_grid_covariance_on_the_camouflage_pair(authors_dir):
    """The method itself (``filtered``, default probes, probe covariances from the grid for
    both filters): correlated ≤ 0.85 × diagonal at footprints 1–8 (measured at 512²:
    0.56 / 0.66 / 0.71 / 0.80, docs/correlated.md; here 128²)."""
    from micropatterns.core.colormap import Colormap
    from micropatterns.core.field import NoiseField
    from micropatterns.core.pattern import Pattern
    from micropatterns.experiments.evaluate import evaluate_footprint

    field = NoiseField.from_images([authors_dir / "noise_1024_2.png", authors_dir / "noise_1024_4.png"])
    pat = Pattern(field, Colormap.load(authors_dir / "colormap" / "cm1.png"),
                  estimator=EstimatorSettings(subtexel=True))
    for f in (1, 2, 4, 8):
        rows = {cf: evaluate_footprint(pat, 128, f, pat.estimator.with_(colour_filter=cf)).row
                for cf in ("diagonal", "correlated")}
        d = rows["diagonal"]["color_rmse_srgb"]["approx_approx"]
        c = rows["correlated"]["color_rmse_srgb"]["approx_approx"]
        assert c <= 0.85 * d, (f, c, d)


def test_cli_records_the_filter_and_rejects_unknown_ones(tmp_path, capsys):
    import json

    from micropatterns.cli import app as cli

    out = tmp_path / "ev"
    rc = cli.main(["evaluate", "--preset", "camo", "--preset-size", "64", "--size", "32", "--footprints", "1,4",
                   "--colour-filter", "correlated", "--subtexel-covariance", "--out", str(out)])
    assert rc == 0
    settings = json.loads((out / "metrics.json").read_text())["settings"]
    assert settings["colour_filter"] == "correlated" and settings["subtexel_covariance"] is True
    capsys.readouterr()
    assert cli.main(["evaluate", "--preset", "camo", "--colour-filter", "full", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("micropatterns: error:") and "--colour-filter" in err
