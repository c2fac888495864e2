"""A view of a mesh, beside :class:`micropatterns.scene.PerspectiveView`: which weighted
lookups of the pattern every pixel makes.

The camera (:class:`micropatterns.scene.Camera`, z-up) looks at the mesh; :func:`place_camera`
puts it where the mesh's bounding sphere fills a given fraction of the view's height squared
(1: the whole view, 1/4, 1/16: the acceptance's three distances).

Per pixel (:meth:`MeshView.lookups`, the CPU path; ``shaders/mesh.frag`` the GPU's): the
nearest triangle the pixel centre's ray meets (:func:`micropatterns.mesh.raster.rasterise`),
the ray meeting that triangle's plane and its exact change per pixel right / down
(:func:`micropatterns.core.mapping.ray_plane`), then the mapping's lookups, each a footprint
``uv + s·dx + t·dy`` with a weight:

* ``uv``: the mesh's uv at the hit, its change from the triangle's uv Jacobian
  (:func:`~micropatterns.core.mapping.uv_delta` of the triangle's edges: what the GPU gets
  from quad differences), times the scale;
* ``world``: ``scale · (x, y)`` of the hit and of its change (the plane's mapping);
* ``triplanar``: up to three lookups, one per axis projection, weighted by
  :func:`~micropatterns.core.mapping.triplanar_weights` of the interpolated normal; lookup
  slot i is always axis i, so that neighbouring pixels pair the same axes.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np

from ..core import mapping as mp
from ..errors import MicropatternsError
from ..scene import Camera, PerspectiveView
from .geometry import Mesh
from .raster import rasterise

#: The mesh camera's defaults (render --mesh without --yaw/--pitch/--fov), degrees.
MESH_CAMERA = {"yaw": 20.0, "pitch": 25.0, "fov": 60.0}
#: The acceptance's three distances: the mesh fills the view, a quarter of it, a sixteenth.
COVERAGES = (1.0, 0.25, 0.0625)


class Lookups(NamedTuple):
    """Weighted lookups per pixel: ``weight`` ``(L, H, W)``, ``uv``, ``dx``, ``dy``
    ``(L, H, W, 2)`` (a footprint each, example periods) and ``valid`` ``(H, W)`` (the pixel
    sees the surface; elsewhere sky)."""

    weight: np.ndarray
    uv: np.ndarray
    dx: np.ndarray
    dy: np.ndarray
    valid: np.ndarray


def plane_lookups(view) -> Lookups:
    """A plane view's one lookup per pixel (``view.footprints()``), weight 1."""
    uv, dx, dy, valid = view.footprints()
    return Lookups(valid[None].astype(np.float64), uv[None], dx[None], dy[None], valid)


def place_camera(mesh: Mesh, coverage: float = 1.0, *, yaw: float = MESH_CAMERA["yaw"],
                 pitch: float = MESH_CAMERA["pitch"], fov: float = MESH_CAMERA["fov"]) -> Camera:
    """The camera looking along ``yaw`` / ``pitch`` (degrees) at the centre of ``mesh``'s
    bounding sphere, from the distance at which that sphere's outline spans ``sqrt(coverage)``
    of the view's height (``coverage`` of its area; 1: it touches the frame)."""
    if not (np.isfinite(coverage) and 0 < coverage <= 1):
        raise MicropatternsError(f"coverage {coverage:g} is out of range: use a fraction of the view, 0 < c <= 1")
    cam = Camera(eye=(0.0, 0.0, 0.0), pitch=np.radians(pitch), yaw=np.radians(yaw), fov_y=np.radians(fov))
    centre, radius = mesh.bounds()
    half = np.arctan(np.tan(cam.fov_y / 2) * np.sqrt(coverage))
    eye = centre - (radius / np.sin(half)) * cam.basis()[0]
    return Camera(eye=tuple(float(x) for x in eye), pitch=cam.pitch, yaw=cam.yaw, fov_y=cam.fov_y)


