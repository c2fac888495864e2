"""Meshes and their views: the built-in ``plane``, ``sphere`` and ``rock``, Wavefront OBJ files,
and :class:`~micropatterns.mesh.view.MeshView`, the weighted lookups of the pattern per pixel
that both renderers draw (issue 27)."""

from .geometry import BUILTIN_MESHES, MAX_FACES, Mesh, builtin_mesh
from .obj import read_obj
from .view import COVERAGES, MESH_CAMERA, Lookups, MeshView, place_camera, plane_lookups

__all__ = ["BUILTIN_MESHES", "COVERAGES", "MAX_FACES", "MESH_CAMERA", "Lookups", "Mesh", "MeshView", "builtin_mesh",
           "place_camera", "plane_lookups", "read_obj"]
