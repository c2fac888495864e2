"""The slope pair options (--slopes, --height, --relief) and the shiny presets on the command
line: render --shading specular shades the pair; bad mixes are one line, exit 2."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from micropatterns.cli import app as cli
from micropatterns.presets import load_preset
from micropatterns.scene import make_view
from micropatterns.shading.cpu import display, render_shading_cpu
from micropatterns.shading.lean import Lighting


def _png(path, seed, side=32):
    rng = np.random.default_rng(seed)
    Image.fromarray(rng.integers(0, 256, (side, side), dtype=np.uint8)).save(path)
    return str(path)


@pytest.fixture
def files(tmp_path):
    y, x = (np.mgrid[0:8, 0:8] * 32).astype(np.uint8)
    cmap = tmp_path / "map.png"
    Image.fromarray(np.stack([x, y, 255 - x], -1)).save(cmap)
    return {"a": _png(tmp_path / "a.png", 1), "b": _png(tmp_path / "b.png", 2), "map": str(cmap),
            "small": _png(tmp_path / "small.png", 3, 16)}


def render(tmp_path, *args):
    out = tmp_path / "out.png"
    return cli.main(["render", "--backend", "cpu", "--size", "24x24", "--camera", "grazing", *args,
                     "-o", str(out)]), out


def _err(capsys, rc, out, *needles):
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("micropatterns: error: "), err
    for n in needles:
        assert n in lines[0], (n, lines[0])
    assert not out.exists()


def test_shiny_preset_shades_its_slope_pair(tmp_path):
    rc, out = render(tmp_path, "--preset", "shiny-stone", "--preset-size", "64", "--shading", "specular",
                     "--filter", "lean")
    assert rc == 0
    shiny = np.asarray(Image.open(out))
    # The slope pair's own radiance, in slope units (amplitude 1), the colour not drawn.
    pair = load_preset("shiny-stone", 64, 0).slopes
    want = display(render_shading_cpu(pair.field, make_view("grazing", 24, 24), "lean", Lighting(amplitude=1.0)))
    assert np.array_equal(shiny[..., :3], want)
    rc, out2 = render(tmp_path, "--preset", "camo", "--preset-size", "64", "--shading", "specular",
                      "--filter", "lean")
    assert rc == 0
    assert not np.array_equal(shiny, np.asarray(Image.open(out2)))   # the colour noises as slopes differ


def test_slopes_and_height_from_files(tmp_path, files):
    common = ["--noise", files["a"], "--noise", files["b"], "--colormap", files["map"], "--shading", "specular",
              "--filter", "lean"]
    rc, out = render(tmp_path, *common, "--height", files["a"], "--relief", "20")
    assert rc == 0
    h = np.asarray(Image.open(out)).copy()
    rc, out = render(tmp_path, *common, "--slopes", f"{files['a']},{files['b']}")
    assert rc == 0
    assert not np.array_equal(h, np.asarray(Image.open(out)))


@pytest.mark.parametrize("extra,needles", [
    (["--slopes", "X,Y", "--height", "H"], ["--slopes SX,SY or --height FILE, not both"]),
    (["--relief", "2"], ["--relief scales a slope pair"]),
    (["--slopes", "only_one.png"], ["not two comma-separated files"]),
    (["--relief", "-1", "--height", "H"], ["must be a positive"]),
    (["--height", "{small}"], ["colour noises' size"]),
    (["--height", "missing.png"], ["missing.png"]),
])
def test_bad_slope_options(tmp_path, capsys, files, extra, needles):
    extra = [e.format(**files) for e in extra]
    rc, out = render(tmp_path, "--noise", files["a"], "--noise", files["b"], "--colormap", files["map"], *extra)
    _err(capsys, rc, out, *needles)


def test_slope_pair_needs_a_pattern(tmp_path, capsys, files):
    rc, out = render(tmp_path, "--noise", files["a"], "--noise", files["b"], "--shading", "specular",
                     "--height", files["a"])
    _err(capsys, rc, out, "add its --colormap")
    rc, out = render(tmp_path, "--design", "any.json", "--height", files["a"])
    _err(capsys, rc, out, "--design takes no slope pair")
    rc, out = render(tmp_path, "--bake", str(tmp_path), "--height", files["a"])
    _err(capsys, rc, out, "--bake holds its own pattern: drop --height")
    out = tmp_path / "never"
    _err(capsys, cli.main(["view", "--height", files["a"]]), out, "unrecognized arguments: --height")
