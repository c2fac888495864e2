"""A mesh's supersampled truth: each pixel's n × n sub-rays cast against the mesh itself.

The texture-space reference (``footprint``: each lookup's footprint parallelogram
supersampled, :func:`micropatterns.core.reference.supersample`) is the truth of what a texture
filter can reach, one footprint per lookup. It is blind to the surface within the pixel: its
curvature, the triangles beyond the centre's, the outline (scripts/silhouette_study.py: 1.2 of
255 off on the sphere's edge-on pixels). The truth here sees all of it: every sub-ray its own
hit, its own uv or triplanar lookups, the unfiltered pattern; a pixel's colour is the mean
over the sub-rays that hit the mesh, its coverage the fraction that hit.

The sub-rays are the pixel centres of the same camera at n times the resolution (the centres
of an n × n sub-grid of each pixel, the same on both backends, so that they agree sample for
sample): on the CPU, that view's rays cast in numpy (:meth:`MeshView.lookups`, band by band
to bound the memory); on the GPU, the mesh rasterised at n times the resolution
(:meth:`GPURenderer.mesh_samples`) and box-filtered over the covered samples.
"""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import numpy as np

from ..core.conventions import SKY
from ..errors import MicropatternsError
from ..gl.cache import renderer
from ..gl.renderer import GPURenderer
from ..io.progress import add_work

#: Sub-rays per CPU band (about 300 B each for a triplanar mesh's lookups).
SUBRAYS_PER_BAND = 1 << 20


class MeshTruth(NamedTuple):
    """Per pixel: ``colour`` ``(H, W, 3)`` linear RGB, the mean over the sub-rays that hit
    the mesh (sky where none does), and ``coverage`` ``(H, W)``, the fraction that hit."""

    colour: np.ndarray
    coverage: np.ndarray

    def image(self) -> np.ndarray:
        """The supersampled image ``(H, W, 3)`` float32: the mesh's colour over the sky by
        coverage (the box filter of every sub-ray, the sky's included)."""
        c = self.coverage[..., None]
        return (c * self.colour + (1 - c) * np.asarray(SKY)).astype(np.float32)


def sub_grid(spp: int) -> int:
    """The sub-grid's side n for ``spp`` samples per pixel (a square number n²)."""
    n = int(round(np.sqrt(spp)))
    if spp < 1 or n * n != spp:
        raise MicropatternsError(f"spp {spp} is not a square number: a mesh's truth casts n x n sub-rays per "
                                 "pixel; use --spp 64, 256 or 1024")
    return n


def fine_view(view, n: int):
    """The same camera at ``n`` times the resolution: its pixel centres are ``view``'s
    sub-rays."""
    return replace(view, width=view.width * n, height=view.height * n)


def mesh_truth(pattern, view, spp: int = 256, backend: str = "gpu", progress=None) -> MeshTruth:
    """The sub-ray truth of the mesh view ``view`` (:class:`micropatterns.mesh.MeshView`) of
    ``pattern``: ``spp`` = n² sub-rays per pixel, with ``backend`` ``"cpu"`` or ``"gpu"``.
    ``progress`` grows by the image's pixels (CPU) or by its one draw pass (GPU), as the
    other modes' bars do, and ticks as they are done."""
    n = sub_grid(spp)
    fine = fine_view(view, n)
    if backend == "gpu":
        add_work(progress, 1)
        colour, hit = renderer(pattern, GPURenderer).mesh_samples(fine)
        if progress is not None:
            progress.update(1)
        return _box(colour, hit, n)
    add_work(progress, view.height * view.width)
    rows = max(1, SUBRAYS_PER_BAND // (fine.width * n))  # image rows per band
    colour = np.empty((view.height, view.width, 3))
    coverage = np.empty((view.height, view.width))
    for j in range(0, view.height, rows):
        band = slice(j * n, min(j + rows, view.height) * n)
        lk = fine.lookups(band)
        c = np.zeros(lk.valid.shape + (3,))
        for w, uv in zip(lk.weight, lk.uv):
            mask = lk.valid & (w > 0)
            c[mask] += w[mask][:, None] * pattern.sample(uv[mask])
        part = _box(c, lk.valid.astype(np.float64), n)
        colour[j:j + rows], coverage[j:j + rows] = part
        if progress is not None:
            progress.update(part.coverage.size)
    return MeshTruth(colour.astype(np.float32), coverage.astype(np.float32))


def _box(colour, hit, n: int) -> MeshTruth:
    """Box-filter the ``(n·h, n·w)`` sub-ray samples ``colour`` ``(..., 3)`` (zero where they
    miss) and ``hit`` (1 or 0) into pixels: the mean over the hits, and their fraction."""
    h, w = hit.shape[0] // n, hit.shape[1] // n
    hits = hit.reshape(h, n, w, n).sum(axis=(1, 3), dtype=np.float64)
    total = (colour * hit[..., None]).reshape(h, n, w, n, 3).sum(axis=(1, 3), dtype=np.float64)
    mean = np.where(hits[..., None] > 0, total / np.maximum(hits, 1)[..., None], np.asarray(SKY))
    return MeshTruth(mean.astype(np.float32), (hits / (n * n)).astype(np.float32))
