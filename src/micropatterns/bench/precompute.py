"""The stages of a pattern's build and bake, and the viewer's re-bake of a design's noise edit.

``micropatterns bench --precompute``, on preset ``camo`` (two 1024² examples, the 256² cells
map; ``--quick``: 64²), each stage timed on its own, median of the repeats, caches cleared
before each repeat (a first build, as ``micropatterns bake`` makes it):

* Gaussianisation — each example checked and sent to Gaussian space (the rank transform);
* pyramids — the field of the Gaussianised examples: its moment pyramids;
* colour table — the pattern's own table of the folded map (fold + blurred copies);
* build — the three together, end to end (``NoiseField.from_arrays``, ``Pattern``, its table);
* encoding — the bake's own table (``BakeSettings.build_table``), the texels and their
  compression (:func:`micropatterns.export.bake.bake_arrays` of the default settings);
* bake — :func:`~micropatterns.export.bake.write_bake` of the pattern, end to end (its table,
  encoding, shader includes, pages, files written and synced).

And the viewer's noise edit: :func:`micropatterns.viewer.designs.bake_design` of a 512² design
(two band noises through a key grid) after its first bake, each repeat with another noise
scale, as the design panel's slider sends them (its caches warm, as in the server), until its
entry is written, and until its answer (what the page draws; the entry is written after it).
"""

from __future__ import annotations

import copy
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

from ..core import colorfilter, example
from ..core.example import gaussianize
from ..core.field import NoiseField
from ..core.pattern import Pattern
from ..export.bake import bake_arrays, write_bake
from ..export.encodings import DEFAULT
from ..figures.pages import Table, text_table
from ..io.examples import check_example
from ..io.progress import progress as progress_bar
from ..presets import preset_inputs
from ..viewer.cache import Cache
from ..viewer.designs import bake_design
from .machine import machine

STAGES = ("gaussianisation", "pyramids", "colour_table", "build", "encoding", "bake")
#: The noise edit's design: ``docs/designs/stone.json`` (two band noises, a 3 × 3 key grid at
#: 128 with two paint dabs) at 512².
DESIGN = {
    "format": "micropatterns-design", "version": 1, "size": 512, "seed": 7,
    "noise": {"generator": "spectral", "correlation": 0.35,
              "noise1": {"spectrum": "band", "scale": 24, "bandwidth": 0.5, "anisotropy": 6, "orientation": 30},
              "noise2": {"spectrum": "band", "scale": 9, "bandwidth": 0.4, "anisotropy": 0, "orientation": 0}},
    "colormap": {"keys": [["#2f2f31", "#6d6c6a", "#9a9996"], ["#4a4644", "#8a8784", "#b9b6b1"],
                          ["#5a2c14", "#a4521f", "#d9a06a"]],
                 "resolution": 128, "paint": [[0.82, 0.85, 0.09, "#b7410e"], [0.9, 0.75, 0.07, "#c4561a"]]},
}


def clear_caches() -> None:
    """Forget the reused tables, blur matrices, frequency grids and phases: a first build."""
    colorfilter.clear_caches()
    example.clear_caches()


def _clock() -> tuple[float, float]:
    """Wall and CPU seconds (this process, every thread: on a loaded machine the wall time is
    mostly the wait for a core, the CPU time what the stage costs)."""
    return time.perf_counter(), time.process_time()


def _stages(examples, cmap, tmp: Path) -> tuple[dict, dict]:
    clear_caches()
    t = [_clock()]
    pairs = [gaussianize(check_example(e, f"noise{i + 1}")) for i, e in enumerate(examples)]
    t.append(_clock())
    field = NoiseField([p[0] for p in pairs], [p[1] for p in pairs])
    t.append(_clock())
    Pattern(field, cmap).table
    t.append(_clock())
    clear_caches()
    pattern = Pattern(NoiseField.from_arrays(examples), cmap)
    pattern.table
    t.append(_clock())
    clear_caches()
    bake_arrays(pattern, dtype="float16", settings=DEFAULT)
    t.append(_clock())
    clear_caches()
    write_bake(pattern, tmp / "bake", settings=DEFAULT, force=True)
    t.append(_clock())
    return tuple(dict(zip(STAGES, (b[i] - a[i] for a, b in zip(t, t[1:])))) for i in (0, 1))


