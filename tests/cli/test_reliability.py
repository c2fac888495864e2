"""Issue 29's CLI and API items, one test each (each failed on main 6c9658d: the docstrings
say how), and a fuzz of the numbers: a result or one MicropatternsError, warnings as errors."""

from __future__ import annotations

import json
import os
import signal
import time
import warnings

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import micropatterns as mp
from micropatterns.cli import app as cli
from micropatterns.core.pattern import Pattern
from micropatterns.core.colormap import Colormap
from micropatterns.design.spec import parse_design
from micropatterns.errors import MicropatternsError
from micropatterns.export.encodings import BakeSettings
from micropatterns.io.images import read_image

TINY = ["--preset", "green", "--preset-size", "64"]


def _one_line(capsys, rc, *needles):
    err = capsys.readouterr().err
    assert rc == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    for n in needles:
        assert n in err, (n, err)
    return err


@pytest.fixture
def alarm():
    """A read that blocks (a FIFO on main) fails the test after 20 s instead of hanging it."""
    def ring(signum, frame):
        raise TimeoutError("blocked")
    old = signal.signal(signal.SIGALRM, ring)
    signal.alarm(20)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, old)


# ------------------------------------------------------------------------------ 1, 2: priced, ranged

def test_1_evaluate_is_priced_before_any_work(tmp_path, capsys):
    """Main grew to 20.8 GB on --size 1000000000; 65536 (in range) is priced in memory."""
    out = tmp_path / "o"
    t = time.perf_counter()
    _one_line(capsys, cli.main(["evaluate", "--size", "1000000000", "--footprints", "1", *TINY, "--out", str(out)]),
              "--size", "from 1 to 65,536")
    _one_line(capsys, cli.main(["evaluate", "--size", "65536", "--footprints", "1", *TINY, "--out", str(out)]),
              "4,294,967,296 pixels", "GB", "--max-memory")
    _one_line(capsys, cli.main(["evaluate", "--size", "4096", "--footprints", "1", "--spp", "65536", *TINY,
                                "--max-memory", "4096", "--out", str(out)]), "samples", "--spp")
    assert time.perf_counter() - t < 10 and not out.exists() and not list(tmp_path.iterdir())


@pytest.mark.parametrize("option, value", [("--table-first", "1e-300"), ("--table-keep", "1e9"),
                                           ("--table-first", "nan"), ("--aniso", "0"), ("--probes", "65")])
def test_2_bake_numbers_are_ranged_when_parsed(tmp_path, capsys, option, value):
    """Main baked --table-first 1e-300 to 4.4 GB with overflow warnings and took --table-keep 1e9."""
    _one_line(capsys, cli.main(["bake", option, value, *TINY, "-o", str(tmp_path / "b")]), option, "from ")
    with pytest.raises(MicropatternsError, match="from 0.25 to 64"):
        BakeSettings(table_first=1e-300)


# ------------------------------------------------------------------------------ 3, 9: the API

API_CASES = [
    (lambda: mp.load_preset("green", 2**16), "GB"),
    (lambda: mp.spectral_noise(size=2**15), "GB"),
    (lambda: mp.load_preset("green", 16.0), "size"),
    (lambda: mp.spectral_noise(size=0), "size"),
    (lambda: mp.spectral_noise(size=-4), "size"),
    (lambda: mp.spectral_noise(frequency=0), "frequency"),
    (lambda: mp.spectral_noise(bandwidth=0), "bandwidth"),
    (lambda: mp.spectral_noise(frequency=float("nan")), "frequency"),
    (lambda: mp.gabor_pair(bandwidth=0), "bandwidth"),
    (lambda: mp.gabor_pair(size=1), "size"),
    (lambda: mp.srgb_to_linear(float("nan")), "srgb_to_linear"),
    (lambda: mp.NoiseField.from_arrays(None), "arrays"),
    (lambda: mp.load_preset("camo", 16).colour_of_moments(np.zeros(2), np.zeros(2)), "cov"),
    (lambda: mp.load_preset("camo", 16).reference(np.zeros((1, 2)), np.full((1, 2), 0.01), np.full((1, 2), 0.01),
                                                 spp=65537), "65536"),
]


