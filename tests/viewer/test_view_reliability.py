"""The viewer's items of issue 29: slow bodies wait in the gate, not on workers (10);
malformed request lines are answered at once (11); no request prints a traceback, an
evicted entry is a clean 404 (12); the palette import reads with the CLI's reader (13);
media types are matched whole (14); bake zips are files of the cache, streamed (4)."""

from __future__ import annotations

import contextlib
import json
import socket
import threading
import time
import tracemalloc

import numpy as np
import pytest
from conftest import patch_png_size
from test_view_bounds import fast, raw  # noqa: F401 - fast: the fixture (short timeouts, 4 workers)
from test_view_design import DESIGN, post_design
from test_view_server import Client, error_of, png_bytes

from micropatterns.viewer import cache as viewer_cache, designs as viewer_designs, gate as viewer_gate
from micropatterns.viewer import server as viewer_server


def _slow_design(port: int, host: str) -> socket.socket:
    """A design POST whose head is in and whose body has barely started."""
    body = json.dumps(DESIGN).encode()
    s = socket.create_connection(("127.0.0.1", port))
    s.sendall((f"POST /api/design HTTP/1.1\r\nHost: {host}\r\nContent-Type: application/json\r\n"
               f"Content-Length: {len(body)}\r\n\r\n").encode() + body[:1])
    return s


# ------------------------------------------------------------------------------ 10: slow bodies

def _idle_timeouts_past_the_trickle(monkeypatch):
    """The fast fixture's 0.5 s idle timeouts, raised for the trickle tests: on a loaded
    machine (the full suite) the trickle thread can stall past 0.5 s, and the socket's idle
    timeout then closes the connection before the deadline under test answers 408 (seen as
    an empty answer). The body deadline, 1 s, is what these tests measure."""
    monkeypatch.setattr(viewer_server._Handler, "timeout", 3.0)
    monkeypatch.setattr(viewer_gate, "HEADER_TIMEOUT", 3.0)


def test_slow_bodies_hold_no_worker_and_end_at_their_deadline(fast, monkeypatch):
    """More slow design bodies than workers (as many as the gate holds, less three): the page and a
    cached preset are served at once, and each slow body is answered 408 at BODY_TIMEOUT
    (not read to its end)."""
    server, client = fast
    _idle_timeouts_past_the_trickle(monkeypatch)
    # Room for three more in the gate: the page's and the preset's connections, each new and
    # then kept alive (the client closes them, but under load the gate sees that late). With
    # one place left, the preset's arrival dropped slow[0], the longest waiting (an empty
    # answer, CI under load).
    n = viewer_gate.MAX_PENDING - 3
    assert n > viewer_server.MAX_CONNECTIONS
    slow = [_slow_design(client.port, client.host) for _ in range(n)]
    try:
        time.sleep(0.2)
        t0 = time.monotonic()
        assert client.request("GET", "/")[0] == 200
        status, _, _ = client.request("POST", "/api/preset", b'{"name": "green"}', {"Content-Type": "application/json"})
        assert status == 200 and time.monotonic() - t0 < 1.0
        stop = threading.Event()

        def trickle():      # one byte per 0.2 s: never silent for the socket timeout
            while not stop.wait(0.2):
                for s in slow:
                    try:
                        s.send(b" ")
                    except OSError:
                        pass
        t = threading.Thread(target=trickle, daemon=True)
        t.start()
        slow[0].settimeout(5.0)
        answer = b""
        with contextlib.suppress(ConnectionResetError):     # closed with trickled bytes unread
            while piece := slow[0].recv(65536):
                answer += piece
        stop.set()
        t.join()
        assert answer.startswith(b"HTTP/1.1 408"), answer[:80]
        assert time.monotonic() - t0 < viewer_server.BODY_TIMEOUT + 1.5
    finally:
        for s in slow:
            s.close()


def test_a_small_body_sent_whole_is_served_from_the_gate(fast):
    """The gate hands the body over with the head: the design is baked as before."""
    _, client = fast
    status, _, body = post_design(client, DESIGN)
    assert status == 200, body


