"""The ``micropatterns view`` command: the WebGL2 viewer on a local server.

:mod:`micropatterns.cli.app` adds it with :func:`add_view_parser`. The first pattern (a
preset, a design, files or a bake directory) goes through the viewer's
:class:`~micropatterns.viewer.cache.Cache`, which bakes it once, keyed by its content and the
settings; its progress is on standard error before the server starts.
"""

from __future__ import annotations

import argparse
import sys
import webbrowser

from ..design.spec import load_design
from ..errors import UsageError
from ..viewer.cache import DEFAULT_CACHE_BYTES, Cache, default_cache_dir
from ..viewer.designs import bake_design
from ..viewer.server import ViewerServer
from .numbers import Ranged, ranged_help
from .options import PROG, add_pattern_arguments, add_quiet_argument, check_file_inputs
from .shading import add_shading_arguments, lighting_from_args

#: The documented ranges of --port and --cache-size (MB).
PORT = Ranged(int, 0, 65535)
CACHE_MB = Ranged(int, 16, 1 << 20)


_VIEW_EXAMPLES = f"""\
Examples:
  # the camo preset; opens the browser on http://127.0.0.1:8765/
  {PROG} view

  # another preset, smaller examples, no browser (open the printed URL yourself)
  {PROG} view --preset rings --preset-size 256 --no-browser

  # a design saved from the page's design panel ('download design'; docs/guide.md)
  {PROG} view --design design.json

  # your own two noises and 2D colour map (more can be dropped into the page)
  {PROG} view --noise n1.png --noise n2.png --colormap cm.png

  # a directory written by 'micropatterns bake'
  {PROG} view out/bake

  # the slope preset, shaded (diffuse + specular), lean filtering; the correlated colour filter
  {PROG} view --preset ridges --shading specular
  {PROG} view --preset camo --colour-filter correlated

The page: drag to orbit, right-drag (or shift-drag, or two fingers) to pan, wheel or pinch
to zoom; camera presets top / oblique / grazing; pattern scale, filter mode (unfiltered,
naive, ours, supersampled reference), the colour filter (diagonal / correlated, 2D maps),
shading (colour / specular: the two noises as slopes, modes unfiltered, mean, lean-diag,
lean, reference), anisotropy K, a split-screen divider with one mode on each side, a
preset picker, FPS and ms/frame, the inputs, the footprint under the cursor in texels, and
"load your own" (PNG/JPEG noises and colour map, picked or dropped).
The server listens on 127.0.0.1 only and writes only into --cache. Ctrl-C stops it.
"""


