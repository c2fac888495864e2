"""Mappings of a pattern onto a surface: the exact footprint of a pixel's ray on a plane, the
change of a mesh's uv over it, and triplanar projection (issue 27).

The Python twin of ``gl/shaders/mapping.glsl``, statement for statement, vectorised over
leading axes (``(..., 3)`` arrays); ``tests/gl/test_mapping.py`` runs both on the same
inputs. The constants below are the one source of the shader's defines
(:data:`micropatterns.gl.glsl.MAPPING_CONSTANTS`) and of a bake manifest's ``mapping`` key.

World frame: z-up, as :mod:`micropatterns.scene`. ``dpy`` / ``ddy`` are per pixel DOWN.
"""

from __future__ import annotations

import numpy as np

#: A plane is seen edge-on where ``|n·d| <= RAY_EDGE_ON · |n| |d|``: its footprint is not
#: defined (the hosts fall back to quad differences).
RAY_EDGE_ON = 1e-4
#: Exponent of ``|n_i|`` in the triplanar blend: 4 keeps the blend zones narrow (a third of
#: the normals see two projections at once) without a visible crease.
TRIPLANAR_SHARPNESS = 4.0
#: Each triplanar weight is lowered by this and clamped at 0 (then renormalised): a
#: projection under 5 % of the blend is skipped, and the blend stays continuous.
TRIPLANAR_SKIP = 0.05
#: The mesh mappings (``render --mapping``): the mesh's own uv, world planar (uv = the
#: world x, y, as the plane), triplanar.
MAPPINGS = ("uv", "world", "triplanar")


def _dot(a, b):
    return np.sum(a * b, axis=-1)


def ray_plane(eye, d, ddx, ddy, n, p):
    """The ray ``eye + t d`` meeting the plane through ``p`` with normal ``n``.

    Returns ``ok (...,)`` bool, ``hit, dpx, dpy (..., 3)``: the point and its exact change
    per pixel right / down, ``dP/dq = t (dd/dq − (n·dd/dq / n·d) d)``; where the plane is
    seen edge-on or behind the eye, ``hit = p`` and ``dpx = dpy = 0`` (mp_ray_plane).
    """
    eye, d, ddx, ddy, n, p = np.broadcast_arrays(*(np.asarray(a, np.float64) for a in (eye, d, ddx, ddy, n, p)))
    nd = _dot(n, d)
    facing = np.abs(nd) > RAY_EDGE_ON * np.linalg.norm(n, axis=-1) * np.linalg.norm(d, axis=-1)
    safe = np.where(facing, nd, 1.0)
    t = np.where(facing, _dot(n, p - eye) / safe, -1.0)
    ok = t > 0.0
    tt = np.where(ok, t, 0.0)[..., None]
    hit = np.where(ok[..., None], eye + tt * d, p)
    dpx = tt * (ddx - (_dot(n, ddx) / safe)[..., None] * d)
    dpy = tt * (ddy - (_dot(n, ddy) / safe)[..., None] * d)
    return ok, hit, dpx, dpy


def uv_delta(dp, px, py, ux, uy):
    """The uv change ``(..., 2)`` of a world change ``dp`` in a triangle's plane, from the quad
    differences of the world position (``px``, ``py``) and of the uv (``ux``, ``uy``): solve
    ``dp = a px + b py`` by least squares and return ``a ux + b uy`` (mp_uv_delta); a
    degenerate quad gives 0."""
    dp, px, py = (np.asarray(a, np.float64) for a in (dp, px, py))
    ux, uy = (np.asarray(a, np.float64) for a in (ux, uy))
    g00 = _dot(px, px)
    g01 = _dot(px, py)
    g11 = _dot(py, py)
    det = g00 * g11 - g01 * g01
    ok = det > 1e-12 * g00 * g11
    det = np.where(ok, det, 1.0)
    rx = _dot(px, dp)
    ry = _dot(py, dp)
    a = np.where(ok, (g11 * rx - g01 * ry) / det, 0.0)
    b = np.where(ok, (g00 * ry - g01 * rx) / det, 0.0)
    return a[..., None] * ux + b[..., None] * uy


#: Which world coordinates each triplanar axis keeps (mp_triplanar_project).
PROJECTION_AXES = ((1, 2), (0, 2), (0, 1))


def triplanar_project(p, axis: int):
    """The projection ``(..., 2)`` along world axis ``axis``: 0 -> (y, z), 1 -> (x, z),
    2 -> (x, y) (mp_triplanar_project)."""
    return np.asarray(p, np.float64)[..., list(PROJECTION_AXES[axis])]


def triplanar_weights(n):
    """The blend ``(..., 3)`` of the three projections from the shading normal ``n``:
    ``|n_i|^TRIPLANAR_SHARPNESS`` normalised, lowered by :data:`TRIPLANAR_SKIP`, clamped at
    0 and normalised again (mp_triplanar_weights)."""
    n = np.abs(np.asarray(n, np.float64))
    a = n / np.maximum(n.max(axis=-1, keepdims=True), 1e-30)
    w = a ** TRIPLANAR_SHARPNESS
    w = w / w.sum(axis=-1, keepdims=True)
    w = np.maximum(w - TRIPLANAR_SKIP, 0.0)
    return w / w.sum(axis=-1, keepdims=True)
