"""The command line: its parser, the evaluate, demo and bench commands, and main."""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import sys
import threading
from pathlib import Path

from .. import __version__
from ..bench.cpu import format_bench, run_bench
from ..bench.first_frame import format_first_frame_bench, run_first_frame_bench
from ..bench.frontier_plot import write_frontier_svg
from ..bench.gpu import format_gpu_bench, run_gpu_bench
from ..bench.mesh import format_mesh_bench, run_mesh_bench
from ..bench.phasor import format_phasor_bench, run_phasor_bench
from ..bench.precompute import format_precompute_bench, run_precompute_bench
from ..bench.three import format_three_bench, run_three_bench, three_version
from ..core.estimate import AUTO_PROBES
from ..core.settings import REALTIME, EstimatorSettings
from ..errors import MicropatternsError, UsageError
from ..experiments.authors import AuthorsBaseline, summary_text as authors_summary
from ..experiments.demo import run_demo
from ..experiments.evaluate import DEFAULT_FOOTPRINTS, check_footprints, run_evaluate, summary_table
from ..gl.authors_source import DEMO_ENV, demo_dir
from ..io.atomic import atomic_write_text, check_output_directory, check_output_file
from ..io.budget import DEFAULT_MAX_MEMORY_GB, EVALUATE_BYTES_PER_PIXEL, MAX_REFERENCE_SAMPLES, check_evaluation
from ..io.images import one_line
from ..io.progress import stage
from ..presets import PRESET_NAMES
from .bake import add_bake_parser
from .numbers import Ranged, ranged_help
from .options import (
    PROG,
    Parser,
    output_file,
    add_force_argument,
    add_pattern_arguments,
    add_quiet_argument,
    FOOTPRINT,
    footprint_list,
    pattern_from_args,
    positive_float,
)
from .phasor import add_phasor_arguments, evaluate_command as evaluate_phasor, wants_phasor
from .render import add_render_parser
from .settings import estimator_settings
from .shading import add_shading_arguments, evaluate_command
from .view import add_view_parser


def cmd_evaluate(args) -> None:
    if args.realtime:
        clash = [o for o, given in (("--probes", args.probes is not None),
                                    ("--subtexel-covariance", args.subtexel_covariance),
                                    ("--shading specular", args.shading == "specular"),
                                    ("--phasor/--route", wants_phasor(args))) if given]
        if clash:
            raise UsageError(f"--realtime is the GPU default's own setting: drop {', '.join(clash)}")
    if args.baseline:
        clash = [o for o, given in (("--preset", args.preset is not None), ("--shading specular", args.shading == "specular"),
                                    ("--phasor/--route", wants_phasor(args))) if given]
        if clash:
            raise UsageError(f"--baseline authors runs their shader on --noise A --noise B --colormap CM: "
                             f"drop {', '.join(clash)}")
        demo_dir(args.authors_demo)     # a missing demo is one line before any slow work
    # Before the slow work: refuse a folder micropatterns did not write (issue 16).
    check_output_directory(args.out, "evaluate", force=args.force)
    if args.shading == "specular":
        return evaluate_command(args)
    if wants_phasor(args):
        return evaluate_phasor(args)
    fps = check_footprints(args.size, args.footprints)  # before the slow loading
    check_evaluation(args.size, fps, args.spp, args.max_memory)     # priced before any work (issue 29)
    pattern, inputs, cmap_name = pattern_from_args(args, estimator_settings(
        args, REALTIME if args.realtime else EstimatorSettings()))
    baseline = AuthorsBaseline(args.noise, args.colormap, demo=args.authors_demo) if args.baseline else None
    metrics = run_evaluate(pattern, size=args.size, footprints=fps, spp=args.spp,
                           estimator_label="realtime (the GPU default)" if args.realtime else None,
                           seed=args.seed, out_dir=args.out, inputs=inputs, colormap_name=cmap_name,
                           progress=not args.quiet, force=args.force, baseline=baseline)
    print(summary_table(metrics["rows"]))
    if baseline is not None:
        print(authors_summary(metrics))
    print(f"colour RMSE of the sRGB values; wrote {Path(args.out) / 'index.html'}")


def cmd_demo(args) -> None:
    check_output_directory(args.out, "demo", force=args.force)
    metrics = run_demo(args.out, quick=args.quick, progress=not args.quiet, force=args.force)
    page = (Path(args.out) / "index.html").resolve()
    print(summary_table(metrics["rows"]))
    print(f"colour RMSE of the sRGB values; wrote {page}")
    print(f"open {page.as_uri()} in a browser")


