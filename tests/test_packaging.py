"""The package as a user installs it: ``python -m build`` makes an sdist and, from it, a wheel
that holds the package data and the licence, with no setuptools deprecation warning; a fresh
venv outside the clone installs the wheel (its dependencies from the hash-pinned
``requirements/gpu.txt``) and runs ``demo``, ``bake`` and ``view`` from there, away from the
source tree."""

from __future__ import annotations

import os
import queue
import re
import signal
import subprocess
import sys
import tarfile
import threading
import urllib.request
import zipfile
from pathlib import Path

import pytest

import micropatterns

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "src" / "micropatterns"
NAME = f"micropatterns-{micropatterns.__version__}"
# What setuptools and pip say about a licence they would stop accepting (issue 25: the TOML
# table `project.license` "is deprecated"), or any other deprecation on the way.
DEPRECATION = re.compile(r"deprecat", re.I)


def _run(args, *, cwd, timeout=300, env=None) -> str:
    p = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    log = p.stdout + p.stderr
    assert p.returncode == 0, f"{' '.join(map(str, args))} failed:\n{log[-4000:]}"
    return log


def _source_files() -> list[str]:
    """The files of the clone as a commit would hold them: tracked, and untracked but not ignored."""
    out = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                         capture_output=True, check=True).stdout.decode()
    return sorted({f for f in out.split("\0") if f and (ROOT / f).is_file()})


def _package_files() -> set[str]:
    """Every file of src/micropatterns, as its path inside the wheel."""
    return {str(Path(f).relative_to("src")) for f in _source_files() if f.startswith("src/micropatterns/")}


@pytest.fixture(scope="module")
def dists(tmp_path_factory):
    """The sdist, the wheel (built from the sdist, as ``build`` does) and the build's output,
    from a copy of the tree with the locked setuptools and wheel of this venv."""
    tmp = tmp_path_factory.mktemp("build")
    tree = tmp / "tree"
    for f in _source_files():
        (tree / f).parent.mkdir(parents=True, exist_ok=True)
        (tree / f).write_bytes((ROOT / f).read_bytes())
    log = _run([sys.executable, "-m", "build", "--no-isolation", "--outdir", str(tmp / "dist"), str(tree)],
               cwd=tmp)
    (sdist,) = (tmp / "dist").glob("*.tar.gz")
    (wheel,) = (tmp / "dist").glob("*.whl")
    return sdist, wheel, log


def test_build_makes_an_sdist_and_a_wheel_without_deprecation(dists):
    sdist, wheel, log = dists
    assert sdist.name == f"{NAME}.tar.gz" and wheel.name == f"{NAME}-py3-none-any.whl"
    assert not DEPRECATION.search(log), [line for line in log.splitlines() if DEPRECATION.search(line)]


def test_wheel_holds_the_package_data_and_the_licence(dists):
    _, wheel, _ = dists
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        # Every file of the package: the shaders, the viewer's static page, the bake's templates.
        missing = _package_files() - names
        assert not missing, f"not in the wheel (pyproject.toml [tool.setuptools.package-data]): {sorted(missing)}"
        assert any(n.startswith("micropatterns/gl/shaders/") for n in names)
        assert "micropatterns/viewer/static/index.html" in names
        assert z.read(f"{NAME}.dist-info/licenses/LICENSE") == (ROOT / "LICENSE").read_bytes()
        meta = z.read(f"{NAME}.dist-info/METADATA").decode()
    assert "License-Expression: Apache-2.0" in meta.splitlines()
    assert f"Version: {micropatterns.__version__}" in meta.splitlines()


def test_sdist_holds_the_source_and_the_licence_not_the_tests(dists):
    """The tests stay in the repository (MANIFEST.in says why); the sdist builds the wheel."""
    sdist, _, _ = dists
    with tarfile.open(sdist) as t:
        names = {n.removeprefix(f"{NAME}/") for n in t.getnames()}
        licence = t.extractfile(f"{NAME}/LICENSE").read()
    assert licence == (ROOT / "LICENSE").read_bytes()
    assert {"pyproject.toml", "README.md", "PKG-INFO"} <= names
    assert not {f"src/{f}" for f in _package_files()} - names
    assert not [n for n in names if n.startswith("tests/")]


