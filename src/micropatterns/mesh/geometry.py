"""Triangle meshes in the library's z-up world, and the built-in ones: ``plane``, ``sphere``
(a UV sphere whose seam joins), ``rock`` (a displaced icosphere, the same for a seed)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import MicropatternsError

#: Most triangles a mesh may have (an OBJ file's faces after triangulation): the CPU
#: rasteriser holds a few arrays of that length per pixel row of triangles.
MAX_FACES = 2_000_000
#: The built-in meshes (``render --mesh``).
BUILTIN_MESHES = ("plane", "sphere", "rock")


@dataclass(frozen=True, eq=False)
class Mesh:
    """A triangle mesh, z-up world units.

    Attributes
    ----------
    name : str
    positions : (V, 3) float64
    normals : (V, 3) float64
        Unit shading normals (interpolated across each triangle, as a GPU does).
    uvs : (V, 2) float64 or None
        Texture coordinates in example periods per unit of ``render --scale``; None where the
        mesh has none (``--mapping uv`` then refuses it).
    indices : (F, 3) int64
        Counter-clockwise triangles (seen from outside).
    """

    name: str
    positions: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray | None
    indices: np.ndarray

    def bounds(self):
        """The centre ``(3,)`` and radius of a sphere holding every vertex (the box's)."""
        lo, hi = self.positions.min(axis=0), self.positions.max(axis=0)
        centre = (lo + hi) / 2
        return centre, float(np.linalg.norm(self.positions - centre, axis=1).max())

    def corners(self):
        """``(F, 3, 3)`` float64: each triangle's three vertices."""
        return self.positions[self.indices]


def checked_mesh(name: str, positions, normals, uvs, indices) -> Mesh:
    """A :class:`Mesh` of the arrays, checked (one line naming what is wrong): finite values,
    indices within the vertices, at least one and at most :data:`MAX_FACES` triangles."""
    p = np.asarray(positions, np.float64).reshape(-1, 3)
    f = np.asarray(indices, np.int64).reshape(-1, 3)
    if len(f) == 0:
        raise MicropatternsError(f"{name} has no faces: a mesh needs at least one triangle")
    if len(f) > MAX_FACES:
        raise MicropatternsError(f"{name} has {len(f)} triangles, more than the {MAX_FACES} a mesh may have: "
                                 "decimate it")
    if f.min() < 0 or f.max() >= len(p):
        raise MicropatternsError(f"{name} has a face index outside its {len(p)} vertices: fix the faces")
    uv = None if uvs is None else np.asarray(uvs, np.float64).reshape(-1, 2)
    check_finite(name, "vertex position", p)
    n = vertex_normals(p, f) if normals is None else np.asarray(normals, np.float64).reshape(-1, 3)
    check_finite(name, "normal", n)
    if uv is not None:
        check_finite(name, "texture coordinate", uv)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.where(length > 0, n / np.where(length > 0, length, 1.0), 0.0)
    return Mesh(name, p, n, uv, f)


def check_finite(name: str, what: str, a: np.ndarray) -> None:
    """One line where ``a`` holds a NaN or an infinity."""
    if not np.isfinite(a).all():
        raise MicropatternsError(f"{name} has a {what} that is not finite (NaN or inf): fix the file")


def vertex_normals(positions, indices):
    """Area-weighted unit normals of the vertices (the faces' cross products summed)."""
    c = positions[indices]
    fn = np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])
    n = np.zeros_like(positions)
    for k in range(3):
        np.add.at(n, indices[:, k], fn)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.where(length > 0, length, 1.0)


def plane_mesh() -> Mesh:
    """The square ``[-1, 1]²`` of z = 0 as two triangles, uv = (x, y): its uv and world
    mappings are the same pattern."""
    p = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]])
    return checked_mesh("plane", p, np.tile([0.0, 0.0, 1.0], (4, 1)), p[:, :2], [[0, 1, 2], [0, 2, 3]])


