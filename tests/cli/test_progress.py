"""Progress output: bars only on a terminal and without --quiet, never in logs or pipes."""

from __future__ import annotations

import contextlib
import fcntl
import io
import os
import pty
import struct
import sys
import termios
import threading

import numpy as np
import pytest

from micropatterns.cli import app as cli
from micropatterns.io.progress import add_work, is_terminal, progress, show_bars, stage


class _Tty(io.StringIO):
    def isatty(self):
        return True


class _Broken(io.StringIO):
    def isatty(self):
        raise ValueError("I/O operation on closed file")


@contextlib.contextmanager
def terminal(columns: int = 100):
    """A pseudo-terminal of ``columns`` columns as a text file, and a function that returns
    everything written to it so far (a thread drains it, so a chatty bar never blocks)."""
    master, slave = pty.openpty()
    # A pty starts 0 columns wide, and tqdm draws nothing in 0 columns.
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 30, columns, 0, 0))
    chunks = []

    def drain():
        while True:
            try:
                data = os.read(master, 65536)
            except OSError:  # the slave side is closed
                return
            if not data:
                return
            chunks.append(data)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    f = open(slave, "w", encoding="utf-8", buffering=1)

    def text() -> str:
        f.flush()
        return b"".join(chunks).decode("utf-8", "replace")

    try:
        yield f, text
    finally:
        f.close()
        reader.join(timeout=5)
        os.close(master)


def _settle(text, needle: str) -> str:
    """The terminal's text once ``needle`` arrived (the reader thread lags a little)."""
    import time

    for _ in range(100):
        t = text()
        if needle in t:
            return t
        time.sleep(0.02)
    return text()


# --------------------------------------------------------------------------- the rule

def test_show_bars_needs_a_terminal_and_no_quiet():
    assert show_bars(True, _Tty()) is True
    assert show_bars(False, _Tty()) is False          # --quiet
    assert show_bars(True, io.StringIO()) is False    # a log file or a pipe
    assert show_bars(True, _Broken()) is False        # a closed stream is no terminal
    assert is_terminal(object()) is False             # no isatty at all
    with terminal() as (f, _):
        assert is_terminal(f) and show_bars(True, f)


def test_default_stream_is_stderr_at_call_time(monkeypatch):
    monkeypatch.setattr(sys, "stderr", _Tty())
    assert show_bars()
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    assert not show_bars()


def test_bar_draws_on_a_terminal_only():
    log = io.StringIO()
    assert list(progress(range(5), desc="work", file=log)) == list(range(5))
    assert log.getvalue() == ""
    with terminal() as (f, text):
        for _ in progress(range(5), desc="work", file=f, mininterval=0):
            pass
        out = _settle(text, "5/5")
    assert "work" in out and "%|" in out and "5/5" in out and "\r" in out
    with terminal() as (f, text):
        list(progress(range(5), desc="work", file=f, enabled=False))
        stage("a stage", file=f, enabled=False)
        assert text() == ""


def test_add_work_grows_the_total():
    bar = progress(enabled=False)
    add_work(bar, 3)
    add_work(bar, 4)
    assert bar.total == 7
    add_work(None, 5)  # no bar: nothing to do


def test_stage_lines_go_to_the_stream_unless_disabled():
    log = io.StringIO()
    stage("demo: gallery", file=log)
    stage("hidden", file=log, enabled=False)
    assert log.getvalue() == "demo: gallery\n"


# --------------------------------------------------------------------------- the commands

def _commands(tmp_path):
    tiny = ["--preset", "green", "--preset-size", "32"]
    return {
        "demo": ["demo", "--quick", "--out", str(tmp_path / "demo")],
        "evaluate": ["evaluate", *tiny, "--size", "32", "--footprints", "1,4", "--out", str(tmp_path / "ev")],
        "bake": ["bake", *tiny, "-o", str(tmp_path / "bake")],
        "render": ["render", *tiny, "--backend", "cpu", "--size", "48x48", "--compare", "--spp", "4",
                   "-o", str(tmp_path / "r.png")],
        "bench": ["bench", "--quick"],
    }


