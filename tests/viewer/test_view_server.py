"""The viewer's local server (micropatterns.view): what it serves, what it bakes, and every
refusal of the issue's safety list — 127.0.0.1 only, Host/Origin (DNS rebinding), the 32 MB
cap, PNG/JPEG only, no path outside its own files, no write outside its cache — with raw
http.client requests. Also the viewer's own shaders (they validate; the present pass's sRGB
is colormap.linear_to_srgb; the correlated and shading variants are the renderers' programs,
two-noise patterns only) and that the uniforms and defines it sends are GPUPattern's, the
lighting shading.Lighting's. The ``micropatterns view`` command itself: test_view_command.py.
"""

from __future__ import annotations

import http.client
import io
import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from micropatterns.core.colormap import linear_to_srgb
from micropatterns.core.conventions import RenderMode
from micropatterns.core.settings import REALTIME
from micropatterns.export.bake import write_bake
from micropatterns.export.encodings import FULL
from micropatterns.gl import (
    context as gl_context,
    glsl as gl_glsl,
    pattern as gl_pattern,
    uniforms as gl_uniforms,
)
from micropatterns.gl.shading import shading_defines
from micropatterns.presets import load_preset
from micropatterns.shading.lean import MODES as SHADING_MODES, Lighting
from micropatterns.viewer import cache as viewer_cache, page as viewer_page, server as viewer_server

PRESET_SIZE = 32


# ------------------------------------------------------------------------------ helpers

def png_bytes(a: np.ndarray, fmt: str = "PNG") -> bytes:
    buf = io.BytesIO()
    Image.fromarray(a).save(buf, format=fmt)
    return buf.getvalue()


def noise_png(side: int = 32, seed: int = 0) -> bytes:
    return png_bytes(np.random.default_rng(seed).integers(0, 256, (side, side), dtype=np.uint8))


def cmap_png(h: int = 8, w: int = 8) -> bytes:
    y, x = np.mgrid[0:h, 0:w]
    rgb = np.stack([255 * x / max(w - 1, 1), 255 * y / max(h - 1, 1), 128 + 0 * x], -1)
    return png_bytes(np.rint(rgb).astype(np.uint8))


def multipart(files: dict) -> tuple[str, bytes]:
    """(Content-Type, body) of a multipart/form-data upload of ``{field: (name, bytes)}``."""
    boundary = "----mp-test-boundary-7f3a"
    out = b""
    for field, (name, data) in files.items():
        out += (f"--{boundary}\r\nContent-Disposition: form-data; name=\"{field}\"; filename=\"{name}\"\r\n"
                "Content-Type: application/octet-stream\r\n\r\n").encode() + data + b"\r\n"
    out += f"--{boundary}--\r\n".encode()
    return f"multipart/form-data; boundary={boundary}", out


class Client:
    def __init__(self, server):
        self.port = server.server_address[1]
        self.host = f"127.0.0.1:{self.port}"

    def request(self, method, path, body=None, headers=None, *, skip_host=False):
        c = http.client.HTTPConnection("127.0.0.1", self.port, timeout=60)
        try:
            if skip_host:
                c.putrequest(method, path, skip_host=True)
                for k, v in (headers or {}).items():
                    c.putheader(k, v)
                c.endheaders(body)
            else:
                c.request(method, path, body=body, headers=headers or {})
            r = c.getresponse()
            return r.status, dict(r.getheaders()), r.read()
        finally:
            c.close()

    def upload(self, files, headers=None):
        ctype, body = multipart(files)
        h = {"Content-Type": ctype, "Origin": f"http://{self.host}"}
        h.update(headers or {})
        return self.request("POST", "/api/upload", body, h)


def error_of(body: bytes) -> str:
    msg = json.loads(body)["error"]
    assert "\n" not in msg and msg
    return msg


@pytest.fixture(scope="module")
def served(tmp_path_factory):
    root = tmp_path_factory.mktemp("view")
    cache = viewer_cache.Cache(root / "cache", preset_size=PRESET_SIZE)
    server = viewer_server.ViewerServer(cache, cache.preset("camo"), port=0).start()
    try:
        yield server, Client(server), root
    finally:
        server.close()


