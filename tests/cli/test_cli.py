"""The ``micropatterns`` command: evaluate's outputs and metrics.json, help texts, bench, demo."""

from __future__ import annotations

import contextlib
import html
import io
import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from PIL import Image

from micropatterns.cli import app as cli
from micropatterns.experiments.evaluate import VARIANT_LABELS, VARIANTS
from micropatterns.io.atomic import MARKER

FIGURES = (
    "fig00_overview.png", "fig01_mean.png", "fig02_variance.png", "fig03_std.png",
    "fig04_exact_exact.png", "fig05_approx_exact.png", "fig06_exact_approx.png", "fig07_approx_approx.png",
)
OUTPUTS = set(FIGURES) | {"error_vs_footprint.svg", "metrics.json", "index.html"}
#: What an evaluate folder holds: its outputs and the marker saying micropatterns wrote them.
WRITTEN = OUTPUTS | {MARKER}
ROW_KEYS = {"footprint", "pixels", "spp", "mean_rmse", "std_rmse", "var_rmse",
            "color_rmse", "color_rmse_srgb", "color_delta_e", "cost"}
SIZE, FOOTPRINTS = 64, (1, 4, 16)


@pytest.fixture(scope="module")
def camo_run(tmp_path_factory):
    """One small evaluate run shared by the output checks: (out dir, stdout)."""
    out = tmp_path_factory.mktemp("evaluate") / "out"
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):  # capsys is function-scoped
        rc = cli.main(["evaluate", "--preset", "camo", "--preset-size", "64", "--size", str(SIZE),
                       "--footprints", ",".join(map(str, FOOTPRINTS)), "--out", str(out)])
    assert rc == 0
    return out, buf.getvalue()


def assert_finite_non_negative(x):
    assert isinstance(x, float) and math.isfinite(x) and x >= 0.0, x


def check_metrics(m: dict, *, size: int, channels: int, footprints, inputs: int):
    """metrics.json has exactly the documented shape."""
    assert set(m) - {"settings"} == {"size", "channels", "colormap", "inputs", "rows"}
    assert m["size"] == size and isinstance(m["size"], int)
    assert m["channels"] == channels and isinstance(m["channels"], int)
    assert isinstance(m["colormap"], str) and m["colormap"]
    assert isinstance(m["inputs"], list) and len(m["inputs"]) == inputs
    assert all(isinstance(i, str) and i for i in m["inputs"])
    assert isinstance(m["rows"], list) and len(m["rows"]) == len(footprints)
    for row, f in zip(m["rows"], footprints):
        assert set(row) == ROW_KEYS
        assert row["footprint"] == f and isinstance(row["footprint"], int)
        assert row["pixels"] == (size // f) ** 2 and isinstance(row["pixels"], int)
        assert isinstance(row["spp"], int) and row["spp"] >= 1
        cost = row["cost"]
        assert set(cost) == {"probes_per_pixel", "fetches_per_pixel", "max_fetches_per_pixel"}
        assert cost["probes_per_pixel"] >= 1 and cost["fetches_per_pixel"] >= 5 * cost["probes_per_pixel"]
        for key in ("mean_rmse", "std_rmse", "var_rmse"):
            assert isinstance(row[key], list) and len(row[key]) == channels
            for x in row[key]:
                assert_finite_non_negative(x)
        for key in ("color_rmse", "color_rmse_srgb", "color_delta_e"):
            assert isinstance(row[key], dict) and set(row[key]) == set(VARIANTS)
            for x in row[key].values():
                assert_finite_non_negative(x)
    if "settings" in m:
        s = m["settings"]
        assert isinstance(s, dict)
        assert {"probes", "seed", "gaussianized", "moments"} <= set(s)
        assert isinstance(s["gaussianized"], bool) and s["moments"] in ("centred", "raw")


# --------------------------------------------------------------------------- evaluate


def test_evaluate_writes_all_files(camo_run):
    out, _ = camo_run
    assert {p.name for p in out.iterdir()} == WRITTEN
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]  # no temporary left


def test_evaluate_metrics_json_shape(camo_run):
    out, _ = camo_run
    m = json.loads((out / "metrics.json").read_text())
    check_metrics(m, size=SIZE, channels=2, footprints=FOOTPRINTS, inputs=2)
    assert m["settings"]["gaussianized"] is True and m["settings"]["seed"] == 0