def _bench_lines(args):
    """Where the GPU benchmarks' one line per timed setting goes: stderr, unless --quiet."""

    return None if args.quiet else stage


def cmd_bench(args) -> None:
    if (args.frontier or args.frontier_out) and (args.backend != "gpu" or args.phasor):
        raise UsageError("--frontier plots the GPU filter settings: use it with --backend gpu, without --phasor")
    if args.frontier_out and not args.frontier:
        raise UsageError("--frontier-out names the file of --frontier: add --frontier")
    if args.frontier_out is None:
        args.frontier_out = FRONTIER_OUT
    if args.precompute and (args.backend != "cpu" or args.mesh or args.phasor or args.frontier
                            or args.three is not None):
        raise UsageError("bench --precompute times the CPU build and bake: use it alone, without --backend, "
                         "--mesh, --phasor, --frontier and --three")
    if args.first_frame and (args.precompute or args.backend != "cpu" or args.mesh or args.phasor or args.frontier
                             or args.three is not None):
        raise UsageError("bench --first-frame times the example page's first load in Chromium: use it alone, "
                         "without --precompute, --backend, --mesh, --phasor, --frontier and --three")
    if args.preset is not None and not args.first_frame:
        raise UsageError("bench --preset picks the pattern of the first-frame bench: add --first-frame")
    if args.link is not None and not args.first_frame:
        raise UsageError("bench --link throttles the first-frame bench's downloads: add --first-frame")
    if args.mesh and (args.backend != "gpu" or args.phasor or args.frontier):
        raise UsageError("bench --mesh times the GPU's mesh mappings: use it with --backend gpu, alone")
    if args.three is not None:
        if args.backend not in ("cpu", "browser") or args.mesh or args.phasor or args.frontier:
            raise UsageError("bench --three times the three.js material in Chromium: use it without --backend gpu, "
                             "--mesh, --phasor and --frontier")
        three_version(args.three)   # a folder that is not three's npm package: one line, before any work
    # Before the benchmark runs (minutes): an output that is a folder, or a file it would replace.
    for option, path, given in (("--json", args.json, args.json is not None),
                                ("--frontier-out", args.frontier_out, args.frontier)):
        if given:
            check_output_file(path, option, force=args.force)
    if args.first_frame:
        result = run_first_frame_bench(preset=args.preset or "camo", quick=args.quick, link_mbit=args.link,
                                       progress=_bench_lines(args))
        print(format_first_frame_bench(result))
    elif args.precompute:
        result = run_precompute_bench(quick=args.quick, progress=not args.quiet)
        print(format_precompute_bench(result))
    elif args.three is not None:
        result = run_three_bench(args.three, quick=args.quick, progress=_bench_lines(args))
        print(format_three_bench(result))
    elif args.mesh:
        result = run_mesh_bench(quick=args.quick, progress=_bench_lines(args))
        print(format_mesh_bench(result))
    elif getattr(args, "phasor", False):
        if args.backend != "gpu":
            raise UsageError("bench --phasor times the GLSL procedural route: add --backend gpu")
        result = run_phasor_bench(quick=args.quick, progress=_bench_lines(args))
        print(format_phasor_bench(result))
    elif args.backend == "gpu":
        result = run_gpu_bench(quick=args.quick, progress=_bench_lines(args), authors_demo=args.authors_demo,
                               frontier=args.frontier)
        print(format_gpu_bench(result))
        if args.frontier:
            write_frontier_svg(result, args.frontier_out)
            print(f"wrote {args.frontier_out}")
    else:
        result = run_bench(quick=args.quick, backend=args.backend, progress=not args.quiet)
        print(format_bench(result))
    if args.json:
        atomic_write_text(args.json, json.dumps(result, indent=2, allow_nan=False) + "\n")
        print(f"wrote {args.json}")


# ------------------------------------------------------------------------------ parser

#: evaluate's documented ranges (--help, docs/cli.md); the pricing bounds the rest.
EVALUATE_SIZE = Ranged(int, 1, 65536)
SPP = Ranged(int, 1, 65536)
MAX_MEMORY = Ranged(float, 0.1, 4096.0)

#: Where ``bench --frontier`` writes its plot when --frontier-out is not given.
FRONTIER_OUT = "out/bench/frontier.svg"

