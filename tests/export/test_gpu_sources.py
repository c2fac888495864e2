"""The GPU build's generated ``gpu-sources.js`` (micropatterns.export.gpu_sources) against the
pass files it is made from (package data ``gpu_build/``: the only hand-written copy).

The module is imported by node, as the page imports it: every ``gpu-*.frag`` file is a pass,
each pass's text is its file with every ``#include`` line replaced by the lines of the file it
names, and every ``gpu-*.glsl`` part is included somewhere. A ``--gpu-build`` bake holds the
module (the same bytes the viewer serves) and none of the files.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

from micropatterns.export import gpu_sources
from micropatterns.export.bake import write_bake
from micropatterns.export.encodings import DEFAULT
from micropatterns.presets import load_preset

FOLDER = Path(gpu_sources.__file__).with_name("gpu_build")


def _module(tmp_path) -> dict:
    """The generated module's exports, as node imports them."""
    node = shutil.which("node")
    if node is None:
        pytest.fail("node not found: the GPU build's sources test needs Node.js (Debian package nodejs)")
    path = tmp_path / "gpu-sources.mjs"
    path.write_bytes(gpu_sources.gpu_sources_js())
    script = f"const m = await import({json.dumps(path.as_uri())}); console.log(JSON.stringify(m));"
    r = subprocess.run([node, "--input-type=module", "-e", script], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def _lines(path: Path, used: set) -> list[str]:
    """A file's lines, each ``#include "X"`` line replaced by the lines of FOLDER / X."""
    out = []
    for line in path.read_text(encoding="ascii").splitlines():
        if line.startswith("#include "):
            name = json.loads(line.removeprefix("#include "))
            used.add(name)
            out += (FOLDER / name).read_text(encoding="ascii").splitlines()
        else:
            out.append(line)
    return out


def test_the_module_holds_every_pass_file_with_its_includes(tmp_path):
    m, used = _module(tmp_path), set()
    frags = sorted(p.name.removeprefix("gpu-").removesuffix(".frag") for p in FOLDER.glob("gpu-*.frag"))
    assert m["PASSES"] == list(gpu_sources.PASSES) and sorted(m["PASSES"]) == frags
    assert set(m["GLSL"]) == set(frags)
    for name in frags:
        assert m["GLSL"][name].splitlines() == _lines(FOLDER / f"gpu-{name}.frag", used), name
    assert m["VERTEX"].splitlines() == _lines(FOLDER / f"gpu-{gpu_sources.VERTEX}.vert", used)
    assert not any("#include" in text for text in [*m["GLSL"].values(), m["VERTEX"]])
    assert used == {p.name for p in FOLDER.glob("gpu-*.glsl")}   # no part left out of every pass


def test_a_gpu_build_bake_holds_the_module_not_the_files(tmp_path):
    out = write_bake(load_preset("green", 16), tmp_path / "g", settings=DEFAULT.with_(gpu_build=True))
    assert (out.path / gpu_sources.SOURCES_JS).read_bytes() == gpu_sources.gpu_sources_js()
    assert not [f for f in out.files if f.startswith("gpu-") and f.endswith((".frag", ".vert", ".glsl"))]
