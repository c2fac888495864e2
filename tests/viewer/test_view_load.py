"""Load test of ``micropatterns view`` (issue 16), loopback only, bounded in count and time.

The server runs as the user runs it (its own process, so its peak memory is its own). While
200 slow connections trickle their headers, 32 design bodies trickle a byte every half
second, 32 downloads of a 512² design's bake zip are read a few KB at a time (issue 29) and
10 uploads of 2048² 16-bit noise pairs are sent at once, the page and a cached preset are
each served within 2 s, the server's peak resident memory stays under 1 GB, and the cache
folder stays within ``--cache-size``.
"""

from __future__ import annotations

import io
import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
from PIL import Image
from test_view_server import multipart

SLOW = 200
SLOW_BODIES = 32
SLOW_ZIPS = 32
ZIP_DESIGN = {"format": "micropatterns-design", "size": 512, "seed": 3,
              "noise": {"noise1": {"scale": 8}, "noise2": {"scale": 4}},
              "colormap": {"keys": [["#303030", "#a0a0a0"], ["#7a3b1c", "#e0c0a0"]]}}
UPLOADS = 10
SIDE = 2048             # the viewer's pixel cap: the heaviest upload it takes
CACHE_MB = 200          # one 2048² bake is ~132 MB: a second one must evict the first
LATENCY_S = 2.0
MEMORY_BYTES = 1_000_000_000


def _png16(side: int, seed: int) -> bytes:
    a = (np.random.default_rng(seed).random((side, side)) * 65535).astype(np.uint16)
    buf = io.BytesIO()
    Image.fromarray(a).save(buf, format="PNG", compress_level=1)
    return buf.getvalue()


def _cmap() -> bytes:
    a = (np.random.default_rng(9).random((16, 64, 3)) * 255).astype(np.uint8)
    buf = io.BytesIO()
    Image.fromarray(a).save(buf, format="PNG")
    return buf.getvalue()


def _status(sock: socket.socket) -> int:
    """The status code of the answer on ``sock``, read until the server closes (0: none)."""
    data = b""
    while piece := sock.recv(1 << 16):
        data += piece
    return int(data.split(b" ", 2)[1]) if data.startswith(b"HTTP/1.1 ") else 0


def _request(port: int, method: str, path: str, body: bytes = b"", ctype: str = "") -> tuple[int, float]:
    """(status, seconds) of one request on a fresh connection."""
    t0 = time.monotonic()
    head = f"{method} {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n"
    if body or method == "POST":
        head += f"Content-Length: {len(body)}\r\n" + (f"Content-Type: {ctype}\r\n" if ctype else "")
    with socket.create_connection(("127.0.0.1", port), timeout=30) as s:
        s.sendall(head.encode() + b"\r\n" + body)
        status = _status(s)
    return status, time.monotonic() - t0


def _body(port: int, path: str, body: bytes) -> bytes:
    """The answer body of a JSON POST (a cached design: at once)."""
    with socket.create_connection(("127.0.0.1", port), timeout=30) as s:
        s.sendall((f"POST {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n"
                   f"Content-Type: application/json\r\nContent-Length: {len(body)}\r\n\r\n").encode() + body)
        data = b""
        while piece := s.recv(1 << 16):
            data += piece
    return data.split(b"\r\n\r\n", 1)[1]


def _upload(port: int, body: bytes, ctype: str, out: list) -> None:
    """One upload sent in 1 MB pieces (an upload that stays open for a while)."""
    head = (f"POST /api/upload HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n"
            f"Content-Type: {ctype}\r\nContent-Length: {len(body)}\r\n\r\n").encode()
    try:
        with socket.create_connection(("127.0.0.1", port), timeout=120) as s:
            s.sendall(head)
            for i in range(0, len(body), 1 << 20):
                s.sendall(body[i:i + (1 << 20)])
                time.sleep(0.05)
            out.append(_status(s))
    except OSError:
        out.append(-1)       # refused (503) and closed while still sending: also an answer


def _slow_zip(port: int, path: str, out: list) -> None:
    """A download read 4 KB every quarter second through a 4 KB receive buffer (about 16 KB/s):
    the status of its answer, or 0 when it was closed before one."""
    s = socket.socket()
    s.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
    head = b""
    try:
        s.settimeout(30)
        s.connect(("127.0.0.1", port))
        s.sendall(f"GET {path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n".encode())
        t0 = time.monotonic()
        while time.monotonic() - t0 < 40 and (piece := s.recv(4096)):
            head = head or piece
            time.sleep(0.25)
    except OSError:
        pass        # dropped for reading too slowly: the answer had started
    finally:
        s.close()
    out.append(int(head.split(b" ", 2)[1]) if head.startswith(b"HTTP/1.1 ") else 0)


