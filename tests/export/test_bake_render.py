"""Rendering from a bake: bake -> load -> render equals rendering the pattern directly
(GPU backend), through the API and through ``micropatterns render --bake DIR``."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from micropatterns.cli import app as cli
from micropatterns.core.metrics import psnr, psnr_srgb8
from micropatterns.core.settings import EstimatorSettings
from micropatterns.errors import MicropatternsError
from micropatterns.export.bake import write_bake
from micropatterns.export.encodings import FULL
from micropatterns.export.load import BakedPattern, load_baked_pattern
from micropatterns.presets import load_preset
from micropatterns.render.dispatch import render
from micropatterns.scene import make_view


@pytest.mark.parametrize("preset", ["camo", "green"])
@pytest.mark.parametrize("dtype", ["float32", "float16"])
def test_round_trip_render(tmp_path, preset, dtype):
    pattern = load_preset(preset, 64)
    baked = load_baked_pattern(write_bake(pattern, tmp_path / "b", dtype=dtype, settings=FULL).path)
    assert isinstance(baked, BakedPattern)
    for camera in ("oblique", "grazing"):
        view = make_view(camera, 64, 48, side=64)
        for mode in ("unfiltered", "filtered", "reference"):
            kw = dict(probes=2, spp=16)
            direct = render(pattern, view, mode, **kw)
            again = render(baked, view, mode, **kw)
            psnr = psnr_srgb8(direct, again)
            assert psnr >= 50.0, (preset, dtype, camera, mode, psnr)
            if dtype == "float32":    # the same texels and uniforms: the same image
                np.testing.assert_array_equal(direct, again)


def test_round_trip_keeps_the_colour_filter(tmp_path):
    pattern = load_preset("camo", 32, estimator=EstimatorSettings(colour_filter="correlated"))
    baked = load_baked_pattern(write_bake(pattern, tmp_path / "b", dtype="float32", settings=FULL).path)
    assert baked.colour_filter == "correlated"
    view = make_view("oblique", 48, 32, side=32)
    np.testing.assert_array_equal(render(pattern, view, "filtered", probes=2),
                                  render(baked, view, "filtered", probes=2))


def test_a_bake_has_no_cpu_path(tmp_path):
    baked = load_baked_pattern(write_bake(load_preset("green", 16), tmp_path / "b").path)
    view = make_view("top", 8, 8, side=16)
    with pytest.raises(MicropatternsError, match="GPU backend only"):
        render(baked, view, "filtered", backend="cpu")


def _png(path):
    return np.asarray(Image.open(path).convert("RGB"), dtype=np.float64)


def test_render_cli_from_a_bake(tmp_path, capsys):
    bake_dir = tmp_path / "bake"
    assert cli.main(["bake", "--preset", "camo", "--preset-size", "64", "-o", str(bake_dir)]) == 0
    common = ["--camera", "grazing", "--size", "48x32"]
    assert cli.main(["render", "--bake", str(bake_dir), *common, "-o", str(tmp_path / "baked.png")]) == 0
    assert cli.main(["render", "--preset", "camo", "--preset-size", "64", *common,
                     "-o", str(tmp_path / "direct.png")]) == 0
    assert psnr(_png(tmp_path / "baked.png"), _png(tmp_path / "direct.png")) >= 50.0
    capsys.readouterr()
    bad = [
        (["--preset", "camo"], "drop --preset"),
        (["--backend", "cpu"], "GPU backend only"),
        (["--moments", "raw"], "centred moments"),
    ]
    for extra, words in bad:
        assert cli.main(["render", "--bake", str(bake_dir), *extra, "-o", str(tmp_path / "x.png")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("micropatterns: error: ") and words in err[0], err
    assert cli.main(["render", "--bake", str(tmp_path / "nope"), "-o", str(tmp_path / "x.png")]) == 2
    assert "is not a directory" in capsys.readouterr().err
    assert not (tmp_path / "x.png").exists()
