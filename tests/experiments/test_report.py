"""The experiments' plot, tables and pages: the variants' words in each, and every curve
visible when curves coincide."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np

from micropatterns.experiments import (
    evaluate as experiments_evaluate,
    plot as experiments_plot,
    tables as experiments_tables,
)
from micropatterns.experiments.evaluate import (
    VARIANT_LABELS,
    VARIANT_LEGEND,
    VARIANTS,
    evaluate_page,
    figure_captions,
)

SVG = "{http://www.w3.org/2000/svg}"
S_VARIANTS = ("exact_exact", "approx_exact", "exact_approx", "approx_approx")


def _rows(same: bool = True):
    """metrics.json-like rows; the four S variants equal (the case where one hid another)."""
    rows = []
    for i, f in enumerate((1, 2, 4, 8, 16)):
        errs = {"unfiltered": 0.2, "naive": 0.1}
        errs.update({v: 0.02 + (0 if same else 0.001 * j) for j, v in enumerate(S_VARIANTS)})
        rows.append({"footprint": f, "pixels": 64 // f, "spp": 16, "color_rmse_srgb": errs,
                     "color_rmse": errs, "color_delta_e": errs, "mean_rmse": [0.1], "std_rmse": [0.1],
                     "var_rmse": [0.1]})
    return rows


def test_every_variant_has_words():
    assert set(VARIANT_LABELS) == set(VARIANTS)
    assert len(set(VARIANT_LABELS.values())) == len(VARIANTS)
    # X_Y: X names the mean, Y the variance (evaluate_footprint's S(ref.mean, cov) etc.).
    for v in S_VARIANTS:
        mean, var = v.split("_")
        words = VARIANT_LABELS[v]
        assert ("exact mean" in words) == (mean == "exact"), v
        assert ("exact variance" in words) == (var == "exact"), v
    assert VARIANT_LABELS["approx_approx"].startswith("ours")
    assert "mean_variance" in VARIANT_LEGEND and "\n" not in VARIANT_LEGEND
    # The legend says why exact_exact can lose to ours, the page's first question.
    assert "exact_exact can lose to ours (approx_approx)" in VARIANT_LEGEND
    assert "one Gaussian" in VARIANT_LEGEND and "probes" in VARIANT_LEGEND


def test_plot_legend_and_tables_carry_the_words():
    svg = experiments_plot.svg_error_plot(_rows(), VARIANTS, labels=VARIANT_LABELS)
    texts = [t.text for t in ET.fromstring(svg).iter(f"{SVG}text")]
    for v in VARIANTS:
        assert f"{v}: {VARIANT_LABELS[v]}" in texts, v
    table = experiments_tables.metrics_table(_rows(), VARIANTS, labels=VARIANT_LABELS)
    assert table.header[3:] == [f"{v}: {VARIANT_LABELS[v]}" for v in VARIANTS]
    # Without words (other callers, e.g. the shading modes) the names alone.
    assert experiments_tables.metrics_table(_rows(), VARIANTS).header[3:] == list(VARIANTS)


def test_evaluate_page_explains_the_curves():
    metrics = {"rows": _rows(), "channels": 2, "inputs": ["a", "b"], "colormap": "m", "size": 16,
               "settings": {"probes": 0}}
    page = evaluate_page(metrics)
    import html

    assert html.escape(VARIANT_LEGEND) in page
    for v in VARIANTS:
        assert html.escape(f"{v}: {VARIANT_LABELS[v]}") in page, v
    captions = figure_captions()
    for v in S_VARIANTS:
        assert VARIANT_LABELS[v] in captions[f"fig0{4 + S_VARIANTS.index(v)}_{v}.png"], v


def test_summary_table_names_its_columns():
    text = experiments_evaluate.summary_table(_rows())
    assert text.splitlines()[0].split() == ["footprint", "naive", "approx_approx", "exact_exact", "naive/approx", "fetches/px"]
    for v in ("naive", "approx_approx", "exact_exact"):
        assert f"{v}: {VARIANT_LABELS[v]}" in text


def test_curve_styles_differ_and_draw_widest_first():
    root = ET.fromstring(experiments_plot.svg_error_plot(_rows(), VARIANTS))
    lines = root.findall(f"{SVG}polyline")
    assert sorted(ln.get("data-variant") for ln in lines) == sorted(VARIANTS)
    styles = [(ln.get("stroke"), ln.get("stroke-width"), ln.get("stroke-dasharray")) for ln in lines]
    assert len(set(styles)) == len(VARIANTS)
    widths = [float(ln.get("stroke-width")) for ln in lines]
    assert widths == sorted(widths, reverse=True)
    s_widths = [float(ln.get("stroke-width")) for ln in lines if ln.get("data-variant") in S_VARIANTS]
    assert len(set(s_widths)) == len(S_VARIANTS)   # coinciding S curves nest, none covers another
    # exact_exact, once hidden under the others, is drawn over the widest curve with markers
    # of a shape no other curve has.
    order = [ln.get("data-variant") for ln in lines]
    assert order.index("exact_exact") > order.index("approx_approx")
    colour = {ln.get("data-variant"): ln.get("stroke") for ln in lines}
    squares = {r.get("fill") for r in root.findall(f"{SVG}rect") if r.get("fill") in colour.values()}
    assert squares == {colour["exact_exact"]}, squares


def _near(img: np.ndarray, hex_colour: str, tol: float = 40.0) -> int:
    rgb = np.array([int(hex_colour[i:i + 2], 16) for i in (1, 3, 5)], np.float64)
    return int((np.linalg.norm(img.astype(np.float64) - rgb, axis=-1) < tol).sum())


def test_coinciding_curves_all_show_in_chromium(browser):
    """The four S curves at the same values, drawn by Chromium: each one's colour shows in
    the plot area (the legend below it is cut off)."""
    import io

    from PIL import Image

    width, height = 720, 420
    svg = experiments_plot.svg_error_plot(_rows(same=True), VARIANTS, width=width, height=height, labels=VARIANT_LABELS)
    page = browser.new_page(viewport={"width": width, "height": height + 200}, device_scale_factor=2)
    try:
        page.set_content(f"<body style='margin:0'>{svg}</body>")
        shot = page.screenshot(clip={"x": 0, "y": 0, "width": width, "height": height - 50})
    finally:
        page.close()
    img = np.asarray(Image.open(io.BytesIO(shot)).convert("RGB"))
    colours = {ln.get("data-variant"): ln.get("stroke") for ln in ET.fromstring(svg).iter(f"{SVG}polyline")}
    counts = {v: _near(img, colours[v]) for v in S_VARIANTS}
    assert all(n > 200 for n in counts.values()), counts
