"""``evaluate --baseline authors``: the authors' own demo shader measured in our harness.

Per footprint of :func:`micropatterns.experiments.evaluate.run_evaluate`, on the same pixel
grid (``(size / f)²`` pixels of ``f × f`` texels from the origin), :class:`AuthorsBaseline`
renders with their shader (:class:`micropatterns.gl.authors.AuthorsScheme`):

* ``authors``: their filtered pattern (``Tile_n_blend_NoAniso`` + the nearest blurred
  colour-map layer, their defaults);
* ``authors_naive``: the colour of their estimated mean (colour-map layer 0);

both against **their own** ground truth: their tiling point-sampled at level 0 (the
patched point-sample mode) on a regular grid of ``d × d`` samples per texel, box-averaged
per pixel (``spp = (f·d)²``). Their hash and tiling are not ours, so each scheme is judged
against its own truth.

Colour spaces: their shader outputs sRGB-encoded values (their colour map is never
decoded). Every sample is decoded to linear RGB before the pixel average, as our reference
averages light, so the truth is a linear-RGB image and ``color_rmse_srgb`` /
``color_rmse`` mean what they mean for our rows (:func:`micropatterns.core.metrics.rmse_srgb`
of linear images). ``color_rmse_srgb_value_mean`` is also recorded: against the average of
the sRGB *values*, the quantity their sRGB-space blur approximates.

Two ratios of ours over theirs (:func:`ratios`): against the linear-light truth (what a
physically based renderer wants: a pixel's colour is the light its footprint sends, and light
adds linearly), and against their own target, ours against our linear truth over theirs
against the sRGB-value average (each scheme against what it was designed for; their
colour-space choice then costs them nothing). Each at our evaluated setting and at ours with
one probe (:func:`equal_cost_setting`: 7 fetches on a square footprint, theirs 5).

The guard (:func:`guard`): their naive and ours measure the same thing (the colour of
the mean) on the same inputs and footprints, so their sRGB errors should agree; a ratio
outside ``1 ± GUARD_TOLERANCE`` at any footprint means the harnesses differ somewhere,
or that the footprint has too few pixels for two independent tilings to agree, or, at one
texel per pixel, that the two patterns smooth their colour maps differently at the texel
scale (their layer 0 is blurred by σ = 1 texel, ours folded onto Gaussian units: camo's 0.83
at f = 1, ``docs/authors-baseline.md``).
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..core.colormap import linear_to_srgb, srgb_to_linear
from ..core.metrics import rmse, rmse_srgb
from ..errors import MicropatternsError
from ..figures.pages import Section, Table, text_table
from ..gl.authors import MAX_TILE, AuthorsScheme, fetches_per_pixel
from ..gl.authors_source import demo_dir
from ..gl.context import default_context
from ..gl.cost import filtered_cost
from ..io.images import read_image

NAME = "authors"
VARIANTS = ("authors", "authors_naive")
LABELS = {
    "authors": "the authors' demo shader (their preprocessing, their truth)",
    "authors_naive": "the authors' naive C(mean), layer 0 of their map (their truth)",
}
#: Their naive and ours must agree within this fraction at every footprint.
GUARD_TOLERANCE = 0.15


def samples_per_texel(min_footprint: int) -> int:
    """Ground-truth samples per texel side: a power of two, 2 to 16, so that the smallest
    footprint gets at least 32 × 32 samples per pixel where it can."""
    want = 32.0 / max(1, int(min_footprint))
    return int(min(16, max(2, 2 ** math.ceil(math.log2(want)))))


def _block_sum(a: np.ndarray, b: int) -> np.ndarray:
    h, w = a.shape[0] // b, a.shape[1] // b
    return a.reshape(h, b, w, b, -1).sum(axis=(1, 3))


def ground_truth(scheme: AuthorsScheme, size: int, footprints, d: int | None = None) -> dict:
    """Their point-sampled pattern averaged per pixel at every footprint.

    Returns ``{f: (linear mean, sRGB-value mean, linear mean of every other sample per
    axis)}`` of ``(n, n, 3)`` float64 arrays in GL row order, and ``"d"``, the samples per
    texel side. The third image (a (d/2)² grid) bounds the truth's own error.
    """
    fps = sorted(int(f) for f in footprints)
    d = samples_per_texel(fps[0]) if d is None else int(d)
    block = fps[0] * d
    full = size * d
    tile = min(full, max(block, (MAX_TILE // block) * block))
    nf = size // fps[0]
    sums = [np.zeros((nf, nf, 3)) for _ in range(3)]
    w = scheme.side
    for ty in range(0, full, tile):
        for tx in range(0, full, tile):
            th, tw = min(tile, full - ty), min(tile, full - tx)
            img = scheme.draw(tw, th, (tx / d / w, ty / d / w), (tw / d / w, th / d / w), "point")
            img = np.clip(img.astype(np.float64), 0.0, 1.0)
            lin = srgb_to_linear(img)
            at = (slice(ty // block, (ty + th) // block), slice(tx // block, (tx + tw) // block))
            sums[0][at] = _block_sum(lin, block)
            sums[1][at] = _block_sum(img, block)
            sums[2][at] = _block_sum(lin[::2, ::2], block // 2)
    out = {"d": d}
    for f in fps:
        m = f // fps[0]
        n = size // f
        out[f] = tuple(_block_sum(s, m).reshape(n, n, 3) / k
                       for s, k in zip(sums, ((f * d) ** 2, (f * d) ** 2, (f * d // 2) ** 2)))
    return out


def rmse_standard_error(est: np.ndarray, truth: np.ndarray) -> float:
    """Standard error of the sRGB RMSE from its pixels' spread (delta method:
    ``std(e²) / (2 · RMSE · √N)``): how much the RMSE of another equally sized draw of tiles
    could differ. Large footprints have few pixels (16 at f = 128 on 512²), so their RMSE is
    a noisy number."""
    d = linear_to_srgb(est) - linear_to_srgb(truth)
    e2 = np.sum(d * d, axis=-1).ravel()
    r = float(np.sqrt(e2.mean()))
    return float(e2.std() / (2.0 * r * np.sqrt(e2.size))) if r > 0 else 0.0


def equal_cost_setting(estimator):
    """Ours at the setting whose fetches are closest to theirs (5 per pixel): ``estimator``
    with one probe and no split, 7 fetches on a square footprint (3 moment fetches and a
    4-tap colour lookup); the rest of the setting stays (the gradient floor costs no fetch)."""
    return estimator.with_(probes=1, max_aniso=1, split=1)


def ours_rows(pattern, uv, dx, dy, reference) -> dict:
    """What a row of ``run_evaluate`` adds for the baseline: our one-probe naive (the guard's
    like for like: one mip fetch per tile, as theirs) and ours at :func:`equal_cost_setting`,
    both sRGB RMSE against our ``reference``, with that setting's cost."""
    one = pattern.naive(uv, dx, dy, probes=1, max_aniso=1, split=1)
    s = equal_cost_setting(pattern.estimator)
    eq = pattern.filtered(uv, dx, dy, s, derivatives="image")
    return {"naive_one_probe_srgb": rmse_srgb(one, reference),
            "equal_cost": {"setting": {"probes": s.probes, "max_aniso": s.max_aniso, "split": s.split,
                                       "gradient": s.gradient},
                           "color_rmse_srgb": rmse_srgb(eq, reference),
                           "cost": filtered_cost(dx, dy, pattern.field.side, pattern.field.k, s)}}


