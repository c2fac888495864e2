"""Is the sphere's edge-on error the footprint's shape? (issue 27, docs/engine.md, "Accuracy")

Per pixel of a mesh view (128 px, camo at 128², scale 2, the real-time setting, the CPU path),
the unfiltered pattern averaged over the same regular N × N sub-pixel positions in four ways:

* ``par``: over the parallelogram ``uv + s·dx + t·dy`` of the view's footprint (what
  ``render --filter footprint`` supersamples, jittered; ``ref256`` is that, 256 spp);
* ``plane``: the sub-rays met with the plane of the centre's hit triangle, the exact
  projective preimage of the pixel square (uv mapping: uv is affine on the triangle);
* ``true``: the sub-rays cast against the mesh itself, each sub-ray's own lookups, averaged
  over the sub-rays that hit (curvature and the outline included);

and the filter (``ours``) over three footprints (uv mapping): the view's (the derivative at
the centre), the secant of the pixel corners' rays cast against the mesh (the centre
triangle's plane where a corner misses), and an oracle rectangle with the mean and covariance
of the sub-rays' true uv. ``lattice``: the view's footprint with the sheared grids (8 probes
or more: no other real-time layout has as many) replaced by as many probes on a Kronecker
lattice, whose every projection is evenly spread. Prints mean 8-bit sRGB errors on faces seen
edge-on (|n·v| < 0.3) and head-on (|n·v| > 0.8) and their ratio. Minutes on 2 cores.

    .venv/bin/python scripts/silhouette_study.py [sphere uv | rock triplanar | MESH MAPPING] [N]
"""

from __future__ import annotations

import sys
from dataclasses import replace

import numpy as np
import micropatterns.core.estimate as estimate
from micropatterns.core import mapping as mp
from micropatterns.core.metrics import srgb8
from micropatterns.core.reference import supersample
from micropatterns.core.settings import REALTIME
from micropatterns.mesh import COVERAGES, MeshView, builtin_mesh, place_camera
from micropatterns.mesh.view import Lookups
from micropatterns.presets import load_preset
from micropatterns.render import render

SIZE = 128
SCALE = 2.0
GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0


class GivenLookups:
    """A mesh view whose one lookup per pixel is given (another footprint, same pixels)."""

    def __init__(self, lookups):
        self._lookups = lookups

    def lookups(self):
        return self._lookups


def replaced(lk, uv, dx, dy):
    """``lk`` with the covered pixels' one footprint replaced by ``uv, dx, dy`` ``(n, 2)``."""
    out = [np.zeros_like(a) for a in (lk.uv, lk.dx, lk.dy)]
    for o, a in zip(out, (uv, dx, dy)):
        o[0][lk.valid] = a
    return GivenLookups(Lookups(lk.weight, *out, lk.valid))


def blocks(a, valid, n):
    """An ``(H·n, W·n, ...)`` sub-pixel image as ``(covered pixels, n², ...)``."""
    t = a.reshape((SIZE, n, SIZE, n) + a.shape[2:]).swapaxes(1, 2)
    return t.reshape((SIZE, SIZE, n * n) + a.shape[2:])[valid]


def colours(pattern, uv):
    """The unfiltered pattern at ``uv`` ``(..., 2)``, linear RGB ``(..., 3)``."""
    return pattern.colour(pattern.field.sample(uv))


def hit_mean(c, hit):
    """Mean of ``c`` ``(n, s, 3)`` over the sub-rays that ``hit`` ``(n, s)``."""
    return (c * hit[..., None]).sum(1) / np.maximum(hit.sum(1), 1)[:, None]


def plane_uv(mesh, tri, eye, rays):
    """uv (times the scale) where ``rays`` ``(n, ..., 3)`` meet the plane of triangles ``tri``
    ``(n,)``, extrapolated affinely; and whether they meet it in front of the eye."""
    c = mesh.corners()[tri]
    e1, e2 = c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]
    t = mesh.uvs[mesh.indices[tri]]
    extra = (None,) * (rays.ndim - 2)
    ok, hit, _, _ = mp.ray_plane(eye, rays, 0 * rays, 0 * rays, np.cross(e1, e2)[(slice(None),) + extra],
                                 c[(slice(None),) + extra + (0,)])
    sub = (slice(None),) + extra
    uv = t[sub + (0,)] + mp.uv_delta(hit - c[sub + (0,)], e1[sub], e2[sub], (t[:, 1] - t[:, 0])[sub],
                                     (t[:, 2] - t[:, 0])[sub])
    return SCALE * uv, ok


def corner_footprint(view, lk):
    """The footprint from the pixel corners' rays cast against the mesh (a view one pixel
    wider whose pixel centres are this view's corners); the centre triangle's plane where a
    corner misses."""
    cam = view.camera
    th = np.tan(cam.fov_y / 2) * (SIZE + 1) / SIZE
    cv = MeshView(view.mesh, replace(cam, fov_y=2 * np.arctan(th)), SIZE + 1, SIZE + 1, SCALE, view.mapping)
    clk = cv.lookups()
    rays = cv.plane_view.rays()[0]
    tri = view.hits[0]
    jj, ii = np.nonzero(lk.valid)
    quad = []
    for dj, di in ((0, 0), (0, 1), (1, 0), (1, 1)):
        puv, _ = plane_uv(view.mesh, tri[jj, ii], np.asarray(cam.eye), rays[jj + dj, ii + di])
        quad.append(np.where(clk.valid[jj + dj, ii + di][:, None], clk.uv[0][jj + dj, ii + di], puv))
    q00, q01, q10, q11 = quad
    return 0.5 * (q01 + q11 - q00 - q10), 0.5 * (q10 + q11 - q00 - q01)


