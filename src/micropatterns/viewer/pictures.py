"""The pictures of a pattern's inputs that the page's inputs panel shows: the noises and
the colour map of a preset, or drawn from a bake's own data, as PNG files."""

from __future__ import annotations

import io

import numpy as np
from PIL import Image

from ..figures.report import colormap_image, to_display


#: zlib level of the pictures: they go to the page on this machine, once per pattern, and a
#: design's re-bake writes three; level 6 (Pillow's default) spent 0.3 s of a noise edit on them.
PNG_LEVEL = 1


def png_bytes(img: np.ndarray) -> bytes:
    """PNG bytes of a ``(H, W, 3)`` uint8 picture."""

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(img)).save(buf, format="PNG", compress_level=PNG_LEVEL)
    return buf.getvalue()


def picture_name(role: str) -> str:
    """The file of the picture of input ``role`` (``noise1``, ``colormap``) in an entry."""
    return f"{role}.png"


def picture_files(items) -> list[tuple[str, str, str, bytes]]:
    """``(role, label, uint8 picture)`` -> ``(role, label, file name, PNG bytes)``."""
    return [(role, text, picture_name(role), png_bytes(img)) for role, text, img in items]


def preset_pictures(examples, cmap) -> list[tuple[str, str, np.ndarray]]:
    """(role, label, uint8 picture) of each generated noise and the colour map."""

    out = [(f"noise{i + 1}", f"noise {i + 1}", to_display(np.asarray(e), "grey")) for i, e in enumerate(examples)]
    out.append(("colormap", f"colour map ({cmap.name})", colormap_image(cmap)))
    return out


def bake_inputs(manifest: dict, blobs: dict) -> list[tuple[str, str, np.ndarray]]:
    """Pictures of a bake's inputs from its data: the centred level-0 means (the noises,
    ±3σ) and the unblurred copy of the colour table."""

    k = int(manifest["channels"])
    std = manifest["noise"]["std"]
    e0 = blobs["moments_l0"]
    out = [(f"noise{c + 1}", f"noise {c + 1}", to_display(e0[..., c], "mean", sigma=float(std[c])))
           for c in range(k)]
    axes = manifest["colour_table"]["axes"]
    ax, ay = axes[0], axes[-1]
    atlas = blobs["colour_table"]
    if k == 1:
        copy0 = atlas[:1, ax["offsets"][0]: ax["offsets"][0] + ax["sizes"][0], :3]
    else:
        copy0 = atlas[ay["offsets"][0]: ay["offsets"][0] + ay["sizes"][0],
                      ax["offsets"][0]: ax["offsets"][0] + ax["sizes"][0], :3]
    out.append(("colormap", "colour table (unblurred copy)", to_display(copy0[::-1], "rgb")))
    return out