@pytest.fixture(scope="module")
def installed(dists, tmp_path_factory):
    """A fresh venv outside the clone with the wheel installed, a working folder beside it, the
    environment to run it in (no PYTHONPATH, no other venv) and pip's output."""
    sdist, wheel, _ = dists
    tmp = tmp_path_factory.mktemp("fresh")
    assert not tmp.is_relative_to(ROOT)
    venv, cwd = tmp / "venv", tmp / "work"
    cwd.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV", "PYTHONHOME")}
    _run([sys.executable, "-m", "venv", str(venv)], cwd=cwd)
    # --no-compile: byte-compiling scipy and numpy would be most of the install's time.
    pip = [str(venv / "bin" / "python"), "-m", "pip", "--disable-pip-version-check", "install", "--no-compile"]
    log = _run(pip + ["--require-hashes", "-r", str(ROOT / "requirements" / "gpu.txt")], cwd=cwd, env=env)
    log += _run(pip + ["--no-deps", str(wheel)], cwd=cwd, env=env)
    return venv, cwd, env, log


def _micropatterns(installed, *args, timeout=300) -> str:
    venv, cwd, env, _ = installed
    return _run([str(venv / "bin" / "micropatterns"), *args], cwd=cwd, env=env, timeout=timeout)


def test_pip_install_says_no_deprecation(installed):
    log = installed[3]
    assert f"Successfully installed {NAME}" in log
    assert not DEPRECATION.search(log), [line for line in log.splitlines() if DEPRECATION.search(line)]


def test_the_venv_runs_the_installed_package_not_the_source_tree(installed):
    venv, cwd, env, _ = installed
    where = _run([str(venv / "bin" / "python"), "-c", "import micropatterns; print(micropatterns.__file__)"],
                 cwd=cwd, env=env).strip()
    assert Path(where).is_relative_to(venv) and not Path(where).is_relative_to(ROOT), where
    assert _micropatterns(installed, "--version").strip() == f"micropatterns {micropatterns.__version__}"


def test_installed_demo(installed):
    _, cwd, _, _ = installed
    _micropatterns(installed, "demo", "--quick", "--quiet", "--out", "demo")
    page = (cwd / "demo" / "index.html").read_text(encoding="utf-8")
    assert "<img" in page and (cwd / "demo" / "evaluate" / "metrics.json").is_file()


def test_installed_bake(installed):
    _, cwd, _, _ = installed
    out = _micropatterns(installed, "bake", "--preset", "camo", "--preset-size", "64", "--quiet", "-o", "bake")
    assert (cwd / "bake" / "manifest.json").is_file(), out
    # The GLSL include comes from the package's shaders, the example page and the three.js
    # module from its templates.
    assert (cwd / "bake" / "micropatterns.glsl").is_file() and (cwd / "bake" / "example" / "index.html").is_file()
    assert (cwd / "bake" / "three" / "micropatterns-three.js").is_file()


def _lines(stream, into: queue.Queue):
    for line in stream:
        into.put(line)


def test_installed_view_serves_its_page(installed, dists):
    venv, cwd, env, _ = installed
    p = subprocess.Popen([str(venv / "bin" / "micropatterns"), "view", "--preset", "camo", "--preset-size", "64",
                          "--port", "0", "--no-browser", "--cache", str(cwd / "view-cache")],
                         cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out: queue.Queue = queue.Queue()
    threading.Thread(target=_lines, args=(p.stdout, out), daemon=True).start()
    try:
        url = None
        while url is None:        # the first line with the URL, once its start-up bake is done
            line = out.get(timeout=120)
            m = re.search(r"http://127\.0\.0\.1:\d+/", line)
            url = m and m[0]
        with urllib.request.urlopen(url, timeout=30) as r:
            status, kind, body = r.status, r.headers.get_content_type(), r.read()
    finally:
        p.send_signal(signal.SIGINT)        # Ctrl-C: the command's own way to stop
        try:
            rc = p.wait(timeout=30)
        finally:
            p.kill()
    assert status == 200 and kind == "text/html"
    with zipfile.ZipFile(dists[1]) as z:     # the page of the installed package
        assert body == z.read("micropatterns/viewer/static/index.html")
    err = p.stderr.read()
    assert rc == 0 and "Traceback" not in err, err
