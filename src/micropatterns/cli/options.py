"""Shared command-line options: the parser, number types and the pattern arguments."""

from __future__ import annotations

import argparse

from ..core.colormap import Colormap
from ..core.correlated import FILTERS
from ..core.estimate import AUTO_PROBES
from ..core.field import NoiseField
from ..core.moments import FORMS
from ..core.noise import SEED_MAX
from ..core.pattern import Pattern
from ..core.settings import MAX_ANISO, MAX_PROBES, EstimatorSettings
from ..design.build import design_pattern, input_names
from ..design.spec import load_design
from ..errors import MicropatternsError, UsageError
from ..io.budget import BASE_BYTES, BYTES_PER_TEXEL, DEFAULT_MAX_PIXELS, check_inputs, check_preset_side
from ..io.images import CHANNELS, MAX_SIDE, MIN_SIDE, as_path
from ..presets import MIN_PRESET_SIZE, PRESET_NAMES, load_preset
from .numbers import Ranged, ranged_help
from .phasor import load_pattern as load_phasor, wants_phasor
from .settings import estimator_settings
from .slopes import add_slope_arguments, attach_slopes, refuse_slopes

PROG = "micropatterns"


class Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line and exit status 2 like every bad input
    (argparse's own report is two lines: the usage and the message)."""

    def error(self, message):
        raise UsageError(f"{message}; see '{self.prog} --help'")


# ------------------------------------------------------------------------------ option types

def int_at_least(low: int, what: str):
    """An argparse type: an integer of at least ``low`` (``what`` words the bound)."""
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if v < low:
            raise argparse.ArgumentTypeError(f"{v} must be {what}")
        return v
    return parse


positive_int = int_at_least(1, "at least 1")


#: The documented ranges of the pattern options (--help and docs/cli.md print them).
SEED = Ranged(int, 0, SEED_MAX)
PRESET_SIDE = Ranged(int, MIN_PRESET_SIZE, MAX_SIDE)
MAX_PIXELS = Ranged(int, MIN_SIDE * MIN_SIDE, MAX_SIDE * MAX_SIDE)
PROBES = Ranged(int, 0, MAX_PROBES)
ANISO = Ranged(int, 1, MAX_ANISO)


def positive_float(text: str) -> float:
    """An argparse type: a positive finite number."""
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (v > 0 and v < float("inf")):
        raise argparse.ArgumentTypeError(f"{text} must be a positive finite number")
    return v


#: Each footprint of evaluate's --footprints (texels per pixel side).
FOOTPRINT = Ranged(int, 1, 65536)


def footprint_list(text: str) -> tuple[int, ...]:
    """An argparse type: comma-separated footprints (``1,4,16``), each in :data:`FOOTPRINT`."""
    parts = [t for t in text.split(",") if t.strip()]
    if not parts:
        raise argparse.ArgumentTypeError(f"{text!r} must list positive integers, e.g. 1,4,16")
    try:
        return tuple(FOOTPRINT(t) for t in parts)
    except argparse.ArgumentTypeError as e:
        raise argparse.ArgumentTypeError(f"{text!r}: {e}") from None


def output_file(fmt: str, suffix: str):
    """The type of an output file option whose command writes ``fmt`` only: a name ending in
    another suffix (``-o x.jpg`` of a PNG) is refused while parsing, before any work, instead
    of holding bytes of another format than its name says. An empty or too long name is
    refused here too, with the writers' own message."""
    def parse(text: str) -> str:
        try:
            path = as_path(text, "output path")
        except MicropatternsError as e:     # argparse would print its own "invalid value"
            raise argparse.ArgumentTypeError(str(e)) from None
        if path.suffix.lower() != suffix:
            raise argparse.ArgumentTypeError(f"{text!r} does not end in {suffix}: the file is written as {fmt} only; "
                                             f"name it *{suffix}")
        return text
    return parse


#: --preset-size's default: the side of the authors' examples.
PRESET_SIZE = 1024


def add_pattern_arguments(parser, *, probes_default=AUTO_PROBES, colour_filter: bool = True,
                          probes_shown: str | None = None, slopes: bool = True):
    """The options that say which pattern a command works on, shared by evaluate, bake and
    render (read back by :func:`pattern_from_args`); returns the "pattern" argument group.
    ``slopes``: offer the slope pair's options (the viewer does not read a pair)."""
    src = parser.add_argument_group("inputs (either --preset, --design, or --noise and --colormap)")
    src.add_argument("--noise", action="append", metavar="FILE",
                     help="noise example image or .npy (repeat for a second noise); square, power-of-two side")
    src.add_argument("--colormap", metavar="FILE", help="colour map image (1 pixel high = 1D) or .json palette")
    src.add_argument("--preset", metavar="NAME", help=f"built-in pattern: {', '.join(PRESET_NAMES)}")
    src.add_argument("--design", metavar="FILE",
                     help="a design JSON (the viewer's 'download design'; format in docs/guide.md): its noises, "
                          "colour map and seed")
    src.add_argument("--preset-size", type=PRESET_SIDE, default=PRESET_SIZE, metavar="N",
                     help=ranged_help(f"side of the preset's generated examples, a power of two (default "
                                      f"{PRESET_SIZE})", PRESET_SIDE))
    src.add_argument("--channel", choices=CHANNELS, default=None,
                     help="channel of colour noise images to use (default luma; files only)")
    src.add_argument("--resize", action="store_true",
                     help="resample non-square or non-power-of-two noise images (files only)")
    src.add_argument("--max-pixels", type=MAX_PIXELS, default=DEFAULT_MAX_PIXELS, metavar="N",
                     help=f"{MAX_PIXELS.text}: refuse an input image (or --preset-size squared) of more than N pixels, read from "
                          f"its header before decoding (default {DEFAULT_MAX_PIXELS:,} = 4096²); building a "
                          f"pattern needs about {BASE_BYTES / 1e9:.1f} GB + {BYTES_PER_TEXEL} bytes per noise "
                          "texel (0.74 GB for a pair of 2048² noises)")
    if slopes:
        add_slope_arguments(src, positive_float)
    pa = parser.add_argument_group("pattern")
    pa.add_argument("--seed", type=SEED, default=0, help=ranged_help("tiling, preset and reference seed (default 0)", SEED))
    pa.add_argument("--no-gaussianize", action="store_true",
                    help="use the examples as they are instead of Gaussianising them")
    pa.add_argument("--moments", choices=FORMS, default="centred", help="moment storage form (default centred)")
    shown = probes_shown or ("the renderer's quality setting" if probes_default is None else probes_default)
    pa.add_argument("--probes", type=PROBES, default=probes_default, metavar="K",
                    help=ranged_help(f"estimator probes per footprint side, 0 = automatic, 1 = the paper's estimator "
                                     f"(2 on a sheared footprint: a curved mesh's silhouette) (default {shown})", PROBES))
    if colour_filter:
        pa.add_argument("--colour-filter", choices=FILTERS, default="diagonal",
                        help="colour filter S(mu, Sigma): diagonal uses the variances only, correlated the full "
                             "2x2 covariance (sigma points along the correlation; 2D maps) (default diagonal)")
    return pa


# ------------------------------------------------------------------------------ commands

def pattern_from_args(args, estimator: EstimatorSettings | None = None):
    """The pattern of ``evaluate``'s inputs with ``estimator`` (default: that of ``args``,
    :func:`estimator_settings`), its input names and its colour map's name."""

    gaussianize = not args.no_gaussianize
    estimator = estimator_settings(args) if estimator is None else estimator
    if getattr(args, "design", None) is not None:
        refuse_slopes(args, "--design")
        return _design_pattern(args, estimator=estimator)
    if wants_phasor(args):   # --phasor / --route: either route of a phasor pattern
        refuse_slopes(args, "--phasor")
        return load_phasor(args, estimator)
    if args.preset is not None:
        given = [o for o, v in (("--noise", args.noise), ("--colormap", args.colormap),
                                ("--channel", args.channel), ("--resize", args.resize)) if v]
        if given:
            raise UsageError(f"--preset makes its own inputs: drop {', '.join(given)} or drop --preset")
        check_preset_side(args.preset_size, getattr(args, "max_pixels", DEFAULT_MAX_PIXELS))
        pattern = load_preset(args.preset, args.preset_size, args.seed, gaussianize_examples=gaussianize,
                              form=args.moments, estimator=estimator)
        attach_slopes(args, pattern)
        tag = f"preset:{args.preset}@{args.preset_size}"
        return pattern, [f"{tag}:{n}" for n in pattern.field.names], f"{tag}:{pattern.cmap.name}"
    check_file_inputs(args)
    field = NoiseField.from_images(args.noise, seed=args.seed, gaussianize_examples=gaussianize,
                                   channel=args.channel or "luma", resize=args.resize, form=args.moments)
    pattern = Pattern(field, Colormap.load(args.colormap), estimator=estimator)
    attach_slopes(args, pattern)
    return pattern, list(args.noise), args.colormap


def check_file_inputs(args) -> None:
    """``--noise`` (one or two) and ``--colormap`` are given, and their headers are within
    ``--max-pixels``: one usage line otherwise, before anything is decoded."""
    if not args.noise or not args.colormap:
        raise UsageError("give --preset NAME, or --noise FILE (once or twice) and --colormap FILE")
    if len(args.noise) > 2:
        raise UsageError(f"{len(args.noise)} --noise files given: a pattern takes 1 or 2 noises")
    check_inputs(args.noise, args.colormap, getattr(args, "max_pixels", DEFAULT_MAX_PIXELS))


def _design_pattern(args, **pattern_kw):
    """``--design FILE``: the design's pattern (:func:`micropatterns.design.build.design_pattern`,
    the viewer's too), its input names and its colour map's name; the design's seed becomes
    ``args.seed`` (the tiling and the reference)."""

    given = [o for o, v in (("--preset", args.preset), ("--noise", args.noise), ("--colormap", args.colormap),
                            ("--channel", args.channel), ("--resize", args.resize),
                            ("--phasor", getattr(args, "phasor", None)), ("--route", getattr(args, "route", None)),
                            # The design holds its size, and its noises are Gaussian already.
                            ("--preset-size", args.preset_size != PRESET_SIZE),
                            ("--no-gaussianize", args.no_gaussianize))
             if v]
    if given:
        raise UsageError(f"--design makes its own inputs: drop {', '.join(given)} or drop --design")
    design = load_design(args.design)
    check_preset_side(design.size, getattr(args, "max_pixels", DEFAULT_MAX_PIXELS), what="the design's size")
    if args.seed not in (0, design.seed):
        raise UsageError(f"{args.design} holds its seed ({design.seed}): drop --seed {args.seed} or change the "
                         "design's \"seed\"")
    args.seed = design.seed
    pattern = design_pattern(design, form=args.moments, **pattern_kw)
    noises, cmap_name = input_names(design)
    return pattern, noises, cmap_name


# ------------------------------------------------------------------------------ entry point

def add_quiet_argument(parser) -> None:
    """The ``--quiet`` option of every command with progress output (read as ``args.quiet``)."""
    parser.add_argument("--quiet", "-q", action="store_true",
                        help="no progress bars or stage lines on stderr (bars are off anyway when stderr "
                             "is not a terminal); results and errors are still printed")


def add_force_argument(parser) -> None:
    """The ``--force`` option of every command that writes a folder (read as ``args.force``)."""
    parser.add_argument("--force", action="store_true",
                        help="replace the output folder even if micropatterns did not write it or it "
                             "holds other files (without it such a folder is refused, never deleted)")