def _noise_codes(path) -> np.ndarray:
    a = read_image(path)
    return np.rint(np.clip(a[..., 0], 0.0, 1.0) * 255.0).astype(np.uint8)   # their gl.R8: the red channel


def _colormap_values(path) -> np.ndarray:
    a = read_image(path)
    if a.shape[2] < 3:                 # grey (+ alpha): R = G = B
        a = np.repeat(a[..., :1], 3, axis=2)
    return np.clip(a[..., :3], 0.0, 1.0)


class AuthorsBaseline:
    """The baseline rows of ``run_evaluate`` (its ``baseline`` hook).

    Parameters
    ----------
    noises : two paths
        The noise images (the same files as our pattern's).
    colormap : path
        The 2D colour map image.
    demo : path, optional
        The authors' demo folder (:func:`micropatterns.gl.authors_source.demo_dir`).
    """

    name = NAME
    variants = VARIANTS
    labels = LABELS

    def __init__(self, noises, colormap, *, demo=None, ctx=None):
        if len(noises) != 2:
            raise MicropatternsError(
                f"--baseline authors takes two noises and a 2D colour map (their shader is a 2D vector "
                f"field), not {len(noises)} noise(s)")
        self.demo = demo_dir(demo)
        self.noises, self.colormap = list(noises), colormap
        self.ctx = ctx
        self.scheme = None
        self.truth = None
        self.prepare_s = 0.0

    def start(self, size: int, footprints) -> None:
        """Preprocess (their textures) and render the ground truth of every footprint."""
        t0 = time.perf_counter()
        if self.scheme is None:
            codes = [_noise_codes(p) for p in self.noises]
            self.scheme = AuthorsScheme(self.ctx or default_context(), codes, _colormap_values(self.colormap),
                                        demo=self.demo)
        t1 = time.perf_counter()
        self.truth = ground_truth(self.scheme, int(size), footprints)
        self.prepare_s = t1 - t0
        self.truth_s = time.perf_counter() - t1
        self.size = int(size)

    def evaluate(self, footprint: int) -> dict:
        """The ``authors`` entry of one footprint's row of ``metrics.json``."""
        t0 = time.perf_counter()
        lin, value_mean, half = self.truth[int(footprint)]
        ims = {"authors": self.scheme.sweep(self.size, footprint, "filtered"),
               "authors_naive": self.scheme.sweep(self.size, footprint, "naive")}
        ims = {k: np.clip(v.astype(np.float64), 0.0, 1.0) for k, v in ims.items()}
        linear = {k: srgb_to_linear(v) for k, v in ims.items()}
        d = self.truth["d"]
        cost = {"probes_per_pixel": 1.0, "fetches_per_pixel": float(fetches_per_pixel(1)),
                "max_fetches_per_pixel": fetches_per_pixel(1)}
        return {
            "reference": f"their tiling point-sampled at level 0, {d}x{d} samples per texel, "
                         "averaged in linear RGB",
            "spp": int((footprint * d) ** 2),
            "color_rmse_srgb": {k: rmse_srgb(v, lin) for k, v in linear.items()},
            "color_rmse": {k: rmse(v, lin) for k, v in linear.items()},
            "color_rmse_srgb_se": {k: rmse_standard_error(v, lin) for k, v in linear.items()},
            "color_rmse_srgb_value_mean": {k: rmse(v, value_mean) for k, v in ims.items()},
            # RMSE between the truth and its own (d/2)² subgrid: above the truth's own error.
            "truth_error_bound_srgb": rmse_srgb(half, lin),
            "cost": {"authors": cost, "authors_naive": dict(cost)},
            "wall_s": time.perf_counter() - t0,
        }

    def ours(self, pattern, uv, dx, dy, reference) -> dict:
        """Our entries of a footprint's row beside theirs (:func:`ours_rows`)."""
        return ours_rows(pattern, uv, dx, dy, reference)

    def summary(self, rows) -> dict:
        """The top-level ``metrics.json`` entries: the guard, the ratios and the baseline's setting."""
        return {
            "authors_guard": guard(rows),
            "authors_ratios": ratios(rows),
            "authors_settings": {
                "demo": str(self.demo), "aniso_level": self.scheme.aniso, "nb_cm": 7,
                "samples_per_texel": int(self.truth["d"]),
                "colormap_side": int(self.scheme.layers.shape[1]),
                "colormap_wrap": "repeat" if self.scheme.colormap_texture.repeat_x else "clamp_to_edge",
                "preprocess_s": round(self.prepare_s, 3), "truth_s": round(self.truth_s, 3),
            },
        }

    def page_sections(self, metrics: dict) -> list[Section]:
        return page_sections(metrics)

    def release(self) -> None:
        if self.scheme is not None:
            self.scheme.release()
            self.scheme = None


