"""`micropatterns render` and `micropatterns bench --backend gpu`, end to end through the CLI."""

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from micropatterns.cli import app as cli
from micropatterns.core.metrics import psnr


def _png(path):
    return np.asarray(Image.open(path).convert("RGB"), dtype=np.float64)


BASE = ["render", "--preset", "camo", "--preset-size", "64", "--size", "48x32"]


def test_every_mode_writes_a_png(tmp_path, capsys):
    outs = {}
    for mode in ("unfiltered", "naive", "ours", "reference"):
        out = tmp_path / f"{mode}.png"
        assert cli.main(BASE + ["--camera", "grazing", "--filter", mode, "--spp", "16", "-o", str(out)]) == 0
        outs[mode] = _png(out)
        assert outs[mode].shape == (32, 48, 3)
    assert not np.array_equal(outs["unfiltered"], outs["ours"])
    assert "wrote" in capsys.readouterr().out


def test_gpu_and_cpu_backends_agree(tmp_path):
    imgs = []
    for backend in ("gpu", "cpu"):
        out = tmp_path / f"{backend}.png"
        assert cli.main(BASE + ["--camera", "oblique", "--backend", backend, "-o", str(out)]) == 0
        imgs.append(_png(out))
    assert psnr(*imgs) >= 40.0


def test_sweep_and_compare(tmp_path, capsys):
    out = tmp_path / "sweep.png"
    assert cli.main(BASE + ["--camera", "sweep", "--footprint", "4", "-o", str(out)]) == 0
    out = tmp_path / "compare.png"
    assert cli.main(BASE + ["--camera", "grazing", "--size", "32x32", "--compare", "--spp", "16",
                            "-o", str(out)]) == 0
    img = _png(out)
    assert img.shape[1] > 4 * 32 and img.shape[0] > 32  # four tiles and their captions
    # The line names the size of the file written, not the --size of one tile.
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert f"({img.shape[1]}x{img.shape[0]}, comparison," in last, last


