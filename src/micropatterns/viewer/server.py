"""The local server of ``micropatterns view``: bakes patterns and serves the WebGL2 viewer.

The page (``viewer/``: ``index.html``, ``viewer.js``, ``viewer.css``) renders a bake — the
``.bin`` files and ``manifest.json`` of :func:`micropatterns.export.bake.write_bake` — with the
package's own GLSL (``shaders/plane.frag`` and friends assembled for GLSL ES 3.00 by
:func:`micropatterns.gl.glsl.shader_source`). Python does every precomputation (moment
pyramids, colour table, the table's uniforms); the page only uploads textures, sets
uniforms and handles interaction.

Routes (all JSON unless noted):

* ``GET /``, ``GET /viewer.js`` ... — the viewer's static files (only those), and
  ``/micropatterns-bin.js``, the bakes' ``.bin`` decoder (:data:`micropatterns.export.web.BIN_JS`),
  and the GPU build's modules (``/gpu-table.js`` ...: :func:`micropatterns.export.web.gpu_build_readers`).
* ``GET /api/progress`` — the bake in hand: ``{"baking", "stage", "done", "total", "seconds"}``.
* ``GET /api/config`` — presets, camera presets (:data:`micropatterns.scene.CAMERAS`),
  modes, colour filters, shading modes and their lighting (:class:`micropatterns.shading.
  Lighting`), sky colour, defaults and the initial pattern.
* ``POST /api/preset`` ``{"name": NAME}`` — bake a preset (cached); returns its pattern.
* ``POST /api/upload`` (multipart/form-data: ``noise1``, optional ``noise2``,
  ``colormap``) — validate and bake uploaded PNG/JPEG files; returns the pattern.
* ``POST /api/design`` (a design document, ``application/json``, at most
  :data:`micropatterns.design.spec.MAX_DESIGN_BYTES`) — validate and bake a design
  (:mod:`micropatterns.viewer.designs`); returns the pattern, with its design and command line
  (with ``X-Page-Texels``, and its texels while it is live: :mod:`micropatterns.viewer.bundle`).
* ``POST /api/palette?kind=stops|keys&colours=N`` (the body: a PNG or JPEG image) — k-means
  of its colours into stops or keys; bakes and writes nothing.
* ``GET /api/thumbnail/NAME`` — a preset's gallery thumbnail (PNG, made in memory).
* ``GET /cache/ID/download/bake.zip`` — a cached bake as a zip (built once into its cache
  entry and streamed from it, :func:`micropatterns.viewer.designs.bake_zip`; the same bytes per
  file as ``micropatterns bake --design`` of the pattern's design).
* ``GET /cache/ID/bake/FILE``, ``GET /cache/ID/inputs/FILE`` — a bake's files, its inputs' pictures.
* ``GET /cache/ID/texels[?table=0]`` — the bake files the page uploads one after the other
  (:func:`micropatterns.viewer.page.texel_names`), without the colour table with ``table=0``.

Safety (it is a local tool that any web page in another tab could call): it binds to
127.0.0.1 only; a request whose ``Host`` is not ``127.0.0.1:PORT`` / ``localhost:PORT``, or
whose ``Origin`` (when sent) is not this server, is refused (DNS rebinding, cross-site
requests); uploads are capped at :data:`MAX_UPLOAD` bytes and must be decodable PNG or
JPEG of at most ``inputs.MAX_UPLOAD_PIXELS``; connections waiting for their headers
(:mod:`micropatterns.viewer.gate`: one thread holds them, with a deadline and a byte cap; a
body of at most 256 KB is read there too, and a request line that is not HTTP/1.x is
answered there at once), requests served at once (:data:`MAX_CONNECTIONS`), zip downloads
(:data:`micropatterns.viewer.send.MAX_DOWNLOADS`), their silence (:data:`SOCKET_TIMEOUT`), a
body's time (:data:`BODY_TIMEOUT`, at every read), a design's price
(:data:`micropatterns.viewer.designs.BUDGET`), multipart parts (:data:`MAX_PARTS`) and nesting are bounded, and the framing is parsed strictly (see
:meth:`_Handler.parse_request`); only the static files and the cache are served (``..``, absolute and encoded
traversal are refused); nothing is written outside the cache folder, and every bake goes
into it atomically (:func:`micropatterns.io.atomic.atomic_directory`).
"""