def add_view_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``view`` command to ``subparsers``; returns its parser."""

    vp = subparsers.add_parser(
        "view", help="real-time WebGL2 viewer in the browser (local server)",
        description="Serve the WebGL2 viewer on 127.0.0.1: the pattern on a plane, orbit/zoom/pan, "
                    "filter modes side by side, presets and your own images, on the package's GLSL.",
        epilog=_VIEW_EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    vp.add_argument("bake", nargs="?", metavar="DIR", help="a bake directory to show ('micropatterns bake')")
    vp.add_argument("--bake", dest="bake_opt", metavar="DIR", help="the same as DIR")
    # --colour-filter and --shading set the page's toggles at start.
    add_pattern_arguments(vp, probes_default=None, colour_filter=True, slopes=False)
    add_shading_arguments(vp)
    # The first pattern is baked before the server starts: its progress is on stderr.
    add_quiet_argument(vp)
    se = vp.add_argument_group("server")
    se.add_argument("--port", type=PORT, default=8765, metavar="P",
                    help=ranged_help("port on 127.0.0.1 (default 8765; 0 = any free port)", PORT))
    se.add_argument("--no-browser", action="store_true", help="do not open a browser; print the URL")
    se.add_argument("--cache", metavar="DIR", default=None,
                    help="folder for bakes and uploads (default ~/.cache/micropatterns/view)")
    se.add_argument("--cache-size", type=CACHE_MB, default=DEFAULT_CACHE_BYTES >> 20, metavar="MB",
                    help=ranged_help(f"bound of the cache folder, least recently used patterns evicted first "
                                     f"(default {DEFAULT_CACHE_BYTES >> 20})", CACHE_MB))
    vp.set_defaults(run=cmd_view)
    return vp


def initial_entry(args, cache):
    """The cache entry the server shows first: the bake DIR, the files, or the preset."""

    bake = args.bake or args.bake_opt
    if args.bake and args.bake_opt:
        raise UsageError("give the bake directory once: DIR or --bake DIR")
    if bake is not None:
        if args.noise or args.colormap or args.preset:
            raise UsageError("a bake directory is a whole pattern: drop --preset, --noise and --colormap")
        return cache.add_bake(bake)
    if args.design is not None:
        if args.noise or args.colormap or args.preset:
            raise UsageError("--design makes its own inputs: drop --preset, --noise and --colormap")
        # The user's own design: no request budget (it is baked before the server starts).
        entry = bake_design(cache, load_design(args.design).canonical(), budget=None)
        cache.live.settle(entry["id"])      # its entry written before the server starts
        return entry
    if not args.noise and not args.colormap:
        return cache.preset(args.preset or "camo")
    if args.preset is None:
        check_file_inputs(args)
        # Baked once, into the cache, keyed by the files' content and the settings.
        return cache.files(args.noise, args.colormap, channel=args.channel or "luma", resize=args.resize)
    return cache.preset(args.preset)


def cmd_view(args) -> None:
    """Bake the initial pattern, serve the page until Ctrl-C."""

    if args.port > 65535:
        raise UsageError(f"--port {args.port} is out of range: use 0 (any free port) to 65535")
    if args.preset is not None and (args.noise or args.colormap):
        raise UsageError("--preset makes its own inputs: drop --noise/--colormap or drop --preset")
    cache = Cache(args.cache or default_cache_dir(), preset_size=args.preset_size, seed=args.seed,
                  gaussianize=not args.no_gaussianize, form=args.moments, max_bytes=args.cache_size << 20)
    with cache.progress.on_terminal(enabled=not args.quiet) as baked:
        entry = initial_entry(args, cache)
    cache.pin(entry["id"])     # the page's first pattern stays, whatever is uploaded after it
    wants = [opt for opt, on in (("--shading specular", args.shading == "specular"),
                                 ("--colour-filter correlated", args.colour_filter == "correlated")) if on]
    manifest = cache.manifest(entry["id"])
    if wants and int(manifest["channels"]) != 2:
        raise UsageError(f"{wants[0]} needs two noises and a 2D colour map; {entry['label']} has one noise")
    if wants and "covariance_l0" not in manifest["files"]:
        raise UsageError(f"{wants[0]} reads the covariance pyramid, which {entry['label']} does not hold: bake it "
                         "again with --covariance always")
    defaults = {"colour_filter": args.colour_filter, "shading": args.shading}
    if args.probes is not None:
        defaults["probes"] = args.probes
    server = ViewerServer(cache, entry, port=args.port, defaults=defaults, lighting=lighting_from_args(args))
    fresh = f"; baked in {sum(baked):.1f} s, later starts reuse it" if baked else ""
    try:
        # Inside the try: a Ctrl-C (or SIGTERM) right after the URL line stops as one at any
        # later moment does, not as an "interrupted" error.
        print(f"{PROG} view: {entry['label']} at {server.url} (cache {cache.root}{fresh}); Ctrl-C stops",
              flush=True)
        if not args.no_browser:
            if not webbrowser.open(server.url):
                print(f"no browser found: open {server.url}", file=sys.stderr)
        server.serve_forever()
    except KeyboardInterrupt:
        print("stopped")
    finally:
        server.server_close()
