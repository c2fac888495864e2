"""Designs (micropatterns.design): the document is validated as strictly as a palette (one
line per problem, size and depth limits, no duplicate or unknown keys), its canonical form
is stable, the noises follow their parameters (scale, orientation, correlation), the maps
their keys, the k-means import is deterministic, and ``bake/render/evaluate --design`` read it
(``bake`` byte for byte the same twice)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from micropatterns.cli import main
from micropatterns.core.colormap import parse_colour
from micropatterns.design.build import design_colormap, design_examples, design_pattern, keys_texels
from micropatterns.design.palette import kmeans, palette_keys, palette_stops
from micropatterns.design.spec import FORMAT, MAX_DEPTH, MAX_DESIGN_BYTES, load_design, parse_design
from micropatterns.errors import MicropatternsError


def doc(**over) -> dict:
    d = {"format": FORMAT, "version": 1, "size": 64, "seed": 5,
         "noise": {"generator": "spectral", "correlation": 0.0,
                   "noise1": {"scale": 8, "anisotropy": 0}, "noise2": {"scale": 4}},
         "colormap": {"keys": [["#000000", "#ff0000"], ["#00ff00", "#ffffff"]], "resolution": 32}}
    d.update(over)
    return d


def text(d) -> str:
    return json.dumps(d)


# ------------------------------------------------------------------------------ validation

def test_canonical_form_fills_defaults_and_is_stable():
    a = parse_design(text(doc()))
    b = parse_design(a.canonical())
    assert a == b and a.canonical() == b.canonical() and a.digest() == b.digest()
    n1 = a.to_dict()["noise"]["noise1"]
    assert n1 == {"spectrum": "band", "scale": 8.0, "bandwidth": 0.4, "anisotropy": 0.0, "orientation": 0.0, "beta": 2.0}
    assert a.to_dict()["colormap"]["paint"] == []
    # A colour triple is the same key as its #rrggbb.
    c = parse_design(text(doc(colormap={"keys": [[[0, 0, 0], "#FF0000"], ["#00ff00", [1, 1, 1]]], "resolution": 32})))
    assert c.canonical() == a.canonical()


@pytest.mark.parametrize("edit, words", [
    (lambda d: d.update(format="palette"), "format"),
    (lambda d: d.update(version=2), "version 1"),
    (lambda d: d.update(size=100), "size"),
    (lambda d: d.update(seed=-1), "seed"),
    (lambda d: d.update(seed=True), "seed"),
    (lambda d: d.update(extra=1), 'unknown key "extra"'),
    (lambda d: d["noise"]["noise1"].update(scale=1), "noise.noise1.scale"),
    (lambda d: d["noise"]["noise1"].update(scale=33), "from 2 to 32"),
    (lambda d: d["noise"]["noise1"].update(scale="8"), "is not a number"),
    (lambda d: d["noise"]["noise1"].update(orientation=400), "orientation"),
    (lambda d: d["noise"]["noise1"].update(spectrum="pink"), "spectrum"),
    (lambda d: d["noise"].update(correlation=1.0), "correlation"),
    (lambda d: d["noise"].update(generator="worley"), "generator"),
    (lambda d: d["noise"].update(gabor={}), "gabor"),
    (lambda d: d["colormap"].update(stops=[[0, "#000000"]]), "exactly one"),
    (lambda d: d["colormap"].update(keys=[["#000000"]]), "grid"),
    (lambda d: d["colormap"].update(keys=[["#000000", "#00000"], ["#000000", "#000000"]]), "#rrggbb"),
    (lambda d: d["colormap"].update(paint=[[0.5, 0.5, 0.1]]), "paint[0]"),
    (lambda d: d["colormap"].update(paint=[[0.5, 2, 0.1, "#000000"]]), "paint[0].y"),
    (lambda d: d["colormap"].update(resolution=8), "resolution"),
    (lambda d: d.update(colormap={"stops": [[0, "#000000"], [1, "#ffffff"]]}), "1D map takes 1 noise"),
    (lambda d: d.update(colormap={"stops": [[0.5, "#000000"], [0.2, "#ffffff"]]}), "increase"),
    (lambda d: d.update(colormap={"phasor": "zigzag"}), "phasor"),
])
def test_bad_designs_are_one_line_naming_the_field(edit, words):
    d = doc()
    edit(d)
    with pytest.raises(MicropatternsError) as e:
        parse_design(text(d), "d.json")
    msg = str(e.value)
    assert "\n" not in msg and msg.startswith("d.json") and words in msg, msg


def test_one_noise_takes_stops_and_no_correlation():
    d = doc(colormap={"stops": [[0, "#000000"], [1, "#ffffff"]]})
    del d["noise"]["noise2"]
    assert parse_design(text(d)).channels == 1
    d["noise"]["correlation"] = 0.5
    with pytest.raises(MicropatternsError, match="needs two noises"):
        parse_design(text(d))


@pytest.mark.parametrize("raw, words", [
    ('{"format": "micropatterns-design", "format": "x"}', "given twice"),
    ('{"format": "micropatterns-design", "seed": NaN}', "NaN is not a number"),
    ("[" * 140000 + "]" * 140000, "bytes"),
    ("[" * 5000 + "]" * 5000, "not a JSON design"),
    (json.dumps({"a": [[[[[[[1]]]]]]]}), f"more than {MAX_DEPTH}"),
    ("{", "not a JSON design"),
    (b"\xff\xfe", "not a JSON design"),
])
def test_unreadable_documents(raw, words):
    with pytest.raises(MicropatternsError, match=words):
        parse_design(raw)
    assert len((" " * (MAX_DESIGN_BYTES + 1)).encode()) > MAX_DESIGN_BYTES


def test_missing_file_is_one_line(tmp_path):
    with pytest.raises(MicropatternsError, match="none.json does not exist: check the path"):
        load_design(tmp_path / "none.json")


# ------------------------------------------------------------------------------ what it makes

def _spectrum_peak(a: np.ndarray) -> tuple[float, float]:
    """(radius in cycles per period, angle in degrees) of a noise's strongest frequency."""
    p = np.abs(np.fft.fft2(a - a.mean())) ** 2
    f = np.fft.fftfreq(a.shape[0], 1 / a.shape[0])
    fx, fy = np.meshgrid(f, f, indexing="xy")
    r = np.hypot(fx, fy)
    return float((r * p).sum() / p.sum()), float(np.degrees(np.arctan2(np.abs(fy * p).sum(), np.abs(fx * p).sum())))