COMMANDS = ("demo", "evaluate", "bake", "render", "bench")


def _run_on_terminal(argv):
    """``main(argv)`` with stderr a terminal: (status, what the terminal showed)."""
    with terminal() as (f, text):
        with contextlib.redirect_stderr(f), contextlib.redirect_stdout(io.StringIO()):
            rc = cli.main(argv)
        return rc, _settle(text, "%|")


@pytest.mark.parametrize("name", COMMANDS)
def test_no_bar_when_stderr_is_not_a_terminal(name, tmp_path, capsys):
    assert cli.main(_commands(tmp_path)[name]) == 0
    err = capsys.readouterr().err
    assert "\r" not in err and "%|" not in err, err


@pytest.mark.parametrize("name", COMMANDS)
def test_bar_on_a_terminal_and_quiet_silences_it(name, tmp_path):
    argv = _commands(tmp_path)[name]
    rc, shown = _run_on_terminal(argv)
    assert rc == 0 and "%|" in shown, shown
    rc, shown = _run_on_terminal(argv + ["--quiet"])
    assert rc == 0 and shown == "", shown


def test_demo_says_where_its_page_is(tmp_path, capsys):
    out = tmp_path / "demo"
    assert cli.main(["demo", "--quick", "--out", str(out)]) == 0
    cap = capsys.readouterr()
    page = (out / "index.html").resolve()
    assert str(page) in cap.out and page.as_uri() in cap.out
    # Stages go to stderr, one line each, even in a log (no bar there).
    assert any(line.startswith("demo: gallery") for line in cap.err.splitlines()), cap.err
    assert any(line.startswith("demo: evaluation done") for line in cap.err.splitlines()), cap.err


class _Counter:
    """What render_cpu needs of a bar, counting."""

    total, n = None, 0

    def update(self, k=1):
        self.n += k

    def refresh(self):
        pass


@pytest.mark.parametrize("mode", ["unfiltered", "naive", "filtered", "reference"])
def test_render_cpu_ticks_per_slice_and_draws_the_same_image(mode, monkeypatch):
    """A bar makes render_cpu work in slices (to tick): the image must not change, and the
    bar counts every ground pixel."""
    from micropatterns.presets import load_preset
    from micropatterns.render import dispatch as render
    from micropatterns.scene import make_view

    pattern = load_preset("green", 32)
    view = make_view("grazing", 40, 30, side=pattern.field.side)
    valid = int(view.footprints()[3].sum())
    whole = render.render_cpu(pattern, view, mode, spp=4)
    monkeypatch.setattr(render, "_CPU_SLICE", 97)  # several slices, the last one short
    bar = _Counter()  # a silent tqdm does not count
    sliced = render.render_cpu(pattern, view, mode, spp=4, progress=bar)
    np.testing.assert_array_equal(sliced, whole)
    assert bar.total == valid and bar.n == valid


def test_gpu_render_ticks_per_reference_pass():
    """On the GPU the bar counts draw passes: spp / REFERENCE_PASS for the reference, one
    for any other mode; the image is the one drawn without a bar."""
    from micropatterns.gl import renderer as gpu
    from micropatterns.presets import load_preset
    from micropatterns.render.dispatch import render
    from micropatterns.scene import make_view

    pattern = load_preset("green", 32)
    view = make_view("grazing", 32, 32, side=pattern.field.side)
    for mode, spp, passes in (("reference", 4 * gpu.REFERENCE_PASS, 4), ("ours", 256, 1)):
        bar = _Counter()
        with_bar = render(pattern, view, mode, backend="gpu", spp=spp, progress=bar)
        assert bar.total == passes and bar.n == passes, (mode, bar.total, bar.n)
        np.testing.assert_array_equal(with_bar, render(pattern, view, mode, backend="gpu", spp=spp))
