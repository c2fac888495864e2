"""A Wavefront OBJ reader: ``v``, ``vt``, ``vn`` and ``f`` (polygons fanned into triangles,
negative indices counted back from the last element read); every other statement (``o``,
``g``, ``s``, ``usemtl``, ``mtllib``, lines, points) is ignored.

OBJ files are y-up (Blender's, three.js's export): a vertex ``(x, y, z)`` of the file is
``(x, -z, y)`` in the library's z-up world, and so are its normals. A bad file is one line
naming the problem (:class:`~micropatterns.errors.MicropatternsError`).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import MicropatternsError
from ..io.images import as_path, os_error, path_label
from .geometry import MAX_FACES, check_finite, checked_mesh, vertex_normals

#: Largest OBJ file read, bytes (a mesh of MAX_FACES triangles in text is about this size).
MAX_OBJ_BYTES = 256 << 20


def _y_up_to_z_up(a: np.ndarray) -> np.ndarray:
    return np.stack([a[:, 0], -a[:, 2], a[:, 1]], -1) if len(a) else a.reshape(0, 3)


def _read_text(path: Path, label: str) -> str:
    if not path.exists():
        raise MicropatternsError(f"{label} does not exist: check the path")
    if not path.is_file():
        # A FIFO or a device would block the read (or never end): only regular files.
        raise MicropatternsError(f"{label} is not a regular file: give a Wavefront .obj file")
    try:
        with open(path, "rb") as f:
            raw = f.read(MAX_OBJ_BYTES + 1)
    except OSError as e:
        raise os_error(label, e) from None
    if len(raw) > MAX_OBJ_BYTES:
        raise MicropatternsError(f"{label} is over {MAX_OBJ_BYTES >> 20} MiB: decimate the mesh")
    if b"\0" in raw:
        raise MicropatternsError(f"{label} is a binary file, not a Wavefront OBJ (text): export it as .obj")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        raise MicropatternsError(f"{label} is not UTF-8 text, so not a Wavefront OBJ: export it as .obj") from None


def _index(token: str, count: int, label: str, lineno: int, what: str) -> int:
    try:
        i = int(token)
    except ValueError:
        raise MicropatternsError(f"{label} line {lineno}: {token!r} is not a {what} index") from None
    j = i - 1 if i > 0 else count + i
    if i == 0 or not 0 <= j < count:
        raise MicropatternsError(f"{label} line {lineno}: {what} index {i} is outside the {count} read so far: "
                                 "fix the face")
    return j


def read_obj(path: str | os.PathLike):
    """The :class:`~micropatterns.mesh.geometry.Mesh` of an OBJ file: its faces' corners,
    one mesh vertex per distinct (v, vt, vn) triple. uvs are None unless every corner has a
    ``vt``; normals are the file's where every corner has a ``vn``, else area-weighted."""
    path = as_path(path, "mesh file")
    label = path_label(path)
    text = _read_text(path, label)
    lists: dict[str, list] = {"v": [], "vt": [], "vn": []}
    corners: list[tuple[int, int, int]] = []
    faces = 0
    for lineno, line in enumerate(text.splitlines(), 1):
        parts = line.split("#", 1)[0].split()
        if not parts:
            continue
        key = parts[0]
        if key in lists:
            want = 2 if key == "vt" else 3
            try:
                vals = [float(x) for x in parts[1:1 + want]]
            except ValueError:
                vals = []
            if len(vals) < want and not (key == "vt" and len(vals) == 1):
                raise MicropatternsError(f"{label} line {lineno}: {key} needs {want} numbers: fix the file")
            lists[key].append((vals + [0.0])[:want])
        elif key == "f":
            if len(parts) < 4:
                raise MicropatternsError(f"{label} line {lineno}: a face needs at least 3 corners")
            poly = []
            for tok in parts[1:]:
                fields = tok.split("/")
                if len(fields) > 3 or not fields[0]:
                    raise MicropatternsError(f"{label} line {lineno}: {tok!r} is not v, v/vt, v//vn or v/vt/vn")
                v = _index(fields[0], len(lists["v"]), label, lineno, "vertex")
                vt = _index(fields[1], len(lists["vt"]), label, lineno, "texture") if len(fields) > 1 and fields[1] else -1
                vn = _index(fields[2], len(lists["vn"]), label, lineno, "normal") if len(fields) > 2 and fields[2] else -1
                poly.append((v, vt, vn))
            faces += len(poly) - 2
            if faces > MAX_FACES:
                raise MicropatternsError(f"{label} has more than {MAX_FACES} triangles: decimate the mesh")
            for k in range(1, len(poly) - 1):       # a fan: convex polygons, as OBJ exporters write
                corners += [poly[0], poly[k], poly[k + 1]]
    if not corners:
        raise MicropatternsError(f"{label} has no faces (f lines): it is not a mesh")
    c = np.array(corners, np.int64)
    keys, inverse = np.unique(c, axis=0, return_inverse=True)
    inverse = inverse.reshape(-1)
    pos = _y_up_to_z_up(np.array(lists["v"], np.float64))
    check_finite(label, "vertex position", pos)
    # Normals from the faces when the file has none everywhere: per position, so that the
    # doubled vertices of a uv seam share theirs.
    if (keys[:, 2] >= 0).all():
        normals = _y_up_to_z_up(np.array(lists["vn"], np.float64))[keys[:, 2]]
    else:
        normals = vertex_normals(pos, c[:, 0].reshape(-1, 3))[keys[:, 0]]
    uvs = np.array(lists["vt"], np.float64)[keys[:, 1]] if (keys[:, 1] >= 0).all() else None
    return checked_mesh(label, pos[keys[:, 0]], normals, uvs, inverse.reshape(-1, 3))
