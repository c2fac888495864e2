"""Node-count and scheme study of the correlated colour filter (docs/correlated.md).

For real footprint moments (the exact μ, Σ of supersampled footprints on an input), compare
S(μ, Σ) from the diagonal table and from the correlated split with n Gauss–Hermite nodes
against a brute-force E[C(X)], X ~ N(μ, Σ) (dense midpoint quadrature in whitened
coordinates of Colormap.lookup of the field-space map). Small sizes: seconds to a minute.

    .venv/bin/python scripts/correlated_study.py [camo-pair|phasor-pair|preset-camo] ...
"""

from __future__ import annotations

import sys

import numpy as np
from micropatterns.core.colormap import Colormap, linear_to_srgb
from micropatterns.core.correlated import correlated_lookup, hermite_rule
from micropatterns.core.field import NoiseField
from micropatterns.core.pattern import Pattern
from micropatterns.core.reference import supersample
from micropatterns.experiments.evaluate import footprint_pixels

from micropatterns.presets import load_preset

A = "/work/shared/data/authors/"


def load(name):
    if name == "camo-pair":
        f = NoiseField.from_images([A + "noise_1024_2.png", A + "noise_1024_4.png"])
        return Pattern(f, Colormap.load(A + "colormap/cm1.png"))
    if name == "phasor-pair":
        f = NoiseField.from_images([A + "noise_sin_1.png", A + "noise_cos_1.png"])
        return Pattern(f, Colormap.load(A + "colormap/colormap_phasor_sin.png"))
    if name == "preset-camo":
        return load_preset("camo", 512)
    raise SystemExit(f"unknown input {name}")


def brute(cmap, mean, cov, m=80, span=5.0):
    """E[C(μ + L z)], z ~ N(0, I₂), midpoint rule on [−span, span]², L = U √Λ (handles |ρ| = 1)."""
    lam, u = np.linalg.eigh(cov)
    L = u * np.sqrt(np.maximum(lam, 0.0))[..., None, :]
    g = -span + (np.arange(m) + 0.5) * (2 * span / m)
    w1 = np.exp(-0.5 * g * g)
    w = np.outer(w1, w1).ravel()
    w /= w.sum()
    zz = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)  # (m², 2)
    out = np.empty(mean.shape[:-1] + (3,))
    for i in range(0, mean.shape[0], 64):
        x = mean[i:i + 64, None, :] + np.einsum("pij,sj->psi", L[i:i + 64], zz)
        out[i:i + 64] = np.einsum("psc,s->pc", cmap.lookup(x), w)
    return out


def eigen_lookup(table, mean, cov, nodes):
    """Alternative split Σ = λ_min I + (λ_max − λ_min) e eᵀ."""
    lam, u = np.linalg.eigh(cov)
    lam = np.maximum(lam, 0.0)
    sig = np.sqrt(lam[..., 0])[..., None] * np.ones(2)
    step = u[..., :, 1] * np.sqrt(lam[..., 1] - lam[..., 0])[..., None]
    z, w = hermite_rule(nodes)
    pts = mean[..., None, :] + z[:, None] * step[..., None, :]
    vals = table.lookup(pts, np.broadcast_to(sig[..., None, :], pts.shape))
    return np.einsum("...nc,n->...c", vals, w)


def shear_lookup(table, mean, cov, nodes):
    """Alternative (conditional) split: x1 entirely along the line, x2 keeps (1 − ρ²)σ2²."""
    s1 = np.sqrt(np.maximum(cov[..., 0, 0], 0))
    s2 = np.sqrt(np.maximum(cov[..., 1, 1], 0))
    with np.errstate(divide="ignore", invalid="ignore"):
        rho = np.clip(np.where(s1 * s2 > 0, cov[..., 0, 1] / (s1 * s2), 0.0), -1, 1)
    step = np.stack([s1, rho * s2], -1)
    sig = np.stack([np.zeros_like(s1), s2 * np.sqrt(1 - rho * rho)], -1)
    z, w = hermite_rule(nodes)
    pts = mean[..., None, :] + z[:, None] * step[..., None, :]
    vals = table.lookup(pts, np.broadcast_to(sig[..., None, :], pts.shape))
    return np.einsum("...nc,n->...c", vals, w)


def rms(a, b):
    d = linear_to_srgb(a) - linear_to_srgb(b)
    return float(np.sqrt(np.mean(np.sum(d * d, -1))))


BINS = ((0.0, 0.3), (0.3, 0.6), (0.6, 0.8), (0.8, 0.9), (0.9, 1.01))


def main(names, pixels=300):
    rng = np.random.default_rng(0)
    rules = [("strata", n) for n in (2, 3, 4, 5, 6)] + [("hermite", n) for n in (2, 3, 4, 6)]
    tags = [f"{r[0][0]}{n}" for r, n in zip(rules, [n for _, n in rules])]
    for name in names:
        pat = load(name)
        print(f"\n== {name}: sRGB RMSE of S against brute-force E[C(X)], X ~ N(mu, Sigma), exact footprint moments "
              f"({pixels} random pixels per footprint); s = strata rule, h = Gauss-Hermite")
        print("f    |rho|  diag    " + "  ".join(f"{t:<6s}" for t in tags) + "  eig-h3  shear-h3")
        per_bin = {b: [] for b in BINS}
        for f in (1, 2, 4, 8, 16, 32):
            size = max(64, 8 * f)
            uv, dx, dy = footprint_pixels(size, f, pat.field.side)
            uv = uv.reshape(-1, 2)
            uv = uv[rng.choice(len(uv), min(len(uv), pixels), replace=False)]
            ref = supersample(pat, uv, dx, dy, seed=1)
            mu, cov = ref.mean, ref.cov
            sd = np.sqrt(np.diagonal(cov, axis1=-2, axis2=-1))
            rho = np.abs(cov[:, 0, 1]) / np.maximum(sd[:, 0] * sd[:, 1], 1e-300)
            truth = brute(pat.field_cmap, mu, cov)
            diag = pat.table.lookup(mu, sd)
            outs = [correlated_lookup(pat.table, mu, cov, n, rule) for rule, n in rules]
            print(f"{f:<4d} {np.mean(rho):.2f}   {rms(diag, truth):.4f}  "
                  + "  ".join(f"{rms(o, truth):.4f}" for o in outs)
                  + f"  {rms(eigen_lookup(pat.table, mu, cov, 3), truth):.4f}  {rms(shear_lookup(pat.table, mu, cov, 3), truth):.4f}",
                  flush=True)
            for b in BINS:
                s = (rho >= b[0]) & (rho < b[1])
                per_bin[b].append((s.sum(), ((linear_to_srgb(diag[s]) - linear_to_srgb(truth[s])) ** 2).sum(),
                                   [((linear_to_srgb(o[s]) - linear_to_srgb(truth[s])) ** 2).sum() for o in outs]))
        print("by |rho| (all footprints pooled): pixels, diag, " + ", ".join(tags))
        for b, rows in per_bin.items():
            n = sum(r[0] for r in rows)
            if n == 0:
                continue
            d = np.sqrt(sum(r[1] for r in rows) / n)
            e = [np.sqrt(sum(r[2][i] for r in rows) / n) for i in range(len(rules))]
            print(f"  [{b[0]:.1f}, {min(b[1], 1):.1f})  {n:4d}  {d:.4f}  " + "  ".join(f"{x:.4f}" for x in e))


if __name__ == "__main__":
    main(sys.argv[1:] or ["camo-pair", "phasor-pair", "preset-camo"])
