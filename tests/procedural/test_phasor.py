"""Phasor patterns on both routes (micropatterns.phasor): the issue's error bounds at small
sizes, the authors' phasor inputs against their demo's errors, user profiles, the CLI."""

from __future__ import annotations

import json

import numpy as np
import pytest

from micropatterns.cli.app import main
from micropatterns.core.colormap import phasor_map, srgb_to_linear
from micropatterns.core.metrics import delta_e
from micropatterns.errors import MicropatternsError
from micropatterns.experiments.evaluate import evaluate_footprint
from micropatterns.presets import phasor_pattern
from micropatterns.procedural.phasor import probe_rule, profile_average

#: The authors' demo against a supersampled truth on noise_sin_1 / noise_cos_1 through
#: colormap_phasor_sin, sRGB RMSE per footprint (issue 5).
DEMO_RMSE = {4: 0.028, 8: 0.065, 16: 0.139, 32: 0.073, 64: 0.023, 128: 0.013}


def _row(pattern, size, fp, procedural):
    # 16 × 16 strata resolve the 32-texel wavelength at every footprint tested here.
    s = pattern.estimator if procedural else pattern.estimator.with_(probes=probe_rule()(fp))
    return evaluate_footprint(pattern, size, fp, s, spp=256)


@pytest.mark.parametrize("route", ["procedural", "example"])
@pytest.mark.parametrize("profile", ["sine", "square"])
def test_filtered_beats_naive_by_half_and_reaches_the_average(profile, route):
    """approx_approx ≤ ½ naive at footprints 8–64 (128² region), and at footprint 128 the
    filtered colour is within ΔE 3 of the profile's average colour (256² region)."""
    procedural = route == "procedural"
    pattern, _, _ = phasor_pattern(profile, route, size=1024 if procedural else 256)
    for fp in (8, 16, 32, 64):
        c = _row(pattern, 128, fp, procedural).row["color_rmse_srgb"]
        assert c["approx_approx"] <= 0.5 * c["naive"], (fp, c)
    res = _row(pattern, 256, 128, procedural)
    avg = profile_average(pattern.field_cmap)
    de = delta_e(res.images["approx_approx"], np.broadcast_to(avg, res.images["approx_approx"].shape))
    assert de.max() < 3.0, de
    if not procedural:
        # The example route's naive C(μ̂) lands on one colour of the map, far from the average.
        de_naive = delta_e(res.images["naive"], np.broadcast_to(avg, res.images["naive"].shape))
        assert de_naive.mean() > 3.0


def test_authors_phasor_pair_beats_half_the_demo(authors_dir):
    """The example route on the authors' sine/cosine pair: ≤ ½ of their demo's sRGB RMSE at
    footprints 4–64 (a 256² region of the 1024² inputs; the full run is in docs/phasor.md)."""
    a = authors_dir
    pattern, _, _ = phasor_pattern("sine", "example", noises=[a / "noise_sin_1.png", a / "noise_cos_1.png"],
                                   colormap=a / "colormap" / "colormap_phasor_sin.png")
    for fp in (4, 8, 16, 32, 64):
        c = _row(pattern, 256, fp, False).row["color_rmse_srgb"]
        assert c["approx_approx"] <= 0.5 * DEMO_RMSE[fp], (fp, c["approx_approx"])


def test_user_profiles_function_and_rows():
    ref = phasor_map("sine")
    fn = phasor_map(lambda p: 0.5 + 0.5 * np.sin(2 * np.pi * p))
    assert np.allclose(fn.texels, ref.texels)
    n = 2048
    row = 0.5 + 0.5 * np.sin(2 * np.pi * (np.arange(n) + 0.5) / n)
    assert np.allclose(phasor_map(row).texels, ref.texels, atol=1e-5)
    # A colour row: each phase gets the row's own colour.
    rgb = np.zeros((4, 3))
    rgb[:, 0] = [0.0, 1.0, 0.0, 1.0]
    m = phasor_map(rgb)
    x = m.lookup(np.array([[0.5 + 0.3 * np.cos(0.125 * 2 * np.pi), 0.5 + 0.3 * np.sin(0.125 * 2 * np.pi)]]))
    assert np.allclose(x, 0.0, atol=0.01)   # bilinear between texels of nearby phases
    x = m.lookup(np.array([[0.5 + 0.3 * np.cos(0.375 * 2 * np.pi), 0.5 + 0.3 * np.sin(0.375 * 2 * np.pi)]]))
    assert np.allclose(x[0], srgb_to_linear(np.array([1.0, 0.0, 0.0])), atol=0.01)
    for bad in (np.zeros((3, 2)), np.array([np.nan, 1.0]), lambda p: p[:1]):
        with pytest.raises(MicropatternsError):
            phasor_map(bad)