def test_scale_orientation_and_correlation_shape_the_noises():
    d = doc(size=128)
    d["noise"]["noise1"] = {"scale": 16, "anisotropy": 40, "orientation": 0}
    d["noise"]["noise2"] = {"scale": 4}
    d["noise"]["correlation"] = 0.0
    a, b = design_examples(parse_design(text(d)))
    ra, _ = _spectrum_peak(a)
    rb, _ = _spectrum_peak(b)
    assert ra == pytest.approx(128 / 16, rel=0.15) and rb == pytest.approx(128 / 4, rel=0.15)
    # Features longer along x (orientation 0): the spectrum lies along fy.
    _, angle = _spectrum_peak(a)
    assert angle > 70
    assert abs(np.corrcoef(a.ravel(), b.ravel())[0, 1]) < 0.05
    for rho in (0.6, -0.4):
        d["noise"]["correlation"] = rho
        a, b = design_examples(parse_design(text(d)))
        assert np.corrcoef(a.ravel(), b.ravel())[0, 1] == pytest.approx(rho, abs=0.03)
        assert a.min() >= 0 and a.max() <= 1 and b.std() == pytest.approx(1 / 6, rel=0.05)


def test_gabor_pair_and_phasor_map():
    d = doc(noise={"generator": "gabor", "gabor": {"scale": 8, "orientation": 0, "spread": 0.1}},
            colormap={"phasor": "square"})
    design = parse_design(text(d))
    re, im = design_examples(design)
    assert _spectrum_peak(re)[0] == pytest.approx(8, rel=0.15)
    assert design_colormap(design).name == "phasor-square"


