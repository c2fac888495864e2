"""gl.cost counts the filtered mode's texture fetches as the GLSL library makes them."""

from __future__ import annotations

import numpy as np
import pytest

from micropatterns.core.estimate import probe_layout
from micropatterns.core.settings import EstimatorSettings
from micropatterns.gl.cost import fetches_per_probe, filtered_cost

SIDE = 256


def _square(texels):
    return np.array([texels / SIDE, 0.0]), np.array([0.0, texels / SIDE])


@pytest.mark.parametrize("k, colour_filter, mixture, want", [
    (2, "diagonal", True, (3, 4)),        # 3 tiles' moments, a bilinear 2D table lookup (4)
    (1, "diagonal", True, (3, 2)),        # a 1D table lookup is 2 fetches
    (2, "correlated", True, (6, 12)),     # + 3 covariance fetches; the lookup per node (3)
    (1, "correlated", True, (3, 2)),      # no cross term in 1D: the diagonal filter
    (2, "diagonal", False, (3, 0)),       # collapsed: the lookup is not per probe
])
def test_fetches_per_probe(k, colour_filter, mixture, want):
    assert fetches_per_probe(k, colour_filter, mixture) == want


def test_gpu_default_on_a_square_footprint_is_one_probe():
    dx, dy = _square(16)
    c = filtered_cost(dx, dy, SIDE, 2, EstimatorSettings(probes=1, max_aniso=4))
    assert c == {"probes_per_pixel": 1.0, "fetches_per_pixel": 7.0, "max_fetches_per_pixel": 7}


def test_anisotropic_footprints_take_probes_along_the_long_edge():
    dx = np.array([[64 / SIDE, 0.0], [16 / SIDE, 0.0]])
    dy = np.array([[0.0, 8 / SIDE], [0.0, 16 / SIDE]])   # 8:1 (capped at 4 probes) and square
    c = filtered_cost(dx, dy, SIDE, 2, EstimatorSettings(probes=1, max_aniso=4))
    assert c["probes_per_pixel"] == 2.5 and c["max_fetches_per_pixel"] == 28
    collapsed = filtered_cost(dx, dy, SIDE, 2, EstimatorSettings(probes=1, max_aniso=4, mixture=False))
    assert collapsed["max_fetches_per_pixel"] == 4 * 3 + 4


def test_automatic_probes_follow_the_layout():
    dx, dy = _square(128)
    s = EstimatorSettings()
    ns, nt, _ = probe_layout(dx, dy, SIDE, s)
    c = filtered_cost(dx, dy, SIDE, 2, s)
    assert c["probes_per_pixel"] == float(ns * nt) > 1 and c["fetches_per_pixel"] == 7.0 * ns * nt
