"""The ``micropatterns render`` command: one view of a pattern, with either backend."""

from __future__ import annotations

import argparse
import time

from ..core.colormap import linear_to_srgb
from ..core.conventions import BACKENDS, MODE_NAMES
from ..core.metrics import rmse_srgb, srgb8
from ..core.temporal import DEFAULT_FRAMES, MAX_FRAMES, check_frames
from ..errors import UsageError
from ..figures.report import grid
from ..io.png import write_png
from ..io.progress import progress
from ..render.dispatch import render, view_lookups
from ..scene import CAMERA_NAMES, CAMERAS, adjusted_camera, camera_degrees, make_view
from ..shading.lean import SHADING_ONLY
from .bake import bake_for_render
from .mesh import MESH_HELP, add_mesh_arguments, mesh_view
from .options import (
    PROG,
    add_pattern_arguments,
    add_quiet_argument,
    output_file,
    pattern_from_args,
    positive_float,
    positive_int,
)
from .phasor import add_phasor_arguments
from .settings import estimator_settings
from .shading import add_shading_arguments, load_pattern, render_command

_RENDER_EXAMPLES = f"""\
Examples:
  # the camo preset seen at a grazing angle, filtered on the GPU
  {PROG} render --preset camo --camera grazing -o grazing.png

  # the same view unfiltered, and with the CPU reference path
  {PROG} render --preset camo --camera grazing --filter unfiltered -o aliased.png
  {PROG} render --preset camo --camera grazing --backend cpu -o cpu.png

  # your own noises and colour map, a supersampled reference at 256 spp
  {PROG} render --noise n1.png --noise n2.png --colormap cm.png --filter reference --spp 256 -o ref.png

  # unfiltered / naive / ours / reference side by side, with their errors
  {PROG} render --preset camo --camera grazing --size 384x384 --compare -o compare.png

  # shiny normal-mapped ridges (the noises as slopes): LEAN filtering, or all modes side by side
  {PROG} render --preset ridges --camera grazing --shading specular --filter lean -o lean.png
  {PROG} render --preset ridges --camera grazing --shading specular --compare -o shading.png

  # a bake (micropatterns bake -o out/bake) rendered from its own files, on the GPU
  {PROG} render --bake out/bake --camera grazing -o baked.png

  # procedural phasor noise: Gabor kernels per pixel, closed-form filtering, no texture
  {PROG} render --preset phasor-sine --route procedural --camera grazing -o phasor.png

  # the orthographic footprint sweep: every pixel covers 16x16 texels
  {PROG} render --preset green --camera sweep --footprint 16 --size 256x256 -o sweep.png

  # a UV-mapped sphere and a triplanar rock, and the rock's supersampled truth on the CPU
  {PROG} render --preset camo --mesh sphere --mapping uv --scale 2 -o sphere.png
  {PROG} render --preset camo --mesh rock --mapping triplanar --coverage 0.25 -o rock.png
  {PROG} render --preset camo --mesh rock --mapping triplanar --filter reference --backend cpu -o rock-ref.png
  # its texture-space reference (each lookup's footprint supersampled, blind to the curvature)
  {PROG} render --preset camo --mesh rock --mapping triplanar --filter footprint -o rock-footprint.png

  # the grazing camera moved: another eye, 20 degrees below the horizon, a 45-degree lens
  {PROG} render --preset camo --camera grazing --eye 1,2,0.4 --pitch 20 --fov 45 -o moved.png

Cameras: top, oblique, grazing (reaches the horizon: footprints from ~1 to thousands of
texels in one frame), sweep. --eye/--yaw/--pitch/--fov replace a preset's values (yaw around
z, 0 = +y; pitch below the horizon; vertical fov; degrees):
{{presets}}
{{meshes}}
Output: an sRGB PNG, written atomically.
"""


def preset_table() -> str:
    """One line per camera preset: its eye, yaw, pitch and fov (degrees), from the presets."""
    rows = []
    for name, cam in CAMERAS.items():
        d = camera_degrees(cam)
        rows.append(f"  {name:<8} --eye {','.join(f'{x:g}' for x in d['eye'])} --yaw {d['yaw']:.10g} "
                    f"--pitch {d['pitch']:.10g} --fov {d['fov']:.10g}")
    return "\n".join(rows)


