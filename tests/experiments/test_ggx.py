"""The GGX mapping of filtered slopes against the supersampled unfiltered normals (CPU shading
path, grazing camera, two shiny presets): the anisotropic lobe beats the mean normal alone, the
isotropic fold lies between, and both keep most of the far half's highlight energy that the mean
normal loses (docs/shading.md, "GGX for engines", has the full-size numbers)."""

from __future__ import annotations

import numpy as np
import pytest

from micropatterns.errors import MicropatternsError
from micropatterns.experiments.ggx import ggx_error
from micropatterns.presets import load_preset
from micropatterns.shading import ggx


@pytest.mark.parametrize("preset", ["shiny-stone", "shiny-bark"])
def test_ggx_mapping_error(preset):
    r = ggx_error(load_preset(preset, 128), size=48, spp=64, base_roughness=0.3)
    rmse, energy = r["rmse"], r["far_energy"]
    assert rmse["anisotropic"] <= 0.6 * rmse["mean"], rmse
    assert rmse["anisotropic"] <= rmse["isotropic"] <= 0.8 * rmse["mean"], rmse
    assert energy["mean"] < 0.8, energy                      # the flat mirror of a plain normal MIP
    assert abs(1 - energy["anisotropic"]) < 0.5 * abs(1 - energy["mean"]), energy
    assert abs(1 - energy["isotropic"]) < 0.5 * abs(1 - energy["mean"]), energy


def test_mapping_values():
    """No slope spread: the base roughness (α0 = r0², its own axes); a spread along one axis
    widens that axis only, by α² = α0² + 2σ²; a correlated one turns the axis to 45°."""
    r0 = 0.4
    a0 = r0 * r0
    np.testing.assert_allclose(ggx.ggx_anisotropic(np.zeros(3), r0)[:2], [a0, a0])
    np.testing.assert_allclose(ggx.ggx_isotropic(np.zeros(3), r0), a0)
    an = ggx.ggx_anisotropic(np.array([0.01, 0.0, 0.0]), r0)
    np.testing.assert_allclose(an, [np.sqrt(a0 ** 2 + 0.02), a0, 1.0, 0.0])
    an = ggx.ggx_anisotropic(np.array([0.01, 0.01, 0.0099]), r0)
    np.testing.assert_allclose(np.abs(an[2:]), [np.sqrt(0.5)] * 2, rtol=1e-6)
    # Eigenvalues 0.0199 and 0.0001 of the covariance, each plus the base's α0²/2.
    np.testing.assert_allclose(an[:2], np.sqrt(a0 ** 2 + 2 * np.array([0.0199, 0.0001])), rtol=1e-9)
    # three.js: alphaT = mix(roughness², 1, anisotropy²) gives αt back, roughness² = αb.
    rough, strength, rot = ggx.three_anisotropy(an)
    np.testing.assert_allclose(rough ** 2 + (1 - rough ** 2) * strength ** 2, an[0], rtol=1e-9)
    np.testing.assert_allclose(rough ** 2, an[1], rtol=1e-9)
    np.testing.assert_allclose(rot, np.pi / 4, rtol=1e-6)
    # A covariance past Cauchy–Schwarz (rounding of estimates) is clipped, never NaN.
    assert np.all(np.isfinite(ggx.ggx_anisotropic(np.array([1e-4, 1e-4, 5e-4]), r0)))


def test_a_pattern_without_slopes_is_refused():
    with pytest.raises(MicropatternsError, match="reads a slope pair"):
        ggx_error(load_preset("camo", 32), size=8, spp=4)
