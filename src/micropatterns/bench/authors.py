"""The authors' shader in ``bench --backend gpu``: set up on the bench's own inputs, timed and
measured on the bench's views.

Inputs: the bench's preset examples as their ``gl.R8`` codes (``rint(255 · x)``) and its 2D
colour map as their sRGB-valued image (256² for camo, the width their ``σ · 256`` assumes;
``quick``: resampled to 64², numbers not comparable). Their preprocessing
(:class:`~micropatterns.gl.authors.AuthorsScheme`) runs once per bench; their shader is drawn
on our views by :class:`~micropatterns.gl.authors_camera.AuthorsCamera`.

Settings: their ``aniso_level`` (:data:`ANISO_LEVELS`: their default 1, ``Tile_n_blend_NoAniso``,
and 4 and 16, ``Tile_n_blend_Aniso_X``). Error: RMSE of linear RGB (their sRGB outputs decoded)
against **their own** truth on the same view (:meth:`AuthorsCamera.truth`, ``d × d`` level-0
point samples per pixel), ground pixels only, as ours is against our reference.
"""

from __future__ import annotations

import numpy as np

from ..core.colormap import linear_to_srgb, srgb_to_linear
from ..core.metrics import rmse
from ..errors import MicropatternsError
from ..gl.authors import DEFAULT_ANISO, AuthorsScheme
from ..gl.authors_camera import AuthorsCamera, aniso_fetches
from ..gl.authors_source import demo_dir

#: Their aniso_level values timed: their default, then two caps for their own cost-error curve.
ANISO_LEVELS = (DEFAULT_ANISO, 4.0, 16.0)


def _colormap_image(cmap, side: int | None) -> np.ndarray:
    """Our 2D map as their PNG would hold it: sRGB values, image rows top first."""
    t = cmap.texels
    if t.ndim != 3:
        raise MicropatternsError("their shader takes a 2D colour map")
    if side and side != t.shape[0]:
        iy = ((np.arange(side) + 0.5) * t.shape[0] / side).astype(int)
        ix = ((np.arange(side) + 0.5) * t.shape[1] / side).astype(int)
        t = t[np.ix_(iy, ix)]
    return linear_to_srgb(t)[::-1]            # our row 0 = noise 2 low = their image's bottom row


def open_authors(examples, cmap, ctx, *, quick: bool = False, demo=None):
    """``(AuthorsCamera, None)``, or ``(None, reason)``: one line saying why their rows are
    skipped (no demo folder, a patch that does not apply, not two noises and a 2D map)."""
    try:
        d = demo_dir(demo)
        if len(examples) != 2:
            raise MicropatternsError(f"their shader takes two noises, the preset has {len(examples)}")
        codes = [np.rint(np.clip(e, 0.0, 1.0) * 255.0).astype(np.uint8) for e in examples]
        scheme = AuthorsScheme(ctx, codes, _colormap_image(cmap, 64 if quick else None), demo=d)
        return AuthorsCamera(scheme, d), None
    except MicropatternsError as e:
        return None, " ".join(str(e).split())


def authors_timers(cam: AuthorsCamera, view):
    """``[(aniso_level, frame timer)]`` of their filtered frame at every :data:`ANISO_LEVELS`."""
    return [(a, cam.frame_timer(view, "filtered", a)) for a in ANISO_LEVELS]


def authors_error(cam: AuthorsCamera, view, aniso: float, truth: np.ndarray, valid: np.ndarray,
                  mode: str = "filtered") -> float:
    """RMSE of their frame (decoded to linear RGB) against their ``truth`` over ``valid``."""
    im = srgb_to_linear(np.clip(cam.render(view, mode, aniso).astype(np.float64), 0.0, 1.0))
    return rmse(im[valid], truth[valid])


def authors_row(cam: AuthorsCamera, view, camera: str, aniso: float, ms: float, err: float, d: int,
                footprints=None) -> dict:
    """One JSON row of their shader."""
    _, dx, dy, valid = footprints if footprints is not None else view.footprints()
    return {"camera": camera, "filter": "authors", "setting": {"aniso_level": float(aniso)},
            "default": float(aniso) == DEFAULT_ANISO, "ms": float(ms), "rmse": float(err),
            "truth": f"their tiling point-sampled at level 0, {d}x{d} samples per pixel, linear RGB",
            **aniso_fetches(dx[valid], dy[valid], cam.scheme.side, aniso)}