def test_keys_interpolate_and_paint_covers():
    design = parse_design(text(doc()))
    t = keys_texels(design.colormap)
    assert t.shape == (32, 32, 3)
    np.testing.assert_allclose(t[0, 0], parse_colour("#000000") * 0.97 + parse_colour("#ff0000") * 0.03, atol=0.02)
    np.testing.assert_allclose(t[-1, -1], parse_colour("#ffffff"), atol=0.06)
    painted = parse_design(text(doc(colormap={**doc()["colormap"], "paint": [[0.5, 0.5, 0.2, "#0000ff"]]})))
    p = keys_texels(painted.colormap)
    np.testing.assert_allclose(p[16, 16], parse_colour("#0000ff"))
    np.testing.assert_array_equal(p[0, 0], t[0, 0])


def test_same_design_same_pattern():
    a = design_pattern(parse_design(text(doc())))
    b = design_pattern(parse_design(text(doc())))
    np.testing.assert_array_equal(a.table.atlas, b.table.atlas)
    np.testing.assert_array_equal(a.field.pyramid.chain.data, b.field.pyramid.chain.data)


def test_a_noise_edit_reuses_the_other_noise_as_it_was_made():
    """The kept field of the unchanged noise is the one a first generation makes (a cold
    cache: the same bytes), and nobody can write into it."""
    from micropatterns.design import build

    def cold_cache():
        build._cached_spectral.cache_clear()
        build._cached_noise.cache_clear()

    d = doc(size=128)
    cold_cache()
    cold = design_examples(parse_design(text(d)))
    d["noise"]["noise1"]["scale"] = 9
    edited = design_examples(parse_design(text(d)))
    hits = build._cached_noise.cache_info().hits
    cold_cache()
    fresh = design_examples(parse_design(text(d)))
    assert hits == 1                                            # noise 2, unchanged
    np.testing.assert_array_equal(edited[1], cold[1])
    for a, b in zip(edited, fresh):
        np.testing.assert_array_equal(a, b)
    noise2 = parse_design(text(d)).noises[1]
    with pytest.raises(ValueError):
        build._spectral(noise2, 128, 5 + build.SECOND_SEED)[0, 0] = 1.0
    with pytest.raises(ValueError):
        build._noise(noise2, 128, 5 + build.SECOND_SEED, "standard")[0, 0] = 1.0


# ------------------------------------------------------------------------------ palette import

def test_kmeans_palette_is_deterministic_and_finds_the_colours():
    rng = np.random.default_rng(1)
    cols = np.array([[0.1, 0.1, 0.1], [0.8, 0.2, 0.1], [0.9, 0.9, 0.8]])
    img = cols[rng.integers(0, 3, (40, 40))] + rng.normal(0, 0.01, (40, 40, 3))
    img = np.clip(img, 0, 1)
    stops = palette_stops(img, 3)
    assert stops == palette_stops(img, 3)
    assert [s[0] for s in stops] == [0.0, 0.5, 1.0]
    got = np.array([[int(s[1][i:i + 2], 16) / 255 for i in (1, 3, 5)] for s in stops])
    np.testing.assert_allclose(got, cols, atol=0.03)     # dark to light
    keys = palette_keys(img, 2)
    assert len(keys) == 2 and all(len(r) == 2 for r in keys)
    c, n = kmeans(np.zeros((10, 3)), 4)
    assert len(c) == 1 and n.tolist() == [10]


# ------------------------------------------------------------------------------ commands

@pytest.fixture
def design_file(tmp_path) -> Path:
    p = tmp_path / "design.json"
    p.write_text(text(doc()), encoding="utf-8")
    return p


def _files(root: Path) -> dict:
    return {q.relative_to(root).as_posix(): q.read_bytes() for q in sorted(root.rglob("*")) if q.is_file()}


