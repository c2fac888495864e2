"""The ``micropatterns bake`` command: export a pattern's GPU data for engines.

Wired into :mod:`micropatterns.cli` with two lines::

    from .bake_cli import add_bake_parser      # with the other imports
    add_bake_parser(sub)                       # in build_parser, after the bench parser

The pattern's inputs are read by :func:`micropatterns.cli.options._load_pattern` (the options of
``evaluate``), so a bake and an evaluation of the same options describe the same pattern.
This module imports :mod:`micropatterns.cli` only inside its functions, so ``cli`` may
import it at the top.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..core.conventions import GPU_DEFAULT
from ..errors import UsageError
from ..export.bake import write_bake
from ..export.include import DEFAULT_TARGETS, INCLUDE_FILES
from ..export.load import load_baked_pattern
from ..export.targets import check_targets, parse_targets
from ..io.atomic import check_output_directory
from ..io.progress import progress
from .options import (
    _load_pattern,
    _positive_int,
    add_force_argument,
    add_pattern_arguments,
    add_quiet_argument,
)

_PROG = "micropatterns"

_BAKE_EXAMPLES = f"""\
Examples:
  # a built-in pattern, float16 textures (the default), into out/bake
  {_PROG} bake --preset camo

  # a smaller preset, float32, a chosen seed and directory
  {_PROG} bake --preset green --preset-size 256 --seed 7 --dtype float32 -o out/green

  # two noise images and a 2D colour map
  {_PROG} bake --noise n1.png --noise n2.png --colormap cm.png -o out/mine

  # one noise through a 1D palette
  {_PROG} bake --noise noise.png --colormap palette.json -o out/palette

  # a design made in the viewer (its 'download design'): the same bytes as its 'download bake'
  {_PROG} bake --design design.json -o out/design

  # every shader target: GLSL, GLSL ES, WGSL (WebGPU) and HLSL (Unity, Unreal, D3D)
  {_PROG} bake --preset camo --targets {','.join(INCLUDE_FILES)}