_MAIN_EXAMPLES = f"""\
Examples:
  {PROG} demo                                   # gallery + evaluation, no files needed
  {PROG} evaluate --preset camo --size 512      # the paper's experiments on a preset
  {PROG} bench --json bench.json                # timings and memory
  {PROG} render --preset camo --camera grazing --compare -o compare.png   # GPU render
  {PROG} bake --preset camo -o out/bake         # textures + GLSL include for engines

Run '{PROG} COMMAND --help' for the options and examples of a command.
"""

_EVALUATE_EXAMPLES = f"""\
Examples:
  # a built-in pattern at the paper's experiment size (1024x1024 texels, footprints 1..128)
  {PROG} evaluate --preset camo

  # two noise images and a 2D colour map, a smaller region and fewer footprints
  {PROG} evaluate --noise n1.png --noise n2.png --colormap cm.png --size 256 --footprints 1,4,16,64

  # one noise through a 1D palette, 4x4 estimator probes, a fixed reference sample count
  {PROG} evaluate --noise noise.png --colormap palette.json --probes 4 --spp 256 --out out/n

  # the colour filter with the full 2x2 covariance of the two noises
  {PROG} evaluate --noise n1.png --noise n2.png --colormap cm.png --colour-filter correlated

  # phasor noise (the paper's Figs. 13-17): procedural Gabor kernels, or the Gabor pair images
  {PROG} evaluate --phasor square --size 512
  {PROG} evaluate --phasor sine --route example --noise re.png --noise im.png --colormap phasor.png

  # the authors' demo shader on the same grid, against its own truth (needs their demo folder)
  {PROG} evaluate --noise n1.png --noise n2.png --colormap cm.png --size 512 --footprints 4,16,64 --baseline authors

  # the noises as slopes of a shiny surface: radiance RMSE of unfiltered / mean / lean-diag / lean
  {PROG} evaluate --shading specular --preset ridges --size 256

Presets: {', '.join(PRESET_NAMES)}.
Writes fig00_overview.png .. fig07_approx_approx.png, error_vs_footprint.svg, metrics.json
and index.html into --out (replaced as a whole, only once everything is written).
"""

_DEMO_EXAMPLES = f"""\
Examples:
  {PROG} demo                  # writes out/demo/index.html
  {PROG} demo --out /tmp/demo

A gallery of six built-in presets (input noises, colour map, the pattern at footprints 1, 4,
16 and 32: unfiltered, naive MIP, filtered) and one evaluation of preset camo at 256x256
texels (footprints 1 to 64), all linked from DIR/index.html, whose path and file:// URL it
prints at the end. No input files; about a minute on two cores, stages and progress bars on
stderr (--quiet: none).
"""