def guard(rows, tolerance: float = GUARD_TOLERANCE) -> dict:
    """Their naive sRGB RMSE over ours, per footprint, and whether all are within
    ``1 ± tolerance``. Ours is the one-probe naive (``naive_one_probe_srgb``: one trilinear
    fetch per tile, as theirs), not the naive of the evaluated estimator: a split or automatic
    layout's mean is more accurate than either (measured: 1.16× at footprint 16 against the
    automatic one on the camouflage pair)."""
    per = []
    for r in rows:
        ours = r.get("naive_one_probe_srgb", r["color_rmse_srgb"]["naive"])
        theirs = r[NAME]["color_rmse_srgb"]["authors_naive"]
        ratio = theirs / ours if ours > 0 else float("inf")
        # Both RMSEs are over the same few pixels with independent tilings: the ratio's own
        # standard error, taking ours as noisy as theirs (same pixels, same kind of error).
        rel = r[NAME]["color_rmse_srgb_se"]["authors_naive"] / theirs if theirs > 0 else 0.0
        se = ratio * rel * np.sqrt(2.0)
        per.append({"footprint": r["footprint"], "pixels": r["pixels"], "ours_naive": ours, "authors_naive": theirs,
                    "ratio": ratio, "ratio_se": float(se), "pass": bool(abs(ratio - 1.0) <= tolerance),
                    "within_2se": bool(abs(ratio - 1.0) <= 2.0 * se)})
    return {"tolerance": tolerance, "pass": all(p["pass"] for p in per), "footprints": per}


