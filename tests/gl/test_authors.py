"""The authors' demo shader as a baseline: their files patched at run time (every patch
checked), their preprocessing reproduced (moments, blurred colour-map layers) and their
shader's modes consistent; evaluate --baseline authors writes its rows; a missing demo
folder is one error line (that test never skips)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from PIL import Image

from micropatterns.cli import app as cli
from micropatterns.errors import MicropatternsError
from micropatterns.gl.authors import NB_CM, AuthorsScheme, box_mipmap
from micropatterns.gl.authors_source import PATCHES, Patch, apply_patches

SIDE = 64
CM = 16


def _noises():
    rng = np.random.default_rng(3)
    out = []
    for _ in range(2):
        a = rng.normal(size=(SIDE, SIDE))
        f = np.fft.fft2(a) * np.exp(-np.add.outer(np.fft.fftfreq(SIDE) ** 2, np.fft.fftfreq(SIDE) ** 2) * 200)
        b = np.real(np.fft.ifft2(f))
        out.append(np.clip(np.rint(128 + 40 * b / b.std()), 0, 255).astype(np.uint8))
    return out


def _colormap():
    y, x = np.mgrid[0:CM, 0:CM] / (CM - 1)
    return np.stack([x, y, 0.5 + 0.5 * np.sin(6 * x * y)], -1)


@pytest.fixture(scope="module")
def scheme(authors_demo, ctx):
    s = AuthorsScheme(ctx, _noises(), _colormap(), demo=authors_demo)
    yield s
    s.release()


def test_a_patch_whose_text_is_missing_fails_loudly():
    p = Patch("x", "a.frag", "not there", "new", "why")
    with pytest.raises(MicropatternsError, match="patch 'x'.*0 time"):
        apply_patches("a.frag", "#version 300 es\nvoid main() {}\n", (p,))
    # CRLF is normalised first; a patch for another file does not apply.
    assert apply_patches("b.frag", "a\r\nb", (p,)) == "a\nb"
    assert all(p.why for p in PATCHES)


def test_the_docs_list_every_patch():
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "docs" / "authors-baseline.md").read_text(encoding="utf-8")
    for p in PATCHES:
        assert f"`{p.name}`" in text, p.name


@pytest.mark.authors
def test_every_patch_applies_to_their_files(authors_demo):
    from micropatterns.gl.authors_source import load_sources

    src = load_sources(authors_demo)
    assert all(s.startswith("#version 330") for s in src.values())
    assert "mp_point_sample" in src["micro_patterns.frag"] and "case 3:" in src["micro_patterns.frag"]


@pytest.mark.authors
def test_moments_texture_is_mipmap_compact_of_the_box_mipmap(scheme):
    # The uploaded R8 chains are the box mipmaps (GL row order: image bottom row first).
    for i, n in enumerate(_noises()):
        for got, want in zip(scheme.noise_levels(i), box_mipmap(n[::-1])):
            assert np.array_equal(got, want)
    chains = [box_mipmap(n[::-1]) for n in _noises()]
    v0 = [c[0].astype(np.float64) / 255 for c in chains]
    for lv, got in enumerate(scheme.moment_levels):
        b = 2 ** lv
        w = SIDE // b
        want = np.zeros((w, w, 4))
        for c in range(2):
            e = chains[c][lv].astype(np.float64) / 255
            d = (v0[c] - np.kron(e, np.ones((b, b)))) ** 2
            want[..., c] = e
            want[..., 2 + c] = d.reshape(w, b, w, b).sum(axis=(1, 3)) / (b * b / 16.0)
        codes = np.rint(np.clip(want, 0, 1) * 255)
        assert got.shape == (w, w, 4)
        assert np.abs(got.astype(np.float64) - codes).max() <= 1, lv
    assert np.all(scheme.moment_levels[0][..., 2:] == 0)     # level 0: no variance


def _blur(a, axis, passes):
    k = np.array([1, 4, 6, 4, 1]) / 16.0
    n = a.shape[axis]
    for _ in range(passes):
        idx = [np.clip(np.arange(n) + o, 0, n - 1) for o in range(-2, 3)]
        a = sum(w * np.take(a, i, axis=axis) for w, i in zip(k, idx))
    return a


@pytest.mark.authors
def test_colour_layers_are_repeated_binomial_blurs(scheme):
    cm = _colormap()[::-1].astype(np.float32).astype(np.float64)   # GL row order
    assert scheme.layers.shape == (NB_CM * NB_CM, CM, CM, 4)
    for j in range(NB_CM):
        col = _blur(cm, 0, 4 ** j)                                 # y: sigma 2^j texels
        for i in range(NB_CM):
            want = np.rint(np.clip(_blur(col, 1, 4 ** i), 0, 1) * 255)
            got = scheme.layers[NB_CM * j + i][..., :3].astype(np.float64)
            assert np.abs(got - want).max() <= 1, (j, i)


_EDGE_PROBE = """#version 330
uniform sampler2DArray TU_cm;
uniform int side;
out vec4 frag_out;
void main()
{
    // Column x of the target: 0, 1 look past the left and right edges at row y's centre,
    // 2, 3 past the bottom and top edges at column y's centre.
    int x = int(gl_FragCoord.x);
    float c = gl_FragCoord.y / float(side), out_lo = -0.3, out_hi = 1.3;
    vec2 uv = x == 0 ? vec2(out_lo, c) : x == 1 ? vec2(out_hi, c) : x == 2 ? vec2(c, out_lo) : vec2(c, out_hi);
    frag_out = texture(TU_cm, vec3(uv, 0.0));
}
"""


@pytest.mark.authors
def test_their_colour_map_clamps_to_the_edge(scheme, ctx):
    # easywebgl's Texture2dArray() sets CLAMP_TO_EDGE, and their blended mean leaves [0, 1]
    # (-0.16 to 1.14 on their inputs): a lookup past an edge takes that edge's texel. REPEAT
    # would give it the opposite edge's colour (30 % of the way across the map here).
    vs = "#version 330\nvoid main() { vec2 p = vec2(gl_VertexID % 2, gl_VertexID / 2) * 4.0 - 1.0; " \
         "gl_Position = vec4(p, 0.0, 1.0); }\n"
    prog = ctx.program(vertex_shader=vs, fragment_shader=_EDGE_PROBE)
    target = ctx.texture((4, CM), 4, dtype="f4")
    fbo = ctx.framebuffer(color_attachments=[target])
    try:
        fbo.use()
        ctx.viewport = (0, 0, 4, CM)
        scheme.colormap_texture.use(0)
        prog["TU_cm"].value = 0
        prog["side"].value = CM
        ctx.vertex_array(prog, []).render(vertices=3)
        got = np.frombuffer(fbo.read(components=4, dtype="f4"), np.float32).reshape(CM, 4, 4)[..., :3] * 255
    finally:
        fbo.release()
        target.release()
        prog.release()
    layer = scheme.layers[0][..., :3].astype(np.float64)            # GL row order: [t, s]
    for x, want in enumerate((layer[:, 0], layer[:, -1], layer[0, :], layer[-1, :])):
        assert np.abs(got[:, x] - want).max() < 0.5, x
    # The map differs between its opposite edges, so a wrapping sampler fails the test.
    assert np.abs(layer[:, 0] - layer[:, -1]).max() > 100 and np.abs(layer[0] - layer[-1]).max() > 100


def _naive_rmse_at(scheme, origin, region, f, d=8):
    """Their naive sRGB RMSE on a ``region``-texel square from ``origin`` (periods) at
    footprint ``f``, against their point samples (d × d per texel) averaged in linear light."""
    from micropatterns.core.colormap import srgb_to_linear
    from micropatterns.core.metrics import rmse_srgb

    n, ext = region // f, region / SIDE

    def lin(w, mode):
        return srgb_to_linear(np.clip(scheme.draw(w, w, origin, (ext, ext), mode).astype(np.float64), 0, 1))

    truth = lin(n * f * d, "point").reshape(n, f * d, n, f * d, 3).mean(axis=(1, 3))
    return rmse_srgb(lin(n, "naive"), truth)


@pytest.mark.authors
def test_their_error_does_not_grow_away_from_the_origin(scheme):
    # Every tile reads the noise at uv + hash, up to 1.5 periods and more from the origin, so
    # the noise must wrap (their tex_nvnv.simple_params(gl.REPEAT, ...)). Clamped, the reads
    # past the edge take its texel: the naive error of a half period was 0.067 at the origin,
    # 0.20 at (0.5, 0.5) and 0.29 from one period on (the guard's failures at 1024²); wrapped,
    # 0.039-0.066 on the same regions, out to 256 periods, where their hash's argument is
    # 256 times larger.
    near = _naive_rmse_at(scheme, (0.0, 0.0), SIDE // 2, 4)
    far = [_naive_rmse_at(scheme, (o, o), SIDE // 2, 4) for o in (0.5, 4.0, 64.0)]
    assert max(far) < 1.5 * near, (near, far)


@pytest.mark.authors
def test_point_mode_is_their_shader_under_magnification(scheme):
    # At 1/8 texel per pixel their filtered shader reads level 0 bilinearly, variance 0,
    # layer 0: exactly what the patched point-sample mode does at any footprint.
    ext = 8 / (8 * SIDE)
    point = scheme.draw(64, 64, (0.1, 0.2), (ext * 8, ext * 8), "point")
    filt = scheme.draw(64, 64, (0.1, 0.2), (ext * 8, ext * 8), "filtered")
    assert np.abs(point - filt).max() < 1e-5


@pytest.mark.authors
def test_filtered_converges_to_their_truth_as_the_footprint_shrinks(scheme):
    from micropatterns.core.colormap import srgb_to_linear
    from micropatterns.core.metrics import rmse_srgb
    from micropatterns.experiments.authors import ground_truth

    # (Beyond a few texels their filter needs a 256-wide map, the 256 of their shader: this
    # one is 16 wide, so only the small footprints are compared.)
    truth = ground_truth(scheme, SIDE, (1, 4))
    err = [rmse_srgb(srgb_to_linear(np.clip(scheme.sweep(SIDE, f), 0, 1)), truth[f][0]) for f in (1, 4)]
    assert err[0] < 0.03 and err[0] < err[1] / 4, err
    assert truth["d"] == 16


def _write_inputs(tmp_path):
    paths = []
    for i, n in enumerate(_noises()):
        paths.append(tmp_path / f"n{i}.png")
        Image.fromarray(n).save(paths[-1])
    cm = tmp_path / "cm.png"
    Image.fromarray(np.rint(_colormap() * 255).astype(np.uint8)).save(cm)
    return paths, cm


@pytest.mark.authors
def test_evaluate_baseline_authors_writes_rows_guard_and_plot(authors_demo, tmp_path, capsys):
    (n1, n2), cm = _write_inputs(tmp_path)
    out = tmp_path / "ev"
    code = cli.main(["evaluate", "--noise", str(n1), "--noise", str(n2), "--colormap", str(cm), "--size", "32",
                     "--footprints", "4,8", "--spp", "16", "--baseline", "authors", "--authors-demo",
                     str(authors_demo), "--out", str(out), "--quiet"])
    assert code == 0
    m = json.loads((out / "metrics.json").read_text())
    for r in m["rows"]:
        a = r["authors"]
        assert set(a["color_rmse_srgb"]) == {"authors", "authors_naive"} == set(a["color_rmse"])
        assert a["cost"]["authors"]["fetches_per_pixel"] == 5
        assert a["truth_error_bound_srgb"] < a["color_rmse_srgb"]["authors_naive"]
    g = m["authors_guard"]
    assert [p["footprint"] for p in g["footprints"]] == [4, 8] and isinstance(g["pass"], bool)
    assert [p["pixels"] for p in g["footprints"]] == [64, 16]
    # Both truths and the equal cost: ours over theirs, ours at one probe (7 fetches on a square).
    for r, q in zip(m["rows"], m["authors_ratios"]):
        a, eq = r["authors"], r["equal_cost"]
        assert eq["setting"]["probes"] == 1 and eq["cost"]["fetches_per_pixel"] == 7
        assert q["ours"]["linear"] == pytest.approx(r["color_rmse_srgb"]["approx_approx"] / a["color_rmse_srgb"]["authors"])
        assert q["ours"]["own_target"] == pytest.approx(
            r["color_rmse_srgb"]["approx_approx"] / a["color_rmse_srgb_value_mean"]["authors"])
        assert q["equal_cost"]["linear"] == pytest.approx(eq["color_rmse_srgb"] / a["color_rmse_srgb"]["authors"])
    assert m["authors_settings"]["colormap_wrap"] == "clamp_to_edge"
    svg = (out / "error_vs_footprint.svg").read_text()
    assert "authors_naive" in svg
    text = capsys.readouterr().out
    assert "authors guard" in text and "authors_naive" in text and "x authors (their target)" in text


def test_a_failing_guard_is_one_warning_line_naming_footprint_and_pixels():
    from micropatterns.experiments.authors import guard_warnings

    def entry(f, n, ratio):
        return {"footprint": f, "pixels": n, "ratio": ratio, "ratio_se": 0.1, "pass": abs(ratio - 1) <= 0.15}

    fps = [entry(64, 64, 0.97), entry(128, 16, 0.65)]
    lines = guard_warnings({"authors_guard": {"tolerance": 0.15, "pass": False, "footprints": fps}})
    assert len(lines) == 1 and "\n" not in lines[0]
    assert "footprint 128 (16 pixels" in lines[0] and "0.65x" in lines[0] and "footprint 64" not in lines[0]
    fps.append(entry(32, 256, 1.2))
    lines = guard_warnings({"authors_guard": {"tolerance": 0.15, "pass": False, "footprints": fps}})
    assert len(lines) == 1 and "footprint 32 (256 pixels" in lines[0] and "footprint 128 (16 pixels" in lines[0]
    assert guard_warnings({"authors_guard": {"tolerance": 0.15, "pass": True, "footprints": fps[:1]}}) == []


def test_the_guard_warning_says_chance_only_within_two_standard_errors():
    from micropatterns.experiments.authors import guard_warnings

    def warn(ratio, se):
        fp = {"footprint": 1, "pixels": 1048576, "ratio": ratio, "ratio_se": se, "pass": False}
        return guard_warnings({"authors_guard": {"tolerance": 0.15, "pass": False, "footprints": [fp]}})[0]

    assert "by chance" in warn(0.80, 0.15) and "larger --size gives more" in warn(0.80, 0.15)
    assert "by chance" not in warn(0.83, 0.004) and "would not change" in warn(0.83, 0.004)
    # The footprint-1 note names the cause (docs/authors-baseline.md): only where f = 1 is a real miss.
    assert "at footprint 1 the naive errors also measure each scheme's own smoothing" in warn(0.83, 0.004)
    assert "own smoothing" not in warn(0.80, 0.15)


def test_missing_demo_folder_is_one_error_line(tmp_path, capsys):
    missing = tmp_path / "no-demo-here"
    code = cli.main(["evaluate", "--noise", "a.png", "--noise", "b.png", "--colormap", "c.png",
                     "--baseline", "authors", "--authors-demo", str(missing), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("micropatterns: error: ")
    assert str(missing) in err and "--authors-demo" in err
    assert not (tmp_path / "o").exists()


def test_evaluate_without_baseline_writes_no_authors_rows(tmp_path):
    out = tmp_path / "ev"
    assert cli.main(["evaluate", "--preset", "camo", "--preset-size", "64", "--size", "16", "--footprints", "4",
                     "--spp", "16", "--out", str(out), "--quiet"]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert "authors_guard" not in m and "authors" not in m["rows"][0]
