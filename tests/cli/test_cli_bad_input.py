"""Bad inputs through the command line: exit status 2, ONE stderr line naming the problem,
no output directory (nor temporary) left behind; and the odd-but-valid image kinds work."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from micropatterns.cli import app as cli
from micropatterns.io.atomic import MARKER, PARTIAL, atomic_directory

SMALL = ["--size", "16", "--footprints", "1,4", "--spp", "4"]


@pytest.fixture
def palette1d(tmp_path) -> Path:
    """A 1D colour map (JSON palette)."""
    p = tmp_path / "palette.json"
    p.write_text(json.dumps({"keys": [[0.0, "#10131a"], [0.5, "#7ea653"], [1.0, "#e8dcc0"]]}))
    return p


@pytest.fixture
def map2d(tmp_path) -> Path:
    """A 2D colour map (8x8 RGB PNG)."""
    p = tmp_path / "map2d.png"
    y, x = (np.mgrid[0:8, 0:8] * 32).astype(np.uint8)
    Image.fromarray(np.stack([x, y, 255 - x], -1)).save(p)
    return p


def evaluate(tmp_path: Path, *args: str) -> tuple[int, Path]:
    out = tmp_path / "out"
    return cli.main(["evaluate", *args, "--out", str(out)]), out


def one_error_line(capsys, rc: int, out: Path, *needles: str) -> str:
    """Exit 2, exactly one ``micropatterns: error:`` line containing every needle, and
    nothing written where the output would go."""
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert rc == 2, err
    assert len(lines) == 1, err
    assert lines[0].startswith("micropatterns: error: "), lines[0]
    assert "Traceback" not in err
    for n in needles:
        assert n in lines[0], (n, lines[0])
    assert not out.exists()
    assert not [p for p in out.parent.iterdir() if p.name.startswith(f".{out.name}.")]
    return lines[0]


# --------------------------------------------------------------------------- bad noise files


@pytest.mark.parametrize("kind, needles", [
    ("non_square", ["non_square.png", "16x8", "square", "--resize"]),
    ("non_pow2", ["non_pow2.png", "12x12", "power-of-two", "--resize"]),
    ("constant", ["constant.png", "constant"]),
    ("npy_nan", ["npy_nan.npy", "NaN"]),
    ("npy_inf", ["npy_inf.npy", "inf"]),
    ("garbage", ["garbage.png", "not a readable image"]),
    ("text", ["text.txt", "not a readable image"]),
    ("empty", ["empty.png", "empty"]),
    ("truncated_png", ["truncated_png.png", "truncated or corrupt"]),
    ("truncated_jpeg", ["truncated_jpeg.jpg", "truncated or corrupt"]),
    ("oversized", ["oversized.png", "9000x9000"]),
    ("bomb", ["bomb.png", "20000x20000", "--max-pixels"]),    # priced from its header first
    ("npy_complex", ["npy_complex.npy", "complex"]),
])
def test_bad_noise_file(kind, needles, make_image, palette1d, tmp_path, capsys):
    rc, out = evaluate(tmp_path, "--noise", str(make_image(kind)), "--colormap", str(palette1d), *SMALL)
    one_error_line(capsys, rc, out, *needles)


@pytest.mark.parametrize("kind", ["non_square", "non_pow2"])
def test_resize_fixes_the_shape(kind, make_image, palette1d, tmp_path, capsys):
    rc, out = evaluate(tmp_path, "--noise", str(make_image(kind)), "--colormap", str(palette1d),
                       "--resize", *SMALL)
    assert rc == 0, capsys.readouterr().err
    assert (out / "metrics.json").is_file()


def test_missing_file(palette1d, tmp_path, capsys):
    rc, out = evaluate(tmp_path, "--noise", str(tmp_path / "nope.png"), "--colormap", str(palette1d), *SMALL)
    one_error_line(capsys, rc, out, "nope.png", "does not exist")


def test_mismatched_pair(make_image, map2d, tmp_path, capsys):
    a = make_image("grey8", "a.png", size=8)
    b = make_image("grey8", "b.png", size=16)
    rc, out = evaluate(tmp_path, "--noise", str(a), "--noise", str(b), "--colormap", str(map2d), *SMALL)
    one_error_line(capsys, rc, out, "a.png", "b.png", "same size")


def test_1d_colormap_with_two_noises(make_image, palette1d, tmp_path, capsys):
    a = make_image("grey8", "a.png", size=8)
    b = make_image("grey16", "b.png", size=8)
    rc, out = evaluate(tmp_path, "--noise", str(a), "--noise", str(b), "--colormap", str(palette1d), *SMALL)
    one_error_line(capsys, rc, out, "palette", "1D", "2")


def test_2d_colormap_with_one_noise(make_image, map2d, tmp_path, capsys):
    rc, out = evaluate(tmp_path, "--noise", str(make_image("grey8")), "--colormap", str(map2d), *SMALL)
    one_error_line(capsys, rc, out, "map2d", "2D")


@pytest.mark.parametrize("kind", ["garbage", "truncated_png"])
def test_bad_colormap_file(kind, make_image, tmp_path, capsys):
    cmap = make_image(kind, f"cm_{kind}.png")
    rc, out = evaluate(tmp_path, "--noise", str(make_image("grey8")), "--colormap", str(cmap), *SMALL)
    one_error_line(capsys, rc, out, f"cm_{kind}.png")


def test_bad_palette_json(make_image, tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    rc, out = evaluate(tmp_path, "--noise", str(make_image("grey8")), "--colormap", str(bad), *SMALL)
    one_error_line(capsys, rc, out, "bad.json", "palette")


# --------------------------------------------------------------------------- bad options


@pytest.mark.parametrize("args, needles", [
    (["--preset", "nope"], ["unknown preset 'nope'", "camo"]),
    (["--preset", "camo", "--preset-size", "24"], ["preset size=24", "power of two"]),
    (["--preset", "camo", "--preset-size", "16", "--size", "8", "--footprints", "1,16"],
     ["size 8", "largest footprint 16"]),
    (["--preset", "camo", "--preset-size", "16", "--size", "16", "--footprints", "1,3"],
     ["footprint 3"]),
    (["--preset", "camo", "--footprints", "1,x"], ["--footprints", "1,x"]),
    (["--preset", "camo", "--size", "0"], ["--size", "from 1 to 65,536"]),
    (["--preset", "camo", "--probes", "-1"], ["--probes"]),
    (["--preset", "camo", "--moments", "median"], ["--moments", "median"]),
    (["--preset", "camo", "--channel", "r"], ["--preset", "--channel"]),
    (["--noise", "a.png"], ["--colormap"]),
    ([], ["--preset", "--noise"]),
    (["--preset", "camo", "--bogus"], ["unrecognized arguments: --bogus"]),
])
def test_bad_options(args, needles, tmp_path, capsys):
    rc, out = evaluate(tmp_path, *args)
    one_error_line(capsys, rc, out, *needles)


def test_three_noises(make_image, palette1d, tmp_path, capsys):
    n = str(make_image("grey8"))
    rc, out = evaluate(tmp_path, "--noise", n, "--noise", n, "--noise", n, "--colormap", str(palette1d), *SMALL)
    one_error_line(capsys, rc, out, "3 --noise", "1 or 2")


def test_no_command(capsys):
    assert cli.main([]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("micropatterns: error: ") and "COMMAND" in lines[0]


@pytest.mark.parametrize("kind, needle", [("missing", "does not exist"), ("npy_nan", "NaN")])
def test_console_process(kind, needle, make_image, palette1d, tmp_path):
    """The real process: status 2, one line, no traceback."""
    noise = tmp_path / "missing.png" if kind == "missing" else make_image(kind)
    out = tmp_path / "out"
    proc = subprocess.run(
        [sys.executable, "-m", "micropatterns.cli", "evaluate", "--noise", str(noise), "--colormap",
         str(palette1d), *SMALL, "--out", str(out)],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 2
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("micropatterns: error: ") and needle in lines[0], proc.stderr
    assert not out.exists()


# --------------------------------------------------------------------------- odd but valid


@pytest.mark.parametrize("kind", ["grey8", "grey16", "rgba", "palette", "jpeg", "jpeg_grey", "la", "rgb16", "npy2d"])
def test_image_kinds_work(kind, make_image, palette1d, tmp_path, capsys):
    rc, out = evaluate(tmp_path, "--noise", str(make_image(kind, size=16)), "--colormap", str(palette1d), *SMALL)
    assert rc == 0, capsys.readouterr().err
    m = json.loads((out / "metrics.json").read_text())
    assert m["channels"] == 1 and len(m["rows"]) == 2


def test_pair_of_kinds_with_2d_map_and_channel(make_image, map2d, tmp_path, capsys):
    a, b = make_image("grey16", size=16), make_image("rgba", size=16)
    rc, out = evaluate(tmp_path, "--noise", str(a), "--noise", str(b), "--colormap", str(map2d),
                       "--channel", "g", *SMALL)
    assert rc == 0, capsys.readouterr().err
    m = json.loads((out / "metrics.json").read_text())
    assert m["channels"] == 2 and m["inputs"] == [str(a), str(b)]


@pytest.mark.parametrize("seed", ["-1", "4294967296", "1.5"])
def test_bad_seed_is_a_usage_error(seed, tmp_path, capsys):
    """--seed outside 0..2^32-1 is one line and exit 2, not an internal error (issue 16)."""
    out = tmp_path / "x"
    rc = cli.main(["evaluate", "--preset", "green", "--preset-size", "16", "--size", "16", "--footprints", "1",
                   "--seed", seed, "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "--seed" in err[0] and "internal error" not in err[0], err
    assert not out.exists()


@pytest.mark.parametrize("scale, rc", [(1e300, 2), (1e17, 0)])
def test_no_gaussianize_huge_values(tmp_path, capsys, scale, rc):
    """Huge example values without Gaussianisation: past the float32 moment chains' range one
    clear line (exit 2), within it a run with no RuntimeWarning (issue 16)."""
    import warnings

    noise = tmp_path / "big.npy"
    np.save(noise, np.random.default_rng(0).random((16, 16)) * scale)
    cmap = tmp_path / "map.png"
    Image.new("RGB", (8, 8), (40, 120, 60)).save(cmap)
    out = tmp_path / "out"
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)   # a warning would end as an internal error
        got = cli.main(["evaluate", "--noise", str(noise), "--noise", str(noise), "--colormap", str(cmap),
                        "--no-gaussianize", "--size", "16", "--footprints", "1,4", "--spp", "4", "--quiet",
                        "--out", str(out)])
    err = capsys.readouterr().err
    assert got == rc, err
    if rc == 2:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and "--no-gaussianize" in lines[0] and "big.npy" in lines[0], lines
        assert not out.exists()


def test_sigterm_leaves_no_partial_output(tmp_path):
    """Issue 16: SIGTERM unwinds like Ctrl-C, so the temporary output directory is deleted."""
    out = tmp_path / "ev"
    cmd = [sys.executable, "-m", "micropatterns.cli", "evaluate", "--preset", "camo", "--preset-size", "256",
           "--size", "256", "--footprints", "1,2,4", "--quiet", "--out", str(out)]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    # Wait until the temporary directory exists: the run is inside atomic_directory.
    deadline = time.monotonic() + 60
    while not list(tmp_path.glob(".ev.*.tmp")) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert proc.poll() is None, "evaluate finished before it could be terminated"
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and err.strip().splitlines()[-1] == "micropatterns: error: interrupted", err
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_stale_temporaries_of_a_killed_run_are_cleaned(tmp_path):
    """A SIGKILLed run leaves its temporary (with the partial marker of a dead pid) and,
    mid-swap, the previous output renamed aside: the next run deletes the first and puts the
    second back, and never touches a look-alike it did not write."""
    out = tmp_path / "b"
    stale = tmp_path / ".b.abc123.tmp"
    stale.mkdir()
    (stale / PARTIAL).write_text(json.dumps({"pid": 2**22 + 12345}))   # no such process
    foreign = tmp_path / ".b.user.tmp"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    aside = tmp_path / ".b.old-0123"
    aside.mkdir()
    (aside / MARKER).write_text(json.dumps({"kind": "bake", "paths": ["x.bin"]}))
    (aside / "x.bin").write_text("previous output")
    with atomic_directory(out, kind="bake") as tmp:
        (tmp / "y.bin").write_text("new")
    assert not stale.exists() and (foreign / "notes.txt").read_text() == "mine"
    assert not aside.exists() and (out / "y.bin").read_text() == "new"


def test_a_fifo_is_not_an_image(tmp_path, capsys):
    fifo = tmp_path / "n.png"
    os.mkfifo(fifo)
    assert cli.main(["evaluate", "--noise", str(fifo), "--colormap", str(fifo), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a regular file" in err[0]


@pytest.mark.parametrize("out, words", [("", "is empty"), ("a" * 300, "300 bytes")])
def test_empty_or_too_long_output_names(tmp_path, capsys, monkeypatch, out, words):
    monkeypatch.chdir(tmp_path)
    for argv in (["evaluate", "--preset", "green", "--preset-size", "64", "--size", "16", "--footprints", "1",
                  "--quiet", "--out", out],
                 ["render", "--preset", "green", "--preset-size", "64", "--size", "16x16", "--quiet", "-o", out]):
        assert cli.main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0], err
    assert list(tmp_path.iterdir()) == []


def test_nested_manifest_and_vanishing_std_are_one_line(tmp_path, capsys):
    """Issue 16: a deeply nested manifest.json (render --bake) and an example whose variance
    underflows float32 (--no-gaussianize) end in one line naming the fix, not exit 3 or a
    constant-looking bake."""
    bake = tmp_path / "b"
    assert cli.main(["bake", "--preset", "green", "--preset-size", "32", "-o", str(bake), "--quiet"]) == 0
    text = (bake / "manifest.json").read_text()
    (bake / "manifest.json").write_text(text.rstrip()[:-1] + ', "deep": ' + "[" * 100000 + "]" * 100000 + "}")
    capsys.readouterr()
    assert cli.main(["render", "--bake", str(bake), "--size", "16x16", "-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nested too deeply" in err[0]
    a = np.full((64, 64), 1e-310)
    a[3, 3] = 2e-310
    np.save(tmp_path / "tiny.npy", a)
    (tmp_path / "cm.json").write_text('{"keys": [[0.0, "#000000"], [1.0, "#ffffff"]]}')
    assert cli.main(["bake", "--no-gaussianize", "--noise", str(tmp_path / "tiny.npy"), "--colormap",
                     str(tmp_path / "cm.json"), "-o", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "standard deviation" in err[0] and "--no-gaussianize" in err[0]
    assert not (tmp_path / "o").exists() and not (tmp_path / "x.png").exists()


@pytest.mark.parametrize("command", ["bake", "render", "evaluate"])
def test_max_pixels_refuses_big_inputs_from_their_header(command, make_image, palette1d, tmp_path, capsys):
    """--max-pixels (issue 16): past it, one line with the estimate, before any decoding."""
    noise = make_image("grey16", size=64)
    out = tmp_path / "x"
    tail = {"bake": ["-o", str(out)], "render": ["-o", str(out / "a.png"), "--size", "16x16"],
            "evaluate": ["--out", str(out), "--size", "16", "--footprints", "1"]}[command]
    rc = cli.main([command, "--noise", str(noise), "--colormap", str(palette1d), "--max-pixels", "1000", *tail])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "4,096 pixels" in err[0] and "--max-pixels 1,000" in err[0], err
    assert "GB" in err[0] and not out.exists()
    rc = cli.main([command, "--preset", "green", "--preset-size", "64", "--max-pixels", "1000", *tail])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "--preset-size 64" in err[0], err


def test_the_memory_estimate_reads_headers_only(tmp_path):
    """A PNG whose header claims 60000² is priced from the header, never decoded."""
    import struct
    import zlib

    from micropatterns.errors import MicropatternsError
    from micropatterns.io.budget import DEFAULT_MAX_PIXELS, check_inputs, header_size

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    png = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 60000, 60000, 8, 0, 0, 0, 0)) + chunk(b"IEND", b"")
    p = tmp_path / "liar.png"
    p.write_bytes(png)
    assert header_size(p) == (60000, 60000)
    with pytest.raises(MicropatternsError, match="3,600,000,000 pixels"):
        check_inputs([p], None, DEFAULT_MAX_PIXELS)


@pytest.mark.parametrize("args, needle", [
    (["--preset", "camo", "--frames", "8"], "--frames is the temporal filter's"),
    (["--preset", "camo", "--filter", "temporal", "--frames", "5000"], "from 1 to 4096"),
    (["--preset", "phasor-sine", "--route", "procedural", "--filter", "temporal"], "moment pyramid"),
    (["--preset", "phasor-sine", "--route", "procedural", "--filter", "temporal", "--backend", "cpu"], "moment pyramid"),
])
def test_temporal_misuse_is_one_line(args, needle, tmp_path, capsys):
    out = tmp_path / "t.png"
    rc = cli.main(["render", *args, "--size", "16x16", "--preset-size", "32", "-o", str(out), "-q"])
    one_error_line(capsys, rc, out, needle)
