"""The core issue's acceptance bounds, at test sizes (256² regions; wider ones for the largest
footprints so that every footprint averages over 256 pixels or more)."""

import numpy as np
import pytest

from micropatterns import Colormap, NoiseField, Pattern, load_preset
from micropatterns.experiments.evaluate import evaluate_footprint

FOOTPRINTS = (4, 8, 16, 32, 64, 128)
# sRGB RMSE of the authors' demo shader against a supersampled ground truth (camouflage).
DEMO_SRGB = {4: 0.009, 8: 0.015, 16: 0.029, 32: 0.033, 64: 0.020, 128: 0.010}


def region(f: int) -> int:
    return max(256, 16 * f)


def rows_of(pattern, probes=None):
    s = pattern.estimator.with_(probes=probes)
    return {f: evaluate_footprint(pattern, region(f), f, s).row for f in FOOTPRINTS}


@pytest.fixture(scope="module")
def camouflage(authors_dir):
    field = NoiseField.from_images([authors_dir / "noise_1024_2.png", authors_dir / "noise_1024_4.png"])
    return Pattern(field, Colormap.from_image(authors_dir / "colormap" / "cm1.png"))


@pytest.fixture(scope="module")
def camouflage_rows(camouflage):
    return rows_of(camouflage)


def check_colour_bounds(rows):
    for f, row in rows.items():
        c = row["color_rmse"]
        assert c["approx_approx"] <= 0.4 * c["naive"], (f, c)
    ratio = np.mean([r["color_rmse"]["approx_approx"] / r["color_rmse"]["exact_exact"] for r in rows.values()])
    assert ratio <= 1.5, ratio


@pytest.mark.authors
def test_camouflage_colour_error(camouflage_rows):
    check_colour_bounds(camouflage_rows)


@pytest.mark.authors
def test_camouflage_beats_the_authors_demo(camouflage_rows):
    for f, row in camouflage_rows.items():
        assert row["color_rmse_srgb"]["approx_approx"] <= 0.6 * DEMO_SRGB[f], (f, row["color_rmse_srgb"])


@pytest.mark.authors
def test_camouflage_moment_error(camouflage, camouflage_rows):
    rows = dict(camouflage_rows)
    for f in (1, 2):
        rows[f] = evaluate_footprint(camouflage, 256, f).row
    for f, row in rows.items():
        assert max(row["mean_rmse"]) <= 0.25, (f, row["mean_rmse"])
        assert max(row["std_rmse"]) <= 0.3, (f, row["std_rmse"])


@pytest.mark.parametrize("name", ["green", "rgb", "camo"])
def test_presets_colour_error(name):
    check_colour_bounds(rows_of(load_preset(name, 256)))


def test_one_probe_is_the_seeds_estimator():
    """probes=1: one Gaussian per footprint, so the mixture and the collapsed forms agree."""
    pat = load_preset("camo", 64)
    uv = np.random.default_rng(1).random((200, 2))
    dx, dy = np.array([8 / 64, 0.0]), np.array([0.0, 8 / 64])
    a = pat.filtered(uv, dx, dy, probes=1)
    b = pat.filtered(uv, dx, dy, probes=1, mixture=False)
    mean, cov = pat.field.moments(uv, dx, dy, probes=1)
    np.testing.assert_allclose(a, b, atol=1e-6)
    np.testing.assert_allclose(a, pat.colour_of_moments(mean, cov), atol=1e-6)


def test_more_probes_cost_less_error():
    """The calibration's claim, checked: sub-probes remove most of the one-probe error."""
    pat = load_preset("camo", 256)
    e = {k: evaluate_footprint(pat, 256, 16, pat.estimator.with_(probes=k)).row["color_rmse"]["approx_approx"]
         for k in (1, 2, 4)}
    assert e[2] < 0.8 * e[1] and e[4] < e[2], e