def _peak_rss(pid: int) -> int:
    status = Path(f"/proc/{pid}/status").read_text()
    return int(re.search(r"VmHWM:\s+(\d+) kB", status).group(1)) * 1024


def _folder_bytes(root: Path) -> int:
    return sum(f.stat().st_size for f in root.rglob("*") if f.is_file())


def test_page_and_cached_preset_within_2_s_under_slow_connections_and_uploads(tmp_path):
    cache = tmp_path / "cache"
    proc = subprocess.Popen(
        [sys.executable, "-m", "micropatterns.cli", "view", "--no-browser", "--port", "0", "--preset", "green",
         "--preset-size", "64", "--cache", str(cache), "--cache-size", str(CACHE_MB)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    slow: list[socket.socket] = []
    try:
        line = proc.stdout.readline()
        m = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
        assert m, line
        port = int(m.group(1))
        t_start = time.monotonic()
        cmap = _cmap()
        bodies = [multipart({"noise1": ("a.png", _png16(SIDE, 2 * i)), "noise2": ("b.png", _png16(SIDE, 2 * i + 1)),
                             "colormap": ("c.png", cmap)}) for i in range(2)]

        design = json.dumps(ZIP_DESIGN).encode()
        status, _ = _request(port, "POST", "/api/design", design, "application/json")
        assert status == 200
        zip_path = json.loads(_body(port, "/api/design", design))["download"]

        for _ in range(SLOW):
            s = socket.create_connection(("127.0.0.1", port))
            s.sendall(f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n".encode())
            slow.append(s)
        slow_bodies = []
        for _ in range(SLOW_BODIES):
            s = socket.create_connection(("127.0.0.1", port))
            s.sendall(f"POST /api/design HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\n"
                      f"Content-Length: {len(design)}\r\n\r\n".encode())
            slow_bodies.append(s)
        stop = threading.Event()

        def trickle():      # one more header line, or body byte, per connection every half second
            while not stop.wait(0.5):
                for s, piece in [*((s, b"X-Slow: 1\r\n") for s in slow), *((s, b" ") for s in slow_bodies)]:
                    try:
                        s.send(piece)
                    except OSError:
                        pass
        threads = [threading.Thread(target=trickle, daemon=True)]
        answers: list[int] = []
        zips: list[int] = []
        zip_threads = [threading.Thread(target=_slow_zip, args=(port, zip_path, zips), daemon=True)
                       for _ in range(SLOW_ZIPS)]
        threads += [threading.Thread(target=_upload, args=(port, *reversed(bodies[i % 2]), answers), daemon=True)
                    for i in range(UPLOADS)]
        for t in zip_threads + threads:
            t.start()

        latencies = []
        preset = json.dumps({"name": "green"}).encode()
        deadline = time.monotonic() + 60
        while any(t.is_alive() for t in threads[1:]) and time.monotonic() < deadline:
            page, t_page = _request(port, "GET", "/")
            cached, t_preset = _request(port, "POST", "/api/preset", preset, "application/json")
            assert (page, cached) == (200, 200)
            latencies += [t_page, t_preset]
            assert _folder_bytes(cache) <= (CACHE_MB << 20) + (1 << 20), "cache past its bound"
            time.sleep(0.25)
        stop.set()
        for t in threads[1:] + zip_threads:
            t.join(timeout=60)
        assert len(answers) == UPLOADS and all(a in (200, 503, -1) for a in answers), answers
        assert answers.count(200) >= 1, answers
        # Each download was answered: sent (200), refused past MAX_DOWNLOADS (503), or its
        # entry evicted by the uploads' bakes (404).
        assert len(zips) == SLOW_ZIPS and set(zips) <= {200, 404, 503} and 200 in zips, zips
        peak = _peak_rss(proc.pid)
        size = _folder_bytes(cache)
        print(f"\nload: {len(latencies)} requests, slowest {max(latencies):.2f} s; uploads {answers}; "
              f"zips {sorted(zips)}; server peak RSS {peak / 1e6:.0f} MB; cache {size / 1e6:.0f} MB of "
              f"{CACHE_MB} MB; {time.monotonic() - t_start:.0f} s")
        assert max(latencies) <= LATENCY_S, latencies
        assert peak < MEMORY_BYTES, f"server peak RSS {peak / 1e6:.0f} MB"
        assert size <= CACHE_MB << 20
    finally:
        for s in slow + locals().get("slow_bodies", []):
            s.close()
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.kill(proc.pid, signal.SIGKILL)