def test_evaluate_figures_are_images(camo_run):
    out, _ = camo_run
    # Rows: 4 in the overview, 3 per noise channel in the moment figures, 3 in the colour ones.
    rows = dict.fromkeys(FIGURES, 3) | {"fig00_overview.png": 4} | dict.fromkeys(FIGURES[1:4], 6)
    for name in FIGURES:
        with Image.open(out / name) as im:
            assert im.format == "PNG" and im.mode == "RGB"
            w, h = im.size
            assert 3 * 128 < w < 3 * 128 + 300  # three footprint columns of 128-pixel tiles + labels
            assert rows[name] * 128 < h < rows[name] * 128 + 100


def test_evaluate_svg_and_page(camo_run):
    out, _ = camo_run
    svg = ET.parse(out / "error_vs_footprint.svg").getroot()
    lines = svg.findall("{http://www.w3.org/2000/svg}polyline")
    assert len(lines) == len(VARIANTS)
    assert all(len(p.get("points").split()) == len(FOOTPRINTS) for p in lines)
    page = (out / "index.html").read_text()
    for name in OUTPUTS - {"index.html"}:
        assert f'"{name}"' in page
    assert "<table>" in page


def test_evaluate_prints_summary(camo_run):
    _, stdout = camo_run
    header = stdout.splitlines()[0].split()
    assert header == ["footprint", "naive", "approx_approx", "exact_exact", "naive/approx", "fetches/px"]
    assert len([ln for ln in stdout.splitlines() if ln.split() and ln.split()[0].isdigit()]) == len(FOOTPRINTS)