Writes into DIR (replaced as a whole, only once everything is written):
  moments.ktx2        every level of the moment pyramid, RGBA SFLOAT: (E1, E2, V1, V2)
                      for two noises, (E, V, 0, 0) for one; upload each level, never
                      generate mipmaps; REPEAT, trilinear
  covariance.ktx2     two noises only: R SFLOAT, C12, same levels
  colour_table.ktx2   the pre-filtered colour table atlas, RGBA SFLOAT (alpha 1),
                      CLAMP_TO_EDGE, bilinear inside each copy
  *_l<level>.bin, colour_table.bin
                      the same texels as raw little-endian floats, row 0 first (WebGL)
  manifest.json       layout, samplers, noise mean, tiling seed and hash, the table's
                      sigma ladders, estimator settings, per-file shape, dtype, sha256
  micropatterns.glsl  the standalone GLSL 3.30 include: samplers mp_moments, mp_table;
                      vec3 mp_filtered(vec2 uv), mp_filtered_grad(uv, dx, dy),
                      mp_unfiltered(uv); everything else baked in (see its header)
  micropatterns_es300.glsl
                      the same for GLSL ES 3.00 / WebGL2
  micropatterns.wgsl, micropatterns.hlsl
                      with --targets ...,wgsl,hlsl: the same library translated to WGSL
                      (WebGPU; needs glslangValidator and naga) and HLSL shader model 5.0
                      (D3D11, Unity, Unreal; needs glslangValidator and spirv-cross)
  micropatterns_params.wgsl
                      with wgsl: the WGSL with its textures as function parameters (TSL)
  unity/MicropatternNode.hlsl, unreal/Micropattern.ush
                      with hlsl: a Unity Shader Graph Custom Function node file and the
                      functions an Unreal material Custom node calls (docs/engine.md)
  example/index.html  a WebGL2 page (no build step) that loads the .bin files and the ES
                      include and renders the plane: serve DIR over HTTP, open example/
                      (from file:// browsers refuse its fetches); drag orbits, wheel zooms
  three/micropatterns-three.js
                      an ES module for three.js: await loadMicroPattern(url, renderer)
                      gives the textures and a ready material (docs/engine.md); with wgsl
                      and a WebGPURenderer, a TSL node material
Row 0 of every texture is v low: upload rows in file order, without flipping.

  # look at it in a browser, then render it again from its files
  python3 -m http.server -d out/bake 8000      # open http://127.0.0.1:8000/example/
  {_PROG} render --bake out/bake --camera grazing -o baked.png
"""


def add_bake_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``bake`` command to ``subparsers`` (the ``add_subparsers`` object of the
    ``micropatterns`` parser); returns its parser."""

    raw = argparse.RawDescriptionHelpFormatter
    ba = subparsers.add_parser(
        "bake", help="export a pattern's textures and manifest for engines (KTX2 + raw .bin)",
        description="Export a pattern's GPU data — moment pyramid, covariance, colour table — as KTX2 "
                    "textures, raw little-endian .bin files for WebGL and a manifest.json that says how "
                    "to sample them.",
        epilog=_BAKE_EXAMPLES, formatter_class=raw)
    add_pattern_arguments(ba, probes_default=None)
    ba.add_argument("--aniso", type=_positive_int, default=None, metavar="K",
                    help="cap on anisotropic probes along the long footprint edge, baked into the "
                         "include (default: the renderer's quality setting, micropatterns.core.conventions.GPU_DEFAULT)")
    ba.add_argument("--dtype", choices=("float16", "float32"), default="float16",
                    help="storage of every texture and .bin file (default float16)")
    ba.add_argument("--targets", default=",".join(DEFAULT_TARGETS), metavar="LIST",
                    help=f"shader includes to write, comma separated, of {', '.join(INCLUDE_FILES)} "
                         f"(default {','.join(DEFAULT_TARGETS)}: no external tool; wgsl and hlsl are translated "
                         "by glslangValidator with naga / spirv-cross)")
    ba.add_argument("-o", "--out", default="out/bake", metavar="DIR", help="output directory (default out/bake)")
    add_quiet_argument(ba)
    add_force_argument(ba)
    ba.set_defaults(run=cmd_bake)
    return ba


def cmd_bake(args) -> None:
    """Load the pattern of ``args``, write the bake, print one line per file."""

    # Before the slow pattern build: an unknown target or a missing translator, and a folder
    # micropatterns did not write (issue 16), are refused at once.
    targets = check_targets(parse_targets(args.targets))
    check_output_directory(args.out, "bake", force=args.force)
    # An engine renders in real time: the include defaults to the GPU renderer's setting.
    if args.probes is None:
        args.probes = GPU_DEFAULT["probes"]
    with progress(desc="bake", unit="step", enabled=not args.quiet) as bar:
        # Building the pattern (Gaussianisation, moment pyramids, colour table) is most of a
        # bake's time and has no units to count: the bar says what it waits for. A bar, not
        # a line: it is erased if the inputs are bad, so the error stays the only line.
        bar.set_postfix_str("building the pattern")
        pattern, inputs, cmap_name = _load_pattern(args)
        pattern.estimator = pattern.estimator.realtime(args.probes, args.aniso)
        out = write_bake(pattern, args.out, dtype=args.dtype, progress=bar, force=args.force, targets=targets,
                         inputs={"noise": [str(n) for n in inputs], "colormap": str(cmap_name)})
    total = 0
    for p in sorted(q for q in Path(out).rglob("*") if q.is_file()):
        size = p.stat().st_size
        total += size
        print(f"{size:>12,d}  {p.relative_to(out).as_posix()}")
    print(f"{total:>12,d}  bytes in all; wrote {Path(out) / 'manifest.json'}")


#: Options that choose a pattern's inputs: a bake already holds its pattern.
_INPUT_OPTIONS = (("--preset", "preset"), ("--design", "design"), ("--noise", "noise"), ("--colormap", "colormap"),
                  ("--channel", "channel"), ("--resize", "resize"), ("--no-gaussianize", "no_gaussianize"))


def bake_for_render(args):
    """The :class:`~micropatterns.export.load.BakedPattern` of ``render --bake DIR``.

    Raises
    ------
    UsageError
        Input options given beside ``--bake`` (the bake fixes the pattern), ``--moments``
        other than the bake's, or ``--backend cpu`` / ``--shading specular`` (a bake holds
        the GPU colour data only).
    MicropatternsError
        ``DIR`` is not a readable bake (see :func:`micropatterns.export.load.load_bake`).
    """

    given = [opt for opt, dest in _INPUT_OPTIONS if getattr(args, dest, None)]
    if given:
        raise UsageError(f"--bake holds its own pattern: drop {', '.join(given)} or drop --bake")
    if getattr(args, "backend", "gpu") != "gpu":
        raise UsageError("--bake renders on the GPU backend only (a bake holds no examples): drop --backend cpu")
    if getattr(args, "shading", "colour") != "colour":
        raise UsageError("--bake holds the colour pattern only: drop --shading specular")
    pattern = load_baked_pattern(args.bake)
    form = pattern.field.pyramid.form
    if getattr(args, "moments", form) not in (form, "centred"):
        raise UsageError(f"the bake stores {form} moments: drop --moments {args.moments}")
    return pattern
