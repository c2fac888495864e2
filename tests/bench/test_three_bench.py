"""`micropatterns bench --three DIR --quick` against tests/js's three: every mesh and setting
timed, each pattern setting costlier than the plain MeshStandardMaterial (not a timed test:
only that the ratios are finite and above 1), and a folder that is not three's package refused
in one line before any work."""

import json
import math

import pytest
from npm import npm_package

from micropatterns.bench.three import MESHES, SETTINGS
from micropatterns.cli import app as cli


def test_three_bench_quick(tmp_path, capsys):
    three = npm_package("three", "bench --three's test", "build/three.module.js")
    out = tmp_path / "three.json"
    assert cli.main(["bench", "--three", str(three), "--quick", "-q", "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    assert result["three"] == json.loads((three / "package.json").read_text())["version"]
    assert "llvmpipe" in result["renderer"].lower()
    rows = result["timings"]
    assert [(r["mesh"], r["setting"]) for r in rows] == [(m, s) for m in MESHES for s in SETTINGS]
    for r in rows:
        assert r["frames"] == result["rounds"] == len(r["ms"]) and all(t > 0 for t in r["ms"])
        assert 0.1 < r["covered"] < 1.0, r     # the mesh is in view, the background around it
        assert math.isfinite(r["over_standard"])
        assert r["over_standard"] == 1.0 if r["setting"] == "standard" else r["over_standard"] > 1.0, r
    text = capsys.readouterr().out
    assert "/ standard" in text and all(s in text for s in SETTINGS)


def test_three_bench_refuses_a_folder_that_is_not_three(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(cli, "run_three_bench", lambda *a, **kw: pytest.fail("the benchmark ran"))
    (tmp_path / "build").mkdir()
    for folder in (tmp_path / "absent", tmp_path / "build"):
        assert cli.main(["bench", "--three", str(folder), "-q"]) == 2
    (tmp_path / "build" / "three.module.js").write_text("")
    assert cli.main(["bench", "--three", str(tmp_path), "-q"]) == 2          # no package.json: version unknown
    assert cli.main(["bench", "--three", str(tmp_path), "--backend", "gpu"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 4 and all(line.startswith("micropatterns: error: --three") or "bench --three" in line
                                 for line in err), err
    assert sum("npm install three" in line for line in err) == 3
    # A three package, and a --json file that the bench would replace: refused before the bench runs.
    (tmp_path / "package.json").write_text('{"version": "0.187.0"}')
    (tmp_path / "b.json").write_text("{}")
    assert cli.main(["bench", "--three", str(tmp_path), "-q", "--json", str(tmp_path / "b.json")]) == 2
    assert "--force" in capsys.readouterr().err