def _noise_edits(repeats: int, size: int, tmp: Path) -> list[float]:
    cache = Cache(tmp / "view")
    design = copy.deepcopy(DESIGN)
    design["size"] = size
    out = []
    for i in range(repeats + 1):
        design["noise"]["noise1"]["scale"] = DESIGN["noise"]["noise1"]["scale"] + 0.5 * i
        t0 = _clock()
        entry = bake_design(cache, json.dumps(design), budget=None)
        t1 = _clock()
        cache.live.settle(entry["id"])      # its entry, written after the answer
        if i:                       # the first bake is the design's own, not an edit
            out.append((*(b - a for a, b in zip(t0, _clock())), t1[0] - t0[0]))
    return out


def run_precompute_bench(*, quick: bool = False, progress: bool = True) -> dict:
    """Measure (see the module docstring); returns the JSON-ready result."""
    size, repeats, design_size = (64, 1, 64) if quick else (1024, 5, 512)
    examples, cmap = preset_inputs("camo", size)
    runs = []
    load = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="mp-bench-") as tmp, \
            progress_bar(total=repeats + 1, desc="bench", unit="run", enabled=progress) as bar:
        _stages(examples, cmap, Path(tmp))         # imports, the pool, the page cache
        for _ in range(repeats):
            runs.append(_stages(examples, cmap, Path(tmp)))
            bar.update()
        edits = _noise_edits(repeats, design_size, Path(tmp))
        bar.update()
    return {
        "bench": "precompute", "quick": bool(quick), "example_size": size, "examples": len(examples),
        "colormap_size": list(cmap.resolution), "repeats": repeats,
        "stages_s": {s: statistics.median(r[0][s] for r in runs) for s in STAGES},
        "stages_cpu_s": {s: statistics.median(r[1][s] for r in runs) for s in STAGES},
        "runs": [r[0] for r in runs],
        "noise_edit": {"design_size": design_size, "seconds": [e[0] for e in edits],
                       "median_s": statistics.median(e[0] for e in edits),
                       "median_cpu_s": statistics.median(e[1] for e in edits),
                       "median_answer_s": statistics.median(e[2] for e in edits)},
        "load": {"before": list(load), "after": list(os.getloadavg())},
        "machine": machine(),
    }


def format_precompute_bench(result: dict) -> str:
    """The result as a terminal report."""
    mach, n, st, cpu = result["machine"], result["example_size"], result["stages_s"], result["stages_cpu_s"]
    edit = result["noise_edit"]
    labels = {"gaussianisation": "Gaussianisation (rank transform)", "pyramids": "moment pyramids",
              "colour_table": "colour table (the pattern's)", "build": "build (the three, end to end)",
              "encoding": "encoding (the bake's table, texels, compression)", "bake": "bake (write_bake, files)"}
    return "\n".join([
        f"machine: {mach['cpu']} ({mach['cpu_count']} CPUs, {mach['threads']} threads), Python {mach['python']}, "
        f"numpy {mach['numpy']}; load average (1 min) {result['load']['before'][0]:.1f} before, "
        f"{result['load']['after'][0]:.1f} after",
        "",
        f"precomputation of camo ({result['examples']} examples {n}x{n}, colour map "
        f"{'x'.join(map(str, result['colormap_size']))}, median of {result['repeats']}, caches cleared):",
        text_table(Table(["stage", "seconds", "CPU seconds"], [[labels[s], st[s], cpu[s]] for s in STAGES])),
        "",
        f"the viewer's re-bake of a noise edit ({edit['design_size']}² design, two noises, key grid at 128): "
        f"median {edit['median_s']:.3f} s ({edit['median_cpu_s']:.3f} CPU seconds) of {len(edit['seconds'])}, "
        f"its answer (the textures in memory, before the entry is written) {edit['median_answer_s']:.3f} s",
    ])
