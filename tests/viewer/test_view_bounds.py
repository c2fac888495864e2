"""The viewer server bounds what a local page or program can push on it (issue 16): pixels,
cache bytes, bakes waiting, multipart parts, connections, time, and strict HTTP parsing."""

from __future__ import annotations

import os
import socket
import threading
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st
from test_view_server import PRESET_SIZE, Client, cmap_png, error_of, multipart, noise_png, png_bytes

from micropatterns.io.atomic import PARTIAL
from micropatterns.viewer import cache as viewer_cache, gate as viewer_gate, server as viewer_server


@pytest.fixture()
def fast(tmp_path, monkeypatch):
    """A server with short timeouts and few connections, so the limits show in seconds."""
    monkeypatch.setattr(viewer_server._Handler, "timeout", 0.5)
    monkeypatch.setattr(viewer_server, "BODY_TIMEOUT", 1.0)
    monkeypatch.setattr(viewer_server, "MAX_CONNECTIONS", 4)
    monkeypatch.setattr(viewer_gate, "HEADER_TIMEOUT", 0.5)
    monkeypatch.setattr(viewer_gate, "MAX_PENDING", 8)
    cache = viewer_cache.Cache(tmp_path / "cache", preset_size=PRESET_SIZE)
    server = viewer_server.ViewerServer(cache, cache.preset("green"), port=0).start()
    try:
        yield server, Client(server)
    finally:
        server.close()


def raw(port: int, data: bytes, timeout: float = 10.0) -> bytes:
    """Send ``data`` on a fresh socket and read the answer until the server closes."""
    with socket.create_connection(("127.0.0.1", port), timeout=timeout) as s:
        s.sendall(data)
        out = b""
        while True:
            try:
                piece = s.recv(65536)
            except socket.timeout:
                break
            if not piece:
                break
            out += piece
    return out


def _post(host: str, headers: str, body: bytes = b"") -> bytes:
    return (f"POST /api/preset HTTP/1.1\r\nHost: {host}\r\n{headers}\r\n").encode() + body


@pytest.mark.parametrize("headers", [
    "Content-Length: 13\r\nTransfer-Encoding: chunked\r\n",        # smuggling: TE with CL
    "Transfer-Encoding: chunked\r\n",
    "Content-Length: +13\r\n", "Content-Length: 1_3\r\n", "Content-Length: -1\r\n",
    "Content-Length: 13\r\nContent-Length: 14\r\n",
])
def test_strict_http_framing_is_400(fast, headers):
    server, client = fast
    body = b'{"name":"x"}\r\n'
    answer = raw(client.port, _post(client.host, headers, body))
    assert answer.startswith(b"HTTP/1.1 400"), answer[:80]
    # One answer: the rest of the body never runs as a second request.
    assert answer.count(b"HTTP/1.1 ") == 1


def test_a_second_host_header_is_400(fast):
    _, client = fast
    answer = raw(client.port, f"GET /api/config HTTP/1.1\r\nHost: {client.host}\r\nHost: evil.example\r\n\r\n"
                 .encode())
    assert answer.startswith(b"HTTP/1.1 400")


def test_http09_and_half_sent_requests_do_not_hold_a_thread(fast):
    """A request line without a version, a header block never finished and a body shorter
    than its Content-Length all end within the socket timeout."""
    _, client = fast
    t0 = time.monotonic()
    raw(client.port, b"GET /\r\n")
    raw(client.port, f"GET / HTTP/1.1\r\nHost: {client.host}\r\n".encode())
    short = raw(client.port, _post(client.host, "Content-Length: 100\r\nContent-Type: application/json\r\n",
                                   b'{"na'))
    assert time.monotonic() - t0 < 8.0
    assert short.startswith(b"HTTP/1.1 408") or short == b""
    status, _, _ = client.request("GET", "/api/config")
    assert status == 200


