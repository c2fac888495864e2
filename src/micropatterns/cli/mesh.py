"""``render --mesh``: the mesh options, and the view they make."""

from __future__ import annotations

import math
from dataclasses import replace

from ..core.mapping import MAPPINGS
from ..errors import UsageError
from ..mesh import BUILTIN_MESHES, MAX_FACES, MESH_CAMERA, MeshView, builtin_mesh, place_camera, read_obj
from ..scene import Camera, adjusted_camera
from .options import positive_float

MESH_HELP = f"""\
Meshes (--mesh): {', '.join(BUILTIN_MESHES)} (the square [-1,1]^2 of z = 0 with uv = (x, y); the
unit UV sphere, uv = (longitude, colatitude) / pi, seam joined; a displaced icosphere, the same
for a --seed, no uv) or a Wavefront OBJ file (v, vt, vn, f; y-up, as exporters write it; at
most {MAX_FACES} triangles). The camera looks along --yaw/--pitch (default {MESH_CAMERA['yaw']:g},
{MESH_CAMERA['pitch']:g}) at the mesh's centre, from where its bounding sphere spans --coverage of
the view (1: it fills it; 0.25, 0.0625: a quarter, a sixteenth), or from --eye.
"""


def add_mesh_arguments(parser) -> None:
    """The ``mesh`` group of ``render``."""
    g = parser.add_argument_group("mesh")
    g.add_argument("--mesh", metavar="NAME|FILE.obj", default=None,
                   help=f"draw a mesh instead of the plane: {', '.join(BUILTIN_MESHES)} or a .obj file")
    g.add_argument("--mapping", choices=MAPPINGS, default=None,
                   help="how the pattern is put on the mesh: its uv, world planar (uv = the world x, y, as on "
                        "the plane) or triplanar (three planar lookups blended by the normal) (default uv "
                        "where the mesh has uv, else triplanar)")
    g.add_argument("--coverage", type=positive_float, default=None, metavar="C",
                   help="place the camera so that the mesh's bounding sphere spans this fraction of the view "
                        "(default 1)")


def mesh_view(args, size):
    """The :class:`~micropatterns.mesh.MeshView` of ``--mesh`` (None without it): the mesh,
    its camera from --coverage or --eye, and --mapping, --scale, --size."""
    if args.mesh is None:
        for opt in ("mapping", "coverage"):
            if getattr(args, opt) is not None:
                raise UsageError(f"--{opt} is a mesh's option: add --mesh {'|'.join(BUILTIN_MESHES)}|FILE.obj")
        return None
    if args.camera is not None:
        raise UsageError("--camera picks a view of the plane: with --mesh place the camera with --coverage, "
                         "or --eye, --yaw, --pitch, --fov")
    if args.shading == "specular":
        raise UsageError("--mesh draws the colour filters (--filter unfiltered, naive, ours, reference, "
                         "temporal, or --compare): drop --shading specular")
    if args.mesh in BUILTIN_MESHES:
        mesh = builtin_mesh(args.mesh, args.seed)
    elif args.mesh.lower().endswith(".obj"):
        mesh = read_obj(args.mesh)
    else:
        raise UsageError(f"--mesh {args.mesh}: use {', '.join(BUILTIN_MESHES)} or a Wavefront .obj file")
    mapping = args.mapping or ("uv" if mesh.uvs is not None else "triplanar")
    angles = {k: getattr(args, k) if getattr(args, k) is not None else v for k, v in MESH_CAMERA.items()}
    if args.eye is not None:
        if args.coverage is not None:
            raise UsageError("--coverage places the camera: drop --eye, or drop --coverage")
        if not all(math.isfinite(x) for x in args.eye):
            raise UsageError(f"--eye {','.join(f'{x:g}' for x in args.eye)}: use three finite numbers X,Y,Z")
        # The angles checked as for the plane; the eye may be anywhere (under z = 0 too).
        camera = replace(adjusted_camera(Camera(), angles), eye=tuple(float(x) for x in args.eye))
    else:
        camera = place_camera(mesh, 1.0 if args.coverage is None else args.coverage, **angles)
    return MeshView(mesh, camera, size[0], size[1], args.scale, mapping)