def test_bake_design_is_byte_identical(design_file, tmp_path, capsys):
    assert main(["bake", "--design", str(design_file), "-o", str(tmp_path / "a"), "-q"]) == 0
    assert main(["bake", "--design", str(design_file), "-o", str(tmp_path / "b"), "-q"]) == 0
    a, b = _files(tmp_path / "a"), _files(tmp_path / "b")
    assert a == b and "manifest.json" in a
    manifest = json.loads(a["manifest.json"])
    digest = parse_design(design_file.read_text()).digest()
    assert manifest["inputs"]["colormap"] == f"design:{digest}:colormap"
    assert manifest["tiling"]["seed"] == 5


def test_render_and_evaluate_read_a_design(design_file, tmp_path, capsys):
    out = tmp_path / "r.png"
    assert main(["render", "--design", str(design_file), "--backend", "cpu", "--size", "32x32", "-o", str(out), "-q"]) == 0
    assert out.is_file()
    assert main(["evaluate", "--design", str(design_file), "--size", "32", "--footprints", "1,4", "--spp", "16",
                 "--out", str(tmp_path / "ev"), "-q"]) == 0
    assert (tmp_path / "ev" / "index.html").is_file()


@pytest.mark.parametrize("extra, words", [
    (["--preset", "camo"], "drop --preset"),
    (["--seed", "9"], "holds its seed (5)"),
    (["--preset-size", "256"], "drop --preset-size"),
    (["--no-gaussianize"], "drop --no-gaussianize"),
    (["--max-pixels", "100"], "the design's size"),
])
def test_design_conflicts_are_usage_errors(design_file, tmp_path, capsys, extra, words):
    assert main(["bake", "--design", str(design_file), *extra, "-o", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and "\n" not in err and "Traceback" not in err


def test_bad_design_file_exit_2(tmp_path, capsys):
    p = tmp_path / "bad.json"
    p.write_text(text(doc(size=3)), encoding="utf-8")
    assert main(["render", "--design", str(p), "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert "bad.json: size: 3" in err and "\n" not in err


def test_the_design_panel_reads_the_schema_of_the_validator():
    """The design panel (design.js, design_noise.js) names the noise numbers the validator takes (spec.SPECTRAL_PARAMS,
    GABOR_PARAMS) and holds none of their bounds or defaults: those come from /api/config's
    design_limits, which is spec.schema(). A number added, renamed or dropped on one side
    fails here."""
    import re

    import micropatterns.viewer
    from micropatterns.design import spec
    from micropatterns.viewer import page

    static = Path(micropatterns.viewer.__file__).parent / "static"
    js = "".join((static / f).read_text(encoding="utf-8") for f in ("design.js", "design_noise.js"))

    def rows(pattern):
        body = re.search(pattern, js, re.S).group(1)
        return re.findall(r'\["(\w+)", "[^"]*", [\d.]+\]', body)

    schema = spec.schema()
    spectral = rows(r"const SPECTRAL = \[(.*?)\];") + rows(r'spec.spectrum === "power" \? \[(.*?)\] : SPECTRAL')
    assert spectral == list(schema["spectral"]) == [p.name for p in spec.SPECTRAL_PARAMS]
    assert rows(r"const GABOR = \[(.*?)\];") == list(schema["gabor"]) == [p.name for p in spec.GABOR_PARAMS]
    assert set(re.findall(r'el\("option", \{ value: "(\w+)"', js)) == set(schema["spectra"])
    assert page.design_limits() == schema
    # The validator takes each default and each bound, and refuses just past them.
    for p in spec.SPECTRAL_PARAMS:
        doc = {"format": spec.FORMAT, "size": 64, "noise": {"noise1": {p.name: p.default}},
               "colormap": {"stops": [[0, "#000000"], [1, "#ffffff"]]}}
        assert getattr(spec.parse_design(json.dumps(doc)).noises[0], p.name) == p.default
        doc["noise"]["noise1"][p.name] = p.lo - 1
        with pytest.raises(MicropatternsError, match=p.name):
            spec.parse_design(json.dumps(doc))
