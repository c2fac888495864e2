"""Palette import: the colours of an image clustered by k-means into gradient stops (1D) or
a grid of colour keys (2D). Our own few lines of NumPy (no scikit-learn), deterministic:
k-means++ seeding from a fixed seed, Lloyd iterations in linear light."""

from __future__ import annotations

import numpy as np

from ..core.colormap import linear_to_srgb, srgb_to_linear
from ..errors import MicropatternsError

#: Pixels clustered at most (the image is subsampled on a regular grid beyond).
MAX_PIXELS = 16384
ITERATIONS = 25
#: Rec. 709 luminance weights (linear light): the order of the stops.
LUMA = np.array([0.2126, 0.7152, 0.0722])


def kmeans(points: np.ndarray, k: int, seed: int = 0, iterations: int = ITERATIONS):
    """k-means of ``points`` ``(N, 3)``: ``(centres (k', 3), counts (k',))`` with the empty
    clusters dropped (``k' ≤ k``), in centre order."""
    rng = np.random.default_rng(seed)
    pts = np.asarray(points, dtype=np.float64)
    centres = [pts[rng.integers(len(pts))]]
    for _ in range(1, k):   # k-means++: each next centre drawn by squared distance
        d2 = np.min([((pts - c) ** 2).sum(-1) for c in centres], axis=0)
        if d2.sum() <= 0:
            break
        centres.append(pts[rng.choice(len(pts), p=d2 / d2.sum())])
    c = np.array(centres)
    for _ in range(iterations):
        label = np.argmin(((pts[:, None, :] - c[None]) ** 2).sum(-1), axis=1)
        new = np.array([pts[label == j].mean(axis=0) if np.any(label == j) else c[j] for j in range(len(c))])
        if np.allclose(new, c, atol=1e-7):
            break
        c = new
    label = np.argmin(((pts[:, None, :] - c[None]) ** 2).sum(-1), axis=1)
    counts = np.bincount(label, minlength=len(c))
    keep = counts > 0
    return c[keep], counts[keep]


def _pixels(srgb: np.ndarray) -> np.ndarray:
    """``(H, W, 3)`` sRGB in [0, 1] -> at most :data:`MAX_PIXELS` linear colours."""
    img = np.asarray(srgb, dtype=np.float64)
    if img.ndim != 3 or img.shape[-1] != 3 or img.shape[0] * img.shape[1] < 1:
        raise MicropatternsError(f"a palette image is (H, W, 3), not {img.shape}")
    step = max(1, int(np.ceil(np.sqrt(img.shape[0] * img.shape[1] / MAX_PIXELS))))
    return srgb_to_linear(img[::step, ::step].reshape(-1, 3))


def _hex(lin: np.ndarray) -> str:
    return "#" + "".join(f"{int(round(float(v) * 255)):02x}" for v in linear_to_srgb(lin))


def palette_stops(srgb: np.ndarray, colours: int = 6, seed: int = 0) -> list:
    """``colours`` stops ``[[position, "#rrggbb"], ...]`` of an image: the k-means centres
    from dark to light, evenly spaced over [0, 1]."""
    c, _ = kmeans(_pixels(srgb), int(colours), seed)
    c = c[np.argsort(c @ LUMA, kind="stable")]
    n = len(c)
    return [[round(i / max(n - 1, 1), 4), _hex(x)] for i, x in enumerate(c)] if n > 1 else [[0.0, _hex(c[0])]]


def palette_keys(srgb: np.ndarray, side: int = 3, seed: int = 0) -> list:
    """A ``side × side`` grid of colour keys of an image: the ``side²`` k-means centres,
    rows (noise 2) from dark to light, each row (noise 1) from grey to saturated; clusters
    that come out empty (an image of few colours) repeat the nearest row's keys."""
    c, _ = kmeans(_pixels(srgb), side * side, seed)
    c = c[np.argsort(c @ LUMA, kind="stable")]
    if len(c) < side * side:   # fewer distinct colours than keys: stretch them over the grid
        c = c[np.linspace(0, len(c) - 1, side * side).round().astype(int)]
    rows = []
    for j in range(side):
        row = c[j * side:(j + 1) * side]
        chroma = row.max(axis=1) - row.min(axis=1)
        rows.append([_hex(x) for x in row[np.argsort(chroma, kind="stable")]])
    return rows