def test_evaluate_replaces_its_own_output_only(tmp_path, capsys):
    """A folder micropatterns did not write is refused and kept; --force replaces it; an
    earlier evaluate output is replaced; a file added to it makes the folder refused again."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "thesis.txt").write_text("precious")
    args = ["evaluate", "--preset", "green", "--preset-size", "16", "--size", "16", "--footprints", "1,4",
            "--spp", "4", "--probes", "1", "--moments", "raw", "--no-gaussianize", "--quiet", "--out", str(out)]
    assert cli.main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "was not written by micropatterns" in err[0] and "--force" in err[0], err
    assert sorted(p.name for p in out.iterdir()) == ["thesis.txt"]
    assert (out / "thesis.txt").read_text() == "precious"
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary left
    assert cli.main([*args, "--force"]) == 0
    assert {p.name for p in out.iterdir()} == WRITTEN
    m = json.loads((out / "metrics.json").read_text())
    check_metrics(m, size=16, channels=1, footprints=(1, 4), inputs=1)
    assert all(r["spp"] == 4 for r in m["rows"])
    assert m["settings"]["probes"] == 1 and m["settings"]["moments"] == "raw"
    assert m["settings"]["gaussianized"] is False
    assert cli.main(args) == 0  # its own earlier output: replaced
    (out / "notes.txt").write_text("mine")
    assert cli.main(args) == 2
    assert "'notes.txt'" in capsys.readouterr().err and (out / "notes.txt").read_text() == "mine"
    assert cli.main(["bake", "--preset", "green", "--preset-size", "16", "--quiet", "-o", str(out)]) == 2
    assert (out / "notes.txt").exists() and (out / "metrics.json").exists()


# --------------------------------------------------------------------------- help


@pytest.mark.parametrize("command", [[], ["evaluate"], ["demo"], ["bench"]])
def test_help_has_examples(command, capsys):
    assert cli.main([*command, "--help"]) == 0
    out = capsys.readouterr().out
    assert "Examples" in out and "micropatterns" in out


# --------------------------------------------------------------------------- bench


def test_bench_precompute_quick_gives_the_stages(tmp_path, capsys):
    path = tmp_path / "pre.json"
    assert cli.main(["bench", "--precompute", "--quick", "--quiet", "--json", str(path)]) == 0
    out = capsys.readouterr().out
    assert "Gaussianisation" in out and "moment pyramids" in out and "encoding" in out and "noise edit" in out
    r = json.loads(path.read_text())
    assert r["bench"] == "precompute" and r["example_size"] == 64 and r["colormap_size"] == [256, 256]
    assert set(r["stages_s"]) == {"gaussianisation", "pyramids", "colour_table", "build", "encoding", "bake"}
    assert all(v > 0 for v in r["stages_s"].values()) and r["noise_edit"]["median_s"] > 0
    assert set(r["stages_cpu_s"]) == set(r["stages_s"]) and r["noise_edit"]["median_cpu_s"] > 0
    assert len(r["load"]["before"]) == 3


def test_bench_precompute_is_alone(capsys):
    assert cli.main(["bench", "--precompute", "--backend", "gpu"]) == 2
    err = capsys.readouterr().err
    assert "--precompute" in err and "Traceback" not in err


@pytest.mark.parametrize("other", [["--precompute"], ["--backend", "gpu"], ["--three", "."]])
def test_bench_first_frame_is_alone(capsys, other):
    # Two modes at once would run one of them silently: one line naming the first-frame bench.
    assert cli.main(["bench", "--first-frame", *other]) == 2
    err = capsys.readouterr().err
    assert "--first-frame" in err and "Traceback" not in err


def test_bench_preset_needs_first_frame(capsys):
    # --preset picks only the first-frame bench's pattern: elsewhere it would be ignored silently.
    assert cli.main(["bench", "--preset", "ridges"]) == 2
    err = capsys.readouterr().err
    assert "--first-frame" in err and "Traceback" not in err


def test_bench_link_needs_first_frame_and_a_rate(capsys):
    # --link throttles only the first-frame bench's downloads: elsewhere it would be ignored silently.
    assert cli.main(["bench", "--link", "50"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--first-frame" in err and "Traceback" not in err and len(err.splitlines()) == 1
    for bad in ("0", "-5", "inf", "fast"):
        assert cli.main(["bench", "--first-frame", "--link", bad]) == 2
        err = capsys.readouterr().err.strip()
        assert "--link" in err and "Traceback" not in err and len(err.splitlines()) == 1, err


def test_bench_quick_writes_json(tmp_path, capsys):
    path = tmp_path / "sub" / "bench.json"
    assert cli.main(["bench", "--quick", "--json", str(path)]) == 0
    out = capsys.readouterr().out
    assert "points/s" in out and "colour table" in out
    r = json.loads(path.read_text())
    assert set(r) == {"backend", "quick", "precompute", "throughput", "memory", "machine"}
    assert r["backend"] == "cpu" and r["quick"] is True
    for key in ("field_s", "table_s", "total_s"):
        assert r["precompute"][key] > 0
    modes = [(t["mode"], t["probes"]) for t in r["throughput"]]
    assert ("sample", None) in modes and ("filtered", 1) in modes and ("filtered", 2) in modes
    assert ("filtered", 4) in modes and any(m == "naive" for m, _ in modes)
    assert all(t["points_per_s"] > 0 and t["footprint"] == 8 for t in r["throughput"])
    mem = r["memory"]
    assert mem["color_table_bytes"] > 0 and mem["moment_pyramid_bytes"] > 0 and mem["color_table_texels"] > 0
    assert r["machine"]["cpu_count"] >= 1 and r["machine"]["numpy"]
    assert not [p for p in path.parent.iterdir() if p.name != "bench.json"]


def test_bench_unknown_backend_is_one_line_error(capsys):
    assert cli.main(["bench", "--backend", "vulkan"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("micropatterns: error: ") and "vulkan" in err[0]


# --------------------------------------------------------------------------- demo


def test_demo_quick(tmp_path, capsys):
    out = tmp_path / "demo"
    assert cli.main(["demo", "--quick", "--out", str(out)]) == 0
    assert "naive/approx" in capsys.readouterr().out
    page = (out / "index.html").read_text()
    gallery = sorted(p.name for p in (out / "gallery").iterdir())
    assert gallery == ["camo.png", "green.png"]
    for name in gallery:
        assert f"gallery/{name}" in page
    assert "evaluate/index.html" in page
    # The curves' words are on the demo page itself (tests/experiments/test_demo_page.py reads it).
    for v in ("naive", "exact_exact", "approx_approx"):
        assert html.escape(VARIANT_LABELS[v]) in page, v
    svg = (out / "evaluate" / "error_vs_footprint.svg").read_text()
    assert html.escape(f"exact_exact: {VARIANT_LABELS['exact_exact']}") in svg
    assert {p.name for p in (out / "evaluate").iterdir()} == WRITTEN
    m = json.loads((out / "evaluate" / "metrics.json").read_text())
    check_metrics(m, size=32, channels=2, footprints=(1, 4, 16), inputs=2)


# --------------------------------------------------------------------------- failures


def test_internal_error_is_one_line_exit_3(monkeypatch, capsys):
    def boom(args):
        raise RuntimeError("something\nbroke")

    monkeypatch.setattr(cli, "cmd_bench", boom)
    monkeypatch.delenv("MICROPATTERNS_DEBUG", raising=False)
    assert cli.main(["bench"]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["micropatterns: internal error: RuntimeError: something broke "
                   "(set MICROPATTERNS_DEBUG=1 for the traceback)"]
    monkeypatch.setenv("MICROPATTERNS_DEBUG", "1")
    with pytest.raises(RuntimeError):
        cli.main(["bench"])


def test_interrupt_is_exit_2(monkeypatch, capsys):
    def stop(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "cmd_bench", stop)
    assert cli.main(["bench"]) == 2
    assert capsys.readouterr().err.strip().splitlines() == ["micropatterns: error: interrupted"]


def test_failure_mid_run_leaves_no_output(tmp_path, monkeypatch, capsys):
    """A failure after some footprints are done leaves neither the output nor a temporary."""
    import micropatterns.experiments.evaluate as ev

    real = ev.evaluate_footprint
    calls = []

    def flaky(*a, **kw):
        calls.append(1)
        if len(calls) == 2:
            raise MemoryError
        return real(*a, **kw)

    monkeypatch.setattr(ev, "evaluate_footprint", flaky)
    out = tmp_path / "out"
    args = ["evaluate", "--preset", "green", "--preset-size", "16", "--size", "16", "--footprints", "1,4",
            "--out", str(out)]
    assert cli.main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "out of memory" in err[0]
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- the authors' data


@pytest.mark.authors
def test_evaluate_authors_inputs(authors_dir: Path, tmp_path, capsys):
    out = tmp_path / "authors"
    noises = [authors_dir / "noise_256_2.png", authors_dir / "noise_256_4.png"]
    cmap = authors_dir / "colormap" / "cm1.png"
    args = ["evaluate", "--noise", str(noises[0]), "--noise", str(noises[1]), "--colormap", str(cmap),
            "--size", "256", "--spp", "16", "--out", str(out)]
    assert cli.main(args) == 0
    assert {p.name for p in out.iterdir()} == WRITTEN
    m = json.loads((out / "metrics.json").read_text())
    check_metrics(m, size=256, channels=2, footprints=(1, 2, 4, 8, 16, 32, 64, 128), inputs=2)
    assert m["inputs"] == [str(p) for p in noises] and m["colormap"] == str(cmap)


def test_evaluate_realtime_is_the_gpu_default(tmp_path, capsys):
    """--realtime evaluates REALTIME on the CPU path and records it and its cost."""
    from micropatterns.render import REALTIME
    from micropatterns.core.settings import REALTIME_FIELDS

    out = tmp_path / "rt"
    assert cli.main(["evaluate", "--preset", "camo", "--preset-size", "64", "--size", "32",
                     "--footprints", "4,16", "--realtime", "--quiet", "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    s = m["settings"]
    assert s["estimator"].startswith("realtime")
    assert {k: s[k] for k in REALTIME_FIELDS} == REALTIME.keywords(REALTIME_FIELDS)
    # square footprints over 2 texels: split into 2 x 2 probes, each 3 moment + 4 colour-table
    # fetches (the gradient floor fetches nothing)
    assert [r["cost"]["fetches_per_pixel"] for r in m["rows"]] == [28.0, 28.0]
    assert "fetches/px" in capsys.readouterr().out
    default = tmp_path / "auto"
    assert cli.main(["evaluate", "--preset", "camo", "--preset-size", "64", "--size", "32",
                     "--footprints", "16", "--quiet", "--out", str(default)]) == 0
    auto = json.loads((default / "metrics.json").read_text())
    assert auto["settings"]["estimator"] == "custom" and auto["rows"][0]["cost"]["probes_per_pixel"] > 1


@pytest.mark.parametrize("extra, named", [(["--probes", "2"], "--probes"),
                                          (["--subtexel-covariance"], "--subtexel-covariance"),
                                          (["--shading", "specular"], "--shading specular")])
def test_evaluate_realtime_refuses_other_settings(tmp_path, capsys, extra, named):
    out = tmp_path / "x"
    assert cli.main(["evaluate", "--preset", "camo", "--realtime", *extra, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--realtime" in err[0] and named in err[0], err
    assert not out.exists()