_BENCH_EXAMPLES = f"""\
Examples:
  {PROG} bench
  {PROG} bench --json bench.json
  {PROG} bench --quick          # seconds; small sizes, numbers not comparable
  {PROG} bench --backend gpu    # OpenGL ms/frame (a GPU, or Mesa llvmpipe without one)
  {PROG} bench --backend gpu --frontier --frontier-out frontier.svg   # + the cost-error plot
  {PROG} bench --backend browser
  {PROG} bench --precompute     # the build's and the bake's stages, and a design's noise edit
  {PROG} bench --backend gpu --mesh   # triplanar against world planar: fetches and ms per frame
  {PROG} bench --three node_modules/three   # the three.js material's ms per frame (npm install three)

--backend cpu (the default) measures the precomputation (field from two 1024x1024 examples,
colour table of a 256x256 map), the throughput of sample / naive / filtered (probes 1, 2, 4
and automatic) at footprint 8 on 1M random points, and the memory of the colour table and
the moment pyramid. --backend gpu times every filter mode on the oblique and grazing
cameras at 1024x1024 and the equal-error speedup over supersampling, and the authors' demo
shader on the same cameras when their demo folder is found; --backend browser
times the WebGL2 viewer in headless Chromium.
"""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``micropatterns`` command."""
    parser = Parser(prog=PROG, description="Colour-mapped noise vector fields: generate, filter, evaluate.",
                     epilog=_MAIN_EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    raw = argparse.RawDescriptionHelpFormatter

    ev = sub.add_parser("evaluate", help="estimated vs exact moments and colours per footprint (the paper's supplement §6)",
                        description="Run the paper's experiments on a pattern: per footprint, the estimated "
                                    "moments and filtered colours against a supersampled reference.",
                        epilog=_EVALUATE_EXAMPLES, formatter_class=raw)
    # None = not given (--realtime refuses it); the pattern's default is 0, automatic.
    pa = add_pattern_arguments(ev, probes_default=None, probes_shown=f"{AUTO_PROBES}, automatic")
    ex = ev.add_argument_group("experiment")
    ex.add_argument("--footprints", type=footprint_list, default=DEFAULT_FOOTPRINTS, metavar="LIST",
                    help=ranged_help("footprints in texels, comma-separated (default 1,2,4,...,128); each",
                                     FOOTPRINT))
    ex.add_argument("--size", type=EVALUATE_SIZE, default=1024, metavar="N",
                    help=ranged_help("side of the evaluated region in texels, >= the largest footprint (default "
                                     "1024)", EVALUATE_SIZE))
    ex.add_argument("--spp", type=SPP, default=None, metavar="N",
                    help=ranged_help("reference samples per pixel (default: 64 to 4096, growing with the "
                                     f"footprint; at most {MAX_REFERENCE_SAMPLES:,} samples in all)", SPP))
    ex.add_argument("--max-memory", type=MAX_MEMORY, default=DEFAULT_MAX_MEMORY_GB, metavar="GB",
                    help=ranged_help(f"refuse an evaluation whose pixels need more than GB gigabytes, priced before "
                                     f"any work at {EVALUATE_BYTES_PER_PIXEL} bytes per pixel of the smallest "
                                     f"footprint (default {DEFAULT_MAX_MEMORY_GB:g})", MAX_MEMORY))
    pa.add_argument("--realtime", action="store_true",
                    help="evaluate exactly the GPU default estimator on the CPU path (micropatterns.core."
                         f"settings.REALTIME: probes {REALTIME.probes}, aniso {REALTIME.max_aniso}, "
                         f"probe mixture, split {REALTIME.split}, gradient floor with the derivatives "
                         "a GPU takes on this pixel grid); metrics.json records the setting and its texture "
                         "fetches per pixel")
    pa.add_argument("--subtexel-covariance", action="store_true",
                    help="take the estimator probes' covariance from the spread of the probe grid (sub-texel "
                         "and cross-tile variation, with its correlation), the pyramid's variances as a floor; "
                         "CPU only, pays most with --colour-filter correlated")
    ex.add_argument("--baseline", choices=["authors"], default=None,
                    help="also run the authors' WebGL2 demo shader (Grenier et al. 2022) on the same grid, "
                         "each scheme against its own truth: rows authors and authors_naive, and the guard "
                         "(their naive within 15%% of ours); needs --noise twice and a 2D --colormap")
    ex.add_argument("--authors-demo", metavar="DIR", default=None,
                    help=f"folder of the authors' demo shaders (default ${DEMO_ENV}, else "
                         "../shared/reference/authors-demo beside the repository)")
    add_shading_arguments(ev)
    add_phasor_arguments(ev)
    ev.add_argument("--out", default="out/evaluate", metavar="DIR", help="output directory (default out/evaluate)")
    add_quiet_argument(ev)
    add_force_argument(ev)
    ev.set_defaults(run=cmd_evaluate)

    de = sub.add_parser("demo", help="gallery of built-in patterns and one evaluation, no files needed",
                        description="Render a gallery of the built-in presets and evaluate one of them.",
                        epilog=_DEMO_EXAMPLES, formatter_class=raw)
    de.add_argument("--out", default="out/demo", metavar="DIR", help="output directory (default out/demo)")
    de.add_argument("--quick", action="store_true", help="tiny sizes (seconds), for tests")
    add_quiet_argument(de)
    add_force_argument(de)
    de.set_defaults(run=cmd_demo)

    be = sub.add_parser("bench", help="timings: the CPU path (default), the GPU renderer, the browser viewer or "
                                      "the three.js material",
                        description="Time one backend (--backend): the numpy CPU path, the OpenGL "
                                    "renderer or the WebGL2 viewer; or (--three DIR) the three.js material.",
                        epilog=_BENCH_EXAMPLES, formatter_class=raw)
    be.add_argument("--json", type=output_file("JSON", ".json"), metavar="FILE", help="also write the results as JSON")
    be.add_argument("--backend", default="cpu", metavar="NAME", help="cpu (the numpy path: precomputation, points/s, memory) or gpu (ms/frame on the "
                         "perspective cameras, equal-error speedup) or browser (ms/frame of the WebGL2 viewer at 1024x1024 "
                         "in headless Chromium) (default cpu)")
    be.add_argument("--quick", action="store_true", help="small sizes and one repeat, for tests")
    be.add_argument("--mesh", action="store_true",
                    help="with --backend gpu: triplanar against world planar mapping on the rock and the UV sphere, "
                         "fetches per pixel and ms/frame")
    be.add_argument("--three", metavar="DIR", default=None,
                    help="ms/frame of the three.js material (plain MeshStandardMaterial, + the pattern's colour, "
                         "triplanar, shiny, shiny MeshPhysicalMaterial) on the rock and the sphere in headless "
                         "Chromium; DIR is a three npm package folder (npm install three: node_modules/three)")
    be.add_argument("--first-frame", action="store_true",
                    help="the example page's first frame in headless Chromium, camo 1024² baked --web and "
                         "--web --gpu-build, 8 loads each (seconds, bytes)")
    be.add_argument("--preset", choices=PRESET_NAMES, default=None, metavar="NAME",
                    help="with --first-frame: the preset baked instead of camo, at 1024² (one of "
                         + ", ".join(PRESET_NAMES) + ")")
    be.add_argument("--link", type=positive_float, default=None, metavar="MBIT",
                    help="with --first-frame: each load's downloads throttled to MBIT megabits per second "
                         "(default: none, served from 127.0.0.1)")
    be.add_argument("--precompute", action="store_true",
                    help="the stages of camo's build and bake (Gaussianisation, pyramids, colour table, encoding; "
                         "1024² examples, 256² map) and the viewer's re-bake of a 512² design's noise edit")
    be.add_argument("--phasor", action="store_true",
                    help="with --backend gpu: procedural phasor noise, filtered against unfiltered ms/frame")
    be.add_argument("--frontier", action="store_true",
                    help="with --backend gpu: also a top-down sweep of footprints 4-128 and the cost-error plot "
                         "(RMSE against ms/frame, log-log, one point per setting, the authors' shader included) "
                         "as SVG")
    be.add_argument("--frontier-out", type=output_file("SVG", ".svg"), metavar="FILE.svg", default=None,
                    help=f"where --frontier writes its plot (default {FRONTIER_OUT})")
    be.add_argument("--authors-demo", metavar="DIR", default=None,
                    help=f"with --backend gpu: folder of the authors' demo shaders, timed next to ours (default "
                         f"${DEMO_ENV}, else ../shared/reference/authors-demo; absent: their rows are skipped)")
    be.add_argument("--force", action="store_true",
                    help="replace an existing --json or --frontier-out file (without it such a file is refused "
                         "before the benchmark runs)")
    add_quiet_argument(be)
    be.set_defaults(run=cmd_bench)
    add_bake_parser(sub)
    add_render_parser(sub)
    add_view_parser(sub)
    return parser


def _error(message: str) -> int:
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return 2


def _terminate(signum, frame):
    # A second SIGTERM while the first unwinds would interrupt the cleanup itself (a
    # traceback and exit -2, issue 29): the rest of this run ignores it.
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise KeyboardInterrupt


def _terminate_as_interrupt():
    """SIGTERM unwinds like Ctrl-C (issue 16): the atomic writers delete their temporaries on
    the way out instead of leaving a partial output behind. Only from the main thread, where
    Python delivers signals. Returns the previous handler (None: not installed)."""
    if threading.current_thread() is threading.main_thread():
        with contextlib.suppress(ValueError, OSError):
            return signal.signal(signal.SIGTERM, _terminate)
    return None


def main(argv=None) -> int:
    """Run the command line ``argv`` (default ``sys.argv[1:]``); returns the exit status."""
    previous = _terminate_as_interrupt()
    try:
        return _main(argv)
    finally:
        # After a SIGTERM the handler is SIG_IGN and stays so: a second TERM arriving after
        # the cleanup, before the process exits, would otherwise kill it (exit -15).
        if previous is not None and signal.getsignal(signal.SIGTERM) is _terminate:
            signal.signal(signal.SIGTERM, previous)


def _main(argv) -> int:
    try:
        args = build_parser().parse_args(argv)
        args.run(args)
        return 0
    except SystemExit as e:  # --help and --version
        return e.code if isinstance(e.code, int) else (0 if e.code is None else 2)
    except KeyboardInterrupt:
        return _error("interrupted")
    except MemoryError:
        return _error("out of memory: use a smaller --size, fewer footprints or a lower --spp")
    except (MicropatternsError, OSError) as e:
        return _error(one_line(e) or type(e).__name__)
    except Exception as e:
        if os.environ.get("MICROPATTERNS_DEBUG", "") not in ("", "0"):
            raise
        print(f"{PROG}: internal error: {type(e).__name__}: {one_line(e)} "
              "(set MICROPATTERNS_DEBUG=1 for the traceback)", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