@dataclass(frozen=True, eq=False)
class MeshView:
    """A perspective view of a mesh (the pixel convention of :mod:`micropatterns.scene`).

    Attributes
    ----------
    mesh : Mesh
    camera : Camera
    width, height : int
    scale : float
        Example periods per world unit (``world``, ``triplanar``) or per uv unit (``uv``).
    mapping : {"uv", "world", "triplanar"}
    """

    mesh: Mesh
    camera: Camera
    width: int
    height: int
    scale: float = 1.0
    mapping: str = "uv"
    kind = "mesh"

    def __post_init__(self):
        if self.mapping not in mp.MAPPINGS:
            raise MicropatternsError(f"unknown mapping {self.mapping!r}: use {', '.join(mp.MAPPINGS)}")
        if self.mapping == "uv" and self.mesh.uvs is None:
            raise MicropatternsError(f"{self.mesh.name} has no texture coordinates (vt on every face): "
                                     "--mapping uv needs them; use --mapping world or triplanar")

    @property
    def plane_view(self) -> PerspectiveView:
        """The same camera and image as a :class:`PerspectiveView` (its rays and uniforms)."""
        return PerspectiveView(self.camera, self.width, self.height, self.scale)

    def clip_range(self):
        """Near and far distances of the depth range, around the mesh's bounding sphere."""
        centre, radius = self.mesh.bounds()
        dist = float(np.linalg.norm(centre - np.asarray(self.camera.eye)))
        far = (dist + radius) * 1.01
        return max(dist - radius, far * 1e-4) * 0.99, far

    def clip_matrix(self) -> np.ndarray:
        """World -> clip ``(4, 4)``: x, y as the rays of :meth:`PerspectiveView.rays` (the
        pixel centre (i + ½, j + ½) sees the ray through it), depth over :meth:`clip_range`."""
        f, r, u = self.camera.basis()
        eye = np.asarray(self.camera.eye, np.float64)
        th = np.tan(self.camera.fov_y / 2)
        near, far = self.clip_range()
        a, b = (far + near) / (far - near), -2 * far * near / (far - near)
        rows = [r / (th * self.width / self.height), u / th, a * f, f]
        m = np.array([[*row, -row @ eye] for row in rows])
        m[2, 3] += b
        return m

    def uniforms(self) -> dict:
        """The uniforms of ``shaders/mesh.frag`` and ``mesh.vert``: the camera's (scene.glsl)
        and the clip matrix (column-major, as GLSL reads a mat4)."""
        return {**self.plane_view.uniforms(), "mp_mesh_clip": tuple(self.clip_matrix().T.ravel())}

    def vertex_data(self) -> np.ndarray:
        """``(3F, 11)`` float32, one row per triangle corner: position, shading normal, uv
        (zero where the mesh has none), the triangle's plane normal (``mesh.vert``'s inputs)."""
        m = self.mesh
        c = m.corners()
        face = np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])
        uv = m.uvs[m.indices] if m.uvs is not None else np.zeros(m.indices.shape + (2,))
        rows = np.concatenate([c, m.normals[m.indices], uv, np.repeat(face[:, None], 3, 1)], axis=-1)
        return np.ascontiguousarray(rows.reshape(-1, 11), np.float32)

    @cached_property
    def hits(self):
        """:func:`~micropatterns.mesh.raster.rasterise` of the pixels' rays (computed once):
        ``tri, t, b1, b2`` ``(H, W)``."""
        d = self.plane_view.rays()[0]
        return rasterise(self.mesh.corners(), np.asarray(self.camera.eye, np.float64), d, self.camera.basis(),
                         np.tan(self.camera.fov_y / 2))

    def facing(self) -> np.ndarray:
        """``|n·v|`` ``(H, W)`` per pixel: the cosine between the hit triangle's normal and the
        ray (1 head-on, 0 edge-on; 0 for sky), to sort pixels by how they see the surface."""
        tri = self.hits[0]
        c = self.mesh.corners()[tri[tri >= 0]]
        n = np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])
        d = self.plane_view.rays()[0][tri >= 0]
        out = np.zeros(tri.shape)
        out[tri >= 0] = np.abs(np.sum(n * d, -1)) / (np.linalg.norm(n, axis=-1) * np.linalg.norm(d, axis=-1))
        return out

    def lookups(self, rows: slice = slice(None)) -> Lookups:
        """The weighted lookups of every pixel (see the module docstring), or of the image
        rows ``rows`` only (a band: the sub-ray truth walks a fine view band by band to
        bound its memory)."""
        d, ddx, ddy = self.plane_view.rays()
        d = d[rows]
        eye = np.asarray(self.camera.eye, np.float64)
        corners = self.mesh.corners()
        tri, _, b1, b2 = (a[rows] for a in self.hits)
        valid = tri >= 0
        k = tri[valid]
        c = corners[k]
        e1, e2 = c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]
        # The exact footprint on the triangle's plane; an edge-on plane (the GPU falls back to
        # quad differences, which the CPU has not) gets a point lookup.
        _, hit, dpx, dpy = mp.ray_plane(eye, d[valid], ddx, ddy, np.cross(e1, e2), c[:, 0])
        bary = np.stack([1 - b1[valid] - b2[valid], b1[valid], b2[valid]], -1)[..., None]
        s = self.scale
        if self.mapping == "uv":
            t = self.mesh.uvs[self.mesh.indices[k]]
            ux, uy = t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]
            slots = [(np.ones(len(k)), s * (bary * t).sum(axis=1), s * mp.uv_delta(dpx, e1, e2, ux, uy),
                      s * mp.uv_delta(dpy, e1, e2, ux, uy))]
        elif self.mapping == "world":
            slots = [(np.ones(len(k)), s * hit[:, :2], s * dpx[:, :2], s * dpy[:, :2])]
        else:
            w = mp.triplanar_weights((bary * self.mesh.normals[self.mesh.indices[k]]).sum(axis=1))
            slots = [(w[:, a], s * mp.triplanar_project(hit, a), s * mp.triplanar_project(dpx, a),
                      s * mp.triplanar_project(dpy, a)) for a in range(3)]
        n = len(slots)
        out = [np.zeros((n,) + valid.shape + tail) for tail in ((), (2,), (2,), (2,))]
        for i, slot in enumerate(slots):
            for arr, v in zip(out, slot):
                arr[i][valid] = v
        return Lookups(*out, valid)