@pytest.mark.parametrize("call, name", API_CASES)
def test_3_9_api_arguments_are_one_error_naming_them(call, name):
    """Main: MemoryError, TypeError, ZeroDivisionError, numpy's errors, NaN arrays with
    RuntimeWarnings, or (spp=65537) no error at all."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(MicropatternsError, match=name):
            call()


# ------------------------------------------------------------------------------ 5: the one opener

@pytest.mark.parametrize("argv", [["bake", "--design", "{fifo}", "-o", "{out}"],
                                  ["evaluate", "--design", "{fifo}", "--out", "{out}"],
                                  ["render", "--design", "{fifo}", "-o", "{out}.png"],
                                  ["evaluate", "--noise", "{noise}", "--colormap", "{fifo}.json", "--out", "{out}"]])
def test_5_a_fifo_is_refused_not_waited_on(tmp_path, capsys, alarm, argv):
    """Main blocked in open() on each of these (only PNG inputs checked for a FIFO)."""
    os.mkfifo(tmp_path / "f")
    os.mkfifo(tmp_path / "f.json")
    np.save(tmp_path / "n.npy", np.random.default_rng(0).random((16, 16)))
    fill = {"fifo": str(tmp_path / "f"), "out": str(tmp_path / "o"), "noise": str(tmp_path / "n.npy")}
    _one_line(capsys, cli.main([a.format(**fill) for a in argv]), "not a regular file")
    with pytest.raises(MicropatternsError, match="not a regular file"):
        Colormap.load(tmp_path / "f.json")


# ------------------------------------------------------------------------------ 6: integral floats

@pytest.mark.parametrize("size", ["64.0", "6.4e1"])
def test_6_a_design_size_of_64_0_is_size_64(size):
    """Main passed 64.0 (== 64) through `in SIZES` and exited 3 in numpy ("n should be an integer")."""
    doc = '{"format": "micropatterns-design", "size": %s, "seed": 3.0, "noise": {"noise1": {}}, ' \
          '"colormap": {"stops": [[0, "#000000"], [1, "#ffffff"]]}}'
    d = parse_design(doc % size)
    assert d.size == 64 and type(d.size) is int and d.seed == 3 and d.digest() == parse_design(doc % "64").digest()
    with pytest.raises(MicropatternsError, match="size: 64.5"):
        parse_design(doc % "64.5")


# ------------------------------------------------------------------------------ 8: .npy dtypes

def test_8_npy_bool_and_inexact_integers_are_refused(tmp_path):
    """Main took bool and any int64 silently; integers are used as they are (documented), exactly."""
    np.save(tmp_path / "b.npy", np.eye(8, dtype=bool))
    np.save(tmp_path / "big.npy", np.full((8, 8), 2**60, dtype=np.int64))
    np.save(tmp_path / "ok.npy", np.arange(64, dtype=np.int64).reshape(8, 8))
    with pytest.raises(MicropatternsError, match="bool"):
        read_image(tmp_path / "b.npy")
    with pytest.raises(MicropatternsError, match="2\\*\\*53"):
        read_image(tmp_path / "big.npy")
    assert read_image(tmp_path / "ok.npy").max() == 63.0


# ------------------------------------------------------------------------------ 17

def test_17_bench_checks_its_outputs_before_it_runs(tmp_path, capsys, monkeypatch):
    """Main overwrote an existing --json file and refused a folder after the benchmark."""
    monkeypatch.setattr(cli, "run_bench", lambda **kw: pytest.fail("the benchmark ran"))
    (tmp_path / "b.json").write_text("mine")
    (tmp_path / "d.json").mkdir()
    _one_line(capsys, cli.main(["bench", "--quick", "--json", str(tmp_path / "b.json")]), "exists", "--force")
    _one_line(capsys, cli.main(["bench", "--quick", "--json", str(tmp_path / "d.json")]), "is a directory")
    assert (tmp_path / "b.json").read_text() == "mine"


def test_17_the_first_sigterm_disarms_the_second():
    """The race of the issue's reproduction, made deterministic: once the first TERM has
    become an interrupt, a second one is ignored (on main the handler stayed armed, so a
    TERM during the cleanup raised inside it: a traceback and exit -2)."""
    previous = signal.signal(signal.SIGTERM, cli._terminate)
    try:
        with pytest.raises(KeyboardInterrupt):
            cli._terminate(signal.SIGTERM, None)
        assert signal.getsignal(signal.SIGTERM) == signal.SIG_IGN
    finally:
        signal.signal(signal.SIGTERM, previous)


# ------------------------------------------------------------------------------ the fuzz

_NUMBER_TEXT = st.one_of(
    st.integers(-2**70, 2**70).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["1e-300", "1e300", "-0", "0x10", "1_0", " 7 ", "", "nan", "-inf", "64.0", "6.4e1"]))
_OPTIONS = [("evaluate", o) for o in ("--size", "--spp", "--footprints", "--seed", "--probes", "--preset-size",
                                      "--max-pixels", "--max-memory")] + \
           [("bake", o) for o in ("--table-first", "--table-keep", "--aniso", "--probes", "--seed")]


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(_OPTIONS), _NUMBER_TEXT)
def test_fuzz_numeric_options_parse_or_one_error(command_option, text):
    """Every numeric option: parsed into its range, or one UsageError (argparse's own exit
    or a traceback would fail)."""
    command, option = command_option
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            args = cli.build_parser().parse_args([command, option, text])
        except MicropatternsError as e:
            assert "\n" not in str(e) and option in str(e)
            return
    v = getattr(args, option.lstrip("-").replace("-", "_"))
    assert all(np.isfinite(x) for x in (v if isinstance(v, tuple) else (v,)))


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(["size", "seed", "correlation", "noise1.scale", "noise1.bandwidth", "noise1.anisotropy",
                        "noise1.orientation", "resolution"]),
       st.one_of(st.integers(-2**70, 2**70), st.floats(allow_nan=False, allow_infinity=False),
                 st.sampled_from(["1e400", "-1e400", "1e-400", "64.0", "6.4e1", "5e-324"])))
def test_fuzz_design_numbers_parse_or_one_error(field, value):
    """A design's numbers (floats, exponents, huge and tiny): a design, or one error."""
    doc = {"format": "micropatterns-design", "size": 64, "noise": {"noise1": {}, "noise2": {}},
           "colormap": {"keys": [["#000000", "#ffffff"], ["#ff0000", "#00ff00"]]}}
    text = json.dumps(value) if not isinstance(value, str) else value
    where = {"size": doc, "seed": doc, "correlation": doc["noise"], "resolution": doc["colormap"]}.get(field)
    key = field.split(".")[-1]
    if where is None:
        where = doc["noise"]["noise1"]
    where[key] = "@@"
    raw = json.dumps(doc).replace('"@@"', text)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            d = parse_design(raw)
        except MicropatternsError as e:
            assert "\n" not in str(e)
            return
    assert isinstance(d.size, int) and isinstance(d.seed, int)


