"""Phasor options of the render and evaluate commands."""

from __future__ import annotations

from pathlib import Path

from ..core.colormap import PROFILES, phasor_map
from ..core.estimate import AUTO_PROBES
from ..errors import MicropatternsError
from ..experiments.evaluate import check_footprints, run_evaluate, summary_table
from ..experiments.phasor import profiles_figure
from ..presets import phasor_pattern
from ..procedural.gabor_pattern import GaborPattern
from ..procedural.phasor import ROUTES, probe_rule
from .settings import estimator_settings

# ------------------------------------------------------------------------- commands

def add_phasor_arguments(parser, *, evaluate: bool = True) -> None:
    """``--route`` (and, for evaluate, ``--phasor``) on a command's parser."""
    g = parser.add_argument_group("phasor (the paper's supplement §6.4)")
    if evaluate:
        g.add_argument("--phasor", metavar="PROFILE",
                       help=f"evaluate a phasor pattern: profile {', '.join(PROFILES)} or an image whose bottom row "
                            "is the profile (Figs. 13-17); with --noise A --noise B (and --colormap) on the example route")
    g.add_argument("--route", choices=ROUTES, default=None,
                   help="phasor patterns: example (Gabor pair images, moment pyramids) or procedural (Gabor kernels "
                        "per pixel, closed-form moments) (default example; --phasor alone: procedural)")


def _profile_of(args):
    phasor = getattr(args, "phasor", None)
    if args.preset is not None:
        if not args.preset.startswith("phasor-"):
            raise MicropatternsError(f"--route and --phasor take a phasor pattern: preset {args.preset!r} is not phasor-*")
        if phasor is not None:
            raise MicropatternsError("give --phasor PROFILE or --preset phasor-PROFILE, not both")
        return args.preset.split("-", 1)[1]
    if phasor is None:
        raise MicropatternsError("the procedural route needs a phasor pattern: give --preset phasor-<profile> "
                                 "or --phasor PROFILE")
    return phasor


def wants_phasor(args) -> bool:
    """True when the command line asks for a phasor route (``--phasor`` or ``--route``)."""
    return bool(getattr(args, "phasor", None)) or getattr(args, "route", None) is not None


def load_pattern(args, estimator):
    """The pattern of a command line with ``--phasor`` / ``--route`` and its ``estimator``
    settings: ``(pattern, inputs, colormap name)`` like :func:`micropatterns.cli.options.pattern_from_args`."""
    profile = _profile_of(args)
    route = args.route or ("procedural" if getattr(args, "phasor", None) and not args.noise else "example")
    if args.noise and args.preset is not None:
        raise MicropatternsError("--preset makes its own inputs: drop --noise or drop --preset")
    if route == "procedural" and args.colormap:
        raise MicropatternsError("the procedural route takes the profile's map: drop --colormap, or use --route example")
    return phasor_pattern(profile, route, size=args.preset_size, seed=args.seed, noises=args.noise,
                          colormap=args.colormap, estimator=estimator,
                          gaussianize_examples=not args.no_gaussianize, form=args.moments,
                          channel=args.channel or "luma", resize=args.resize)


def evaluate_command(args) -> None:
    """``micropatterns evaluate --phasor PROFILE [--route ...]``."""

    fps = check_footprints(args.size, args.footprints)
    pattern, inputs, cmap_name = load_pattern(args, estimator_settings(args))
    procedural = isinstance(pattern, GaborPattern)
    # The example route's automatic probes use 1-texel cells (EXAMPLE_CELL_TEXELS).
    rule = probe_rule() if not procedural and pattern.probes == AUTO_PROBES else None
    maps = [phasor_map(p) for p in PROFILES]
    if pattern.cmap.name not in [m.name for m in maps]:
        maps.append(pattern.cmap)
    figure = ("fig_profiles.png", profiles_figure(maps),
              "Fig. 13 (top rows): the profiles, the colour along the phase with its luminance curve, and their "
              "colour maps profile ∘ atan2.")
    metrics = run_evaluate(pattern, size=args.size, footprints=fps, probe_rule=rule, spp=args.spp, seed=args.seed,
                           out_dir=args.out, inputs=inputs, colormap_name=cmap_name,
                           extra_figures=[figure], progress=not args.quiet, force=args.force)
    print(summary_table(metrics["rows"]))
    route = "procedural" if procedural else "example"
    print(f"phasor {cmap_name}, {route} route; colour RMSE of the sRGB values; wrote {Path(args.out) / 'index.html'}")