def oracle_footprint(buv, hit):
    """The rectangle with the mean and covariance of the sub-rays' true uv: ``uv, dx, dy``."""
    w = hit / np.maximum(hit.sum(1, keepdims=True), 1)
    mu = (buv * w[..., None]).sum(1)
    d = buv - mu[:, None]
    lam, vec = np.linalg.eigh(np.einsum("ps,psi,psj->pij", w, d, d) + 1e-14 * np.eye(2))
    lam = np.maximum(lam, 0.0)
    return mu, np.sqrt(12 * lam[:, :1]) * vec[:, :, 0], np.sqrt(12 * lam[:, 1:]) * vec[:, :, 1]


def lattice_grid(grid):
    """``estimate.probe_grid`` with grids of 8 probes or more on a Kronecker lattice."""
    def probe_grid(ns, nt):
        p = ns * nt
        if p < 8:
            return grid(ns, nt)
        i = np.arange(p)
        along, across = (i + 0.5) / p - 0.5, np.mod(i * GOLDEN + 0.5, 1.0) - 0.5
        return np.stack([along, across] if ns >= nt else [across, along], -1)
    return probe_grid


def study(pattern, mesh, mapping, coverage, n):
    cam = place_camera(mesh, coverage)
    view = MeshView(mesh, cam, SIZE, SIZE, SCALE, mapping)
    lk = view.lookups()
    valid, facing = lk.valid, view.facing()[lk.valid]
    fine = MeshView(mesh, cam, SIZE * n, SIZE * n, SCALE, mapping)
    big = fine.lookups()
    hit = blocks(big.valid, valid, n)
    true = sum(blocks(w, valid, n)[..., None] * colours(pattern, blocks(uv, valid, n))
               for w, uv in zip(big.weight, big.uv))
    img = {"ours": render(pattern, view, "ours", backend="cpu")[valid],
           "ref256": render(pattern, view, "footprint", backend="cpu", spp=256)[valid],
           "true": hit_mean(true, hit)}
    off = (np.arange(n) + 0.5) / n - 0.5
    s, t = (a.ravel()[None, :, None] for a in np.meshgrid(off, off, indexing="xy"))
    par = sum(w[valid][:, None, None] * colours(pattern, uv[valid][:, None] + s * dx[valid][:, None]
                                                          + t * dy[valid][:, None])
              for w, uv, dx, dy in zip(lk.weight, lk.uv, lk.dx, lk.dy))
    img["par"] = par.mean(1)
    rows = [("ours", "ref256"), ("ours", "par"), ("ours", "true"), ("par", "true")]
    if mapping == "uv":
        rays = blocks(fine.plane_view.rays()[0], valid, n)
        puv, ok = plane_uv(mesh, view.hits[0][valid], np.asarray(cam.eye), rays)
        img["plane"] = hit_mean(colours(pattern, puv), ok)
        img["ours(corners)"] = render(pattern, replaced(lk, lk.uv[0][valid], *corner_footprint(view, lk)),
                                      "ours", backend="cpu")[valid]
        buv = blocks(big.uv[0], valid, n)
        oracle = oracle_footprint(buv, hit)
        far = np.where(hit[..., None], buv, np.nan)
        seam = ((np.nanmax(far, 1) - np.nanmin(far, 1)) > 1.0).any(1)
        img["ours(oracle)"] = render(pattern, replaced(lk, *oracle), "ours", backend="cpu")[valid]
        img["par(oracle)"] = supersample(pattern, *oracle, spp=256).colour
        rows += [("ours", "plane"), ("par", "plane"), ("plane", "true"), ("ours(corners)", "true"),
                 ("ours(oracle)", "true"), ("par(oracle)", "true")]
    grid = estimate.probe_grid
    estimate.probe_grid = lattice_grid(grid)
    try:
        img["lattice"] = render(pattern, view, "ours", backend="cpu")[valid]
    finally:
        estimate.probe_grid = grid
    rows += [("lattice", "ref256")]
    edge, head = facing < 0.3, facing > 0.8
    print(f"{mesh.name} {mapping}, coverage {coverage:g}, {n}x{n} sub-rays: {edge.sum()} pixels edge-on, "
          f"{head.sum()} head-on; edge-on sub-rays that hit the mesh {hit[edge].mean():.3f}")
    srgb = {k: srgb8(v).astype(np.float64) for k, v in img.items()}
    for a, b in rows:
        e = np.sqrt(np.mean((srgb[a] - srgb[b]) ** 2, -1))
        print(f"  {a:>14s} vs {b:<7s} edge-on {e[edge].mean():6.3f}  head-on {e[head].mean():6.3f}  "
              f"ratio {e[edge].mean() / e[head].mean():7.2f}")
    e = np.sqrt(np.mean((srgb["par"] - srgb["true"]) ** 2, -1))
    if mapping == "uv":
        # A pixel whose sub-rays' uv are a period apart straddles the uv seam (or a pole).
        print(f"  edge-on pixels across the uv seam: {(edge & seam).sum()}; par vs true without them "
              f"{e[edge & ~seam].mean():.3f}")
    for lo, hi in ((0.0, 0.05), (0.05, 0.1), (0.1, 0.2), (0.2, 0.3)):
        band = (facing >= lo) & (facing < hi)
        print(f"  |n.v| {lo:.2f}-{hi:.2f}: {band.sum():5d} pixels, par vs true {e[band].mean():.2f}")


def main(argv):
    name, mapping = (argv[0], argv[1]) if len(argv) >= 2 else ("sphere", "uv")
    n = int(argv[2]) if len(argv) >= 3 else 8
    pattern = load_preset("camo", 128, estimator=REALTIME)
    for coverage in COVERAGES:
        study(pattern, builtin_mesh(name), mapping, coverage, n)


if __name__ == "__main__":
    main(sys.argv[1:])