def test_idle_connections_hold_no_worker_and_the_longest_waiting_is_dropped(fast):
    """Silent sockets wait in the gate, not on workers: with 8 times the workers idle, the
    page is served at once; one past MAX_PENDING drops the one that has waited longest."""
    _, client = fast
    idle = [socket.create_connection(("127.0.0.1", client.port)) for _ in range(viewer_gate.MAX_PENDING)]
    try:
        time.sleep(0.1)
        t0 = time.monotonic()
        assert client.request("GET", "/api/config")[0] == 200
        assert time.monotonic() - t0 < 0.3
        late = socket.create_connection(("127.0.0.1", client.port))
        idle[0].settimeout(2.0)
        assert idle[0].recv(1) == b""        # closed by the server, not timed out
        late.close()
    finally:
        for s in idle:
            s.close()


def test_requests_beyond_the_workers_get_503(fast):
    """One request more than MAX_CONNECTIONS being served is answered 503, and the page is
    served again once the workers are free."""
    server, client = fast
    for _ in range(viewer_server.MAX_CONNECTIONS):
        server._slots.acquire()
    try:
        answer = raw(client.port, f"GET /api/config HTTP/1.1\r\nHost: {client.host}\r\n\r\n".encode())
        assert answer.startswith(b"HTTP/1.1 503")
    finally:
        for _ in range(viewer_server.MAX_CONNECTIONS):
            server._slots.release()
    assert client.request("GET", "/api/config")[0] == 200


def _responses(sock: socket.socket, n: int) -> list[int]:
    """The status codes of the next ``n`` responses on ``sock`` (bodies by Content-Length)."""
    buf, codes = b"", []
    while len(codes) < n:
        while b"\r\n\r\n" not in buf:
            piece = sock.recv(65536)
            assert piece, buf[:200]
            buf += piece
        head, _, buf = buf.partition(b"\r\n\r\n")
        lines = head.decode("latin-1").split("\r\n")
        length = next(int(v) for k, _, v in (h.partition(": ") for h in lines[1:]) if k.lower() == "content-length")
        while len(buf) < length:
            buf += sock.recv(65536)
        buf = buf[length:]
        codes.append(int(lines[0].split()[1]))
    return codes


def test_keep_alive_and_pipelined_requests_are_answered_in_order(fast):
    """A kept-alive connection goes back to the gate with what it read past its request."""
    _, client = fast
    one = f"GET /api/config HTTP/1.1\r\nHost: {client.host}\r\n\r\n".encode()
    with socket.create_connection(("127.0.0.1", client.port), timeout=5) as s:
        s.sendall(one + one)
        assert _responses(s, 2) == [200, 200]
        s.sendall(one)      # and again after the pipelined pair, on the same socket
        assert _responses(s, 1) == [200]


def test_a_header_block_past_the_limit_is_431(fast):
    _, client = fast
    answer = raw(client.port, b"GET / HTTP/1.1\r\nX: " + b"a" * (viewer_gate.MAX_HEADER_BYTES + 10))
    assert answer.startswith(b"HTTP/1.1 431")


def test_multipart_parts_are_counted_before_parsing(fast):
    _, client = fast
    boundary = "b0"
    body = b"".join(f"--{boundary}\r\nContent-Disposition: form-data; name=\"f{i}\"\r\n\r\nx\r\n".encode()
                    for i in range(5000)) + f"--{boundary}--\r\n".encode()
    t0 = time.monotonic()
    status, _, answer = client.request("POST", "/api/upload", body, {
        "Content-Type": f"multipart/form-data; boundary={boundary}", "Origin": f"http://{client.host}"})
    assert status == 400 and "parts" in error_of(answer)
    assert time.monotonic() - t0 < 2.0


def test_nested_json_and_nested_multipart_are_400(fast):
    _, client = fast
    deep = b"[" * 2000 + b"]" * 2000     # 4 KB, past the parser's recursion limit
    status, _, answer = client.request("POST", "/api/preset", deep, {"Content-Type": "application/json"})
    assert status == 400 and "JSON" in error_of(answer)
    inner = "multipart/mixed; boundary=in"
    body = ('--out\r\nContent-Disposition: form-data; name="noise1"; filename="a.png"\r\n'
            f"Content-Type: {inner}\r\n\r\n--in\r\nContent-Type: text/plain\r\n\r\nx\r\n--in--\r\n"
            "--out--\r\n").encode()
    status, _, answer = client.request("POST", "/api/upload", body, {
        "Content-Type": "multipart/form-data; boundary=out", "Origin": f"http://{client.host}"})
    assert status == 400


