"""The slope pair options of the pattern inputs: ``--slopes``, ``--height`` and ``--relief``."""

from __future__ import annotations

import argparse

from ..core.slopes import SlopePair, SlopeSettings
from ..errors import UsageError
from ..io.budget import DEFAULT_MAX_PIXELS, check_inputs
from ..io.examples import load_examples


def file_pair(text: str) -> tuple[str, str]:
    """An argparse type: two comma-separated file names (``sx.png,sy.png``)."""
    parts = [t.strip() for t in text.split(",")]
    if len(parts) != 2 or not all(parts):
        raise argparse.ArgumentTypeError(f"{text!r} is not two comma-separated files: give SX,SY, "
                                         "e.g. slope_x.png,slope_y.png")
    return parts[0], parts[1]


def add_slope_arguments(group, positive_float) -> None:
    """``--slopes``, ``--height`` and ``--relief`` in the inputs ``group`` (read back by
    :func:`attach_slopes`)."""
    group.add_argument("--slopes", type=file_pair, metavar="SX,SY",
                       help="a slope pair for --shading specular and the bake's filtered normals: two slope "
                            "images (x, y), tiled with the colour noises' tiles (docs/shading.md)")
    group.add_argument("--height", metavar="FILE",
                       help="a slope pair from the gradient of a height image (e.g. the colour noise itself, so "
                            "that the relief follows the colour)")
    group.add_argument("--relief", type=positive_float, metavar="A",
                       help="scale of --slopes (slope per unit of image value) or --height (the height, in "
                            "example texels, of a step of 1 in the image) (default 1)")


def slope_files(args) -> tuple[list[str], SlopeSettings] | None:
    """The slope images and settings the options ask for, or None; one usage line for a bad mix."""
    slopes, height, relief = (getattr(args, n, None) for n in ("slopes", "height", "relief"))
    if slopes and height:
        raise UsageError("give --slopes SX,SY or --height FILE, not both")
    if not slopes and not height:
        if relief is not None:
            raise UsageError("--relief scales a slope pair: add --slopes SX,SY or --height FILE")
        return None
    files = list(slopes) if slopes else [height]
    return files, SlopeSettings("images" if slopes else "height", 1.0 if relief is None else relief)


def refuse_slopes(args, route: str) -> None:
    """One usage line where a pattern ``route`` (``--design``, ``--phasor``) takes no slope pair."""
    given = [o for o in ("slopes", "height", "relief") if getattr(args, o, None) is not None]
    if given:
        raise UsageError(f"{route} takes no slope pair: drop {', '.join('--' + o for o in given)}")


def attach_slopes(args, pattern) -> None:
    """Give ``pattern`` the slope pair of ``--slopes`` / ``--height`` (if any), loaded with the
    noises' ``--channel`` and ``--max-pixels``; a preset's own pair is replaced."""
    asked = slope_files(args)
    if asked is None:
        return
    files, settings = asked
    check_inputs(files, None, getattr(args, "max_pixels", DEFAULT_MAX_PIXELS))
    arrays = load_examples(files, channel=getattr(args, "channel", None) or "luma")
    pattern.set_slopes(SlopePair.build(arrays, settings, pattern.field, names=files))
