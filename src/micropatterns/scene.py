"""Views of the textured plane: which footprint every pixel of an image covers.

A view maps each pixel to the parallelogram ``uv + s·dx + t·dy``, ``s, t ∈ [−½, ½]``, of
the texture plane it sees (uv in example periods). The GLSL library computes the same
thing in ``shaders/scene.glsl`` from the uniforms of :meth:`PerspectiveView.uniforms`, so
the CPU and GPU backends render identical footprints.

Pixel convention: pixel ``(i, j)`` is column i from the left and row j from the TOP, its
centre at ``(i + ½, j + ½)``. ``dx`` is the footprint's change for one pixel to the right,
``dy`` for one pixel down.

Perspective: an infinite plane z = 0, world units, ``uv = scale · (x, y)``. The camera at
``eye`` looks along ``yaw`` (0 = +y) and ``pitch`` below the horizon. A pixel's ray is
``D = forward + a·right + b·up`` with ``a = (2(i+½)/W − 1)·tan(fov/2)·W/H`` and
``b = (1 − 2(j+½)/H)·tan(fov/2)``; it meets the plane at ``P = eye + t·D``,
``t = −eye.z / D.z``, and the exact derivative of that intersection is
``∂P/∂q = t (∂D/∂q − (∂D.z/∂q / D.z) D)`` — analytic, not finite differences. Rays that
miss the plane, or meet it beyond ``far`` world units, are sky.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .errors import MicropatternsError


@dataclass(frozen=True)
class Camera:
    """A pinhole camera over the plane z = 0.

    Attributes
    ----------
    eye : (3,) float
        Position, world units; ``eye[2] > 0`` is the height above the plane.
    pitch : float
        Angle of the view direction below the horizon, radians (π/2 = straight down).
    yaw : float
        Heading of the view direction around z, radians (0 = +y).
    fov_y : float
        Vertical field of view, radians.
    """

    eye: tuple = (0.0, 0.0, 1.0)
    pitch: float = np.pi / 4
    yaw: float = 0.0
    fov_y: float = np.radians(60.0)

    def basis(self):
        """Unit ``forward``, ``right``, ``up`` vectors ``(3,)`` each."""
        h = np.array([np.sin(self.yaw), np.cos(self.yaw), 0.0])
        forward = np.cos(self.pitch) * h + np.sin(self.pitch) * np.array([0.0, 0.0, -1.0])
        right = np.array([np.cos(self.yaw), -np.sin(self.yaw), 0.0])
        up = np.cross(right, forward)
        return forward, right, up


# Footprints, at 1024×1024 pixels and scale 1 on a 1024² example: top 1.15 texels; oblique
# 0.6 (bottom) to 8 (top); grazing 0.5 near the bottom to thousands at the horizon,
# which sits inside the frame.
CAMERAS = {
    "top": Camera(eye=(0.5, 0.5, 1.0), pitch=np.pi / 2, yaw=0.0),
    "oblique": Camera(eye=(0.0, 0.0, 0.6), pitch=np.radians(45.0), yaw=0.3),
    "grazing": Camera(eye=(0.0, 0.0, 0.25), pitch=np.radians(12.0), yaw=0.3),
}
CAMERA_NAMES = tuple(CAMERAS) + ("sweep",)


def camera_degrees(camera: Camera) -> dict:
    """``eye``, ``yaw``, ``pitch`` and ``fov`` of ``camera``, angles in degrees: the units of
    ``render --eye/--yaw/--pitch/--fov`` (and of the presets' table in docs/engine.md)."""
    return {"eye": tuple(float(x) for x in camera.eye), "yaw": float(np.degrees(camera.yaw)),
            "pitch": float(np.degrees(camera.pitch)), "fov": float(np.degrees(camera.fov_y))}


def adjusted_camera(base: Camera, changes: dict) -> Camera:
    """``base`` with the entries of ``changes`` (``eye``, ``yaw``, ``pitch``, ``fov``; angles in
    degrees, as :func:`camera_degrees` gives them) put in its place, validated.

    Raises
    ------
    MicropatternsError
        One line naming the value and its range: an eye not above the plane or not finite,
        a pitch outside [-90, 90] degrees, a field of view outside (0, 180) degrees.
    """
    v = {**camera_degrees(base), **changes}
    eye = tuple(float(x) for x in v["eye"])
    if len(eye) != 3 or not all(np.isfinite(eye)) or eye[2] <= 0:
        raise MicropatternsError(f"camera eye {','.join(f'{x:g}' for x in eye)}: use three finite numbers "
                                 "X,Y,Z with Z > 0 (the height above the plane z = 0)")
    for name, ok, bounds in (("yaw", lambda x: True, "any finite number"),
                             ("pitch", lambda x: -90.0 <= x <= 90.0, "-90 to 90 (90: straight down)"),
                             ("fov", lambda x: 0.0 < x < 180.0, "more than 0 and less than 180")):
        x = float(v[name])
        if not (np.isfinite(x) and ok(x)):
            raise MicropatternsError(f"camera {name} {x:g} degrees is out of range: use {bounds}")
    # Only what changed: a preset's own radians stay exact (no round trip through degrees).
    fields = {"yaw": "yaw", "pitch": "pitch", "fov": "fov_y"}
    new = {fields[k]: np.radians(float(x)) for k, x in changes.items() if k in fields}
    if "eye" in changes:
        new["eye"] = eye
    return replace(base, **new)


@dataclass(frozen=True)
class PerspectiveView:
    """A perspective view of the plane.

    Attributes
    ----------
    camera : Camera
    width, height : int
        Image size in pixels.
    scale : float
        Example periods per world unit (the pattern scale).
    far : float
        Rays meeting the plane beyond this distance (world units) are sky; it keeps uv
        within float32 range on the GPU.
    """

    camera: Camera
    width: int
    height: int
    scale: float = 1.0
    far: float = 400.0

    def uniforms(self) -> dict:
        """The values ``shaders/scene.glsl`` reads (``mp_view_*`` uniforms)."""
        f, r, u = self.camera.basis()
        return {
            "mp_view_kind": 0,
            "mp_view_size": (float(self.width), float(self.height)),
            "mp_view_eye": tuple(float(x) for x in self.camera.eye),
            "mp_view_forward": tuple(f), "mp_view_right": tuple(r), "mp_view_up": tuple(u),
            "mp_view_tan_half": float(np.tan(self.camera.fov_y / 2)),
            "mp_view_scale": float(self.scale),
            "mp_view_far": float(self.far),
            "mp_view_footprint": 0.0,
        }

    def rays(self):
        """The pixels' rays: ``d`` ``(H, W, 3)`` through each pixel centre (not unit: forward
        + a·right + b·up) and its exact change per pixel right, ``ddx`` ``(3,)``, and down,
        ``ddy`` ``(3,)`` (the ray is affine in the pixel). ``mp_view_ray`` of scene.glsl."""
        w, h = self.width, self.height
        f, r, u = self.camera.basis()
        th = np.tan(self.camera.fov_y / 2)
        i = np.arange(w) + 0.5
        j = np.arange(h) + 0.5
        a = (2 * i / w - 1) * th * (w / h)
        b = (1 - 2 * j / h) * th
        d = f + a[None, :, None] * r + b[:, None, None] * u  # (H, W, 3)
        ddx = (2.0 / w) * th * (w / h) * r
        ddy = -(2.0 / h) * th * u
        return d, ddx, ddy

    def footprints(self):
        """Per pixel: ``uv, dx, dy`` ``(H, W, 2)`` float64 and ``valid`` ``(H, W)`` bool."""
        eye = np.asarray(self.camera.eye, dtype=np.float64)
        d, ddx, ddy = self.rays()
        dz = d[..., 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = -eye[2] / dz
            valid = (dz < 0) & (t * np.linalg.norm(d, axis=-1) < self.far)
            t = np.where(valid, t, 0.0)
            p = eye + t[..., None] * d
            jx = t[..., None] * (ddx - (ddx[2] / np.where(valid, dz, -1.0))[..., None] * d)
            jy = t[..., None] * (ddy - (ddy[2] / np.where(valid, dz, -1.0))[..., None] * d)
        s = self.scale
        return s * p[..., :2], s * jx[..., :2], s * jy[..., :2], valid


@dataclass(frozen=True)
class SweepView:
    """Orthographic footprint sweep: every pixel covers exactly ``footprint`` × ``footprint``
    texels of a ``side``-texel example; row j holds ``v = (j + ½)·footprint / side`` (the
    pixel grid of :func:`micropatterns.experiments.evaluate.footprint_pixels`)."""

    footprint: float
    width: int
    height: int
    side: int

    def uniforms(self) -> dict:
        return {
            "mp_view_kind": 1,
            "mp_view_size": (float(self.width), float(self.height)),
            "mp_view_eye": (0.0, 0.0, 0.0), "mp_view_forward": (0.0, 0.0, 0.0),
            "mp_view_right": (0.0, 0.0, 0.0), "mp_view_up": (0.0, 0.0, 0.0),
            "mp_view_tan_half": 0.0, "mp_view_scale": 1.0 / self.side, "mp_view_far": 0.0,
            "mp_view_footprint": float(self.footprint),
        }

    def footprints(self):
        step = self.footprint / self.side
        i = (np.arange(self.width) + 0.5) * step
        j = (np.arange(self.height) + 0.5) * step
        uv = np.stack(np.meshgrid(i, j, indexing="xy"), -1)
        dx = np.broadcast_to([step, 0.0], uv.shape).copy()
        dy = np.broadcast_to([0.0, step], uv.shape).copy()
        return uv, dx, dy, np.ones(uv.shape[:2], dtype=bool)


def make_view(camera, width: int, height: int, *, scale: float = 1.0, side: int = 1024,
              footprint: float = 8.0):
    """A view by name: a camera preset (``top``, ``oblique``, ``grazing``) or ``sweep``; or
    the perspective view of a :class:`Camera` (:func:`adjusted_camera`)."""
    if width < 1 or height < 1 or width > 8192 or height > 8192:
        raise MicropatternsError(f"image size {width}x{height} is out of range: use 1..8192 per side")
    if not np.isfinite(scale) or scale <= 0:
        raise MicropatternsError(f"scale {scale} must be a positive number")
    if isinstance(camera, Camera):
        return PerspectiveView(camera, int(width), int(height), float(scale))
    if camera == "sweep":
        if not np.isfinite(footprint) or footprint <= 0:
            raise MicropatternsError(f"footprint {footprint} must be a positive number of texels")
        return SweepView(float(footprint), int(width), int(height), int(side))
    if camera not in CAMERAS:
        raise MicropatternsError(f"unknown camera {camera!r}: use {', '.join(CAMERA_NAMES)}")
    return PerspectiveView(CAMERAS[camera], int(width), int(height), float(scale))
