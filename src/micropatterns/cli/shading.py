"""Shading options of the render and evaluate commands."""

from __future__ import annotations

from pathlib import Path

from ..core.colormap import builtin
from ..core.field import NoiseField
from ..core.pattern import Pattern
from ..errors import UsageError
from ..experiments.evaluate import check_footprints
from ..experiments.shading import comparison, run_shading_evaluate, summary
from ..render.shading import render_shading
from ..shading.cpu import check_field, display
from ..shading.lean import MODES, SHADING_DEFAULT, SLOPE_PAIR_AMPLITUDE, Lighting
from .options import pattern_from_args, positive_float
from .settings import estimator_settings
from .slopes import slope_files

# ----------------------------------------------------------------------------- commands

def add_shading_arguments(parser):
    """``--shading``, ``--amplitude`` and ``--roughness`` (render and evaluate)."""

    d = Lighting()
    g = parser.add_argument_group("shading (the pattern's slope pair, or its two noises as slopes; docs/shading.md)")
    g.add_argument("--shading", choices=("colour", "specular"), default="colour",
                   help="colour: the colour-mapped pattern; specular: the noises are the slopes of a shiny "
                        "surface, diffuse + Beckmann specular under a fixed light (default colour)")
    g.add_argument("--amplitude", type=positive_float, default=None, metavar="A",
                   help=f"slope scale: b = A (N - mean), the RMS slope of a Gaussianised noise (default "
                        f"{d.amplitude:g}); a slope pair (--slopes, --height, a shiny preset) is in slope units "
                        f"already: A multiplies it (default {SLOPE_PAIR_AMPLITUDE:g}; --relief sets its scale)")
    g.add_argument("--roughness", type=positive_float, default=d.roughness, metavar="ALPHA",
                   help=f"base Beckmann roughness of a micro-facet (default {d.roughness:g})")
    return g


def lighting_from_args(args, slope_pair: bool = False) -> Lighting:
    """The light of ``--amplitude`` and ``--roughness``; ``slope_pair``: the slopes are a
    pattern's slope pair (slope units: the amplitude defaults to 1)."""
    default = SLOPE_PAIR_AMPLITUDE if slope_pair else None
    return Lighting().with_(amplitude=default if args.amplitude is None else args.amplitude,
                            roughness=args.roughness)


def render_command(args, pattern, view):
    """``render --shading specular``: the sRGB image and what it shows."""

    if getattr(args, "bake", None) is not None:
        raise UsageError("--shading specular reads the slopes from --preset or --noise files, not from --bake")
    mode = args.filter or "lean"
    if mode not in MODES:
        raise UsageError(f"--filter {mode} is a colour filter: with --shading specular use {', '.join(MODES)}")
    estimator = estimator_settings(args, SHADING_DEFAULT)
    lighting = lighting_from_args(args, is_slope_pair(pattern))
    if args.compare:
        img = comparison(pattern, view, lighting, backend=args.backend, estimator=estimator, spp=args.spp,
                         seed=args.seed)
        return img, "shading comparison"
    img = render_shading(pattern, view, mode, lighting, args.backend, estimator=estimator, spp=args.spp,
                         seed=args.seed)
    return display(img), f"shading {mode}"


def is_slope_pair(pattern) -> bool:
    """Whether :func:`load_pattern`'s pattern is a slope pair's (its field in slope units)."""
    return bool(getattr(pattern, "slope_units", False))


def load_pattern(args):
    """The pattern of a ``--shading specular`` command and its input names: as
    :func:`micropatterns.cli.options.pattern_from_args`, except that two ``--noise`` files need no
    ``--colormap`` (shading does not read it; a built-in map stands in). A pattern with a slope
    pair is shaded with it: the returned pattern's field is the pair's (the colour is not
    drawn; :func:`is_slope_pair` tells)."""

    if args.preset is not None or args.colormap is not None:
        pattern, inputs, _ = pattern_from_args(args)
        if getattr(pattern, "slopes", None) is not None:
            settings = pattern.slopes.settings
            return pattern.slope_pattern(builtin("stripes")), inputs + [f"slopes:{settings.source}@{settings.relief:g}"]
    elif slope_files(args) is not None:
        raise UsageError("--slopes / --height give a pattern a slope pair: add its --colormap (or a --preset)")
    elif not args.noise or len(args.noise) != 2:
        raise UsageError("--shading specular reads two slope noises: give --preset NAME or --noise A --noise B")
    else:
        field = NoiseField.from_images(args.noise, seed=args.seed, gaussianize_examples=not args.no_gaussianize,
                                       channel=args.channel or "luma", resize=args.resize, form=args.moments)
        pattern, inputs = Pattern(field, builtin("stripes")), list(args.noise)
    check_field(pattern.field)
    return pattern, inputs


def evaluate_command(args) -> None:
    """``evaluate --shading specular``: the radiance experiment, its table on stdout."""

    fps = check_footprints(args.size, args.footprints)
    pattern, inputs = load_pattern(args)
    metrics = run_shading_evaluate(pattern, size=args.size, footprints=fps, out_dir=args.out, inputs=inputs,
                                   spp=args.spp, seed=args.seed,
                                   lighting=lighting_from_args(args, is_slope_pair(pattern)),
                                   progress=not args.quiet, force=args.force)
    print(summary(metrics["rows"]))
    print(f"radiance RMSE against the supersampled reference; wrote {Path(args.out) / 'index.html'}")
