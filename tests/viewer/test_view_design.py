"""The viewer's design endpoints under the server's rules: POST /api/design (JSON only, size
cap, depth, one-line errors, cached by content, 503 when the bake queue is full), the bake
zip (the same bytes as ``micropatterns bake --design``), the gallery thumbnails and the
palette import (k-means, nothing written), each refused for another Host or Origin; nothing
is written outside the cache."""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from test_view_server import Client, error_of, png_bytes

from micropatterns.cli import main
from micropatterns.design.spec import FORMAT, MAX_DESIGN_BYTES
from micropatterns.viewer import cache as viewer_cache, server as viewer_server

DESIGN = {"format": FORMAT, "size": 64, "seed": 2,
          "noise": {"noise1": {"scale": 8, "anisotropy": 3, "orientation": 20}, "noise2": {"scale": 4},
                    "correlation": 0.3},
          "colormap": {"keys": [["#303030", "#a0a0a0"], ["#7a3b1c", "#e0c0a0"]], "resolution": 32,
                       "paint": [[0.3, 0.7, 0.1, "#b7410e"]]}}


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    root = tmp_path_factory.mktemp("view-design")
    cache = viewer_cache.Cache(root / "cache", preset_size=32)
    server = viewer_server.ViewerServer(cache, cache.preset("green"), port=0).start()
    try:
        yield server, Client(server), root
    finally:
        server.close()


def post_design(client, body, ctype="application/json", **headers):
    h = {"Content-Type": ctype, "Origin": f"http://{client.host}", **headers}
    return client.request("POST", "/api/design", body if isinstance(body, bytes) else json.dumps(body).encode(), h)


def test_design_bakes_once_and_says_how_to_reproduce_it(served):
    server, client, _ = served
    status, _, body = post_design(client, DESIGN)
    assert status == 200, body
    info = json.loads(body)
    assert info["id"].startswith("design-") and info["channels"] == 2 and info["side"] == 64
    assert info["design"]["noise"]["correlation"] == 0.3 and info["design"]["colormap"]["resolution"] == 32
    assert info["command"] == "micropatterns bake --design design.json --covariance always -o out/design"
    assert info["download"] == f"/cache/{info['id']}/download/bake.zip"
    assert [i["role"] for i in info["inputs"]] == ["noise1", "noise2", "colormap"]
    # The same design (spelled differently) is the same cached pattern.
    same = json.loads(json.dumps(DESIGN))
    same["colormap"]["keys"][0][0] = [48 / 255, 48 / 255, 48 / 255]
    status, _, body2 = post_design(client, same)
    assert status == 200 and json.loads(body2)["id"] == info["id"]


def test_bake_zip_is_the_cli_bake(served, tmp_path, capsys):
    server, client, root = served
    info = json.loads(post_design(client, DESIGN)[2])
    status, headers, data = client.request("GET", info["download"])
    assert status == 200 and headers["Content-Type"] == "application/zip"
    assert headers["Content-Disposition"] == f'attachment; filename="{info["id"]}.zip"'
    assert client.request("GET", info["download"])[2] == data          # the same bytes each time
    z = zipfile.ZipFile(io.BytesIO(data))
    got = {n.split("/", 1)[1]: z.read(n) for n in z.namelist()}
    (tmp_path / "design.json").write_text(json.dumps(DESIGN), encoding="utf-8")
    command = info["command"].split()      # the page's own command line, run as it says
    assert main(["bake", "--design", str(tmp_path / "design.json"), *command[4:-2], "-o", str(tmp_path / "bake"),
                 "-q"]) == 0
    want = {p.relative_to(tmp_path / "bake").as_posix(): p.read_bytes()
            for p in (tmp_path / "bake").rglob("*") if p.is_file()}
    assert sorted(got) == sorted(want) and got == want
    for bad in ("/cache/nope/download/bake.zip", "/cache/design-0/download/bake.zip", "/cache/../download/bake.zip"):
        assert client.request("GET", bad)[0] in (400, 404)


@pytest.mark.parametrize("body, ctype, status, words", [
    ({**DESIGN, "seed": -1}, "application/json", 400, "seed: -1"),
    ({**DESIGN, "size": 48}, "application/json", 400, "size: 48"),
    (b"{" * 10, "application/json", 400, "not a JSON design"),
    (json.dumps({"a": [[[[[[[[1]]]]]]]]}).encode(), "application/json", 400, "nested"),
    (DESIGN, "text/plain", 415, "application/json"),
    (b" " * (MAX_DESIGN_BYTES + 1), "application/json", 413, "at most"),
])
def test_bad_designs_are_refused_with_one_line(served, body, ctype, status, words):
    _, client, _ = served
    got, _, reply = post_design(client, body, ctype)
    assert got == status and words in error_of(reply), reply


