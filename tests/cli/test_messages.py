"""Messages that send a user the right way (issue 25): no moderngl names its installs and
--backend cpu, --version prints the package's version, and an output file whose suffix is not
the format its command writes is refused while parsing, before any work."""

from __future__ import annotations

import subprocess
import sys

import pytest

import micropatterns
from micropatterns.cli import app as cli

BASE = ["render", "--preset", "camo", "--preset-size", "64", "--size", "16x16", "--quiet"]

# The interpreter as after `make demo` (the runtime lock): importing moderngl fails.
WITHOUT_MODERNGL = ("import sys; sys.modules['moderngl'] = None; "
                    "from micropatterns.cli import main; sys.exit(main(sys.argv[1:]))")


def _without_moderngl(*args: str) -> subprocess.CompletedProcess:
    # -W error: a RuntimeWarning on the way would be a traceback, not the one line.
    return subprocess.run([sys.executable, "-W", "error", "-c", WITHOUT_MODERNGL, *args],
                          capture_output=True, text=True, timeout=120)


def test_missing_moderngl_names_the_installs_and_the_cpu_backend(tmp_path):
    out = tmp_path / "x.png"
    p = _without_moderngl(*BASE, "-o", str(out))
    lines = p.stderr.splitlines()
    assert p.returncode == 2, p.stderr
    assert len(lines) == 1 and lines[0].startswith("micropatterns: error: moderngl is not installed"), lines
    for fix in ("make install", "pip install 'micropatterns[gpu]'", "--backend cpu"):
        assert fix in lines[0], (fix, lines[0])
    # Not the message of a missing system library: those are installed.
    assert "libegl" not in lines[0] and "no GL context" not in lines[0]
    assert not out.exists()


def test_without_moderngl_the_cpu_backend_the_message_names_works(tmp_path):
    out = tmp_path / "x.png"
    p = _without_moderngl(*BASE, "--backend", "cpu", "-o", str(out))
    assert p.returncode == 0, p.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_version_prints_the_package_version(capsys):
    assert cli.main(["--version"]) == 0
    assert capsys.readouterr().out.strip() == f"micropatterns {micropatterns.__version__}"


def test_version_is_the_installed_metadata():
    """One source: the distribution's metadata is built from ``micropatterns.__version__``."""
    from importlib.metadata import version

    assert version("micropatterns") == micropatterns.__version__, (
        "the installed metadata is older than micropatterns.__version__: pip install --no-deps "
        "--no-build-isolation -e .")


@pytest.mark.parametrize("argv, given, suffix", [
    (BASE + ["-o", "{tmp}/x.jpg"], "x.jpg", ".png"),
    (BASE + ["-o", "{tmp}/x"], "x", ".png"),
    (BASE + ["--compare", "-o", "{tmp}/x.png.webp"], "x.png.webp", ".png"),
    (["bench", "--quick", "--json", "{tmp}/x.csv"], "x.csv", ".json"),
    (["bench", "--backend", "gpu", "--frontier", "--frontier-out", "{tmp}/x.png"], "x.png", ".svg"),
])
def test_output_suffix_the_command_cannot_write_is_refused_before_any_work(argv, given, suffix, tmp_path,
                                                                           monkeypatch, capsys):
    def no_work(args):
        raise AssertionError("the command ran")

    # Refused by the parser: the commands never start (a bench or render would take seconds).
    monkeypatch.setattr(cli, "cmd_bench", no_work)
    monkeypatch.setattr("micropatterns.cli.render.cmd_render", no_work)
    rc = cli.main([a.format(tmp=tmp_path) for a in argv])
    lines = capsys.readouterr().err.splitlines()
    assert rc == 2 and len(lines) == 1, lines
    assert lines[0].startswith("micropatterns: error: ") and given in lines[0] and f"*{suffix}" in lines[0], lines
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("name", ["x.png", "X.PNG"])
def test_render_writes_the_png_its_name_says(name, tmp_path):
    out = tmp_path / name
    assert cli.main(BASE + ["--backend", "cpu", "-o", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