def test_an_upload_body_meets_its_deadline_byte_by_byte(fast, monkeypatch):
    """A body past the gate's bound goes to a worker, whose reads stop at the deadline: a
    trickle of one byte per 0.1 s is answered 408 at BODY_TIMEOUT, not read to its end."""
    _, client = fast
    _idle_timeouts_past_the_trickle(monkeypatch)
    n = viewer_server.MAX_DESIGN_BYTES + 1000
    with socket.create_connection(("127.0.0.1", client.port), timeout=5) as s:
        s.sendall((f"POST /api/upload HTTP/1.1\r\nHost: {client.host}\r\n"
                   f"Content-Type: multipart/form-data; boundary=b\r\nContent-Length: {n}\r\n\r\n").encode())
        t0 = time.monotonic()
        answer = b""
        sending = True
        s.setblocking(False)
        while time.monotonic() - t0 < 4.0:
            # A send that fails means the server closed with trickled bytes unread (a reset,
            # under load): its 408 is still queued here, so stop sending and read on. The
            # loop once broke there, and a queued answer read as b"" (CI, stop 34).
            if sending:
                try:
                    s.send(b"-")
                except OSError:
                    sending = False
            try:
                piece = s.recv(65536)
            except BlockingIOError:
                time.sleep(0.1)
                continue
            except OSError:
                break
            if not piece:
                break
            answer += piece
    assert answer.startswith(b"HTTP/1.1 408"), answer[:80]
    assert time.monotonic() - t0 < viewer_server.BODY_TIMEOUT + 1.0


# ------------------------------------------------------------------------------ 11: malformed lines

