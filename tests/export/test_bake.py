"""micropatterns.bake: the exported textures, .bin files and manifest.

The KTX2 files are read by independent readers in test_bake_ktx2_readers.py.
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from micropatterns.errors import MicropatternsError
from micropatterns.export import bake
from micropatterns.export.bake import bake_arrays, write_bake
from micropatterns.export.encodings import FULL
from micropatterns.export.load import load_bake
from micropatterns.export.three import THREE_FILES
from micropatterns.io.atomic import MARKER
from micropatterns.presets import load_preset



@pytest.fixture(scope="module")
def camo():
    return load_preset("camo", 64)


@pytest.fixture(scope="module")
def green():
    return load_preset("green", 64)


@pytest.fixture(scope="module", params=["camo", "green"])
def pattern(request, camo, green):
    return {"camo": camo, "green": green}[request.param]


def _files(d: Path) -> dict[str, str]:
    return {p.relative_to(d).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(d.rglob("*")) if p.is_file()}


def _siblings(d: Path) -> list[str]:
    return sorted(p.name for p in d.parent.iterdir())


# ------------------------------------------------------------------------------ arrays

def test_bake_arrays_are_the_uploaded_data(camo, green):
    m, blobs = bake_arrays(camo)
    chain = camo.field.pyramid.chain
    assert m["format"] == "micropatterns-bake" and m["version"] == bake.VERSION
    assert m["channels"] == 2 and m["example_side"] == 64 and m["levels"] == chain.levels == 7
    for lv in range(chain.levels):
        s = 64 >> lv
        a = chain.level(lv)
        assert blobs[f"moments_l{lv}"].shape == (s, s, 4) and blobs[f"moments_l{lv}"].dtype == np.float32
        np.testing.assert_array_equal(blobs[f"moments_l{lv}"], a[..., :4])
        np.testing.assert_array_equal(blobs[f"covariance_l{lv}"], a[..., 4:5])
    atlas = camo.table.atlas
    assert blobs["colour_table"].shape == atlas.shape[:2] + (4,)
    np.testing.assert_array_equal(blobs["colour_table"][..., :3], atlas)
    assert np.all(blobs["colour_table"][..., 3] == 1.0)
    assert m["colour_table"]["atlas_size"] == [atlas.shape[1], atlas.shape[0]]
    assert m["layout"]["moments"]["channels"] == ["E1", "E2", "V1", "V2"]
    assert m["layout"]["covariance"]["channels"] == ["C12"]
    assert m["tiling"]["seed_mix"] == (camo.field.seed * 0x9E3779B9) % 2**32
    assert m["tiling"]["hash"] == "pcg2d" and m["tiling"]["offset_bits"] == 24
    assert m["noise"]["mean"] == pytest.approx(list(camo.field.mean))
    assert m["noise"]["moment_form"] == "centred" and m["noise"]["gaussianized"] is True
    assert set(m["estimator"]) == {"probes", "max_aniso", "auto_min_probes", "auto_cell_texels",
                                   "max_probes_per_pixel", "capped_probe_widths", "split", "gradient",
                                   "split_cell_texels", "split_max_probes", "shear_edge_ratio",
                                   "sheared_probes"}
    ax = camo.table.axes[1]
    assert m["colour_table"]["axes"][1]["offsets"] == [int(o) for o in ax.offsets]
    assert m["colour_table"]["axes"][1]["sigmas"] == [float(s) for s in ax.sigmas]

    m1, b1 = bake_arrays(green)
    assert m1["channels"] == 1 and not any(n.startswith("covariance") for n in b1)
    assert "covariance" not in m1["layout"] and m1["layout"]["moments"]["channels"] == ["E", "V", "0", "0"]
    c1 = green.field.pyramid.chain
    for lv in range(c1.levels):
        got = b1[f"moments_l{lv}"]
        np.testing.assert_array_equal(got[..., :2], c1.level(lv)[..., :2])
        assert np.all(got[..., 2:] == 0.0)
    assert b1["colour_table"].shape == (1, green.table.atlas.shape[0], 4)
    np.testing.assert_array_equal(b1["colour_table"][0, :, :3], green.table.atlas)
    assert m1["colour_table"]["atlas_size"] == [green.table.atlas.shape[0], 1]


def test_raw_form_names_its_channels():
    p = load_preset("camo", 16, form="raw")
    m, _ = bake_arrays(p)
    assert m["layout"]["moments"]["channels"] == ["E1", "E2", "M1", "M2"]
    assert m["layout"]["covariance"]["channels"] == ["X12"]
    assert m["noise"]["moment_form"] == "raw"


# ------------------------------------------------------------------------------ round trip

def test_round_trip_float32_is_exact(pattern, tmp_path):
    m, blobs = bake_arrays(pattern)
    out = write_bake(pattern, tmp_path / "b", dtype="float32", inputs=["test"], settings=FULL).path
    lm, lb = load_bake(out)
    assert list(lb) == list(blobs)
    for name, a in blobs.items():
        assert lb[name].dtype == np.float32
        np.testing.assert_array_equal(lb[name], a)
    assert lm["inputs"] == ["test"]
    assert set(lm["ktx2"]) == ({"moments.ktx2", "covariance.ktx2", "colour_table.ktx2"} if m["channels"] == 2
                               else {"moments.ktx2", "colour_table.ktx2"})
    rest = {k: v for k, v in lm.items() if k not in ("ktx2", "inputs")}
    assert rest == json.loads(json.dumps(m))
    expected = ({e["bin"] for e in m["files"].values()} | set(lm["ktx2"]) | {"manifest.json", "example", "three",
                                                                            m["shaders"]["bin_decoder"]}
                | {m["shaders"][t] for t in m["shaders"]["targets"]} | {MARKER})
    assert set(p.name for p in out.iterdir()) == expected


def test_round_trip_float16_within_half_precision(pattern, tmp_path):
    _, blobs = bake_arrays(pattern)
    lm, lb = load_bake(write_bake(pattern, tmp_path / "b", settings=FULL).path)
    assert lm["dtype"] == "float16" and all(e["dtype"] == "float16" for e in lm["files"].values())
    for name, a in blobs.items():
        np.testing.assert_array_equal(lb[name], a.astype(np.float16).astype(np.float32))
        assert np.all(np.abs(lb[name] - a) <= 2.0**-11 * np.abs(a) + 2.0**-24), name


def test_manifest_is_sorted_and_indented(camo, tmp_path):
    out = write_bake(camo, tmp_path / "b", settings=FULL).path
    text = (out / "manifest.json").read_text()
    m = json.loads(text)
    assert text == json.dumps(m, sort_keys=True, indent=2) + "\n"


def test_float16_overflow_is_one_clear_error(tmp_path):
    from micropatterns.core.colormap import builtin
    from micropatterns.core.field import NoiseField
    from micropatterns.core.pattern import Pattern

    rng = np.random.default_rng(0)
    big = rng.standard_normal((16, 16)) * 1e6
    p = Pattern(NoiseField.from_arrays([big], gaussianize_examples=False), builtin("green"))
    with pytest.raises(MicropatternsError, match="float32") as e:
        write_bake(p, tmp_path / "b", dtype="float16", settings=FULL)
    assert "\n" not in str(e.value)
    assert not (tmp_path / "b").exists() and _siblings(tmp_path / "b") == []
    load_bake(write_bake(p, tmp_path / "b", dtype="float32", settings=FULL).path)


def test_bad_dtype(camo, tmp_path):
    with pytest.raises(MicropatternsError, match="float16 or float32"):
        write_bake(camo, tmp_path / "b", dtype="float64", settings=FULL)


# ------------------------------------------------------------------------------ determinism

@pytest.mark.parametrize("dtype", ["float16", "float32"])
def test_bakes_are_byte_identical(camo, tmp_path, dtype):
    a = write_bake(camo, tmp_path / "one", dtype=dtype, inputs={"noise": ["x"], "colormap": "y"}, settings=FULL).path
    again = load_preset("camo", 64)
    b = write_bake(again, tmp_path / "two" / "nested", dtype=dtype, inputs={"noise": ["x"], "colormap": "y"}, settings=FULL).path
    fa, fb = _files(a), _files(b)
    # .bin per level (moments, covariance) + table, 3 KTX2, manifest, 2 GLSL includes, example page,
    # three.js modules, .bin decoder, the output marker (its listing has no date: identical too)
    assert fa == fb and len(fa) == 2 * 7 + 1 + 3 + 1 + 2 + 1 + len(THREE_FILES) + 1 + 1


def test_other_seed_other_bake(tmp_path):
    a = _files(write_bake(load_preset("green", 16, seed=1), tmp_path / "a", settings=FULL).path)
    b = _files(write_bake(load_preset("green", 16, seed=2), tmp_path / "b", settings=FULL).path)
    assert a["manifest.json"] != b["manifest.json"]


# ------------------------------------------------------------------------------ atomicity

@pytest.mark.parametrize("exc", [OSError(28, "No space left on device"), RuntimeError("boom")])
def test_failed_bake_leaves_nothing(camo, tmp_path, monkeypatch, exc):
    real = bake._write_file
    calls = []

    def failing(path, data):
        calls.append(path.name)
        if len(calls) == 4:
            raise exc
        real(path, data)

    monkeypatch.setattr(bake, "_write_file", failing)
    out = tmp_path / "b"
    with pytest.raises(MicropatternsError if isinstance(exc, OSError) else RuntimeError) as e:
        write_bake(camo, out, settings=FULL)
    assert len(calls) == 4
    assert "\n" not in str(e.value)
    assert not out.exists()
    assert _siblings(out) == []  # no temporary directory left either


def test_failed_bake_keeps_the_previous_one(camo, tmp_path, monkeypatch):
    out = write_bake(camo, tmp_path / "b", settings=FULL).path
    before = _files(out)

    def failing(path, data):
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(bake, "_write_file", failing)
    with pytest.raises(MicropatternsError, match="cannot write the bake"):
        write_bake(camo, out, dtype="float32", settings=FULL)
    assert _files(out) == before and _siblings(out) == ["b"]


# ------------------------------------------------------------------------------ load_bake errors

def _one_line_error(path, match, **kw):
    with pytest.raises(MicropatternsError, match=match) as e:
        load_bake(path, **kw)
    assert "\n" not in str(e.value)


def test_load_bake_rejects_damage(green, tmp_path):
    out = write_bake(green, tmp_path / "b", settings=FULL).path
    _one_line_error(tmp_path / "nowhere", "not a directory")
    _one_line_error(tmp_path, "no manifest.json")

    d = tmp_path / "altered"
    shutil.copytree(out, d)
    raw = bytearray((d / "moments_l1.bin").read_bytes())
    raw[3] ^= 0x01
    (d / "moments_l1.bin").write_bytes(bytes(raw))
    _one_line_error(d, "moments_l1.bin does not match its sha256")

    d = tmp_path / "truncated"
    shutil.copytree(out, d)
    (d / "colour_table.bin").write_bytes((d / "colour_table.bin").read_bytes()[:-2])
    _one_line_error(d, "colour_table.bin is .* bytes, expected")

    d = tmp_path / "missing"
    shutil.copytree(out, d)
    (d / "moments_l6.bin").unlink()
    _one_line_error(d, "moments_l6.bin is missing")

    d = tmp_path / "noktx"
    shutil.copytree(out, d)
    (d / "moments.ktx2").unlink()
    _one_line_error(d, "moments.ktx2 is missing")
    load_bake(d, check_ktx2=False)

    def edited(name, change):
        d = tmp_path / name
        shutil.copytree(out, d)
        m = json.loads((d / "manifest.json").read_text())
        change(m)
        (d / "manifest.json").write_text(json.dumps(m))
        return d

    _one_line_error(edited("v1", lambda m: m.update(version=1)), f"version 1; this micropatterns reads version {bake.VERSION}")
    _one_line_error(edited("fmt", lambda m: m.update(format="other")), "not a micropatterns-bake manifest")
    _one_line_error(edited("shape", lambda m: m["files"]["moments_l0"].update(shape=[32, 32, 4])),
                    r"moments_l0 has shape \[32, 32, 4\], expected \[64, 64, 4\]")
    _one_line_error(edited("escape", lambda m: m["files"]["moments_l0"].update(bin="../x.bin")),
                    "not a plain file name")
    _one_line_error(edited("lack", lambda m: m["files"].pop("moments_l3")), "lacks moments_l3")
    _one_line_error(edited("dtype", lambda m: m["files"]["colour_table"].update(dtype="float64")),
                    "float16 or float32")
    d = tmp_path / "json"
    shutil.copytree(out, d)
    (d / "manifest.json").write_text("{not json")
    _one_line_error(d, "cannot be read as JSON")


# ------------------------------------------------------------------------------ command line

def _cli(argv):
    from micropatterns.cli import options as cli
    from micropatterns.cli.bake import add_bake_parser

    parser = cli.Parser(prog="micropatterns")
    sub = parser.add_subparsers(dest="command", required=True)
    add_bake_parser(sub)
    return parser, parser.parse_args(argv)


def test_cli_bake_preset(tmp_path, capsys):
    from micropatterns.cli.bake import cmd_bake

    _, args = _cli(["bake", "--preset", "green", "--preset-size", "16", "--seed", "3", "--full",
                    "--dtype", "float32", "-o", str(tmp_path / "b")])
    args.run(args)
    assert args.run is cmd_bake
    m, blobs = load_bake(tmp_path / "b")
    assert m["dtype"] == "float32" and m["tiling"]["seed"] == 3 and m["example_side"] == 16
    assert m["inputs"] == {"noise": ["preset:green@16:green-1"], "colormap": "preset:green@16:green"}
    p = load_preset("green", 16, 3)
    _, ref = bake_arrays(p)
    for name, a in ref.items():
        np.testing.assert_array_equal(blobs[name], a)
    out = capsys.readouterr().out
    assert "moments.ktx2" in out and "manifest.json" in out and "GPU bytes" in out


def test_cli_bake_files_and_usage(tmp_path, capsys):
    from micropatterns.errors import UsageError

    rng = np.random.default_rng(1)
    np.save(tmp_path / "n1.npy", rng.random((16, 16)))
    np.save(tmp_path / "n2.npy", rng.random((16, 16)))
    (tmp_path / "pal.json").write_text(json.dumps({"keys": [[0, "#000000"], [1, "#ffffff"]]}))
    _, args = _cli(["bake", "--noise", str(tmp_path / "n1.npy"), "--colormap", str(tmp_path / "pal.json"),
                    "-o", str(tmp_path / "one")])
    args.run(args)
    assert load_bake(tmp_path / "one")[0]["channels"] == 1

    _, args = _cli(["bake", "--preset", "camo", "--noise", "x.png", "-o", str(tmp_path / "bad")])
    with pytest.raises(UsageError, match="drop --noise"):
        args.run(args)
    assert not (tmp_path / "bad").exists()
    _, args = _cli(["bake", "--noise", str(tmp_path / "n1.npy"), "-o", str(tmp_path / "bad")])
    with pytest.raises(UsageError, match="--colormap"):
        args.run(args)

    parser, _ = _cli(["bake", "--preset", "green"])
    with pytest.raises(SystemExit):
        parser.parse_args(["bake", "--help"])
    text = capsys.readouterr().out
    assert "Examples:" in text and "--dtype" in text and "KTX2" in text
    with pytest.raises(UsageError):
        parser.parse_args(["bake", "--dtype", "float64"])


def test_float16_texels_are_checked_by_their_bits():
    """encode_texels' float16 check (the exponent's bits) is np.isfinite on every bit pattern."""
    from micropatterns.export.encodings import _finite

    every = np.arange(1 << 16, dtype=np.uint32).astype("<u2").view("<f2")
    for bits, v in zip(range(1 << 16), every):
        assert _finite(np.array([0.5, v], "<f2")) == bool(np.isfinite(v)), hex(bits)
    assert _finite(np.zeros(0, "<f2")) and not _finite(np.array([np.inf], "<f4"))


@pytest.mark.parametrize("dtype, fix", [("float16", "--dtype float32"), ("float32", "drop --no-gaussianize")])
def test_overflow_names_a_fix_not_already_in_use(dtype, fix):
    """float16 overflow suggests float32; float32 overflow does not suggest float32 again."""
    from micropatterns.export.encodings import encode_texels

    a = np.array([1.0, 1e300 if dtype == "float32" else 1e6])
    with pytest.raises(MicropatternsError) as e:
        encode_texels("moments_l0", a, dtype)
    msg = str(e.value)
    assert fix in msg and dtype in msg and "\n" not in msg
    if dtype == "float32":
        assert "--dtype float32" not in msg