def test_bad_render_options_are_one_line(tmp_path, capsys):
    for extra in (["--camera", "bogus"], ["--size", "0x10"], ["--scale", "-1"], ["--filter", "magic"]):
        assert cli.main(BASE + extra + ["-o", str(tmp_path / "x.png")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("micropatterns: error: "), err
    assert not (tmp_path / "x.png").exists()


def test_bench_gpu_quick_writes_the_json_shape(tmp_path):
    path = tmp_path / "gpu.json"
    assert cli.main(["bench", "--backend", "gpu", "--quick", "--json", str(path)]) == 0
    r = json.loads(path.read_text())
    assert r["backend"] == "gpu" and r["renderer"] and r["size"] == [128, 128]
    assert {"camera", "filter", "probes", "aniso", "default", "ms"} <= set(r["frames"][0])
    assert sum(f["default"] for f in r["frames"]) == 2  # one default frame per camera
    assert all(f["ms"] > 0 for f in r["frames"])
    # cost against error: more probes per pixel never filter worse than one
    ours = {(f["camera"], f["probes"], f["aniso"], f["mixture"]): f["rmse"] for f in r["frames"] if f["filter"] == "ours"}
    unf = {f["camera"]: f["rmse"] for f in r["frames"] if f["filter"] == "unfiltered"}
    for cam in unf:
        assert ours[(cam, 4, 16, True)] <= ours[(cam, 1, 16, True)] < unf[cam]
    # the correlated colour filter is timed at the default setting, against the diagonal one
    corr = [f for f in r["frames"] if f["colour_filter"] == "correlated"]
    assert {f["camera"] for f in corr} == set(unf) == set(r["correlated_over_diagonal"])
    assert all(f["rmse"] < unf[f["camera"]] for f in corr)
    for e in r["equal_error"]:
        assert {"camera", "ours_rmse", "spp", "reference_ms", "speedup"} <= set(e)
        assert e["speedup"] > 0 and e["ours_rmse"] < e["unfiltered_rmse"]


def test_no_gl_context_is_one_line_and_writes_nothing(tmp_path):
    """A machine without a usable EGL driver (here: glvnd pointed at no vendor)."""
    import os
    import subprocess
    import sys

    out = tmp_path / "x.png"
    env = dict(os.environ, __EGL_VENDOR_LIBRARY_FILENAMES=str(tmp_path / "none.json"))
    p = subprocess.run([sys.executable, "-m", "micropatterns.cli"] + BASE + ["-o", str(out)],
                       env=env, capture_output=True, text=True, timeout=120)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "no GL context" in lines[0] and "libegl" in lines[0], lines
    assert not out.exists()


def test_shader_that_does_not_compile_is_one_line(tmp_path, monkeypatch, capsys):
    """A broken shader source reaches the user as one line naming the file and the error."""
    from micropatterns.gl import cache as gl_cache, glsl as gpu

    broken = tmp_path / "shaders"
    broken.mkdir()
    for name in gpu.shader_names():
        (broken / name).write_text((gpu.SHADER_DIR / name).read_text())
    (broken / "pattern.glsl").write_text((broken / "pattern.glsl").read_text() + "\nthis is not glsl;\n")
    monkeypatch.setattr(gpu, "SHADER_DIR", broken)
    monkeypatch.setattr(gl_cache, "_renderers", [])
    out = tmp_path / "x.png"
    assert cli.main(BASE + ["-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("micropatterns: error: ") and "pattern.glsl" in err[0], err
    assert not out.exists()


def test_procedural_phasor_renders_on_both_backends(tmp_path):
    """The real-time settings (split, gradient floor) that render passes do not apply to the
    closed-form procedural route: both backends render it, and agree."""
    paths = {}
    for backend in ("gpu", "cpu"):
        paths[backend] = tmp_path / f"{backend}.png"
        assert cli.main(["render", "--preset", "phasor-sine", "--route", "procedural", "--backend", backend,
                         "--size", "48x32", "--quiet", "-o", str(paths[backend])]) == 0
    a, b = (np.asarray(Image.open(p), dtype=np.float64) for p in paths.values())
    assert psnr(a, b) >= 40.0


# ------------------------------------------------------------------------------ explicit camera

def _camera_rows() -> list[str]:
    """docs/engine.md's table of the camera presets, as the presets give it."""
    from micropatterns.scene import CAMERAS, camera_degrees

    rows = []
    for name, cam in CAMERAS.items():
        d = camera_degrees(cam)
        rows.append(f"| `{name}` | {','.join(f'{x:g}' for x in d['eye'])} | {d['yaw']:.10g} | {d['pitch']:.10g} "
                    f"| {d['fov']:.10g} |")
    return rows


def test_the_docs_list_the_camera_presets():
    text = (Path(__file__).resolve().parents[2] / "docs" / "engine.md").read_text(encoding="utf-8")
    head = "| `--camera` | `--eye` | `--yaw` | `--pitch` | `--fov` |\n|---|---|---|---|---|\n"
    assert head + "\n".join(_camera_rows()) + "\n\n" in text


def test_explicit_camera_is_the_preset_it_names(tmp_path, capsys):
    """--eye/--yaw/--pitch/--fov with the values the help prints give the preset's image; a
    moved camera another one, the same on both backends."""
    from micropatterns.cli.render import preset_table

    line = next(ln for ln in preset_table().splitlines() if ln.split()[0] == "grazing").split()[1:]
    imgs = {}
    for name, extra in (("preset", ["--camera", "grazing"]), ("explicit", ["--camera", "top", *line]),
                        ("moved", ["--camera", "grazing", "--eye", "1,2,0.4", "--pitch", "20", "--fov", "45"]),
                        ("moved_cpu", ["--camera", "grazing", "--eye", "1,2,0.4", "--pitch", "20", "--fov", "45",
                                       "--backend", "cpu"])):
        out = tmp_path / f"{name}.png"
        assert cli.main(BASE + extra + ["-o", str(out)]) == 0, capsys.readouterr().err
        imgs[name] = _png(out)
    assert psnr(imgs["preset"], imgs["explicit"]) >= 60.0   # yaw printed to 10 digits
    assert psnr(imgs["preset"], imgs["moved"]) < 30.0
    assert psnr(imgs["moved"], imgs["moved_cpu"]) >= 40.0


def test_explicit_camera_keeps_a_presets_radians():
    from micropatterns.scene import CAMERAS, adjusted_camera

    cam = adjusted_camera(CAMERAS["grazing"], {"eye": (1.0, 2.0, 0.4)})
    assert (cam.yaw, cam.pitch, cam.fov_y) == (CAMERAS["grazing"].yaw, CAMERAS["grazing"].pitch,
                                               CAMERAS["grazing"].fov_y)
    assert cam.eye == (1.0, 2.0, 0.4)
    assert np.isclose(adjusted_camera(cam, {"pitch": 30.0}).pitch, np.radians(30.0))


@pytest.mark.parametrize("extra,needle", [
    (["--eye", "1,2"], "is not X,Y,Z"), (["--eye", "0,0,0"], "Z > 0"), (["--eye", "0,inf,1"], "finite"),
    (["--yaw", "nan"], "camera yaw"), (["--pitch", "91"], "-90 to 90"), (["--fov", "180"], "less than 180"),
    (["--fov", "wide"], "not a number of degrees"), (["--camera", "sweep", "--pitch", "10"], "perspective camera"),
])
def test_bad_camera_is_one_line(extra, needle, tmp_path, capsys):
    assert cli.main(BASE + extra + ["-o", str(tmp_path / "x.png")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("micropatterns: error: ") and needle in err[0], err
    assert not (tmp_path / "x.png").exists()
