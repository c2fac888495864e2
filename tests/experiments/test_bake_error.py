"""micropatterns.experiments.bake_error: a bake's encodings against today's float16 bake."""

from __future__ import annotations

import numpy as np

from micropatterns.experiments.bake_error import BASELINE, bake_error, variant_pattern
from micropatterns.export.encodings import DEFAULT, WEB
from micropatterns.presets import load_preset


def test_bake_error_compares_with_the_float16_bake():
    pattern = load_preset("camo", 32)
    r = bake_error(pattern, {"same": BASELINE, "web": WEB}, size=16, footprints=(1, 4, 16),
                   cameras=("oblique",), width=32, spp=16, reference_spp=16)
    assert [row["footprint"] for row in r["footprints"]] == [1, 4, 16] and r["cameras"][0]["camera"] == "oblique"
    for row in r["footprints"] + r["cameras"]:
        assert set(row["rmse"]) == {"float16", "same", "web"} and all(np.isfinite(list(row["rmse"].values())))
        assert row["delta_pct"]["float16"] == row["delta_pct"]["same"] == 0.0   # the same data, the same error
    # Rounding the moments to 6 mantissa bits changes the moments the filter reads.
    assert any(row["rmse"]["web"] != row["rmse"]["float16"] for row in r["footprints"])


def test_variant_pattern_holds_the_stored_data():
    pattern = load_preset("camo", 16)
    p, baked = variant_pattern(pattern, DEFAULT)
    assert p.table.atlas.shape[:2] == tuple(baked.table.atlas.shape[:2]) != pattern.table.atlas.shape[:2]
    np.testing.assert_array_equal(p.table.atlas, baked.table.atlas)
    level = p.field.pyramid.chain.level(1)
    np.testing.assert_array_equal(level[..., :4], baked.field.pyramid.chain.level(1)[..., :4])
    assert pattern.field.pyramid.chain.data is not p.field.pyramid.chain.data   # the pattern is untouched
    np.testing.assert_array_equal(level[..., :4], pattern.field.pyramid.chain.level(1)[..., :4].astype(np.float16))
