"""The ``micropatterns view`` command (the server in a subprocess): its bad input is one line and
exit 2, it serves a bake directory and files from the command line, and --colour-filter /
--shading / --amplitude set the page's start values.
"""

from __future__ import annotations

import http.client
import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from micropatterns.export.bake import write_bake
from micropatterns.presets import load_preset
from micropatterns.shading.lean import MODES as SHADING_MODES

PRESET_SIZE = 32


def _cli(*args, timeout=60):
    return subprocess.run([sys.executable, "-m", "micropatterns.cli", *args], capture_output=True, text=True,
                          timeout=timeout)


@pytest.mark.parametrize("args, needle", [
    (["--port", "-1"], "--port"),
    (["--port", "70000"], "port"),
    (["{missing}"], "not a directory"),
    (["{missing}", "--bake", "x"], "once"),
    (["--preset", "nope"], "unknown preset"),
    (["--preset", "camo", "--noise", "a.png"], "--preset"),
    (["--preset", "green", "--shading", "specular"], "two noises"),
    (["--preset", "green", "--colour-filter", "correlated"], "two noises"),
    (["--colour-filter", "full"], "--colour-filter"),
])
def test_view_command_bad_input(tmp_path, args, needle):
    args = [a.format(missing=tmp_path / "nope") for a in args]
    r = _cli("view", "--no-browser", "--cache", str(tmp_path / "c"), "--preset-size", "16", *args)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("micropatterns: error:") and needle in lines[0], r.stderr


def test_view_of_a_bake_without_covariance_refuses_the_correlated_filter(tmp_path):
    """The light-bake default leaves the covariance out for the diagonal filter: asking the
    viewer for the correlated one is one line naming the fix, not a silent diagonal."""
    r = _cli("bake", "--preset", "camo", "--preset-size", "16", "-o", str(tmp_path / "b"), "-q")
    assert r.returncode == 0, r.stderr
    r = _cli("view", str(tmp_path / "b"), "--no-browser", "--cache", str(tmp_path / "c"),
             "--colour-filter", "correlated")
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "--covariance always" in lines[0], r.stderr


def _serve(tmp_path, *args):
    """``micropatterns view ARGS`` in a subprocess: its /api/config once it listens."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "micropatterns.cli", "view", *args, "--no-browser",
                             "--port", "0", "--cache", str(tmp_path / "c")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        line = proc.stdout.readline()
        assert " at http://127.0.0.1:" in line, line + proc.stderr.read()
        port = int(line.split("http://127.0.0.1:")[1].split("/")[0])
        for _ in range(300):   # the server is up once it printed its URL; retry briefly anyway
            try:
                c = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
                c.request("GET", "/api/config")
                return json.loads(c.getresponse().read())
            except ConnectionError:
                time.sleep(0.1)
        raise AssertionError(f"the view server on port {port} never answered")
    finally:
        proc.terminate()
        proc.wait(timeout=10)


@pytest.mark.parametrize("form", ["DIR", "--bake DIR"])
def test_view_command_serves_a_bake(tmp_path, form):
    bake = write_bake(load_preset("camo", PRESET_SIZE), tmp_path / "b").path
    cfg = _serve(tmp_path, *form.replace("DIR", str(bake)).split())
    assert cfg["initial"]["label"] == "bake b" and cfg["initial"]["side"] == PRESET_SIZE


def test_view_command_serves_files(tmp_path):
    """Files the command line takes (a .npy noise, a JSON palette), with --probes for the page."""
    np.save(tmp_path / "n.npy", np.random.default_rng(4).random((32, 32)))
    (tmp_path / "p.json").write_text(json.dumps({"keys": [[0.0, "#0f2a12"], [1.0, "#eef5d0"]]}))
    cfg = _serve(tmp_path, "--noise", str(tmp_path / "n.npy"), "--colormap", str(tmp_path / "p.json"),
                 "--probes", "3")
    init = cfg["initial"]
    assert init["channels"] == 1 and init["label"] == "n.npy + p.json" and cfg["defaults"]["probes"] == 3
    assert [i["role"] for i in init["inputs"]] == ["noise1", "colormap"]
    assert list((tmp_path / "c").iterdir()) and {p.name for p in tmp_path.iterdir()} == {"n.npy", "p.json", "c"}


def test_view_command_starts_the_toggles(tmp_path):
    """--colour-filter and --shading set the page's start values; --amplitude its light."""
    cfg = _serve(tmp_path, "--preset", "ridges", "--preset-size", "16", "--colour-filter", "correlated",
                 "--shading", "specular", "--amplitude", "0.5")
    d = cfg["defaults"]
    assert (d["colour_filter"], d["shading"]) == ("correlated", "specular")
    assert cfg["lighting"]["mp_shading_amplitude"] == 0.5 and cfg["initial"]["channels"] == 2
    assert set(cfg["initial"]["shaders"]["shading"]) == set(SHADING_MODES)