def sphere_mesh(segments: int = 64, rings: int = 32) -> Mesh:
    """The unit sphere about the origin, poles on z, ``segments`` × ``rings`` quads.

    uv = (longitude, colatitude from the south pole) / π: texels are square at the equator,
    and u runs 0 to 2, a whole number of example periods, so the pattern joins across the
    seam, where the vertices are doubled (u = 0 and u = 2). Each pole has one vertex per
    segment, at the segment's middle u, so no triangle spans the seam.
    """
    lon = np.linspace(0.0, 2 * np.pi, segments + 1)
    col = np.linspace(0.0, np.pi, rings + 1)
    u = np.broadcast_to(lon / np.pi, (rings + 1, segments + 1)).copy()
    mid = (lon[:-1] + lon[1:]) / 2 / np.pi
    u[0, :-1], u[-1, 1:] = mid, mid       # the pole vertex each pole triangle uses
    th = col[:, None]
    p = np.stack([np.sin(th) * np.cos(lon), np.sin(th) * np.sin(lon), -np.cos(th) + 0 * lon], -1)
    uv = np.stack([u, np.broadcast_to(col[:, None] / np.pi, u.shape)], -1)
    idx = np.arange((rings + 1) * (segments + 1)).reshape(rings + 1, segments + 1)
    a, b = idx[:-1, :-1], idx[:-1, 1:]
    c, d = idx[1:, 1:], idx[1:, :-1]
    # Each quad a-b-c-d as a-b-c and a-c-d, but one triangle per pole quad (the other would
    # have no area): no a-b-c on the south row, no a-c-d on the north one.
    tris = [np.stack([a[1:], b[1:], c[1:]], -1).reshape(-1, 3), np.stack([a[:-1], c[:-1], d[:-1]], -1).reshape(-1, 3)]
    return checked_mesh("sphere", p.reshape(-1, 3), p.reshape(-1, 3), uv.reshape(-1, 2), np.concatenate(tris))


def _icosphere(subdivisions: int):
    t = (1 + 5 ** 0.5) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
         (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2),
         (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5),
         (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    verts = [np.array(x, np.float64) / np.linalg.norm(x) for x in v]
    faces = np.array(f, np.int64)
    for _ in range(subdivisions):
        mid: dict = {}

        def middle(i, j):
            key = (min(i, j), max(i, j))
            if key not in mid:
                m = verts[i] + verts[j]
                verts.append(m / np.linalg.norm(m))
                mid[key] = len(verts) - 1
            return mid[key]

        new = []
        for a, b, c in faces.tolist():
            ab, bc, ca = middle(a, b), middle(b, c), middle(c, a)
            new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = np.array(new, np.int64)
    return np.array(verts), faces


def rock_mesh(seed: int = 0, subdivisions: int = 4) -> Mesh:
    """An icosphere of radius about 1 displaced along its normals by a sum of eight random
    waves (directions, frequencies 1.5 to 4, phases drawn from ``seed``): a lumpy stone with
    faces at every orientation, for triplanar mapping. It has no uv."""
    p, f = _icosphere(subdivisions)
    rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, 27])
    dirs = rng.normal(size=(8, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    freq = rng.uniform(1.5, 4.0, 8)
    phase = rng.uniform(0, 2 * np.pi, 8)
    r = 1.0 + (0.12 / freq) @ np.sin(freq[:, None] * (dirs @ p.T) + phase[:, None])
    return checked_mesh("rock", p * r[:, None], None, None, f)


def builtin_mesh(name: str, seed: int = 0) -> Mesh:
    """A built-in mesh by name (:data:`BUILTIN_MESHES`)."""
    if name == "plane":
        return plane_mesh()
    if name == "sphere":
        return sphere_mesh()
    if name == "rock":
        return rock_mesh(seed)
    raise MicropatternsError(f"unknown mesh {name!r}: use {', '.join(BUILTIN_MESHES)} or a .obj file")