def test_an_image_past_the_pixel_cap_is_refused_from_its_header(fast, tmp_path):
    """A repeating 4096² PNG is a few KB: refused before it is decoded or baked."""
    _, client = fast
    big = png_bytes(np.zeros((4096, 4096), np.uint8))
    assert len(big) < 200_000
    t0 = time.monotonic()
    status, _, answer = client.upload({"noise1": ("big.png", big), "colormap": ("c.png", cmap_png())})
    assert status == 413 and "4096x4096" in error_of(answer) and "2048x2048" in error_of(answer)
    assert time.monotonic() - t0 < 5.0


def test_cache_is_bounded_least_recently_used_first(tmp_path):
    """Entries beyond max_bytes go, oldest use first; the one just baked and a pinned one stay."""
    cache = viewer_cache.Cache(tmp_path / "c", preset_size=PRESET_SIZE, max_bytes=1)
    first = cache.preset("green")
    cache.pin(first["id"])
    entries = [cache.upload(_files(seed)) for seed in range(3)]
    kept = {p.name for p in (tmp_path / "c").iterdir() if not p.name.startswith(".")}
    assert kept == {first["id"], entries[-1]["id"]}
    with pytest.raises(viewer_cache.MicropatternsError):
        viewer_cache.Cache(tmp_path / "d", max_bytes=0)


def test_a_cached_preset_is_served_while_a_bake_runs(tmp_path, monkeypatch):
    """The bake lock is for bakes: a preset already in the cache does not wait behind one; and
    at most MAX_WAITING_BAKES requests wait for the lock, the next is told the viewer is busy."""
    cache = viewer_cache.Cache(tmp_path / "c", preset_size=PRESET_SIZE)
    cache.preset("green")
    release = threading.Event()
    started = threading.Event()
    real = cache.pattern_files

    def slow(*a, **kw):
        started.set()
        release.wait(30)
        return real(*a, **kw)

    monkeypatch.setattr(cache, "pattern_files", slow)
    t = threading.Thread(target=cache.upload, args=(_files(7),))
    t.start()
    try:
        assert started.wait(30)
        t0 = time.monotonic()
        assert cache.preset("green")["id"]
        assert time.monotonic() - t0 < 1.0
        waiting = [threading.Thread(target=lambda s=s: _ignore(cache.upload, _files(100 + s)))
                   for s in range(viewer_cache.MAX_WAITING_BAKES)]
        for w in waiting:
            w.start()
        time.sleep(0.3)
        with pytest.raises(viewer_cache.ViewerError) as e:
            cache.upload(_files(999))
        assert e.value.status == 503
    finally:
        release.set()
        t.join(60)
        for w in locals().get("waiting", []):
            w.join(60)


def _files(seed: int) -> dict:
    """An upload of two noises and a 2D colour map, distinct per seed."""
    return {"noise1": ("a.png", noise_png(32, seed)), "noise2": ("b.png", noise_png(32, seed + 1)),
            "colormap": ("c.png", cmap_png())}


def _ignore(fn, *a):
    try:
        fn(*a)
    except Exception:
        pass


def test_view_has_a_cache_size_option(capsys):
    from micropatterns import cli
    from micropatterns.cli.app import build_parser

    assert build_parser().parse_args(["view", "--cache-size", "64"]).cache_size == 64
    assert cli.main(["view", "--cache-size", "0"]) == 2
    assert "from 16 to 1,048,576" in capsys.readouterr().err