@settings(max_examples=150, deadline=None)
@given(st.sampled_from(["size", "frequency", "bandwidth", "angle", "anisotropy", "beta"]),
       st.one_of(st.integers(-2**40, 2**14), st.floats(), st.booleans(), st.none()))
def test_fuzz_generators_give_a_result_or_one_error(name, value):
    """spectral_noise / gabor_pair on small grids: finite arrays in [0, 1], or one error."""
    kw = {"size": 16, name: value} if name != "size" else {"size": value}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for fn in (mp.spectral_noise, mp.gabor_pair):
            args = {k: v for k, v in kw.items() if k in ("size", "frequency", "bandwidth", "angle") or
                    fn is mp.spectral_noise}
            if isinstance(args.get("size"), int) and args["size"] > 512:
                args["size"] = 2**20    # a big size is refused, never made
            try:
                out = fn(**args, kind="oriented") if fn is mp.spectral_noise else fn(**args)
            except MicropatternsError as e:
                assert "\n" not in str(e)
                continue
            for a in (out if isinstance(out, tuple) else (out,)):
                assert np.all(np.isfinite(a)) and a.min() >= 0 and a.max() <= 1


@settings(max_examples=100, deadline=None)
@given(st.one_of(st.floats(), st.lists(st.floats(), min_size=0, max_size=5), st.text(max_size=4)),
       st.sampled_from(["srgb_to_linear", "linear_to_srgb"]))
def test_fuzz_srgb_conversions(value, name):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            out = getattr(mp, name)(value)
        except MicropatternsError as e:
            assert "\n" not in str(e)
            return
    assert np.all(np.isfinite(out))


def test_colour_of_moments_still_broadcasts():
    p = mp.load_preset("camo", 16)
    assert isinstance(p, Pattern)
    assert p.colour_of_moments(np.zeros((3, 2)), np.eye(2) * 0.1).shape == (3, 3)


@pytest.mark.parametrize("side", [60000, 65000])
def test_17_a_huge_upload_names_the_viewers_bound(side):
    """Main: Pillow's bomb error hid the header's size, so the loader answered "at most
    8192x8192"; the bound is the viewer's 2048²."""
    import io as _io

    from PIL import Image
    from conftest import patch_png_size

    from micropatterns.viewer.cache import check_pixels

    buf = _io.BytesIO()
    Image.new("L", (4, 4)).save(buf, format="PNG")
    with pytest.raises(MicropatternsError, match=rf"{side}x{side} \(.*\): the viewer takes images of at most 2048x2048 pixels"):
        check_pixels(patch_png_size(buf.getvalue(), side, side), "n.png", "noise")


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.one_of(st.floats(), st.integers(-3, 3), st.booleans()),
                          st.sampled_from(["#000000", "#ffffff", [0.5, 0.5, 0.5], [2, 0, 0], "red"])),
                max_size=5),
       st.one_of(st.integers(-2, 70000), st.floats(), st.booleans()), st.booleans())
def test_fuzz_palettes_give_a_map_or_one_error(keys, resolution, smooth):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            cm = Colormap.from_palette([list(k) for k in keys], resolution=resolution, smooth=smooth)
        except MicropatternsError as e:
            assert "\n" not in str(e)
            return
    assert np.all(np.isfinite(cm.texels))


@settings(max_examples=40, deadline=None)
@given(st.one_of(st.integers(-2**40, 2**40), st.floats(), st.booleans(), st.none()),
       st.one_of(st.integers(-5, 2**33), st.floats(), st.none()))
def test_fuzz_load_preset_sizes_and_seeds(size, seed):
    """Sizes past 64 are refused or, when in range, swapped for 16 (the fuzz is about the
    checks, not about making big patterns)."""
    if isinstance(size, int) and not isinstance(size, bool) and 16 < size <= 8192 and not size & (size - 1):
        size = 16
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            p = mp.load_preset("green", size, seed)
        except MicropatternsError as e:
            assert "\n" not in str(e)
            return
    assert p.field.side == 16