def test_other_hosts_and_origins_are_refused(served):
    _, client, _ = served
    assert post_design(client, DESIGN, Origin="http://evil.example")[0] == 403
    assert client.request("GET", "/api/thumbnail/camo", headers={"Host": "evil.example"})[0] == 403
    assert client.request("GET", "/cache/x/download/bake.zip", headers={"Origin": "http://evil.example"})[0] == 403
    assert client.request("POST", "/api/palette", png_bytes(np.zeros((4, 4, 3), np.uint8)),
                          {"Content-Type": "image/png", "Origin": "http://evil.example"})[0] == 403


def test_busy_queue_answers_503(served):
    server, client, _ = served
    cache = server.cache
    with cache._count_lock:
        cache._waiting = viewer_cache.MAX_WAITING_BAKES
    try:
        status, _, body = post_design(client, {**DESIGN, "seed": 77})
    finally:
        with cache._count_lock:
            cache._waiting = 0
    assert status == 503 and "busy" in error_of(body)


def test_gallery_thumbnails(served):
    _, client, _ = served
    status, headers, body = client.request("GET", "/api/thumbnail/camo")
    assert status == 200 and headers["Content-Type"] == "image/png"
    assert Image.open(io.BytesIO(body)).size == (96, 96)
    assert client.request("GET", "/api/thumbnail/nope")[0] == 404
    cfg = json.loads(client.request("GET", "/api/config")[2])
    assert all(p["thumbnail"] == f"/api/thumbnail/{p['name']}" for p in cfg["presets"])
    assert cfg["design_limits"]["max_bytes"] == MAX_DESIGN_BYTES


def _palette(client, data: bytes, query: str = "", ctype: str = "image/png", **headers):
    h = {"Content-Type": ctype, "Origin": f"http://{client.host}", **headers}
    return client.request("POST", f"/api/palette{'?' if query else ''}{query}", data, h)


def test_palette_import_writes_nothing(served):
    _, client, root = served
    before = {p for p in (root / "cache").rglob("*")}
    img = np.zeros((20, 20, 3), np.uint8)
    img[:, 10:] = (200, 60, 20)
    status, _, body = _palette(client, png_bytes(img), "kind=stops&colours=2")
    assert status == 200, body
    assert json.loads(body) == {"stops": [[0.0, "#000000"], [1.0, "#c83c14"]]}
    status, _, body = _palette(client, png_bytes(img, "JPEG"), "kind=keys", ctype="image/jpeg")
    assert status == 200 and len(json.loads(body)["keys"]) == 3
    big = Image.new("RGB", (1, 1))
    for data, query, ctype, code, words in [
            (b"hello", "", "image/png", 400, "not a PNG"),
            (png_bytes(img), "kind=swatches", "image/png", 400, "stops or keys"),
            (png_bytes(img), "colours=40", "image/png", 400, "2 to 16"),
            (png_bytes(img), "kind=keys&colours=9", "image/png", 400, "2 to 4"),
            (png_bytes(img), "kind=stops&kind=keys", "image/png", 400, "once each"),
            (png_bytes(img), "x=1", "image/png", 400, "once each"),
            (png_bytes(img), "", "multipart/form-data; boundary=x", 415, "image/png"),
            (_huge_png_header(big), "", "image/png", 413, "at most 2048x2048")]:
        status, _, body = _palette(client, data, query, ctype)
        assert status == code and words in error_of(body), (query, body)
    assert _palette(client, png_bytes(img), Origin="http://evil.example")[0] == 403
    assert {p for p in (root / "cache").rglob("*")} == before
    assert not any(Path(root).glob("*.zip"))


def _huge_png_header(im) -> bytes:
    """A PNG whose header says 8192² (the pixel cap is read from it, before decoding)."""
    from conftest import patch_png_size
    buf = io.BytesIO()
    im.save(buf, format="PNG")
    return patch_png_size(buf.getvalue(), 8192, 8192)


def test_progress_reports_the_bake_in_hand(tmp_path):
    """GET /api/progress's source: the cache's BakeProgress goes through the bake's stages,
    ends with every step done, and is idle after."""
    from micropatterns.viewer import cache as viewer_cache

    cache = viewer_cache.Cache(tmp_path / "c", preset_size=32)
    seen = []
    real = cache.progress.update

    def update(n=1):
        real(n)
        seen.append(cache.progress.snapshot())
    cache.progress.update = update
    assert cache.progress.snapshot()["baking"] is False
    cache.preset("green")
    assert seen and all(s["baking"] for s in seen)
    assert any(s["stage"].startswith("encode") for s in seen) and seen[-1]["stage"] == "write files"
    assert seen[-1]["done"] == seen[-1]["total"] > 0
    assert cache.progress.snapshot() == {"baking": False, "stage": "", "done": 0, "total": 0, "seconds": 0.0}


def test_progress_route_answers_while_idle(served):
    _, client, _ = served
    status, _, body = client.request("GET", "/api/progress")
    assert status == 200 and json.loads(body)["baking"] is False
