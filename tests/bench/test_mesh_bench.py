"""`micropatterns bench --backend gpu --mesh --quick`: every mesh and mapping timed and costed;
triplanar fetches more than world planar and skips some of its lookups."""

import json

from micropatterns.cli import app as cli


def test_mesh_bench_quick(tmp_path, capsys):
    out = tmp_path / "mesh.json"
    assert cli.main(["bench", "--backend", "gpu", "--mesh", "--quick", "-q", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert {(r["mesh"], r["mapping"]) for r in rows} == {(m, p) for m in ("rock", "sphere")
                                                          for p in ("world", "triplanar")}
    for r in rows:
        assert r["ms"] > 0 and r["fetches_per_pixel"] > 0
        if r["mapping"] == "world":
            assert r["lookups_per_pixel"] == 1.0 and r["skipped_share"] == 0.0
        else:
            # Three projections, some skipped (flat-ish regions see one or two of them).
            assert 1.0 < r["lookups_per_pixel"] < 3.0 and 0 < r["skipped_share"] < 2 / 3
            assert 1.0 < r["fetches_over_world"] < 3.0
    assert "fetches / world" in capsys.readouterr().out
    assert cli.main(["bench", "--backend", "cpu", "--mesh", "-q"]) == 2
