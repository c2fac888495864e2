"""``micropatterns view`` at start-up: the first pattern's bake shows its progress on stderr
(stage lines, a bar on a terminal, nothing with --quiet), and files given with --noise and
--colormap are baked once, through the cache, under a key of their content and the settings:
a second run, in another process, reuses the entry."""

from __future__ import annotations

import io
import os
import re
import subprocess
import sys
from contextlib import redirect_stderr

import numpy as np
from PIL import Image

from micropatterns.viewer.cache import Cache

SIZE = "16"   # --preset-size: a bake of well under a second


def start(cache, *args) -> tuple[str, str]:
    """Run ``micropatterns view ARGS`` until it prints its URL; returns (that line, its stderr)."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "micropatterns.cli", "view", *args, "--no-browser", "--port", "0",
                             "--cache", str(cache)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        line = proc.stdout.readline()
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=30)
    assert " at http://127.0.0.1:" in line, line + err
    return line, err


def entries(cache) -> list[str]:
    return sorted(p.name for p in cache.iterdir() if not p.name.startswith("."))


def test_start_up_bake_is_reported(tmp_path):
    """Not a terminal: no bar (io.progress's rule), and the URL line says what the start waited for."""
    cache = tmp_path / "c"
    line, err = start(cache, "--preset", "rings", "--preset-size", SIZE)
    assert re.search(r"\(cache .*; baked in [0-9.]+ s, later starts reuse it\); Ctrl-C stops$", line), line
    assert err == ""
    # Cached: no bake, nothing waited for.
    line, err = start(cache, "--preset", "rings", "--preset-size", SIZE)
    assert "baked" not in line and err == ""


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_start_up_bake_bar_on_a_terminal(tmp_path):
    """On a terminal the bake's steps are a tqdm bar, as `micropatterns bake`'s; --quiet none."""
    cache = Cache(tmp_path / "c", preset_size=int(SIZE))
    tty = _Terminal()
    with redirect_stderr(tty), cache.progress.on_terminal() as baked:
        cache.preset("camo")
    out = tty.getvalue()
    assert f"baking preset camo (preset, {SIZE}²):" in out and "step" in out and "\r" in out, out
    assert len(baked) == 1 and baked[0] > 0
    tty = _Terminal()
    with redirect_stderr(tty), cache.progress.on_terminal(enabled=False) as baked:
        cache.preset("rings")
    assert tty.getvalue() == "" and len(baked) == 1
    # Outside the block the cache's bakes (the page's) print nothing: the page shows them.
    tty = _Terminal()
    with redirect_stderr(tty):
        cache.preset("green")
    assert tty.getvalue() == ""


def _png(path, a):
    Image.fromarray(np.asarray(a, np.uint8)).save(path)
    return str(path)


def test_view_files_bakes_once_across_runs(tmp_path):
    rng = np.random.default_rng(3)
    n1 = _png(tmp_path / "n1.png", rng.integers(0, 256, (32, 32)))
    n2 = _png(tmp_path / "n2.png", rng.integers(0, 256, (32, 32)))
    y, x = np.mgrid[0:8, 0:8]
    cm = _png(tmp_path / "cm.png", np.stack([x * 32, y * 32, 255 - x * 16], -1))
    cache = tmp_path / "c"
    args = ("--noise", n1, "--noise", n2, "--colormap", cm)
    line, _ = start(cache, *args)
    assert "n1.png + n2.png + cm.png at " in line and "baked in" in line, line
    (first,) = entries(cache)
    # Another process, the same command: the same key, no bake.
    line, _ = start(cache, *args)
    assert entries(cache) == [first] and "baked" not in line, line
    # Another setting is another pattern.
    start(cache, *args, "--seed", "5", "--quiet")
    assert len(entries(cache)) == 2 and first in entries(cache)