def ratios(rows) -> list[dict]:
    """Per footprint, ours over theirs (sRGB RMSE): ``linear``, both against the linear-light
    truth; ``own_target``, ours against our linear truth over theirs against the average of the
    sRGB values, the target of their sRGB-space blur. ``ours`` is the evaluated setting,
    ``equal_cost`` ours at :func:`equal_cost_setting`; with their fetches per pixel."""
    out = []
    for r in rows:
        a = r[NAME]
        theirs = {"linear": a["color_rmse_srgb"]["authors"], "own_target": a["color_rmse_srgb_value_mean"]["authors"]}
        row = {"footprint": r["footprint"], "pixels": r["pixels"], "authors": theirs,
               "authors_fetches_per_pixel": a["cost"]["authors"]["fetches_per_pixel"]}
        for key, err, cost in (("ours", r["color_rmse_srgb"]["approx_approx"], r["cost"]),
                               ("equal_cost", r["equal_cost"]["color_rmse_srgb"], r["equal_cost"]["cost"])):
            row[key] = {"color_rmse_srgb": err, "fetches_per_pixel": cost["fetches_per_pixel"],
                        **{t: err / e if e > 0 else float("inf") for t, e in theirs.items()}}
        out.append(row)
    return out


def guard_warnings(metrics: dict) -> list[str]:
    """One warning line naming every footprint of ``metrics['authors_guard']`` that fails,
    with its pixel count (the fewer the pixels, the more two independent tilings' RMSEs differ
    by chance); no line when the guard passes."""
    g = metrics.get("authors_guard")
    if not g or g["pass"]:
        return []
    failing = [p for p in g["footprints"] if not p["pass"]]
    bad = [f"footprint {p['footprint']} ({p['pixels']} pixels: {p['ratio']:.2f}x ours, "
           f"standard error {p['ratio_se']:.2f})" for p in failing]
    # A larger region only helps where the miss is within chance: camo at f = 1 misses by 0.17
    # on 1 048 576 pixels (standard error 0.004), a real difference that more pixels keep. At one
    # texel per pixel a naive error measures how sharp the map is at its own texel scale, and the two
    # patterns smooth their maps there by design: their layer 0 is the map blurred by one texel, ours
    # the map folded onto 256 texels of Gaussian units (docs/authors-baseline.md, the guard).
    chance = all(abs(p["ratio"] - 1.0) <= 2.0 * p["ratio_se"] for p in failing)
    one = any(p["footprint"] == 1 and abs(p["ratio"] - 1.0) > 2.0 * p["ratio_se"] for p in failing)
    why = ("with few pixels the two differ by chance: a larger --size gives more" if chance else
           "more than 2 standard errors from 1: the two patterns differ there, a larger --size "
           "would not change that" + ("; at footprint 1 the naive errors also measure each scheme's own "
                                      "smoothing of its map at the texel scale (their layer 0 blurred by one "
                                      "texel, ours folded onto Gaussian units), see docs/authors-baseline.md"
                                      if one else ""))
    return [f"warning: authors guard: their naive RMSE is outside 1 +- {g['tolerance']:g} of ours at "
            f"{', '.join(bad)}; {why}"]