from __future__ import annotations

import contextlib
import json
import mimetypes
import os
import re
import shutil
import sys
import threading
import time
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import parse_qs, unquote, urlsplit

from ..design.spec import MAX_DESIGN_BYTES
from ..errors import MicropatternsError
from ..export.web import BIN_JS, bin_js_path, gpu_build_readers
from . import designs, gate
from .bundle import send_pattern
from .cache import ENTRY_ID, MAX_UPLOAD, Cache, ViewerError
from .multipart import Body, boundary_of, receive
from .page import config, page_pattern, texel_parts
from .send import MAX_DOWNLOADS, send_file, send_files

VIEWER_DIR = Path(__file__).with_name("static")
HOST = "127.0.0.1"
#: Seconds a connection may stay silent (each socket read or write), and a request body may
#: take in all, before the server drops it.
SOCKET_TIMEOUT = 10.0
BODY_TIMEOUT = 60.0
#: Requests served at once, each on a worker thread once its header block is in (until then a
#: connection waits in :class:`micropatterns.viewer.gate.Gate`, without a thread); more are
#: answered 503 and closed.
MAX_CONNECTIONS = 32
#: Upload bodies read at once (each up to MAX_UPLOAD bytes in memory); more are answered 503.
MAX_UPLOADS = 2
#: Parts of an upload's multipart body at most (the form has three), counted before parsing.
MAX_PARTS = 8
#: Headers sent once at most: a second copy is a 400, never "the first one wins".
SINGLE_HEADERS = ("content-length", "host", "content-type", "transfer-encoding", "origin")
_DIGITS = re.compile(r"^[0-9]{1,12}$")


# ------------------------------------------------------------------------------ HTTP

