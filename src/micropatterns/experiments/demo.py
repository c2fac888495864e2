"""The built-in demonstration: a gallery of presets and one full evaluation, no input files.

The gallery follows the paper's Fig. 12: per preset, the input noises and the colour map,
then the pattern seen from several distances, unfiltered, with the naive MIP and filtered.
A distance is an orthographic footprint sweep: every pixel of a square tile covers
``f × f`` texels (``dx = (f/W, 0)``, ``dy = (0, f/W)``), so the tile at ``f = 64`` shows
``64×`` more of the plane than the one at ``f = 1``, as a receding surface would.

``make demo`` is a new user's first run, so :data:`FULL` is sized to finish in about a
minute on two cores: a filtered tile costs its pixels × the automatic probe count (4-texel
probe cells, 8 × 8 probes at f = 32 but 16 × 16 at f = 64), so the sweep stops at f = 32
(already 16 example periods per tile), and the evaluation covers 256² texels at footprints
1 to 64 (its reference at f = 1 was a third of the whole at 512²). ``micropatterns
evaluate`` keeps the paper's full sizes.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from ..figures.pages import Figure, Section, index_html
from ..figures.report import colormap_image, grid, stack, strip, to_display
from ..io.atomic import atomic_directory, atomic_write_text
from ..io.png import write_png
from ..io.progress import progress as progress_bar, stage
from ..presets import PRESETS, load_preset, preset_inputs, preset_pattern
from .evaluate import VARIANT_LABELS, footprint_pixels, run_evaluate
from .tables import metrics_table


@dataclass(frozen=True)
class DemoSettings:
    """What the demo renders.

    Attributes
    ----------
    presets : tuple of str
        Gallery presets.
    example_size : int
        Side of the gallery's generated examples.
    tile : int
        Side, in pixels, of every gallery tile.
    distances : tuple of int
        Footprints of the gallery sweep.
    evaluate_preset : str
    evaluate_size : int
        Example side and evaluated region of the evaluation run.
    evaluate_footprints : tuple of int
    seed : int
    """

    # Six presets; with the automatic probe count a filtered 128² tile costs ~3 s at f = 32
    # and ~12 s at f = 64 (two cores), hence the sweep's last distance.
    presets: tuple = ("camo", "rings", "bark", "green", "rgb", "phasor-square")
    example_size: int = 256
    tile: int = 128
    distances: tuple = (1, 4, 16, 32)
    evaluate_preset: str = "camo"
    evaluate_size: int = 256
    evaluate_footprints: tuple = (1, 2, 4, 8, 16, 32, 64)
    seed: int = 0


FULL = DemoSettings()
#: A seconds-long version for tests: the same outputs, tiny sizes.
QUICK = DemoSettings(presets=("camo", "green"), example_size=32, tile=32, distances=(1, 4, 16),
                     evaluate_size=32, evaluate_footprints=(1, 4, 16))

_SWEEP_ROWS = (("unfiltered", "unfiltered C(N(uv))"), ("naive", "naive C(μ̂)"),
               ("filtered", "filtered S(μ̂, σ̂)"))
#: The variants of the page's table, named by their words only (evaluate/ has the names too).
_TABLE_VARIANTS = ("naive", "exact_exact", "approx_approx")

# The page opens with what a newcomer needs to read it: what the pictures are, why far away
# the filtered colour is flat (the right answer, not a loss of detail), how to read the curves.
_INTRO = (
    "micropatterns draws procedural micro-patterns (one or two noise images seen through a colour "
    "map: camouflage, bark, rings, lichen) and filters them: a pixel shows the average colour of the "
    "patch of surface it covers, its footprint, rather than one sample of it. Each gallery picture "
    "shows a preset's inputs, then the pattern at growing distances (footprints f = {distances}: at "
    "f = n a pixel covers n × n texels) in three rows. Unfiltered: one sample per pixel, C(N(uv)), "
    "which aliases into noise. Naive: the colour map of the footprint's mean noise value, C(μ̂), "
    "which drifts to wrong colours. Filtered (ours): the colour map averaged over a Gaussian of the "
    "footprint's estimated mean μ̂ and standard deviation σ̂, S(μ̂, σ̂)."
)
_FLAT = (
    "Far away, the filtered tiles turn into a flat colour, and that is the right answer. There a "
    "pixel covers many periods of the pattern: its features are smaller than a pixel, so no pixel "
    "can show them, and the correct colour of a pixel is the average colour over its footprint, "
    "which is nearly the same for every pixel. A supersampled reference (many samples per pixel, "
    "averaged) is flat there too. The detail of the unfiltered row at those distances is aliasing, "
    "not detail; the naive row is flat as well, but in the wrong colour."
)
_CURVES = (
    "The evaluation plots the colour error against the footprint, both on log scales: the RMSE of "
    "the sRGB colours against the supersampled reference, so lower is better. The curves to compare "
    "are the naive MIP C(μ̂); S(μ, σ), the colour filter fed the footprint's true mean and standard "
    "deviation (measured from the reference samples); and ours, S(μ̂, σ̂), fed the ones estimated "
    "from the moment pyramid as a real-time render does. Ours near S(μ, σ) means the estimates are "
    "good; both far below the naive curve means that filtering the colour map, not only the noise, "
    "is what removes the error. S(μ, σ) is not the reference: it fits one Gaussian to the whole "
    "footprint, while ours averages S over several probes (a mixture of Gaussians), so ours can be "
    "the lower curve."
)


def sweep(pattern, footprint: int, pixels: int) -> dict[str, np.ndarray]:
    """The pattern on a ``pixels × pixels`` tile whose pixels each cover ``footprint`` texels.

    Returns
    -------
    dict
        ``unfiltered`` (:meth:`Pattern.sample` at the pixel centres), ``naive`` and
        ``filtered``, each ``(pixels, pixels, 3)`` linear RGB.
    """
    uv, dx, dy = footprint_pixels(pixels * footprint, footprint, pattern.field.side)
    return {"unfiltered": pattern.sample(uv), "naive": pattern.naive(uv, dx, dy),
            "filtered": pattern.filtered(uv, dx, dy)}


def gallery_figure(name: str, settings: DemoSettings = FULL, *, tick=None, patterns=None) -> np.ndarray:
    """One preset's gallery picture: its inputs above its distance sweep, ``(H, W, 3)`` uint8.

    ``tick()`` is called after each distance of the sweep; ``patterns`` (a dict) receives the
    preset's pattern, so that the evaluation of the same preset and size need not build it again.
    """
    examples, cmap = preset_inputs(name, settings.example_size, settings.seed)
    pattern = preset_pattern(name, examples, cmap, settings.seed)
    if patterns is not None:
        patterns[name] = pattern
    cell = settings.tile
    inputs = [to_display(e, "grey") for e in examples] + [colormap_image(cmap, cell)]
    headers = [f"noise {i + 1}" for i in range(len(examples))] + [f"colour map ({cmap.name})"]
    top = grid([("inputs", inputs)], headers, cell=cell, title=f"{name}: {PRESETS[name].description}")
    shots = []
    for f in settings.distances:
        shots.append(sweep(pattern, f, cell))
        if tick is not None:
            tick()
    rows = [(label, [to_display(s[key], "rgb") for s in shots]) for key, label in _SWEEP_ROWS]
    return stack([top, strip(rows, settings.distances, cell)])


def run_demo(out_dir, *, quick: bool = False, progress: bool = True, force: bool = False) -> dict:
    """Write the gallery and the evaluation under ``out_dir`` with an ``index.html``.

    Parameters
    ----------
    out_dir : path
        Replaced as a whole once everything is written: ``gallery/<preset>.png``,
        ``evaluate/`` (see :func:`~micropatterns.experiments.evaluate.run_evaluate`) and ``index.html``.
    quick : bool
        Tiny sizes (:data:`QUICK`), for tests.
    progress : bool
        Progress bars on a terminal.

    Returns
    -------
    dict
        The evaluation's metrics.
    """

    s = QUICK if quick else FULL
    figures = []
    patterns = {}
    t0 = time.perf_counter()
    with atomic_directory(out_dir, kind="demo", force=force) as tmp:
        stage(f"demo: gallery of {len(s.presets)} presets, footprints {', '.join(map(str, s.distances))} "
              f"on {s.tile}x{s.tile} tiles", enabled=progress)
        with progress_bar(total=len(s.presets) * len(s.distances), desc="demo: gallery", unit="tile",
                          enabled=progress) as bar:
            for name in s.presets:
                bar.set_postfix_str(name)
                keep = patterns if name == s.evaluate_preset else None  # the rest need not stay in memory
                write_png(tmp / "gallery" / f"{name}.png", gallery_figure(name, s, tick=bar.update,
                                                                          patterns=keep))
                figures.append(Figure(f"gallery/{name}.png", f"Preset {name}."))
        stage(f"demo: gallery done ({time.perf_counter() - t0:.0f} s); evaluating preset {s.evaluate_preset} "
              f"at {s.evaluate_size}x{s.evaluate_size} texels, footprints "
              f"{', '.join(map(str, s.evaluate_footprints))}", enabled=progress)
        # The gallery built this very pattern when its example size is the evaluated size.
        pattern = (patterns.get(s.evaluate_preset) if s.example_size == s.evaluate_size else None) \
            or load_preset(s.evaluate_preset, s.evaluate_size, s.seed)
        metrics = run_evaluate(
            pattern, size=s.evaluate_size, footprints=s.evaluate_footprints, seed=s.seed,
            out_dir=tmp / "evaluate", inputs=pattern.field.names, colormap_name=pattern.cmap.name,
            progress=progress,
        )
        stage(f"demo: evaluation done ({time.perf_counter() - t0:.0f} s in all); writing the page",
              enabled=progress)
        sweep_text = (
            f"Each tile is {s.tile}x{s.tile} pixels; at f = n every pixel covers n x n texels of "
            f"{s.example_size}x{s.example_size} examples (an orthographic view receding from the "
            "surface). Unfiltered: one sample at the pixel centre (aliases). Naive: the colour map "
            "of the estimated mean (colours drift to the wrong ones). Filtered: the method."
        )
        atomic_write_text(tmp / "index.html", index_html("micropatterns demo", [
            Section("What the pictures are", _INTRO.format(distances=", ".join(map(str, s.distances)))),
            Section("Why the filtered colour becomes flat at a distance", _FLAT),
            Section("How to read the curves", _CURVES),
            Section("Gallery (the paper's Fig. 12)", sweep_text, figures=figures),
            Section(f"Evaluation: preset {s.evaluate_preset}, {s.evaluate_size}x{s.evaluate_size} texels",
                    "Colour RMSE (sRGB) against the supersampled reference, at footprints "
                    f"{', '.join(map(str, s.evaluate_footprints))}. The demo evaluates a smaller region "
                    "than 'micropatterns evaluate' (1024x1024, footprints 1 to 128) to finish in about "
                    "a minute.",
                    figures=[Figure("evaluate/error_vs_footprint.svg", "Colour error against footprint."),
                             Figure("evaluate/fig00_overview.png", "Reference, unfiltered, naive and filtered.")],
                    table=metrics_table(metrics["rows"], _TABLE_VARIANTS, labels=VARIANT_LABELS, names=False),
                    links=[("evaluate/index.html", "all figures and metrics of the evaluation")]),
        ]))
    return metrics