def test_profile_average_of_sine_is_the_midpoint():
    from micropatterns.core.colormap import parse_colour

    a, b = parse_colour("#10131a"), parse_colour("#e8dcc0")
    assert np.allclose(profile_average(phasor_map("sine")), 0.5 * (a + b), atol=2e-3)


def test_cli_evaluate_phasor_both_routes(tmp_path, capsys):
    for route in ("procedural", "example"):
        out = tmp_path / route
        rc = main(["evaluate", "--phasor", "square", "--route", route, "--size", "64", "--footprints", "16,64",
                   "--preset-size", "256", "--out", str(out)])
        assert rc == 0
        m = json.loads((out / "metrics.json").read_text())
        assert [r["footprint"] for r in m["rows"]] == [16, 64]
        assert set(m["rows"][0]["color_rmse_srgb"]) >= {"naive", "exact_exact", "approx_exact", "exact_approx",
                                                         "approx_approx"}
        assert (out / "fig_profiles.png").is_file() and "fig_profiles.png" in (out / "index.html").read_text()
        if route == "example":
            assert m["settings"]["probes"].startswith("phasor rule") and m["rows"][0]["probes"] == 16
    # A user profile as an image row: its colours along the phase.
    from micropatterns.io.png import write_png

    x = (np.arange(32) + 0.5) / 32
    write_png(tmp_path / "ramp.png", np.stack([x, x * x, 1 - x], -1)[None])
    out = tmp_path / "row"
    assert main(["evaluate", "--phasor", str(tmp_path / "ramp.png"), "--size", "64", "--footprints", "64",
                 "--preset-size", "256", "--out", str(out)]) == 0
    assert json.loads((out / "metrics.json").read_text())["colormap"] == "phasor-ramp"


def test_cli_render_procedural_and_errors(tmp_path, capsys):
    out = tmp_path / "p.png"
    assert main(["render", "--preset", "phasor-sine", "--route", "procedural", "--size", "32x32",
                 "--preset-size", "256", "-o", str(out)]) == 0
    assert out.is_file()
    capsys.readouterr()
    for argv in (["evaluate", "--phasor", "nope", "--out", str(tmp_path / "x")],
                 ["evaluate", "--preset", "camo", "--route", "procedural", "--out", str(tmp_path / "y")],
                 ["render", "--preset", "phasor-sine", "--route", "procedural", "--compare", "--size", "8x8",
                  "-o", str(tmp_path / "z.png")]):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("micropatterns: error:"), err
    assert not (tmp_path / "x").exists() and not (tmp_path / "z.png").exists()


def test_bench_phasor_quick_reports_every_mode(capsys):
    """``bench --backend gpu --phasor --quick``: every mode on both cameras, ratios to the
    same route's unfiltered frame, from one run (numbers not asserted: wall-clock)."""
    from micropatterns.bench.phasor import CAMERAS, run_phasor_bench

    res = run_phasor_bench(quick=True, progress=None)
    rows = res["frames"]
    assert sorted((r["camera"], r["route"], r["filter"], str(r["colour_filter"]), str(r["mixture"])) for r in rows) == \
        sorted((c, route, f, str(cf), str(x)) for c in CAMERAS for route, f, cf, x in (
            ("procedural", "unfiltered", None, None), ("procedural", "naive", None, None),
            ("procedural", "filtered", "diagonal", True), ("procedural", "filtered", "correlated", True),
            ("procedural", "filtered", "diagonal", False), ("example", "unfiltered", None, None),
            ("example", "filtered", "diagonal", True)))
    for r in rows:
        assert r["ms"] > 0 and r["frames"] == 2 * res["rounds"]
        if r["filter"] == "unfiltered":
            assert r["ratio_to_unfiltered"] == 1.0
    assert main(["bench", "--phasor", "--quick"]) == 2     # the CPU backend has no phasor bench
    assert "--backend gpu" in capsys.readouterr().err