class _Handler(BaseHTTPRequestHandler):
    server_version = "micropatterns-view"
    protocol_version = "HTTP/1.1"
    # StreamRequestHandler puts it on the socket: a half-sent body cannot hold a thread.
    timeout = SOCKET_TIMEOUT

    def setup(self):
        self._conn, self.request = self.request, self.request.sock
        super().setup()
        self.rfile.close()     # the stdlib's reader: the gate has read the head already
        self.rfile = gate.Prefixed(self.connection, self._conn.data)

    def handle(self):
        """One request; a kept-alive connection goes back to the gate (no thread while idle)."""
        self.close_connection = True
        self.handle_one_request()

    def finish(self):
        super().finish()
        self._conn.keep = not self.close_connection
        self._conn.leftover = self.rfile.leftover()

    def parse_request(self) -> bool:
        """The stdlib's parsing, then what a strict HTTP/1.1 server refuses with 400: HTTP/0.9,
        a repeated Host, Content-Length (and the other single headers), Transfer-Encoding (no
        chunked bodies here) and a Content-Length that is not plain digits (``+13``, ``1_3``)."""
        if not super().parse_request():
            return False
        problem = None
        if self.request_version == "HTTP/0.9":
            problem = "HTTP/0.9 requests are not served"
        else:
            for name in SINGLE_HEADERS:
                if len(self.headers.get_all(name) or []) > 1:
                    problem = f"the {name} header is sent twice"
            if problem is None and self.headers.get("Transfer-Encoding") is not None:
                problem = "Transfer-Encoding is not accepted: send the body with a Content-Length"
            length = self.headers.get("Content-Length")
            if problem is None and length is not None and not _DIGITS.match(length):
                problem = f"Content-Length {length!r} is not a number of bytes"
        if problem is not None:
            self.close_connection = True
            self._json(HTTPStatus.BAD_REQUEST, {"error": problem})
            return False
        return True

    # ---------------------------------------------------------------- plumbing
    def log_message(self, format, *args):  # noqa: A002 - the stdlib's name
        if self.server.verbose:
            super().log_message(format, *args)

    answered = False     # whether the status line is out (a fault after it cannot be a 500)
    timing = ""          # a Server-Timing value for the answer (a bake's parts; a handler a request)

    def start_answer(self, status: int, ctype: str, length: int, *, cache: bool = False,
                     attachment: str | None = None):
        """The status line and the headers of every answer (``length`` bytes of body)."""
        self.answered = True
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        if attachment is not None:     # a name of ours ([a-z0-9-] and .zip): no quoting needed
            self.send_header("Content-Disposition", f'attachment; filename="{attachment}"')
        self.send_header("Content-Length", str(length))
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header("Cross-Origin-Resource-Policy", "same-origin")
        self.send_header("Cache-Control", "max-age=3600" if cache else "no-store")
        if self.timing:
            self.send_header("Server-Timing", self.timing)
        if ctype.startswith("text/html"):
            self.send_header("Content-Security-Policy",
                             "default-src 'self'; img-src 'self' blob: data:; frame-ancestors 'none'")
        self.end_headers()

    def _send(self, status: int, body: bytes, ctype: str, *, cache: bool = False, attachment: str | None = None):
        self.start_answer(status, ctype, len(body), cache=cache, attachment=attachment)
        if self.command != "HEAD":
            self.wfile.write(body)

    def _json(self, status: int, obj):
        self._send(status, json.dumps(obj, allow_nan=False).encode("utf-8"), "application/json")

    def _error(self, e: ViewerError):
        # The body of a refused request may be unread: never reuse the connection after it.
        self.close_connection = True
        self._json(e.status, {"error": " ".join(str(e).split())})

    def _internal(self, e: Exception):
        """A fault of ours, or a client gone mid-answer: one line on stderr (never a
        traceback), and a 500 when the answer has not started."""
        if isinstance(e, (ConnectionError, TimeoutError)):
            self.close_connection = True
            return self.server.handle_error(self.connection, self.client_address, e)
        print(f"micropatterns view: internal error on {self.command} {self.path[:100]}: "
              f"{type(e).__name__}: {' '.join(str(e).split())[:300]}", file=sys.stderr)
        if self.answered:
            self.close_connection = True
        else:
            self._error(ViewerError(f"internal error ({type(e).__name__}): please report it",
                                    HTTPStatus.INTERNAL_SERVER_ERROR))

    def _check_origin(self):
        """Host and Origin must name this server (DNS rebinding, other sites' pages)."""
        port = self.server.server_address[1]
        own = {f"127.0.0.1:{port}", f"localhost:{port}"}
        host = self.headers.get("Host")
        if host not in own:
            raise ViewerError(f"refused: Host {host!r} is not this server (127.0.0.1:{port})", HTTPStatus.FORBIDDEN)
        origin = self.headers.get("Origin")
        if origin is not None and origin not in {f"http://{h}" for h in own}:
            raise ViewerError(f"refused: Origin {origin!r} is not this server", HTTPStatus.FORBIDDEN)
        if self.headers.get("Sec-Fetch-Site", "same-origin") not in ("same-origin", "none"):
            raise ViewerError("refused: a cross-site request", HTTPStatus.FORBIDDEN)

    def _path(self) -> list[str]:
        """The request path's segments; refuses absolute URLs, ``..``, backslashes, NUL
        and encoded separators."""
        target = self.path
        if not target.startswith("/") or target.startswith("//"):
            raise ViewerError("refused: absolute request target", HTTPStatus.BAD_REQUEST)
        raw = urlsplit(target).path
        decoded = unquote(raw)
        if decoded != unquote(decoded) or "%2f" in raw.lower() or "%5c" in raw.lower():
            raise ViewerError("refused: encoded path separators", HTTPStatus.BAD_REQUEST)
        segs = decoded.split("/")[1:]
        if any(s in (".", "..") or "\\" in s or "\x00" in s or ":" in s for s in segs) or "//" in decoded:
            raise ViewerError("refused: the path leaves the served folders", HTTPStatus.BAD_REQUEST)
        return segs

    # ---------------------------------------------------------------- methods
    def do_GET(self):
        try:
            self._check_origin()
            segs = self._path()
            if segs == [""]:
                segs = ["index.html"]
            if len(segs) == 1 and segs[0] in self.server.static:
                ctype = mimetypes.guess_type(segs[0])[0] or "application/octet-stream"
                if ctype.startswith("text/") or ctype.endswith("javascript"):
                    ctype += "; charset=utf-8"
                return self._send(200, self.server.static[segs[0]](), ctype)
            if segs == ["api", "config"]:
                return self._json(200, self.server.config())
            if segs == ["api", "progress"]:
                return self._json(200, self.server.cache.progress.snapshot())
            if len(segs) == 3 and segs[:2] == ["api", "thumbnail"]:
                return self._send(200, designs.thumbnail(segs[2], self.server.cache.settings["seed"]), "image/png",
                                  cache=True)
            if segs[:1] == ["cache"] and segs[2:] == ["download", "bake.zip"] and len(segs) == 4:
                if not ENTRY_ID.match(segs[1]):
                    raise ViewerError("not found", HTTPStatus.NOT_FOUND)
                # A download takes its worker for as long as the client reads: a few at once.
                if not self.server._downloads.acquire(blocking=False):
                    raise ViewerError("the viewer is busy with other downloads: try again in a moment",
                                      HTTPStatus.SERVICE_UNAVAILABLE)
                try:
                    name, path = designs.bake_zip(self.server.cache, segs[1])
                    return send_file(self, path, "application/zip", attachment=name)
                finally:
                    self.server._downloads.release()
            if len(segs) == 3 and segs[0] == "cache" and segs[2] == "texels" and ENTRY_ID.match(segs[1]):
                table = parse_qs(urlsplit(self.path).query).get("table") != ["0"]
                return send_files(self, texel_parts(self.server.cache, segs[1], table=table),
                                  "application/octet-stream", cache=True)
            if len(segs) == 4 and segs[0] == "cache":
                path = self.server.cache.file(segs[1], segs[2], segs[3])
                ctype = {".json": "application/json", ".png": "image/png", ".jpeg": "image/jpeg",
                         ".jpg": "image/jpeg"}.get(path.suffix, "application/octet-stream")
                return send_file(self, path, ctype, cache=True)
            raise ViewerError("not found", HTTPStatus.NOT_FOUND)
        except ViewerError as e:
            self._error(e)
        except Exception as e:     # noqa: BLE001 - a request never ends in a traceback
            self._internal(e)

    do_HEAD = do_GET

    def _length(self, limit: int) -> int:
        length = self.headers.get("Content-Length")
        if length is None:
            raise ViewerError("a POST needs a Content-Length", HTTPStatus.LENGTH_REQUIRED)
        n = int(length)    # plain digits: parse_request checked
        if n > limit:
            raise ViewerError(f"the upload is {n:,} bytes: at most {limit // (1024 * 1024)} MB is accepted",
                              HTTPStatus.REQUEST_ENTITY_TOO_LARGE)
        return n

    def _media_type(self) -> str:
        """The Content-Type's media type, without its parameters: matched whole, never by
        prefix (``application/jsonx`` is not JSON)."""
        return self.headers.get("Content-Type", "").split(";", 1)[0].strip().lower()

    def _deadline(self) -> float:
        """The body's deadline, on the reads of ``rfile`` too (each one waits until then at most)."""
        self.rfile.deadline = time.monotonic() + BODY_TIMEOUT
        return self.rfile.deadline

    def _body(self, limit: int) -> bytes:
        body = Body(self.rfile, self._length(limit), self._deadline())
        try:
            return b"".join(iter(body.read, b""))
        except (TimeoutError, OSError):
            raise ViewerError("the request body did not arrive in time", HTTPStatus.REQUEST_TIMEOUT) from None

    def do_POST(self):
        try:
            self._check_origin()
            # A bake may take seconds of both cores: its worker yields the CPU to the threads
            # serving pages and cached patterns (Linux threads have their own nice value; this
            # worker ends with its request, and raising it back would need privileges).
            with contextlib.suppress(AttributeError, OSError):
                os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), 10)
            segs = self._path()
            t0, c0 = time.perf_counter(), time.process_time()
            if segs == ["api", "preset"]:
                body = self._body(4096)
                try:
                    name = json.loads(body or b"{}").get("name")
                except (ValueError, AttributeError, RecursionError):
                    raise ViewerError('send {"name": PRESET} as JSON') from None
                entry = self.server.cache.preset(name)
            elif segs == ["api", "design"]:
                if self._media_type() != "application/json":
                    raise ViewerError("send the design as application/json", HTTPStatus.UNSUPPORTED_MEDIA_TYPE)
                entry = designs.bake_design(self.server.cache, self._body(MAX_DESIGN_BYTES), budget=designs.BUDGET)
            elif segs == ["api", "palette"]:
                # The body is the image itself; counted with the uploads (one more body in memory).
                if not self.server._uploads.acquire(blocking=False):
                    raise ViewerError("the viewer is busy with other uploads: try again in a moment",
                                      HTTPStatus.SERVICE_UNAVAILABLE)
                try:
                    if self._media_type() not in ("image/png", "image/jpeg"):
                        raise ViewerError("send the palette image as image/png or image/jpeg",
                                          HTTPStatus.UNSUPPORTED_MEDIA_TYPE)
                    body = self._body(designs.MAX_PALETTE_BYTES)
                    return self._json(200, designs.palette_import(self.server.cache, body, urlsplit(self.path).query))
                finally:
                    self.server._uploads.release()
            elif segs == ["api", "upload"]:
                # At most MAX_UPLOADS bodies arriving at once (each streamed to files of a
                # staging folder: ten 30 MB uploads held in memory were 3 GB).
                if not self.server._uploads.acquire(blocking=False):
                    raise ViewerError("the viewer is busy with other uploads: try again in a moment",
                                      HTTPStatus.SERVICE_UNAVAILABLE)
                stage = None
                try:
                    n = self._length(MAX_UPLOAD)
                    boundary_of(self.headers.get("Content-Type", ""))    # 415 before a byte is read
                    stage = self.server.cache.new_stage()
                    try:
                        files = receive(self.rfile, self.headers.get("Content-Type", ""), n, stage,
                                        deadline=self._deadline(), max_parts=MAX_PARTS)
                    except (TimeoutError, OSError):
                        raise ViewerError("the request body did not arrive in time",
                                          HTTPStatus.REQUEST_TIMEOUT) from None
                    entry = self.server.cache.upload(files)
                finally:
                    if stage is not None:
                        shutil.rmtree(stage, ignore_errors=True)
                    self.server._uploads.release()
            else:
                raise ViewerError("not found", HTTPStatus.NOT_FOUND)
            t1, c1 = time.perf_counter(), time.process_time()
            info = page_pattern(self.server.cache, entry, self.headers.get("X-Page-Shaders"))
            # The bake's wall and CPU time (the process's; the nice-10 worker waits for a core).
            self.timing = (f"bake;dur={(t1 - t0) * 1e3:.1f}, cpu;dur={(c1 - c0) * 1e3:.1f}, "
                           f"pattern;dur={(time.perf_counter() - t1) * 1e3:.1f}")
            send_pattern(self, self.server.cache, info, self.headers.get("X-Page-Texels"))
        except ViewerError as e:
            self._error(e)
        except MicropatternsError as e:
            self._error(ViewerError(str(e)))
        except Exception as e:     # noqa: BLE001 - a request never ends in a traceback
            self._internal(e)

    def do_PUT(self):
        self._error(ViewerError("method not allowed", HTTPStatus.METHOD_NOT_ALLOWED))

    do_DELETE = do_PATCH = do_OPTIONS = do_PUT