def test_a_new_cache_sweeps_what_a_killed_server_left(tmp_path):
    """Staged uploads and temporaries of a dead process go; those of a live one, and files
    that are not ours, stay."""
    root = tmp_path / "c"
    viewer_cache.Cache(root, preset_size=PRESET_SIZE)
    dead, live = 2**22 + 4321, os.getpid()
    (root / ".uploads" / f"{dead}-abc").mkdir()
    (root / ".uploads" / f"{live}-def").mkdir()
    tmp = root / ".x.123.tmp"
    tmp.mkdir()
    (tmp / PARTIAL).write_text(f'{{"pid": {dead}}}')
    (root / ".mine.tmp").mkdir()
    viewer_cache.Cache(root, preset_size=PRESET_SIZE)
    assert sorted(p.name for p in (root / ".uploads").iterdir()) == [f"{live}-def"]
    assert not tmp.exists() and (root / ".mine.tmp").exists()


_TOKENS = st.sampled_from(["Content-Length", "Transfer-Encoding", "Host", "Origin", "Content-Type",
                           "Connection", "X-Junk"])
_VALUES = st.one_of(st.integers(-5, 10**6).map(str), st.sampled_from(
    ["+13", "1_3", "0x10", " 7", "chunked", "identity", "", "127.0.0.1", "evil.example", "\u00e9",
     "multipart/form-data; boundary=b", "application/json", "close", "keep-alive"]),
    st.text(st.characters(min_codepoint=32, max_codepoint=126), max_size=20))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(method=st.sampled_from(["GET", "POST", "HEAD", "PUT", "BREW", "G\u00c9T"]),
       path=st.sampled_from(["/", "/api/preset", "/api/upload", "/api/config", "/cache/x/bake/y", "*", "//x"]),
       version=st.sampled_from(["HTTP/1.1", "HTTP/1.0", "HTTP/0.9", "HTTP/2.0", "", "HTTP/1.1 extra"]),
       headers=st.lists(st.tuples(_TOKENS, _VALUES), max_size=6),
       body=st.binary(max_size=64))
def test_any_request_gets_one_answer_or_a_close_and_the_server_lives(fast, method, path, version, headers, body):
    """Fuzzed request lines, headers and bodies: the server answers with a status line (or
    closes), within its timeouts, and serves the next request."""
    _, client = fast
    lines = [f"{method} {path} {version}".rstrip(), f"Host: {client.host}"]
    lines += [f"{k}: {v}" for k, v in headers]
    data = ("\r\n".join(lines) + "\r\n\r\n").encode("utf-8", "replace") + body
    t0 = time.monotonic()
    answer = raw(client.port, data, timeout=5.0)
    assert time.monotonic() - t0 < 5.0
    # A status line; for an HTTP/0.9 request line the stdlib sends the body alone (JSON, or
    # its own HTML error page).
    assert answer == b"" or answer.startswith((b"HTTP/1.", b"<", b'{"error"')), answer[:60]
    assert client.request("GET", "/api/config")[0] == 200


def test_uploads_beyond_the_bound_get_503(fast):
    """While MAX_UPLOADS bodies are being received, another upload is refused at once."""
    server, client = fast
    # Bodies past the gate's bound (a design's size), which the workers stream to files.
    big = {**_files(5), "noise1": ("a.png", noise_png(640, 5))}
    ctype, body = multipart(big)
    assert len(body) > viewer_server.MAX_DESIGN_BYTES
    holders = []
    for _ in range(viewer_server.MAX_UPLOADS):
        s = socket.create_connection(("127.0.0.1", client.port))
        s.sendall((f"POST /api/upload HTTP/1.1\r\nHost: {client.host}\r\nContent-Type: {ctype}\r\n"
                   f"Content-Length: {len(body)}\r\n\r\n").encode() + body[:10])
        holders.append(s)
    try:
        time.sleep(0.2)
        status, _, answer = client.upload(_files(6))
        assert status == 503 and "busy" in error_of(answer)
    finally:
        for s in holders:
            s.close()
    time.sleep(1.5)     # the held bodies time out and free their slots
    assert client.upload(_files(6))[0] == 200