@pytest.mark.parametrize("data, status", [
    (b"GET /\r\n", b"400"),                                     # HTTP/0.9, no blank line
    (b"GET / HTTP/2.0\r\n", b"505"),                            # another version, head unfinished
    (b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n", b"505"),              # HTTP/2 with prior knowledge
    (b"\x16\x03\x01\x02\x00\x01\x00\x01\xfc\x03\x03", b"400"),  # a TLS client hello
    (b"GET / HTTP/1.1 extra\r\n", b"400"),
])
def test_malformed_request_lines_are_answered_at_once(fast, data, status):
    _, client = fast
    t0 = time.monotonic()
    answer = raw(client.port, data, timeout=5.0)
    assert answer.startswith(b"HTTP/1.1 " + status), answer[:80]
    assert time.monotonic() - t0 < 0.4      # before the gate's header timeout


def test_malformed_request_lines_take_no_worker(fast):
    """Ten times the workers in HTTP/0.9 lines at once: the page is still served."""
    _, client = fast
    socks = []
    for _ in range(10 * viewer_server.MAX_CONNECTIONS):
        s = socket.create_connection(("127.0.0.1", client.port))
        s.sendall(b"GET /\r\n")
        socks.append(s)
    try:
        assert client.request("GET", "/")[0] == 200
        socks[-1].settimeout(2.0)
        assert socks[-1].recv(12).startswith(b"HTTP/1.1 400")
    finally:
        for s in socks:
            s.close()


# ------------------------------------------------------------------------------ 12: no traceback

def test_an_evicted_entry_is_a_clean_404(fast, capfd):
    """A bake file and a zip asked for after their entry was evicted: 404, and nothing on
    stderr (the zip's folder walk raised from pathlib)."""
    server, client = fast
    info = json.loads(post_design(client, {**DESIGN, "seed": 5})[2])
    manifest = f"/cache/{info['id']}/bake/manifest.json"
    assert client.request("GET", manifest)[0] == 200
    # Evicted between the lookup and the read: the file is gone under the open.
    real = server.cache.file
    server.cache.file = lambda *a: _evicted(server.cache, info["id"], real(*a))
    try:
        assert client.request("GET", manifest)[0] == 404
    finally:
        server.cache.file = real
    real_dir = server.cache.bake_dir
    server.cache.bake_dir = lambda pid: _evicted(server.cache, pid, real_dir(pid))
    try:
        status, _, body = client.request("GET", info["download"])
    finally:
        server.cache.bake_dir = real_dir
    assert status == 404 and "not in the cache" in error_of(body)
    assert capfd.readouterr().err == ""


def _evicted(cache, pid, path):
    import shutil
    shutil.rmtree(cache.root / pid)
    return path


def test_an_internal_fault_is_a_500_and_one_line(fast, capfd, monkeypatch):
    _, client = fast

    def broken(*a, **kw):
        raise ValueError("n should be an integer")
    monkeypatch.setattr(viewer_designs, "bake_design", broken)
    status, _, body = post_design(client, DESIGN)
    assert status == 500 and "ValueError" in error_of(body)
    err = capfd.readouterr().err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1, err
    assert client.request("GET", "/api/config")[0] == 200


# ------------------------------------------------------------------------------ 13: palette

def _palette(client, data: bytes, query: str = "kind=stops&colours=2", ctype: str = "image/png"):
    return client.request("POST", f"/api/palette?{query}", data,
                          {"Content-Type": ctype, "Origin": f"http://{client.host}"})


def _two_colours() -> np.ndarray:
    img = np.zeros((20, 20, 3), np.uint8)
    img[:, 10:] = (200, 60, 20)
    return img


def test_the_palette_image_is_read_by_the_clis_reader(fast):
    _, client = fast
    good = png_bytes(_two_colours())
    assert _palette(client, good)[0] == 200
    status, _, body = _palette(client, patch_png_size(good, 20, 40))        # the header lies about its rows
    assert status == 400 and "truncated" in error_of(body) and "the palette image" in error_of(body)
    status, _, body = _palette(client, patch_png_size(good, 60000, 60000))  # a header bomb, priced
    msg = error_of(body)
    assert status == 413 and "60000x60000" in msg and "GB" in msg and "2048x2048" in msg, msg
    for colours in ("%C2%B2", "%D9%A3"):       # superscript two, Arabic-Indic three: str.isdigit
        status, _, body = _palette(client, good, f"kind=stops&colours={colours}")
        assert status == 400 and "2 to 16" in error_of(body)
    answer = raw(client.port, f"POST /api/palette?colours=\u00b2 HTTP/1.1\r\nHost: {client.host}\r\n"
                              f"Content-Type: image/png\r\nContent-Length: {len(good)}\r\n\r\n".encode() + good)
    assert answer.startswith(b"HTTP/1.1 400") and b"percent-encode" in answer, answer[:200]


def test_an_upload_header_bomb_names_the_viewers_bound(fast):
    """A 60000² PNG header is refused from its header with the viewer's 2048² bound (it said
    8192, the CLI's)."""
    _, client = fast
    bomb = patch_png_size(png_bytes(np.zeros((8, 8), np.uint8)), 60000, 60000)
    status, _, body = client.upload({"noise1": ("a.png", bomb), "colormap": ("c.png", png_bytes(_two_colours()))})
    assert status == 413 and "2048x2048" in error_of(body) and "8192" not in error_of(body)
    jpeg = bytearray(png_bytes(np.zeros((8, 8), np.uint8), "JPEG"))
    sof = jpeg.index(b"\xff\xc0")                  # baseline frame header: precision, height, width
    jpeg[sof + 5:sof + 9] = (60000).to_bytes(2, "big") * 2
    status, _, body = client.upload({"noise1": ("a.jpg", bytes(jpeg)), "colormap": ("c.png", png_bytes(_two_colours()))})
    assert status == 413 and "2048x2048" in error_of(body) and "8192" not in error_of(body), body


# ------------------------------------------------------------------------------ 14: media types

@pytest.mark.parametrize("ctype, status", [
    ("application/jsonx", 415), ("application/json-seq", 415), ("application/json5", 415),
    ("application/json; charset=utf-8", 200), ("Application/JSON", 200)])
def test_the_design_media_type_is_matched_whole(fast, ctype, status):
    _, client = fast
    assert post_design(client, DESIGN, ctype)[0] == status


def test_the_palette_media_type_is_matched_whole(fast):
    _, client = fast
    assert _palette(client, png_bytes(_two_colours()), ctype="image/pngx")[0] == 415


# ------------------------------------------------------------------------------ 4: zips

def test_a_bake_zip_is_one_file_of_the_cache_streamed(fast):
    """The zip is built once into its entry (ZIP_NAME) and sent from it in pieces: serving it
    allocates a small fraction of its size (in memory, it was twice its size per download)."""
    server, client = fast
    info = json.loads(post_design(client, {**DESIGN, "size": 512})[2])
    first = client.request("GET", info["download"])[2]
    path = server.cache.root / info["id"] / viewer_cache.ZIP_NAME
    assert path.read_bytes() == first and len(first) > 1_000_000
    import http.client
    tracemalloc.start()
    try:
        c = http.client.HTTPConnection("127.0.0.1", client.port, timeout=30)
        c.request("GET", info["download"])
        r = c.getresponse()
        got = 0
        while piece := r.read(1 << 16):
            got += len(piece)
        c.close()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert r.status == 200 and got == len(first)
    assert peak < len(first) / 4, f"serving a {len(first):,}-byte zip allocated {peak:,} bytes"


def test_zip_downloads_beyond_the_bound_get_503(fast):
    server, client = fast
    info = json.loads(post_design(client, DESIGN)[2])
    for _ in range(viewer_server.MAX_DOWNLOADS):
        server._downloads.acquire()
    try:
        status, _, body = client.request("GET", info["download"])
    finally:
        for _ in range(viewer_server.MAX_DOWNLOADS):
            server._downloads.release()
    assert status == 503 and "downloads" in error_of(body)
    assert client.request("GET", info["download"])[0] == 200



# ------------------------------------------------------------------------------ 15: SIGTERM

def test_closing_the_server_cancels_the_bake_in_hand_and_deletes_its_temporary(tmp_path, monkeypatch):
    """What ``micropatterns view`` does on SIGTERM (KeyboardInterrupt, then ``server_close``)
    while a design's entry is being written (after its answer from memory): the write stops at
    its next step, and when the close returns the cache holds no ``.design-*.tmp`` (it stayed
    until the next start) and no entry."""
    cache = viewer_cache.Cache(tmp_path / "cache", preset_size=16)
    server = viewer_server.ViewerServer(cache, cache.preset("green"), port=0).start()
    client = Client(server)
    encoding = threading.Event()
    real = cache.progress.update

    def update(n=1):        # a slow encoder: the close comes in the middle of it
        encoding.set()
        time.sleep(0.05)
        real(n)
    monkeypatch.setattr(cache.progress, "update", update)
    answers = []
    t = threading.Thread(target=lambda: answers.append(post_design(client, {**DESIGN, "size": 256})[0]))
    t.start()
    try:
        # The textures are encoded in memory (the page's answer), then the entry is written
        # (viewer/live.py): the close comes while its temporary folder is being filled.
        assert encoding.wait(60)
        deadline = time.monotonic() + 60
        while not list(cache.root.glob(".design-*.tmp")) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert list(cache.root.glob(".design-*.tmp"))
    finally:
        server.close()
    assert not list(cache.root.glob(".*.tmp")) and not list((cache.root / ".uploads").iterdir())
    t.join(30)
    assert not list(cache.root.glob("design-*"))        # cancelled: never moved into place


# ------------------------------------------------------------------------------ 16: a design's price

_KEYS = [["#303030", "#a0a0a0"], ["#7a3b1c", "#e0c0a0"]]


@pytest.mark.parametrize("colormap, field", [
    ({"keys": _KEYS, "resolution": 512}, "colormap.resolution"),          # 18 s in the CLI, 492 s under load
    ({"keys": _KEYS, "resolution": 256, "paint": [[0.5, 0.5, 0.1, "#ffffff"]] * 4096}, "colormap.paint"),
])
def test_a_design_over_the_budget_is_refused_before_it_is_queued(fast, colormap, field):
    server, client = fast
    t0 = time.monotonic()
    status, _, body = post_design(client, {**DESIGN, "colormap": colormap})
    msg = error_of(body)
    assert status == 413 and field in msg and "budget" in msg and "micropatterns bake --design" in msg, msg
    # Parsing 4096 dabs takes a second or two on a loaded 2-core machine; their bake, minutes.
    assert time.monotonic() - t0 < 10.0
    assert server.cache.progress.snapshot()["baking"] is False and not list(server.cache.root.glob(".*.tmp"))


def test_the_budget_takes_every_size_with_the_default_map():
    """The page's own designs (any size, the default keys) are never refused."""
    from micropatterns.design.cost import design_cost
    from micropatterns.design.spec import SIZES, parse_design

    budget = viewer_designs.BUDGET
    for size in SIZES:
        doc = {**DESIGN, "size": size, "colormap": {"keys": _KEYS}}
        c = design_cost(parse_design(json.dumps(doc)))
        assert c.seconds <= budget.seconds and c.bytes <= budget.bytes, (size, c)


def test_a_design_the_builder_refuses_is_answered(fast):
    """``"size": 64.0``: the connection was dropped. Now an answer, whatever the reader
    decides (relcli's reader takes 64.0 as 64: a bake, 200): never a dropped connection."""
    _, client = fast
    status, _, body = post_design(client, {**DESIGN, "size": 64.0})
    assert status == 200 or (status in (400, 500) and error_of(body)), body