def tree(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*")}


# ------------------------------------------------------------------------------ serving

def test_binds_loopback_only(served):
    server, _, _ = served
    assert server.server_address[0] == "127.0.0.1"
    assert server.url == f"http://127.0.0.1:{server.server_address[1]}/"


def test_static_files_and_config(served):
    server, client, _ = served
    status, headers, body = client.request("GET", "/")
    assert status == 200 and headers["Content-Type"].startswith("text/html") and b"viewer.js" in body
    assert "default-src 'self'" in headers["Content-Security-Policy"]
    for name in ("viewer.js", "viewer.css"):
        status, _, body = client.request("GET", f"/{name}")
        assert status == 200 and body == (viewer_server.VIEWER_DIR / name).read_bytes()
    status, _, body = client.request("GET", "/api/config")
    cfg = json.loads(body)
    from micropatterns.scene import CAMERAS

    assert set(cfg["cameras"]) == set(CAMERAS)
    assert cfg["cameras"]["grazing"]["pitch"] == pytest.approx(float(CAMERAS["grazing"].pitch))
    init = cfg["initial"]
    assert init["channels"] == 2 and init["side"] == PRESET_SIZE
    # The shaders are the library's, assembled for WebGL2.
    assert init["shaders"]["plane"]["2"] == gl_glsl.shader_source("plane.frag", "es300", viewer_page.plane_defines(
        json.loads(client.request("GET", init["manifest"])[2]), 2))
    assert init["shaders"]["vertex"].startswith("#version 300 es")
    # Every file of the bake the page loads is served, byte for byte.
    manifest = json.loads(client.request("GET", init["manifest"])[2])
    for entry in manifest["files"].values():
        status, _, data = client.request("GET", init["base"] + entry["bin"])
        assert status == 200 and len(data) == entry["bytes"]
    for inp in init["inputs"]:
        status, headers, data = client.request("GET", inp["url"])
        assert status == 200 and data[:8] == b"\x89PNG\r\n\x1a\n"


def test_pattern_uniforms_are_gpupatterns(ctx, tmp_path):
    """The uniforms the page gets from the manifest are GPUPattern's for the same pattern."""
    pattern = load_preset("camo", PRESET_SIZE)
    write_bake(pattern, tmp_path / "b", dtype="float16", settings=FULL)   # the pattern's own table
    manifest = json.loads((tmp_path / "b" / "manifest.json").read_text())
    sent = viewer_page.pattern_uniforms(manifest)
    gp = gl_pattern.GPUPattern(pattern, ctx)
    try:
        for name, value in gp.uniforms.items():
            np.testing.assert_allclose(np.ravel(sent[name]), np.ravel(value), rtol=1e-6, err_msg=name)
        assert set(sent) == set(gp.uniforms)
        # The toggles' programs are the ones GPURenderer and ShadingRenderer build.
        assert gl_glsl.manifest_defines(manifest) == gp.defines
        shaders = viewer_page.page_shaders(manifest)
        # (GPURenderer.program's defines for render(..., "ours" or "temporal", colour_filter="correlated");
        # the gradient floor is the filtered mode's only.)
        assert shaders["correlated"] == {str(int(m)): gl_glsl.shader_source("plane.frag", "es300", dict(
            gp.defines, MP_MODE=int(m), MP_MIXTURE=1, MP_COVARIANCE=1, MP_CORRELATED=1, MP_SCREEN_DERIVATIVES=0,
            MP_GRADIENT=int(REALTIME.gradient and m == RenderMode.FILTERED)))
            for m in (RenderMode.FILTERED, RenderMode.TEMPORAL)}
        assert list(shaders["shading"]) == list(SHADING_MODES)
        for mode, src in shaders["shading"].items():
            assert src == gl_glsl.shader_source("shading.frag", "es300", shading_defines(gp.defines, mode)), mode
        # Ours in two passes (colour edits) and a key edit's pass: the filtered mode's defines, the pass its own.
        assert shaders["colour_pass"] == {str(p): gl_glsl.shader_source("colour_pass.frag", "es300", dict(
            gp.defines, MP_MODE=int(RenderMode.FILTERED), MP_MIXTURE=1, MP_COVARIANCE=0, MP_CORRELATED=0,
            MP_SCREEN_DERIVATIVES=0, MP_GRADIENT=int(REALTIME.gradient), MP_PASS=p)) for p in (0, 1, 2)}
        assert "#define MP_CORRELATED 1" in shaders["correlated"]["2"]
        assert "#define MP_COVARIANCE 1" in shaders["shading"]["lean"]
        assert "#define MP_COVARIANCE 0" in shaders["shading"]["mean"]
    finally:
        gp.release()


def test_one_noise_has_no_toggle_shaders(tmp_path):
    """A 1D map has no cross term and no slopes: no correlated or shading programs."""
    write_bake(load_preset("green", 16), tmp_path / "g", dtype="float16")
    shaders = viewer_page.page_shaders(json.loads((tmp_path / "g" / "manifest.json").read_text()))
    assert shaders["correlated"] == {} and shaders["shading"] == {} and set(shaders["plane"]) == {"0", "1", "2", "3", "6"}


def test_config_lighting_is_shadings():
    cfg = viewer_page.config()
    assert cfg["colour_filters"] == ["diagonal", "correlated"] and cfg["shading_modes"] == list(SHADING_MODES)
    for light in (Lighting(), Lighting(amplitude=0.5, roughness=0.3)):
        got = viewer_page.config(None, light)["lighting"]
        want = light.uniforms()
        assert set(got) == set(want)
        for k, v in want.items():
            np.testing.assert_allclose(np.ravel(got[k]), np.ravel(v), rtol=1e-12, err_msg=k)
    json.dumps(cfg, allow_nan=False)


def test_viewer_shaders_validate(served, tmp_path):
    exe = shutil.which("glslangValidator")
    if exe is None:
        pytest.fail("glslangValidator not found: apt-get install glslang-tools")
    for name in ("view_present.frag", "view_footprint.frag"):
        for target in ("es300", "gl330"):
            path = tmp_path / f"{target}_{name}"
            path.write_text(gl_glsl.shader_source(name, target))
            r = subprocess.run([exe, str(path)], capture_output=True, text=True, timeout=60)
            assert r.returncode == 0, r.stdout + r.stderr
    # Every ES 3.00 program the page may compile for a two-noise pattern, variants included.
    shaders = json.loads(served[1].request("GET", "/api/config")[2])["initial"]["shaders"]
    sources = [("plane", m, src) for m, src in shaders["plane"].items()]
    sources += [(kind, m, src) for kind in ("correlated", "shading", "colour_pass") for m, src in shaders[kind].items()]
    assert len(sources) == 5 + 2 + 5 + 3     # plane modes, correlated variants, shading modes, ours' two passes and a key edit's
    for kind, m, src in sources:
        path = tmp_path / f"{kind}_{m}.frag"
        path.write_text(src)
        r = subprocess.run([exe, str(path)], capture_output=True, text=True, timeout=60)
        assert r.returncode == 0, f"{kind} {m}: " + r.stdout + r.stderr


def test_present_pass_is_linear_to_srgb(ctx):
    """GPU ≡ CPU: the page's last pass encodes exactly like colormap.linear_to_srgb."""
    import moderngl

    rng = np.random.default_rng(3)
    lin = np.concatenate([rng.random((31, 64, 3)), np.linspace(-0.1, 1.1, 64 * 3).reshape(1, 64, 3)])
    lin = lin.astype(np.float32)
    h, w = lin.shape[:2]
    src = ctx.texture((w, h), 4, np.concatenate([lin, np.ones((h, w, 1), np.float32)], -1).tobytes(), dtype="f4")
    dst = ctx.texture((w, h), 4, dtype="f4")
    fbo = ctx.framebuffer(color_attachments=[dst])
    prog = gl_context.build_program(ctx, "view_present.frag", "quad.vert")
    try:
        fbo.use()
        ctx.viewport = (0, 0, w, h)
        src.use(0)
        gl_uniforms.set_uniforms(prog, {"mp_present_frame": 0, "mp_present_split": -1.0, "mp_present_line": (1.0, 1.0, 1.0)})
        ctx.vertex_array(prog, []).render(moderngl.TRIANGLES, vertices=3)
        out = np.frombuffer(fbo.read(components=4, dtype="f4"), np.float32).reshape(h, w, 4)[..., :3]
        np.testing.assert_allclose(out, linear_to_srgb(lin), atol=2e-6)
    finally:
        for o in (prog, fbo, dst, src):
            o.release()


# ------------------------------------------------------------------------------ refusals

@pytest.mark.parametrize("host", ["evil.example", "evil.example:80", "127.0.0.1", "127.0.0.1:1", "localhost",
                                  "0.0.0.0:{port}", "[::1]:{port}"])
def test_refuses_foreign_host(served, host):
    server, client, _ = served
    status, _, body = client.request("GET", "/api/config", headers={"Host": host.format(port=client.port)})
    assert status == 403 and "Host" in error_of(body)


def test_refuses_missing_host(served):
    _, client, _ = served
    status, _, body = client.request("GET", "/", skip_host=True)
    assert status == 403


def test_accepts_localhost_name(served):
    _, client, _ = served
    assert client.request("GET", "/api/config", headers={"Host": f"localhost:{client.port}"})[0] == 200


@pytest.mark.parametrize("origin", ["http://evil.example", "null", "http://127.0.0.1:1", "https://127.0.0.1:{port}"])
def test_refuses_foreign_origin(served, origin):
    _, client, root = served
    origin = origin.format(port=client.port)
    status, _, body = client.request("GET", "/api/config", headers={"Origin": origin})
    assert status == 403 and "Origin" in error_of(body)
    before = tree(root)
    status, _, body = client.upload({"noise1": ("a.png", noise_png()), "colormap": ("c.png", cmap_png())},
                                    headers={"Origin": origin})
    assert status == 403 and tree(root) == before           # nothing baked
    status, _, _ = client.request("POST", "/api/preset", json.dumps({"name": "rings"}).encode(),
                                  {"Origin": origin, "Content-Type": "application/json"})
    assert status == 403 and tree(root) == before


def test_refuses_cross_site_fetch(served):
    _, client, _ = served
    status, _, _ = client.request("GET", "/api/config", headers={"Sec-Fetch-Site": "cross-site"})
    assert status == 403


def test_upload_cap(served):
    """A body over 32 MB is refused from its Content-Length, before it is read."""
    _, client, root = served
    before = tree(root)
    c = http.client.HTTPConnection("127.0.0.1", client.port, timeout=30)
    try:
        c.putrequest("POST", "/api/upload")
        c.putheader("Content-Type", "multipart/form-data; boundary=x")
        c.putheader("Content-Length", str(viewer_cache.MAX_UPLOAD + 1))
        c.putheader("Origin", f"http://{client.host}")
        c.endheaders()
        c.send(b"--x\r\n")          # a little of it: the server answers without waiting for the rest
        r = c.getresponse()
        assert r.status == 413 and "32 MB" in error_of(r.read())
    finally:
        c.close()
    assert tree(root) == before


@pytest.mark.parametrize("kind", ["gif", "bmp", "npy", "text", "empty"])
def test_refuses_non_png_jpeg(served, kind):
    _, client, root = served
    grey = np.random.default_rng(1).integers(0, 256, (32, 32), dtype=np.uint8)
    data = {
        "gif": lambda: png_bytes(grey, "GIF"), "bmp": lambda: png_bytes(grey, "BMP"),
        "npy": lambda: b"\x93NUMPY" + b"\x00" * 100, "text": lambda: b"hello", "empty": lambda: b"",
    }[kind]()
    before = tree(root)
    status, _, body = client.upload({"noise1": (f"n.{kind}", data), "colormap": ("c.png", cmap_png())})
    msg = error_of(body)
    assert status == 400 and f"n.{kind}" in msg and ("PNG or JPEG" in msg or "empty" in msg)
    assert tree(root) == before


def test_bad_images_one_line_and_nothing_written(served, tmp_path):
    """Decodable-looking but bad files: the loaders' one-line errors, with the user's name."""
    _, client, root = served
    good = noise_png()
    truncated = good[: len(good) // 2]
    cases = {
        "truncated": ({"noise1": ("t.png", truncated), "colormap": ("c.png", cmap_png())}, "t.png"),
        "not pow2": ({"noise1": ("odd.png", noise_png(12)), "colormap": ("c.png", cmap_png())}, "12"),
        "constant": ({"noise1": ("flat.png", png_bytes(np.full((32, 32), 77, np.uint8))),
                      "colormap": ("c.png", cmap_png())}, "flat.png"),
        "sizes differ": ({"noise1": ("a.png", noise_png(32)), "noise2": ("b.png", noise_png(16, 2)),
                          "colormap": ("c.png", cmap_png())}, "b.png"),
        "1 noise, 2D map": ({"noise1": ("a.png", noise_png()), "colormap": ("c.png", cmap_png())}, "2D"),
        "no colormap": ({"noise1": ("a.png", noise_png())}, "colormap"),
        "unknown field": ({"noise1": ("a.png", noise_png()), "colormap": ("c.png", cmap_png()),
                           "script": ("x.png", noise_png())}, "script"),
    }
    before = tree(root)
    for what, (files, needle) in cases.items():
        status, _, body = client.upload(files)
        msg = error_of(body)
        assert status == 400, what
        assert needle in msg, (what, msg)
        assert str(root) not in msg, (what, msg)        # no staging paths in the message
    assert tree(root) == before, "a refused upload left files behind"


@pytest.mark.parametrize("path", [
    "/../../../../etc/passwd",
    "/%2e%2e/%2e%2e/etc/passwd",
    "/cache/..%2f..%2f..%2fetc%2fpasswd",
    "/cache/%252e%252e/x/y",
    "/cache/{pid}/bake/../entry.json",
    "/cache/{pid}/bake/..%5centry.json",
    "/cache/{pid}/bake/%2e%2e/entry.json",
    "//etc/passwd",
    "http://127.0.0.1/etc/passwd",
    "/etc/passwd",
    "/cache/{pid}/../../view.py",
    "/cache/{pid}/bake/entry.json",
    "/cache/{pid}/inputs/../bake/manifest.json",
    "/cache/.uploads/x/y",
    "/view.py",
    "/viewer/../view.py",
    "/cache/{pid}/bake/moments.ktx2/..",
    "/index.html%00.png",
])
def test_refuses_paths_outside(served, path):
    server, client, _ = served
    pid = server.initial["id"]
    status, _, body = client.request("GET", path.format(pid=pid))
    assert status in (400, 403, 404), (path, status)
    assert b"root:" not in body and b"import" not in body and b'"source"' not in body


def test_only_get_and_post(served):
    _, client, _ = served
    for method in ("PUT", "DELETE", "PATCH"):
        assert client.request(method, "/api/upload", b"x")[0] == 405


# ------------------------------------------------------------------------------ baking

def test_upload_bakes_into_cache_only(served, tmp_path, monkeypatch):
    server, client, root = served
    monkeypatch.chdir(tmp_path)
    files = {"noise1": ("my noise.png", noise_png(32, 5)), "noise2": ("n2.jpg", png_bytes(
        np.random.default_rng(6).integers(0, 256, (32, 32), dtype=np.uint8), "JPEG")),
        "colormap": ("cm.png", cmap_png())}
    outside = tree(root) - {p for p in tree(root) if p.startswith("cache")}
    status, _, body = client.upload(files)
    assert status == 200, body
    info = json.loads(body)
    assert info["channels"] == 2 and info["side"] == 32 and "my_noise.png" in info["label"]
    entry = root / "cache" / info["id"]
    assert (entry / "bake" / "manifest.json").is_file()
    assert list(tmp_path.iterdir()) == []                    # nothing in the working directory
    assert tree(root) - {p for p in tree(root) if p.startswith("cache")} == outside
    assert not list((root / "cache").glob(".*.tmp")) and not any((root / "cache" / ".uploads").iterdir())
    # The page's pictures are the files as given (JPEG stays JPEG).
    jpg = [i for i in info["inputs"] if i["role"] == "noise2"][0]
    status, headers, data = client.request("GET", jpg["url"])
    assert status == 200 and headers["Content-Type"] == "image/jpeg" and data == files["noise2"][1]
    # The same files again: the cached bake, not a second one.
    status, _, body2 = client.upload(files)
    assert json.loads(body2)["id"] == info["id"]


def test_preset_route(served):
    _, client, _ = served
    h = {"Origin": f"http://{client.host}", "Content-Type": "application/json"}
    status, _, body = client.request("POST", "/api/preset", json.dumps({"name": "green"}).encode(), h)
    assert status == 200 and json.loads(body)["channels"] == 1
    status, _, body = client.request("POST", "/api/preset", json.dumps({"name": "nope"}).encode(), h)
    assert status == 400 and "unknown preset" in error_of(body)
    status, _, body = client.request("POST", "/api/preset", b"{not json", h)
    assert status == 400


def test_bake_directory_is_served_read_only(tmp_path):
    pattern = load_preset("green", PRESET_SIZE)
    bake = write_bake(pattern, tmp_path / "mybake").path
    before = {p: p.stat().st_mtime_ns for p in bake.iterdir()}
    cache = viewer_cache.Cache(tmp_path / "cache")
    server = viewer_server.ViewerServer(cache, cache.add_bake(bake), port=0).start()
    try:
        client = Client(server)
        info = json.loads(client.request("GET", "/api/config")[2])["initial"]
        assert info["channels"] == 1 and [i["role"] for i in info["inputs"]] == ["noise1", "colormap"]
        table = json.loads((bake / "manifest.json").read_text())["files"]["colour_table"]["bin"]
        status, _, data = client.request("GET", info["base"] + table)
        assert status == 200 and data == (bake / table).read_bytes()
        # Only the manifest's files: not the KTX2 or anything else put in the directory.
        (bake / "secret.txt").write_text("no")
        for name in ("secret.txt", "moments.ktx2"):
            assert client.request("GET", info["base"] + name)[0] == 404
    finally:
        server.close()
    (bake / "secret.txt").unlink()
    assert {p: p.stat().st_mtime_ns for p in bake.iterdir()} == before
