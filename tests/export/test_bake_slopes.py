"""A bake of a pattern with a slope pair: its moment and covariance pyramids in every encoding,
the manifest's slopes block, load's checks, and nothing added to a bake without one."""

from __future__ import annotations

import json

import numpy as np
import pytest

from micropatterns.core.settings import REALTIME
from micropatterns.errors import MicropatternsError
from micropatterns.export.bake import write_bake
from micropatterns.export.encodings import DEFAULT, decode_texels, decompress, TEXELS
from micropatterns.export.ktx2 import read_ktx2
from micropatterns.export.load import load_baked_pattern
from micropatterns.presets import load_preset


@pytest.fixture(scope="module")
def shiny():
    return load_preset("shiny-stone", 32, estimator=REALTIME)


@pytest.mark.parametrize("dtype,compress", [("float16", True), ("float32", False)])
def test_slope_pyramids_in_every_encoding(tmp_path, shiny, dtype, compress):
    settings = DEFAULT.with_(compress=compress, formats=("bin", "ktx2")).with_dtype(dtype)
    bake = write_bake(shiny, tmp_path / "b", settings=settings)
    m = json.loads((bake.path / "manifest.json").read_text())
    assert m["slopes"]["source"] == "height" and m["slopes"]["relief"] == 16.0
    np.testing.assert_allclose(m["slopes"]["mean"], shiny.slopes.mean, atol=1e-12)
    chain = shiny.slopes.field.pyramid.chain
    tol = 2e-3 if dtype == "float16" else 0.0
    for tex, cut, c in (("slope_moments", slice(0, 4), 4), ("slope_covariance", slice(4, 5), 1)):
        assert m["layout"][tex]["texture"] == f"{tex}.ktx2"
        ktx = read_ktx2((bake.path / f"{tex}.ktx2").read_bytes())
        assert len(ktx["levels"]) == chain.levels
        for lv in range(chain.levels):
            want = np.asarray(chain.level(lv), np.float32)[..., cut]
            entry = m["files"][f"{tex}_l{lv}"]
            assert entry["shape"] == list(want.shape) and entry["dtype"] == dtype
            raw = decompress((bake.path / entry["bin"]).read_bytes(), entry["compression"], TEXELS[dtype], c)
            got = decode_texels(raw, dtype, want.shape)
            np.testing.assert_allclose(got, want, rtol=tol, atol=tol * np.abs(want).max())
            assert np.array_equal(decode_texels(ktx["levels"][lv], dtype, want.shape), got)
    # The colour's own files are those of the same pattern without the pair.
    plain = load_preset("shiny-stone", 32, estimator=REALTIME)
    plain.set_slopes(None)
    other = write_bake(plain, tmp_path / "p", settings=settings)
    for rel in other.files:
        if rel != "manifest.json" and not rel.endswith(".glsl"):
            assert (other.path / rel).read_bytes() == (bake.path / rel).read_bytes(), rel
    assert not [f for f in other.files if "slope" in f]
    assert "slopes" not in json.loads((other.path / "manifest.json").read_text())


def test_load_checks_the_slope_files(tmp_path, shiny):
    bake = write_bake(shiny, tmp_path / "b")
    assert load_baked_pattern(bake.path) is not None
    mpath = bake.path / "manifest.json"
    m = json.loads(mpath.read_text())
    del m["files"]["slope_covariance_l2"]
    mpath.write_text(json.dumps(m))
    with pytest.raises(MicropatternsError, match="lacks slope_covariance_l2"):
        load_baked_pattern(bake.path)