def baseline_table(metrics: dict) -> Table:
    """Per footprint: our one-probe naive, their naive and their filtered sRGB RMSE (each
    against its own truth), the guard ratio, their truth's samples per pixel and fetches per pixel."""
    g = {p["footprint"]: p for p in metrics.get("authors_guard", {}).get("footprints", [])}
    rows = []
    for r in metrics["rows"]:
        a = r[NAME]
        rows.append([r["footprint"], r.get("naive_one_probe_srgb", r["color_rmse_srgb"]["naive"]),
                     a["color_rmse_srgb"]["authors_naive"],
                     a["color_rmse_srgb"]["authors"], g.get(r["footprint"], {}).get("ratio", float("nan")),
                     g.get(r["footprint"], {}).get("ratio_se", float("nan")),
                     a["truth_error_bound_srgb"], a["spp"], a["cost"]["authors"]["fetches_per_pixel"]])
    return Table(["footprint", "ours naive (1 probe)", "authors_naive", "authors", "guard ratio", "ratio se", "truth bound",
                  "truth spp", "fetches/px"], rows)


def ratio_table(metrics: dict) -> Table:
    """Per footprint, ours over theirs against both truths, at our evaluated setting and at
    equal cost (one probe), with the guard's ratio and verdict beside each row."""
    g = {p["footprint"]: p for p in metrics["authors_guard"]["footprints"]}
    rows = []
    for r in metrics["authors_ratios"]:
        p, o, e = g[r["footprint"]], r["ours"], r["equal_cost"]
        rows.append([r["footprint"], r["pixels"], o["color_rmse_srgb"], r["authors"]["linear"], o["linear"],
                     r["authors"]["own_target"], o["own_target"], e["color_rmse_srgb"], e["fetches_per_pixel"],
                     e["linear"], e["own_target"], p["ratio"], "pass" if p["pass"] else "FAIL"])
    return Table(["footprint", "pixels", "ours", "authors", "x authors", "authors (sRGB-value truth)",
                  "x authors (their target)", "ours 1 probe", "its fetches/px", "x authors", "x authors (their target)",
                  "guard ratio", "guard"], rows)


def summary_text(metrics: dict) -> str:
    """The terminal lines of the baseline: its tables, what the columns are, the guard."""
    g = metrics["authors_guard"]
    verdict = "pass" if g["pass"] else "FAIL"
    return "\n".join([
        "the authors' demo shader, each scheme against its own ground truth (sRGB RMSE):",
        text_table(baseline_table(metrics)),
        "  guard ratio: authors_naive / ours naive (ratio se: its standard error from the pixels' spread); "
        "truth bound: RMSE between their truth and its "
        "(d/2)^2 subgrid (above the truth's own error)",
        "ours over theirs (sRGB RMSE):",
        text_table(ratio_table(metrics)),
        "  x authors: both against the linear-light truth (what a physically based renderer wants: light adds "
        "linearly); x authors (their target): ours against our linear truth over theirs against the average of "
        "the sRGB values, the target of their sRGB-space blur; ours 1 probe: ours at the cost closest to their "
        f"{fetches_per_pixel(1)} fetches",
        f"authors guard ({verdict}): their naive within 1 +- {g['tolerance']:g} of ours at every footprint",
        *guard_warnings(metrics),
        *([f"warning: their shader's sigma * 256 assumes a 256-texel colour map; this one is "
           f"{side} texels: their filtered rows blur it {256 / side:g}x too much or too little"]
          if (side := metrics["authors_settings"]["colormap_side"]) != 256 else [])])


def page_sections(metrics: dict) -> list[Section]:
    """The evaluate page's sections on the baseline: the guard's table, then the ratios."""
    g = metrics["authors_guard"]
    return [Section(
        "Baseline: the authors' demo shader",
        "Their micro_patterns.frag and preprocessing (mipmap_compact, gauss_blur), run in moderngl with "
        "the patches listed in docs/authors-baseline.md, on the same pixel grid; each scheme against its "
        f"own ground truth (theirs: their tiling point-sampled at level 0). Guard "
        f"({'pass' if g['pass'] else 'FAIL'}): their naive sRGB RMSE within 1 ± {g['tolerance']:g} of ours.",
        table=baseline_table(metrics)),
        Section(
        "Ours over the authors'",
        "sRGB RMSE ratios. × authors: both against the linear-light truth, what a physically based renderer "
        "wants (light adds linearly). × authors (their target): ours against our linear truth over theirs against "
        "the average of the sRGB values, the target of their sRGB-space blur. Ours 1 probe: ours at the cost "
        f"closest to their {fetches_per_pixel(1)} fetches per pixel.",
        table=ratio_table(metrics))]
