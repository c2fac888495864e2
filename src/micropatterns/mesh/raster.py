"""The CPU rasteriser: per pixel, the nearest triangle its centre's ray meets (a depth test
in numpy), exactly as the ray is cast (Möller–Trumbore), without a GPU's fixed-point
snapping; only pixels whose centre lies inside a triangle's screen box are tried."""

from __future__ import annotations

import numpy as np

#: (triangle, pixel) pairs tested per chunk: bounds the rasteriser's memory (~100 B a pair).
PAIRS_PER_CHUNK = 1 << 21


def _boxes(corners, eye, basis, th, width, height):
    """Each triangle's pixel box ``(i0, i1, j0, j1)``, inclusive; the whole frame for a
    triangle reaching behind the eye, an empty box for one wholly behind it."""
    f, r, u = basis
    rel = corners - eye
    z = rel @ f
    front = z > 1e-9
    zs = np.where(front, z, 1.0)
    i = ((rel @ r) / (zs * th * width / height) + 1) / 2 * width - 0.5
    j = (1 - (rel @ u) / (zs * th)) / 2 * height - 0.5
    i0, i1 = np.ceil(i.min(axis=1)), np.floor(i.max(axis=1))
    j0, j1 = np.ceil(j.min(axis=1)), np.floor(j.max(axis=1))
    some = front.any(axis=1)
    partial = some & ~front.all(axis=1)
    i0, j0 = np.where(partial, 0, i0), np.where(partial, 0, j0)
    i1, j1 = np.where(partial, width - 1, i1), np.where(partial, height - 1, j1)
    i0, j0 = np.clip(i0, 0, width), np.clip(j0, 0, height)
    i1, j1 = np.clip(i1, -1, width - 1), np.clip(j1, -1, height - 1)
    empty = ~some | (i1 < i0) | (j1 < j0)
    return [np.where(empty, 0, a).astype(np.int64) for a in (i0, i1 - i0 + 1, j0, j1 - j0 + 1)]


def rasterise(corners, eye, d, basis, th):
    """The nearest hit of each pixel's ray ``eye + t d``.

    Parameters
    ----------
    corners : (F, 3, 3) float
        The triangles.
    eye : (3,) ; d : (H, W, 3)
        The rays (:meth:`micropatterns.scene.PerspectiveView.rays`).
    basis, th
        The camera's (forward, right, up) and tan(fov / 2), to find each triangle's box.

    Returns
    -------
    tri : (H, W) int64
        The hit triangle, -1 where the ray meets none.
    t, b1, b2 : (H, W) float64
        The ray parameter and the barycentric weights of corners 1 and 2 at the hit.
    """
    h, w = d.shape[:2]
    i0, nw, j0, nh = _boxes(corners, eye, basis, th, w, h)
    counts = nw * nh
    best_t = np.full(h * w, np.inf)
    tri = np.full(h * w, -1, np.int64)
    b1 = np.zeros(h * w)
    b2 = np.zeros(h * w)
    flat_d = d.reshape(-1, 3)
    e1 = corners[:, 1] - corners[:, 0]
    e2 = corners[:, 2] - corners[:, 0]
    tv = eye - corners[:, 0]
    ends = np.cumsum(counts)
    start = 0
    while start < len(counts):
        # Whole triangles per chunk, about PAIRS_PER_CHUNK pairs each.
        stop = max(start + 1, int(np.searchsorted(ends, ends[start] - counts[start] + PAIRS_PER_CHUNK, "right")))
        k = np.repeat(np.arange(start, stop), counts[start:stop])
        if len(k):
            first = np.repeat(ends[start:stop] - counts[start:stop], counts[start:stop])
            local = np.arange(len(k)) + (ends[start] - counts[start]) - first
            px = (j0[k] + local // nw[k]) * w + i0[k] + local % nw[k]
            ray = flat_d[px]
            pv = np.cross(ray, e2[k])
            det = np.sum(e1[k] * pv, axis=1)
            ok = np.abs(det) > 1e-300
            inv = 1.0 / np.where(ok, det, 1.0)
            s1 = np.sum(tv[k] * pv, axis=1) * inv
            q = np.cross(tv[k], e1[k])
            s2 = np.sum(ray * q, axis=1) * inv
            t = np.sum(e2[k] * q, axis=1) * inv
            hit = ok & (s1 >= 0) & (s2 >= 0) & (s1 + s2 <= 1) & (t > 0)
            k, px, t, s1, s2 = k[hit], px[hit], t[hit], s1[hit], s2[hit]
            # The nearest per pixel: sort by (pixel, t), keep each pixel's first, then the
            # depth test against the chunks before.
            order = np.lexsort((t, px))
            px, t = px[order], t[order]
            keep = np.ones(len(px), bool)
            keep[1:] = px[1:] != px[:-1]
            sel = order[keep]
            px, t = px[keep], t[keep]
            nearer = t < best_t[px]
            sel, px = sel[nearer], px[nearer]
            best_t[px], tri[px], b1[px], b2[px] = t[nearer], k[sel], s1[sel], s2[sel]
        start = stop
    best_t[tri < 0] = 0.0
    return tri.reshape(h, w), best_t.reshape(h, w), b1.reshape(h, w), b2.reshape(h, w)