def _eye(text: str) -> tuple[float, float, float]:
    try:
        eye = tuple(float(t) for t in text.split(","))
    except ValueError:
        eye = ()
    if len(eye) != 3:
        raise argparse.ArgumentTypeError(f"{text!r} is not X,Y,Z (three numbers), e.g. 0,0,0.25")
    return eye


def _degrees(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of degrees") from None


def _size(text: str) -> tuple[int, int]:
    try:
        w, h = (int(t) for t in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not WIDTHxHEIGHT, e.g. 1024x768") from None
    if not (1 <= w <= 8192 and 1 <= h <= 8192):
        raise argparse.ArgumentTypeError(f"{text!r}: each side must be 1..8192 pixels")
    return w, h


def add_render_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``render`` to the ``micropatterns`` sub-commands; returns its parser."""

    re = subparsers.add_parser(
        "render", help="render a view of the textured plane or of a mesh (GPU or CPU backend)",
        description="Render a pattern on an infinite plane under a perspective camera, as a "
                    "footprint sweep, or on a mesh (--mesh, --mapping), with one filter mode, to an sRGB PNG.",
        epilog=_RENDER_EXAMPLES.format(presets=preset_table(), meshes=MESH_HELP), formatter_class=argparse.RawDescriptionHelpFormatter)
    add_pattern_arguments(re, probes_default=None)
    re.add_argument("--bake", metavar="DIR",
                    help="render a directory written by 'micropatterns bake' instead of --preset / --noise "
                         "(GPU backend only)")
    vw = re.add_argument_group("view")
    vw.add_argument("--camera", choices=CAMERA_NAMES, default=None, help="camera preset (default oblique)")
    vw.add_argument("--eye", type=_eye, default=None, metavar="X,Y,Z",
                    help="camera position, world units, Z > 0 above the plane (default: the preset's); with "
                         "--mesh anywhere, in place of --coverage")
    for name, what in (("yaw", "heading around z, 0 = +y"), ("pitch", "angle below the horizon, -90 to 90"),
                       ("fov", "vertical field of view, more than 0 and less than 180")):
        vw.add_argument(f"--{name}", type=_degrees, default=None, metavar="DEG",
                        help=f"camera {what}, degrees (default: the preset's)")
    vw.add_argument("--scale", type=positive_float, default=1.0,
                    help="pattern scale: example periods per world unit (default 1)")
    vw.add_argument("--size", type=_size, default=(1024, 1024), metavar="WxH", help="image size (default 1024x1024)")
    vw.add_argument("--footprint", type=positive_float, default=8.0,
                    help="texels per pixel of the sweep camera (default 8)")
    fl = re.add_argument_group("filtering")
    fl.add_argument("--filter", choices=MODE_NAMES + ("ours",) + SHADING_ONLY, default=None,
                    help="unfiltered, naive (colour map of the mean), ours (the method), reference "
                         "(supersampled; on a --mesh, the pixel's sub-rays cast on the mesh), temporal "
                         "(one jittered probe per frame, --frames of them averaged: a static camera under "
                         "TAA) or footprint (each lookup's footprint supersampled: a mesh's texture-space "
                         "reference, what a texture filter can reach; the plane's reference) (default "
                         "ours); with --shading specular: "
                         "unfiltered, mean, lean-diag, lean or reference (default lean)")
    fl.add_argument("--aniso", type=positive_int, default=None, metavar="K",
                    help="cap on anisotropic probes along the long footprint edge (default: the "
                         "renderer's quality setting, micropatterns.core.settings.REALTIME)")
    fl.add_argument("--spp", type=positive_int, default=256, metavar="N",
                    help="samples per pixel of --filter reference or footprint (default 256, at most 1024 on "
                         "the GPU; a square on a --mesh)")
    fl.add_argument("--frames", type=positive_int, default=None, metavar="N",
                    help=f"frames averaged by --filter temporal (default {DEFAULT_FRAMES}, at most {MAX_FRAMES})")
    fl.add_argument("--collapse", action="store_true",
                    help="ours (and lean, lean-diag with --shading specular): one Gaussian per footprint "
                         "(the probes' collapsed moments) instead of "
                         "the mixture of the probes")
    add_shading_arguments(re)
    add_mesh_arguments(re)

    add_phasor_arguments(re, evaluate=False)
    re.add_argument("--compare", action="store_true",
                    help="render unfiltered, naive, ours and the --spp reference side by side, with each "
                         "one's sRGB RMSE against the reference (square --size recommended)")
    re.add_argument("--backend", choices=BACKENDS, default="gpu", help="gpu (moderngl/EGL) or cpu (default gpu)")
    re.add_argument("-o", "--out", type=output_file("PNG", ".png"), default="out/render.png", metavar="FILE",
                    help="output PNG (default out/render.png)")
    add_quiet_argument(re)
    re.set_defaults(run=cmd_render)
    return re


def cmd_render(args) -> None:
    """Load the pattern, render the view, write the PNG."""

    if args.bake is not None:
        pattern = bake_for_render(args)
    else:
        pattern = load_pattern(args)[0] if args.shading == "specular" else pattern_from_args(args)[0]
    w, h = args.size
    view = mesh_view(args, args.size)
    if view is None:
        view = make_view(_camera(args), w, h, scale=args.scale, side=pattern.field.side, footprint=args.footprint)
    # Both backends default to the GPU's quality setting (its split and gradient floor too),
    # so their images are comparable; the options given go over it, and a bake keeps its
    # colour filter.
    estimator = estimator_settings(args, pattern.estimator.realtime()).with_(colour_filter=pattern.colour_filter)
    if args.frames is not None and (args.filter != "temporal" or args.compare or args.shading == "specular"):
        raise UsageError("--frames is the temporal filter's: add --filter temporal (without --compare or --shading)")
    if args.frames is not None:
        check_frames(args.frames)      # the renderers' own check, before anything is loaded to render
    kw = dict(backend=args.backend, estimator=estimator, spp=args.spp, seed=args.seed)
    if args.frames is not None:
        kw["frames"] = args.frames
    t0 = time.perf_counter()
    if args.shading == "specular":
        img, what = render_command(args, pattern, view)
    elif args.filter in SHADING_ONLY:
        raise UsageError(f"--filter {args.filter} filters normals: add --shading specular")
    else:
        # One bar for the whole image (all four of --compare): ground pixels on the CPU,
        # draw passes on the GPU (the reference draws spp / 64 of them).
        unit = "pass" if args.backend == "gpu" else "px"
        with progress(desc="render", unit=unit, enabled=not args.quiet, unit_scale=unit == "px") as bar:
            kw["progress"] = bar
            if args.compare:
                img, what = _comparison(pattern, view, kw), "comparison"
            else:
                img = linear_to_srgb(render(pattern, view, args.filter or "ours", **kw))
                what = args.filter or "ours"
    dt = time.perf_counter() - t0
    write_png(args.out, img)
    # The written size, not the view's: --compare writes four tiles and their captions.
    print(f"wrote {args.out} ({img.shape[1]}x{img.shape[0]}, {what}, {args.backend}, {dt:.2f} s)")


def _camera(args):
    """The ``--camera`` preset's name, or (with --eye, --yaw, --pitch or --fov) its camera
    with those values in place."""
    changes = {k: getattr(args, k) for k in ("eye", "yaw", "pitch", "fov") if getattr(args, k) is not None}
    name = args.camera or "oblique"
    if not changes:
        return name
    if name not in CAMERAS:
        raise UsageError(f"--eye, --yaw, --pitch and --fov place a perspective camera, not the {name} "
                         f"view: use them with --camera {', '.join(CAMERAS)}")
    return adjusted_camera(CAMERAS[name], changes)


def _comparison(pattern, view, kw):
    """The four modes in one labelled row, errors against the reference in the captions."""

    valid = view_lookups(view).valid
    ref = render(pattern, view, "reference", **kw)
    images, headers = [], []
    for mode in ("unfiltered", "naive", "ours"):
        img = render(pattern, view, mode, **kw)
        images.append(img)
        headers.append(f"{mode}: sRGB RMSE {rmse_srgb(img[valid], ref[valid]):.4f}")
    images.append(ref)
    headers.append(f"reference, {kw['spp']} spp")
    tiles = [srgb8(im) for im in images]
    return grid([("", tiles)], headers, cell=max(view.width, view.height))