class ViewerServer(ThreadingHTTPServer):
    """The viewer's HTTP server on 127.0.0.1.

    Parameters
    ----------
    cache : Cache
    initial : dict
        The cache entry shown first (:meth:`Cache.preset`, :meth:`Cache.upload`,
        :meth:`Cache.add_bake`).
    port : int
        0 picks a free port (see :attr:`url`).
    verbose : bool
        Log every request on stderr.
    defaults : dict, optional
        Overrides of the page's initial settings (``probes``, ``max_aniso``, ``camera``,
        ``mode``, ``scale``, ``spp``, ``colour_filter``, ``shading`` (``colour`` or
        ``specular``), ``shading_left``/``shading_right``; see :func:`config`).
    lighting : micropatterns.shading.lean.Lighting, optional
        The light, material and slope scale of the shading modes (default ``Lighting()``).

    Use ``serve_forever()`` (blocking) or :meth:`start` (a daemon thread) and
    :meth:`close`.
    """

    daemon_threads = True
    allow_reuse_address = True

    def process_request(self, request, client_address):
        """A new connection waits in the gate until its header block is in."""
        self.gate.admit(request, client_address)

    def _dispatch(self, sock, client_address, data: bytes):
        """A whole request head (on the gate's thread): a worker thread, at most
        :data:`MAX_CONNECTIONS` at once; beyond, a 503 and close."""
        if not self._slots.acquire(blocking=False):
            return gate.drop(sock, b"HTTP/1.1 503 Service Unavailable\r\nContent-Length: 0\r\n"
                                   b"Connection: close\r\n\r\n")
        threading.Thread(target=self._work, args=(sock, client_address, data), daemon=True).start()

    def _work(self, sock, client_address, data: bytes):
        conn = gate.Conn(sock, data)
        try:
            self.finish_request(conn, client_address)
        except Exception:
            conn.keep = False
            self.handle_error(sock, client_address)
        finally:
            self._slots.release()
        if conn.keep and not self._closing:
            self.gate.admit(sock, client_address, conn.leftover)
        else:
            self.shutdown_request(sock)

    def handle_error(self, request, client_address, err: BaseException | None = None):
        """A client that went away (reset, broken pipe, timeout) is one log line with
        ``verbose``; anything else one line always: never a traceback (issue 29)."""
        err = err or sys.exc_info()[1]
        if isinstance(err, (ConnectionError, TimeoutError)):
            if self.verbose:
                print(f"micropatterns view: {client_address[0]} dropped: {type(err).__name__}", file=sys.stderr)
            return
        print(f"micropatterns view: a request from {client_address[0]} failed: {type(err).__name__}: "
              f"{' '.join(str(err).split())[:300]}", file=sys.stderr)

    def __init__(self, cache: Cache, initial: dict, *, port: int = 0, verbose: bool = False,
                 defaults: dict | None = None, lighting=None):
        if not 0 <= int(port) <= 65535:
            raise MicropatternsError(f"port {port} is out of range: use 0 (any free port) to 65535")
        self.cache = cache
        self.initial = initial
        self.verbose = verbose
        self.defaults = dict(defaults or {})
        self.lighting = lighting
        # Each static file by name: a function giving its bytes now (a file, or a generated module).
        self.static = {p.name: p.read_bytes for p in VIEWER_DIR.iterdir() if p.is_file() and not p.name.startswith(".")}
        self.static[BIN_JS] = bin_js_path().read_bytes   # the bakes' .bin decoder, the same file a bake holds
        self.static.update(gpu_build_readers())   # the GPU build's modules: a colour edit's table (live_table.js)
        self._thread = None
        self._slots = threading.BoundedSemaphore(MAX_CONNECTIONS)
        self._uploads = threading.BoundedSemaphore(MAX_UPLOADS)
        self._downloads = threading.BoundedSemaphore(MAX_DOWNLOADS)
        self._closing = False
        # The gate reads designs and presets' names itself (a slow one holds no worker);
        # uploads and palette images are the workers' to stream, two at a time.
        self.gate = gate.Gate(self._dispatch, max_body=MAX_DESIGN_BYTES, body_timeout=BODY_TIMEOUT)
        try:
            super().__init__((HOST, int(port)), _Handler)
        except OSError as e:
            self.gate.close()
            raise MicropatternsError(
                f"cannot listen on {HOST}:{port}: {e.strerror or type(e).__name__}; choose another --port"
            ) from None

    @property
    def url(self) -> str:
        return f"http://{HOST}:{self.server_address[1]}/"

    def config(self) -> dict:
        cfg = config(page_pattern(self.cache, self.initial), self.lighting)
        cfg["defaults"].update(self.defaults)
        return cfg

    def start(self) -> "ViewerServer":
        self._thread = threading.Thread(target=self.serve_forever, name="micropatterns-view", daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        self._closing = True
        if self._thread is not None:
            self.shutdown()
            self._thread.join(timeout=10)
            self._thread = None
        self.server_close()

    def server_close(self) -> None:
        """Stop serving; the cache's bake in hand is cancelled and its temporaries deleted."""
        self._closing = True
        self.gate.close()
        super().server_close()
        self.cache.close()
