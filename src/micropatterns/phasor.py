"""Phasor patterns (METHOD §6, seed §6.4, Figs. 13–17): the two routes and their experiment.

A phasor pattern is the pair (Re, Im) of a complex Gabor noise through a colour map that
depends on the angle only, profile ∘ atan2 (:func:`micropatterns.colormap.phasor_map`):

* ``route="example"``: Gabor pair images (:func:`micropatterns.example.gabor_pair`, or the
  user's two noise images), tiled and blended, filtered through the moment pyramids;
* ``route="procedural"``: the noise evaluated per pixel from its impulses
  (:mod:`micropatterns.gabor`), filtered with its closed-form moments, no texture.

``micropatterns evaluate --phasor PROFILE [--route procedural|example]`` runs the seed's
experiment on either route (:func:`evaluate_command`) and adds a row of the profiles and
their colour maps; ``render --preset phasor-sine --route procedural`` renders the
procedural route (:func:`load_pattern` is the hook of the commands' pattern loading).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .colormap import PROFILES, linear_to_srgb, phasor_map, phasor_profile_row
from .errors import MicropatternsError
from .estimate import MAX_PROBES_PER_PIXEL

ROUTES = ("example", "procedural")
#: Probe cells of the example route's automatic setting, texels. Phasor noise changes
#: phase by a quarter turn every 8 texels at the presets' wavelength (the authors' pairs:
#: about as fast), and one Gaussian per 4-texel probe (the library's default cell) then
#: misses the arc the values trace; 1-texel cells are within the demo bound at every
#: footprint (docs/phasor.md).
EXAMPLE_CELL_TEXELS = 1.0
#: Most probes per side the rule gives: the library's cap of probes per pixel (256: 16 per
#: side). 32 per side would halve the error at footprints 64–128 (docs/phasor.md).
EXAMPLE_MAX_PROBES = int(np.sqrt(MAX_PROBES_PER_PIXEL))


def probe_rule(cell_texels: float = EXAMPLE_CELL_TEXELS, max_probes: int = EXAMPLE_MAX_PROBES):
    """Probes per side for a footprint of f texels: ``clip(⌈f / cell⌉, 2, max_probes)``.

    Returns a callable ``footprint -> int`` with a ``description`` (recorded in
    ``metrics.json``).
    """
    def rule(footprint) -> int:
        return int(np.clip(np.ceil(float(footprint) / cell_texels - 1e-9), 2, max_probes))

    rule.description = f"phasor rule: ceil(footprint / {cell_texels:g} texel), 2..{max_probes} per side"
    return rule


def profile_colormap(profile: str):
    """The 2D map of a profile: a built-in name (:data:`PROFILES`) or an image file whose
    bottom row is the profile (phase left to right)."""
    if profile in PROFILES:
        return phasor_map(profile)
    path = Path(profile)
    if not path.is_file():
        raise MicropatternsError(
            f"phasor profile {profile!r} is neither {', '.join(PROFILES)} nor an image file (its bottom row is the profile)"
        )
    return phasor_map(phasor_profile_row(path), name=f"phasor-{path.stem}")


def phasor_pattern(profile: str = "sine", route: str = "procedural", *, size: int = 1024, seed: int = 0,
                   noises=None, colormap=None, colour_filter: str = "diagonal", **field_kw):
    """A phasor pattern on either route.

    Parameters
    ----------
    profile : str
        Built-in profile or profile image (:func:`profile_colormap`).
    route : {"procedural", "example"}
    size : int
        Procedural: virtual texels per period. Example: side of the generated Gabor pair
        (as preset ``phasor-<profile>``). Both have a 32-texel wavelength.
    noises : list of paths, optional
        Example route: two noise images instead of the generated pair.
    colormap : path, optional
        A colour-map file instead of the profile's map (example route with ``noises``).
    field_kw
        ``gaussianize_examples``, ``form``, ``channel``, ``resize`` of the example field.

    Returns
    -------
    pattern : Pattern or GaborPattern
    inputs : list of str
    cmap_name : str
    """
    from .colormap import Colormap

    if route not in ROUTES:
        raise MicropatternsError(f"route {route!r} is unknown: use example or procedural")
    cmap = Colormap.load(colormap) if colormap is not None else profile_colormap(profile)
    if route == "procedural":
        from .gabor import GaborField, GaborPattern, preset_noise

        if noises:
            raise MicropatternsError("the procedural route makes its own noise: drop --noise, or use --route example")
        pattern = GaborPattern(GaborField(preset_noise(size, seed), size), cmap, colour_filter=colour_filter)
        return pattern, [f"procedural:gabor@{size}"], cmap.name
    from .field import NoiseField
    from .pattern import Pattern

    if noises:
        if len(noises) != 2:
            raise MicropatternsError(f"a phasor pattern takes two noises (Re, Im), not {len(noises)}")
        load = {k: field_kw[k] for k in ("gaussianize_examples", "form", "channel", "resize") if k in field_kw}
        field = NoiseField.from_images(list(noises), seed=seed, **load)
        return Pattern(field, cmap, colour_filter=colour_filter), [str(n) for n in noises], cmap.name
    from .presets import preset_inputs, preset_pattern

    examples, _ = preset_inputs("phasor-sine", size, seed)   # the Gabor pair; the map is ours
    kw = {k: field_kw[k] for k in ("gaussianize_examples", "form") if k in field_kw}
    pattern = preset_pattern(cmap.name, examples, cmap, seed, colour_filter=colour_filter, **kw)
    return pattern, [f"gabor_pair@{size}:re", f"gabor_pair@{size}:im"], cmap.name


def phase_colours(cmap, samples: int) -> np.ndarray:
    """A phasor map's colour at phases ``(i + ½)/samples``, linear RGB ``(samples, 3)``, read
    on a circle around the domain centre (at 0.4 of the domain's width)."""
    (x0, x1), (y0, y1) = cmap.domain
    a = 2 * np.pi * (np.arange(samples) + 0.5) / samples
    r = 0.4 * min(x1 - x0, y1 - y0)
    return cmap.lookup(np.stack([0.5 * (x0 + x1) + r * np.cos(a), 0.5 * (y0 + y1) + r * np.sin(a)], -1))


def profile_average(cmap, samples: int = 4096) -> np.ndarray:
    """The average colour of a phasor map over the phase, linear RGB ``(3,)``: the colour a
    fully averaged footprint must reach."""
    return phase_colours(cmap, samples).mean(axis=0)


def profiles_figure(cmaps, cell: int = 128) -> np.ndarray:
    """Fig. 13's top rows: each profile (its colour along the phase, and the curve of its
    luminance) above its 2D colour map. ``cmaps``: phasor maps; returns ``(H, W, 3)`` uint8."""
    from .report import colormap_image, grid

    plots = []
    for cm in cmaps:
        srgb = linear_to_srgb(phase_colours(cm, cell))
        y = srgb @ np.array([0.2126, 0.7152, 0.0722])
        span = max(float(y.max() - y.min()), 1e-6)
        h = cell * 3 // 4
        rows = np.clip(np.round((1.0 - (y - y.min()) / span) * (h - 8) + 4).astype(int), 0, h - 1)
        img = np.full((cell, cell, 3), 255, np.uint8)
        img[h:] = np.round(srgb * 255).astype(np.uint8)[None]
        for i in range(cell):
            lo, hi = sorted((rows[i], rows[max(i - 1, 0)]))
            img[lo:hi + 1, i] = (20, 20, 20)
        plots.append(img)
    return grid([("profile (phase 0..1)", plots), ("colour map", [colormap_image(cm, cell) for cm in cmaps])],
                [cm.name for cm in cmaps], cell=cell)


# ------------------------------------------------------------------------- commands

def add_phasor_arguments(parser, *, evaluate: bool = True) -> None:
    """``--route`` (and, for evaluate, ``--phasor``) on a command's parser."""
    g = parser.add_argument_group("phasor (seed §6.4)")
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


def load_pattern(args):
    """The pattern of a command line with ``--phasor`` / ``--route``: ``(pattern, inputs,
    colormap name)`` like :func:`micropatterns.cli._load_pattern`."""
    profile = _profile_of(args)
    route = args.route or ("procedural" if getattr(args, "phasor", None) and not args.noise else "example")
    if args.noise and args.preset is not None:
        raise MicropatternsError("--preset makes its own inputs: drop --noise or drop --preset")
    if route == "procedural" and args.colormap:
        raise MicropatternsError("the procedural route takes the profile's map: drop --colormap, or use --route example")
    return phasor_pattern(profile, route, size=args.preset_size, seed=args.seed, noises=args.noise,
                          colormap=args.colormap, colour_filter=getattr(args, "colour_filter", "diagonal"),
                          gaussianize_examples=not args.no_gaussianize, form=args.moments,
                          channel=args.channel or "luma", resize=args.resize)


def evaluate_command(args) -> None:
    """``micropatterns evaluate --phasor PROFILE [--route ...]``."""
    from .evaluate import check_footprints, run_evaluate
    from .report import summary_table

    fps = check_footprints(args.size, args.footprints)
    pattern, inputs, cmap_name = load_pattern(args)
    procedural = hasattr(pattern, "gpu_data")
    # The example route's automatic probes use 1-texel cells (EXAMPLE_CELL_TEXELS).
    probes = args.probes if procedural or args.probes != 0 else probe_rule()
    maps = [phasor_map(p) for p in PROFILES]
    if pattern.cmap.name not in [m.name for m in maps]:
        maps.append(pattern.cmap)
    figure = ("fig_profiles.png", profiles_figure(maps),
              "Fig. 13 (top rows): the profiles, the colour along the phase with its luminance curve, and their "
              "colour maps profile ∘ atan2.")
    metrics = run_evaluate(pattern, size=args.size, footprints=fps, probes=probes, spp=args.spp, seed=args.seed,
                           out_dir=args.out, inputs=inputs, colormap_name=cmap_name,
                           colour_filter=args.colour_filter, extra_figures=[figure], progress=not args.quiet)
    print(summary_table(metrics["rows"]))
    route = "procedural" if procedural else "example"
    print(f"phasor {cmap_name}, {route} route; colour RMSE of the sRGB values; wrote {Path(args.out) / 'index.html'}")
