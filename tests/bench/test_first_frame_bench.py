"""`micropatterns bench --first-frame --quick`: both bakes of camo at 64² load in the example
page, each timed by the page's own stamp and fetched cold (a load served from the HTTP cache
fails the bench). Not a timed test: only that the numbers are there and plausible. The bench
runs as the command (its own process: a second sync Playwright cannot start in a thread that
has the session's)."""

import json
import subprocess
import sys


def _bench(tmp_path, *args):
    out = tmp_path / "ff.json"
    p = subprocess.run([sys.executable, "-m", "micropatterns.cli", "bench", "--first-frame", "--quick", "-q",
                        "--json", str(out), *args], capture_output=True, text=True, timeout=600)
    assert p.returncode == 0, p.stderr
    return json.loads(out.read_text()), p.stdout


def test_first_frame_bench_quick(tmp_path):
    result, text = _bench(tmp_path)
    assert result["example_side"] == 64 and result["loads"] == 1 and result["link_mbit"] is None
    bakes = result["bakes"]
    assert set(bakes) == {"--web", "--web --gpu-build"}
    for label, b in bakes.items():
        assert len(b["seconds"]) == 1 and 0 < b["median_s"] < 60, (label, b)
        # What the page fetched, at most the bake (the manifest, its include, the files it reads).
        assert 0 < b["fetched_bytes"] <= b["disk_bytes"], (label, b)
    assert result["gpu_build_over_web"] == bakes["--web --gpu-build"]["median_s"] / bakes["--web"]["median_s"]
    assert "--web --gpu-build" in text and "median s" in text and "no throttling" in text and "ratio of the medians" in text


def test_first_frame_bench_over_a_slow_link(tmp_path):
    """--link throttles each tab's downloads: at 2 Mbit/s the --web bake's bytes alone take longer
    than its load at 127.0.0.1 ever does here."""
    result, text = _bench(tmp_path, "--link", "2")
    assert result["link_mbit"] == 2
    web = result["bakes"]["--web"]
    assert web["median_s"] >= web["fetched_bytes"] * 8 / 2e6 * 0.9, web
    assert "a 2 Mbit/s link" in text
