"""The local server of ``micropatterns view``: bakes patterns and serves the WebGL2 viewer.

The page (``viewer/``: ``index.html``, ``viewer.js``, ``viewer.css``) renders a bake — the
``.bin`` files and ``manifest.json`` of :func:`micropatterns.bake.write_bake` — with the
package's own GLSL (``shaders/plane.frag`` and friends assembled for GLSL ES 3.00 by
:func:`micropatterns.gpu.shader_source`). Python does every precomputation (moment
pyramids, colour table, the table's uniforms); the page only uploads textures, sets
uniforms and handles interaction.

Routes (all JSON unless noted):

* ``GET /``, ``GET /viewer.js`` ... — the viewer's static files (only those).
* ``GET /api/config`` — presets, camera presets (:data:`micropatterns.scene.CAMERAS`),
  modes, colour filters, shading modes and their lighting (:class:`micropatterns.shading.
  Lighting`), sky colour, defaults and the initial pattern.
* ``POST /api/preset`` ``{"name": NAME}`` — bake a preset (cached); returns its pattern.
* ``POST /api/upload`` (multipart/form-data: ``noise1``, optional ``noise2``,
  ``colormap``) — validate and bake uploaded PNG/JPEG files; returns the pattern.
* ``GET /cache/ID/bake/FILE``, ``GET /cache/ID/inputs/FILE`` — a bake's files and the
  pictures of its inputs.

Safety (it is a local tool that any web page in another tab could call): it binds to
127.0.0.1 only; a request whose ``Host`` is not ``127.0.0.1:PORT`` / ``localhost:PORT``, or
whose ``Origin`` (when sent) is not this server, is refused (DNS rebinding, cross-site
requests); uploads are capped at :data:`MAX_UPLOAD` bytes and must be decodable PNG or
JPEG; only the static files and the cache are served (``..``, absolute and encoded
traversal are refused); nothing is written outside the cache folder, and every bake goes
into it atomically (:func:`micropatterns.io.atomic_directory`).
"""

from __future__ import annotations

import hashlib
import json
import mimetypes
import os
import re
import shutil
import threading
import uuid
from email.parser import BytesParser
from email.policy import HTTP as _HTTP_POLICY
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from types import SimpleNamespace
from urllib.parse import unquote, urlsplit

import numpy as np

from .errors import MicropatternsError
from .gpu import manifest_defines

VIEWER_DIR = Path(__file__).with_name("viewer")
HOST = "127.0.0.1"
#: Largest request body accepted (an upload of two noises and a colour map).
MAX_UPLOAD = 32 * 1024 * 1024
#: Upload fields: the noises, in order, then the colour map.
UPLOAD_FIELDS = ("noise1", "noise2", "colormap")
#: Storage of the viewer's bakes: float16 textures are filterable in every WebGL2.
VIEW_DTYPE = "float16"
#: The plane.frag modes the page compiles (unfiltered, naive, ours, reference).
PAGE_MODES = (0, 1, 2, 3)
#: The modes the colour filter changes (ours), as in :meth:`gpu.GPURenderer.render`.
CORRELATED_MODES = (2,)

_ID = re.compile(r"^[a-z0-9][a-z0-9-]{0,95}$")
_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,127}$")
_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
_JPEG_MAGIC = b"\xff\xd8\xff"


class ViewerError(MicropatternsError):
    """A request the server refuses: ``status`` is the HTTP status, the message one line."""

    def __init__(self, message: str, status: int = 400):
        super().__init__(message)
        self.status = int(status)


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/micropatterns/view`` (default ``~/.cache/micropatterns/view``)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "micropatterns" / "view"


# ------------------------------------------------------------------------------ page data

def image_kind(data: bytes) -> str | None:
    """``"png"`` or ``"jpeg"`` from the file signature, else None."""
    if data.startswith(_PNG_MAGIC):
        return "png"
    if data.startswith(_JPEG_MAGIC):
        return "jpeg"
    return None


def plane_defines(manifest: dict, mode: int, correlated: bool = False) -> dict:
    """The defines of ``plane.frag`` for a bake and a mode, as :class:`gpu.GPURenderer`
    builds them for a float moment pyramid (mixture on); ``correlated``: the full-covariance
    colour filter (two noises only), which reads the covariance pyramid."""
    return {
        **manifest_defines(manifest),
        "MP_MODE": int(mode),
        "MP_MIXTURE": 1,
        "MP_COVARIANCE": int(bool(correlated)),
        "MP_CORRELATED": int(bool(correlated)),
        "MP_SCREEN_DERIVATIVES": 0,
    }


def pattern_uniforms(manifest: dict) -> dict:
    """The pattern uniforms of the shader library for a bake (what :class:`gpu.GPUPattern`
    sets for float textures), from its manifest; arrays as lists, ready for JSON.

    They come from :func:`micropatterns.gpu.pattern_uniforms` and
    :func:`micropatterns.gpu.table_uniforms`, the functions GPUPattern uses, fed with the
    manifest's field, tiling and σ ladders.
    """
    from .gpu import pattern_uniforms as gpu_pattern_uniforms
    from .gpu import table_uniforms

    table = manifest["colour_table"]
    tiling = manifest["tiling"]
    u = gpu_pattern_uniforms(manifest["noise"]["mean"], manifest["example_side"], tiling["tile_scale"],
                             tiling["seed"])
    u.update(table_uniforms([SimpleNamespace(**ax) for ax in table["axes"]], tuple(table["atlas_size"])))
    return {name: (np.asarray(v).ravel().tolist() if isinstance(v, np.ndarray) else v) for name, v in u.items()}


def page_shaders(manifest: dict) -> dict:
    """Every GLSL ES 3.00 source the page compiles for a bake: the vertex stage, plane.frag
    per mode, the present pass and the footprint probe; for two noises also ``correlated``
    (plane.frag's ``ours`` with the correlated colour filter, :data:`CORRELATED_MODES`) and
    ``shading`` (shading.frag per mode of :data:`micropatterns.shading.MODES`, the two
    noises as slopes). The page compiles each program when it is first drawn."""
    from .gpu import shader_source
    from .shading import MODES, shading_defines

    base = plane_defines(manifest, 2)
    two = int(manifest["channels"]) == 2
    return {
        "vertex": shader_source("quad.vert", "es300", base),
        "plane": {str(m): shader_source("plane.frag", "es300", plane_defines(manifest, m)) for m in PAGE_MODES},
        "correlated": {str(m): shader_source("plane.frag", "es300", plane_defines(manifest, m, correlated=True))
                       for m in (CORRELATED_MODES if two else ())},
        "shading": {m: shader_source("shading.frag", "es300", shading_defines(manifest_defines(manifest), m))
                    for m in (MODES if two else ())},
        "present": shader_source("view_present.frag", "es300"),
        "footprint": shader_source("view_footprint.frag", "es300"),
    }


def config(initial: dict | None = None, lighting=None) -> dict:
    """What the page needs before any pattern: presets, cameras, modes, colour filters,
    shading modes and the ``mp_shading_*`` uniforms of ``lighting`` (a
    :class:`micropatterns.shading.Lighting`; default ``Lighting()``), sky, defaults."""
    from .correlated import FILTERS
    from .gpu import REFERENCE_PASS
    from .noise import seed_mix
    from .presets import PRESETS
    from .render import GPU_DEFAULT, MODE_NAMES, SKY
    from .scene import CAMERAS, PerspectiveView
    from .shading import MODES as SHADING_MODES
    from .shading import Lighting

    return {
        "presets": [{"name": p.name, "description": p.description} for p in PRESETS.values()],
        "cameras": {name: {"eye": [float(x) for x in c.eye], "pitch": float(c.pitch), "yaw": float(c.yaw),
                           "fov_y": float(c.fov_y)} for name, c in CAMERAS.items()},
        "modes": {name: i for i, name in enumerate(MODE_NAMES)},
        "colour_filters": list(FILTERS),
        # Shading (two noises as slopes): its modes and the fixed light of shading.Lighting.
        "shading_modes": list(SHADING_MODES),
        "lighting": {name: (list(v) if isinstance(v, tuple) else v)
                     for name, v in (lighting or Lighting()).uniforms().items()},
        "sky": [float(x) for x in SKY],
        "far": float(PerspectiveView.far),
        "defaults": {"probes": int(GPU_DEFAULT["probes"]), "max_aniso": int(GPU_DEFAULT["max_aniso"]),
                     "camera": "oblique", "mode": "filtered", "scale": 1.0, "spp": 64,
                     "colour_filter": "diagonal", "shading": "colour", "shading_left": "lean",
                     "shading_right": "mean"},
        "ref_seed_mix": seed_mix(0),
        "reference_pass": int(REFERENCE_PASS),
        "max_upload": MAX_UPLOAD,
        "upload_fields": list(UPLOAD_FIELDS),
        "initial": initial,
    }


# ------------------------------------------------------------------------------ the cache

def _png(img: np.ndarray) -> bytes:
    """PNG bytes of a ``(H, W, 3)`` uint8 picture."""
    import io

    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(img)).save(buf, format="PNG")
    return buf.getvalue()


def _pictures(items) -> list[tuple[str, str, str, bytes]]:
    """``(role, label, uint8 picture)`` -> ``(role, label, file name, PNG bytes)``."""
    return [(role, text, f"{role}.png", _png(img)) for role, text, img in items]


def _preset_inputs(examples, cmap) -> list[tuple[str, str, np.ndarray]]:
    """(role, label, uint8 picture) of each generated noise and the colour map."""
    from .report import colormap_image, to_display

    out = [(f"noise{i + 1}", f"noise {i + 1}", to_display(np.asarray(e), "grey")) for i, e in enumerate(examples)]
    out.append(("colormap", f"colour map ({cmap.name})", colormap_image(cmap)))
    return out


def _bake_inputs(manifest: dict, blobs: dict) -> list[tuple[str, str, np.ndarray]]:
    """Pictures of a bake's inputs from its data: the centred level-0 means (the noises,
    ±3σ) and the unblurred copy of the colour table."""
    from .report import to_display

    k = int(manifest["channels"])
    std = manifest["noise"]["std"]
    e0 = blobs["moments_l0"]
    out = [(f"noise{c + 1}", f"noise {c + 1}", to_display(e0[..., c], "mean", sigma=float(std[c])))
           for c in range(k)]
    axes = manifest["colour_table"]["axes"]
    ax, ay = axes[0], axes[-1]
    atlas = blobs["colour_table"]
    if k == 1:
        copy0 = atlas[:1, ax["offsets"][0]: ax["offsets"][0] + ax["sizes"][0], :3]
    else:
        copy0 = atlas[ay["offsets"][0]: ay["offsets"][0] + ay["sizes"][0],
                      ax["offsets"][0]: ax["offsets"][0] + ax["sizes"][0], :3]
    out.append(("colormap", "colour table (unblurred copy)", to_display(copy0[::-1], "rgb")))
    return out


class Cache:
    """The server's folder: one directory per baked pattern, ``ID/bake`` (the bake),
    ``ID/inputs`` (pictures of the inputs) and ``ID/entry.json``; uploads are staged in
    ``.uploads`` and removed once baked. Nothing is written anywhere else.

    Parameters
    ----------
    root : path
        The cache folder (created).
    preset_size, seed, gaussianize, form :
        How presets and uploads are turned into patterns (the options of ``evaluate``).
    """

    def __init__(self, root, *, preset_size: int = 512, seed: int = 0, gaussianize: bool = True,
                 form: str = "centred"):
        self.root = Path(os.fspath(root)).resolve()
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            (self.root / ".uploads").mkdir(exist_ok=True)
        except OSError as e:
            raise MicropatternsError(
                f"cannot create the viewer cache {self.root}: {e.strerror or type(e).__name__}; "
                "pass --cache DIR") from None
        self.settings = {"preset_size": int(preset_size), "seed": int(seed), "gaussianize": bool(gaussianize),
                         "form": str(form)}
        self._lock = threading.Lock()
        self._external: dict[str, Path] = {}   # id -> a user's bake directory (read only)

    # ---------------------------------------------------------------- paths
    def bake_dir(self, pid: str) -> Path:
        return self._external.get(pid) or self.root / pid / "bake"

    def entry(self, pid: str) -> dict:
        """The pattern description the page loads (see :func:`page_pattern`)."""
        path = self.root / pid / "entry.json"
        try:
            return json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            raise ViewerError(f"pattern {pid} is not in the cache", HTTPStatus.NOT_FOUND) from None

    def _key(self, kind: str, parts) -> str:
        h = hashlib.sha256(json.dumps([kind, self.settings], sort_keys=True).encode())
        for p in parts:
            h.update(hashlib.sha256(p if isinstance(p, bytes) else str(p).encode()).digest())
        return f"{kind}-{h.hexdigest()[:20]}"

    # ---------------------------------------------------------------- baking
    def store(self, pid: str, label: str, pattern, pictures, source: dict) -> dict:
        """Write ``ID/`` atomically: the bake of ``pattern`` (None: the bake is elsewhere),
        the input ``pictures`` ``(role, label, file name, bytes)`` and the entry."""
        from .bake import write_bake
        from .io import atomic_directory

        with atomic_directory(self.root / pid) as tmp:
            if pattern is not None:
                write_bake(pattern, tmp / "bake", dtype=VIEW_DTYPE, inputs=source)
            (tmp / "inputs").mkdir()
            for _, _, name, data in pictures:
                (tmp / "inputs" / name).write_bytes(data)
            entry = {"id": pid, "label": label, "source": source,
                     "inputs": [{"role": r, "label": t, "file": n} for r, t, n, _ in pictures]}
            (tmp / "entry.json").write_text(json.dumps(entry, sort_keys=True), encoding="utf-8")
        return entry

    def preset(self, name: str) -> dict:
        """Bake preset ``name`` (once; later calls reuse the cache); returns its entry."""
        from .presets import PRESETS, preset_inputs, preset_pattern

        if not isinstance(name, str) or name not in PRESETS:
            raise ViewerError(f"unknown preset {name!r}: choose one of {', '.join(PRESETS)}")
        s = self.settings
        pid = self._key("preset", [name])
        with self._lock:
            if not (self.root / pid / "entry.json").is_file():
                examples, cmap = preset_inputs(name, s["preset_size"], s["seed"])
                pattern = preset_pattern(name, examples, cmap, s["seed"], gaussianize_examples=s["gaussianize"],
                                         form=s["form"])
                self.store(pid, f"{name} (preset, {s['preset_size']}²)", pattern,
                            _pictures(_preset_inputs(examples, cmap)), {"preset": name, **s})
            return self.entry(pid)

    def pattern_files(self, pid: str, examples, colormap, label: str, source: dict) -> dict:
        """Bake the pattern of image files ``examples`` + ``colormap`` under ``pid``."""
        from .colormap import Colormap
        from .field import NoiseField
        from .pattern import Pattern

        s = self.settings
        field = NoiseField.from_images([str(p) for p in examples], seed=s["seed"],
                                       gaussianize_examples=s["gaussianize"], form=s["form"])
        cmap = Colormap.load(str(colormap))
        pattern = Pattern(field, cmap)
        # The pictures are the files as given: the browser decodes PNG and JPEG itself.
        pictures = []
        for role, text, p in [*[(f"noise{i + 1}", f"noise {i + 1}", p) for i, p in enumerate(examples)],
                              ("colormap", "colour map", colormap)]:
            data = Path(p).read_bytes()
            pictures.append((role, f"{text} ({Path(p).name})", f"{role}.{image_kind(data) or 'png'}", data))
        return self.store(pid, label, pattern, pictures, source)

    def upload(self, files: dict) -> dict:
        """Validate and bake an upload: ``files`` maps a field of :data:`UPLOAD_FIELDS` to
        ``(file name, bytes)``. Returns the entry; bad files raise :class:`ViewerError`
        (one line naming the file)."""
        unknown = [f for f in files if f not in UPLOAD_FIELDS]
        if unknown:
            raise ViewerError(f"unknown upload field {unknown[0]!r}: send {', '.join(UPLOAD_FIELDS)}")
        if "noise1" not in files or "colormap" not in files:
            raise ViewerError("an upload needs noise1 and colormap (and optionally noise2)")
        roles = [r for r in UPLOAD_FIELDS if r in files]
        for role in roles:
            fname, data = files[role]
            if not data:
                raise ViewerError(f"{fname} ({role}) is empty: pick a PNG or JPEG image")
            if image_kind(data) is None:
                raise ViewerError(f"{fname} ({role}) is not a PNG or JPEG image: convert it to PNG")
        pid = self._key("upload", [r.encode() + b"\0" + files[r][1] for r in roles])
        names = {r: _safe_name(files[r][0], r) for r in roles}
        label = " + ".join(names[r] for r in roles)
        with self._lock:
            if (self.root / pid / "entry.json").is_file():
                return self.entry(pid)
            stage = self.root / ".uploads" / uuid.uuid4().hex
            stage.mkdir(parents=True)
            try:
                paths = {}
                for r in roles:
                    # The suffix the loaders go by is the content's, whatever the name says.
                    ext = {"png": ".png", "jpeg": ".jpg"}[image_kind(files[r][1])]
                    paths[r] = stage / r / (Path(names[r]).stem + ext)
                    paths[r].parent.mkdir()
                    paths[r].write_bytes(files[r][1])
                noises = [paths[r] for r in ("noise1", "noise2") if r in paths]
                try:
                    return self.pattern_files(pid, noises, paths["colormap"], label,
                                              {"upload": [names[r] for r in roles], **self.settings})
                except MicropatternsError as e:
                    # Name the user's file, not the staging path.
                    msg = str(e)
                    for r in roles:
                        msg = msg.replace(str(paths[r]), names[r])
                    raise ViewerError(" ".join(msg.split())) from None
            finally:
                shutil.rmtree(stage, ignore_errors=True)

    def add_bake(self, path) -> dict:
        """Serve a bake directory written by ``micropatterns bake`` (read, never written);
        its input pictures are drawn from its data into the cache."""
        from .bake import MANIFEST, load_bake

        src = Path(os.fspath(path)).resolve()
        manifest, blobs = load_bake(src, check_ktx2=False)
        digest = hashlib.sha256((src / MANIFEST).read_bytes()).hexdigest()[:20]
        pid = f"bake-{digest}"
        with self._lock:
            entry = self.store(pid, f"bake {src.name}", None, _pictures(_bake_inputs(manifest, blobs)),
                                {"bake": str(src)})
            self._external[pid] = src
        return entry

    # ---------------------------------------------------------------- reading
    def manifest(self, pid: str) -> dict:
        from .bake import MANIFEST

        try:
            return json.loads((self.bake_dir(pid) / MANIFEST).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            raise ViewerError(f"the bake of pattern {pid} cannot be read", HTTPStatus.NOT_FOUND) from None

    def file(self, pid: str, sub: str, name: str) -> Path:
        """The path of a servable file, or :class:`ViewerError` (404): bake files named in
        the manifest, input pictures named in the entry."""
        if not _ID.match(pid) or not _NAME.match(name) or sub not in ("bake", "inputs"):
            raise ViewerError("not found", HTTPStatus.NOT_FOUND)
        if sub == "bake":
            from .bake import MANIFEST

            root = self.bake_dir(pid)
            allowed = {MANIFEST} | {f["bin"] for f in self.manifest(pid).get("files", {}).values()}
        else:
            root = self.root / pid / "inputs"
            allowed = {p["file"] for p in self.entry(pid)["inputs"]}
        path = (root / name).resolve()
        if name not in allowed or path.parent != root.resolve() or not path.is_file():
            raise ViewerError("not found", HTTPStatus.NOT_FOUND)
        return path


def _safe_name(name: str, role: str) -> str:
    """A plain file name for an uploaded file (for messages and the staging folder)."""
    base = re.sub(r"[^A-Za-z0-9_.-]", "_", os.path.basename(str(name or "").replace("\\", "/")))[:100]
    base = base.lstrip(".") or role
    return base if _NAME.match(base) else role


def page_pattern(cache: Cache, entry: dict) -> dict:
    """The JSON the page loads for a cached pattern: where its bake and pictures are, the
    pattern uniforms and the assembled shaders."""
    pid = entry["id"]
    manifest = cache.manifest(pid)
    est = manifest.get("estimator", {})
    return {
        "id": pid,
        "label": entry["label"],
        "channels": int(manifest["channels"]),
        "side": int(manifest["example_side"]),
        "base": f"/cache/{pid}/bake/",
        "manifest": f"/cache/{pid}/bake/manifest.json",
        "inputs": [{"role": p["role"], "label": p["label"], "url": f"/cache/{pid}/inputs/{p['file']}"}
                   for p in entry["inputs"]],
        "uniforms": pattern_uniforms(manifest),
        "shaders": page_shaders(manifest),
        "estimator": {"probes": int(est.get("probes", 0)), "max_aniso": int(est.get("max_aniso", 16))},
    }


# ------------------------------------------------------------------------------ HTTP

def parse_multipart(content_type: str, body: bytes) -> dict:
    """``{field: (file name, bytes)}`` of a multipart/form-data body (file parts only)."""
    if not content_type.lower().startswith("multipart/form-data") or "boundary=" not in content_type:
        raise ViewerError("an upload must be multipart/form-data", HTTPStatus.UNSUPPORTED_MEDIA_TYPE)
    msg = BytesParser(policy=_HTTP_POLICY).parsebytes(
        b"Content-Type: " + content_type.encode("latin-1") + b"\r\nMIME-Version: 1.0\r\n\r\n" + body)
    if not msg.is_multipart():
        raise ViewerError("the upload is not a readable multipart/form-data body")
    out = {}
    for part in msg.iter_parts():
        field = part.get_param("name", header="content-disposition")
        if not field:
            continue
        if field in out:
            raise ViewerError(f"upload field {field!r} is given twice")
        data = part.get_payload(decode=True) or b""
        out[field] = (part.get_filename() or field, data)
    return out


class _Handler(BaseHTTPRequestHandler):
    server_version = "micropatterns-view"
    protocol_version = "HTTP/1.1"

    # ---------------------------------------------------------------- plumbing
    def log_message(self, format, *args):  # noqa: A002 - the stdlib's name
        if self.server.verbose:
            super().log_message(format, *args)

    def _send(self, status: int, body: bytes, ctype: str, *, cache: bool = False):
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header("Cross-Origin-Resource-Policy", "same-origin")
        self.send_header("Cache-Control", "max-age=3600" if cache else "no-store")
        if ctype.startswith("text/html"):
            self.send_header("Content-Security-Policy",
                             "default-src 'self'; img-src 'self' blob: data:; frame-ancestors 'none'")
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def _json(self, status: int, obj):
        self._send(status, json.dumps(obj, allow_nan=False).encode("utf-8"), "application/json")

    def _error(self, e: ViewerError):
        # The body of a refused request may be unread: never reuse the connection after it.
        self.close_connection = True
        self._json(e.status, {"error": " ".join(str(e).split())})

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
                path = VIEWER_DIR / segs[0]
                ctype = mimetypes.guess_type(path.name)[0] or "application/octet-stream"
                if ctype.startswith("text/") or ctype.endswith("javascript"):
                    ctype += "; charset=utf-8"
                return self._send(200, path.read_bytes(), ctype)
            if segs == ["api", "config"]:
                return self._json(200, self.server.config())
            if len(segs) == 4 and segs[0] == "cache":
                path = self.server.cache.file(segs[1], segs[2], segs[3])
                ctype = {".json": "application/json", ".png": "image/png", ".jpeg": "image/jpeg",
                         ".jpg": "image/jpeg"}.get(path.suffix, "application/octet-stream")
                return self._send(200, path.read_bytes(), ctype, cache=True)
            raise ViewerError("not found", HTTPStatus.NOT_FOUND)
        except ViewerError as e:
            self._error(e)

    do_HEAD = do_GET

    def _body(self, limit: int) -> bytes:
        try:
            n = int(self.headers.get("Content-Length", ""))
        except ValueError:
            raise ViewerError("a POST needs a Content-Length", HTTPStatus.LENGTH_REQUIRED) from None
        if n < 0:
            raise ViewerError("bad Content-Length")
        if n > limit:
            raise ViewerError(f"the upload is {n:,} bytes: at most {limit // (1024 * 1024)} MB is accepted",
                              HTTPStatus.REQUEST_ENTITY_TOO_LARGE)
        return self.rfile.read(n)

    def do_POST(self):
        try:
            self._check_origin()
            segs = self._path()
            if segs == ["api", "preset"]:
                body = self._body(4096)
                try:
                    name = json.loads(body or b"{}").get("name")
                except (ValueError, AttributeError):
                    raise ViewerError('send {"name": PRESET} as JSON') from None
                entry = self.server.cache.preset(name)
            elif segs == ["api", "upload"]:
                body = self._body(MAX_UPLOAD)
                files = parse_multipart(self.headers.get("Content-Type", ""), body)
                entry = self.server.cache.upload(files)
            else:
                raise ViewerError("not found", HTTPStatus.NOT_FOUND)
            self._json(200, page_pattern(self.server.cache, entry))
        except ViewerError as e:
            self._error(e)
        except MicropatternsError as e:
            self._error(ViewerError(str(e)))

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
    lighting : micropatterns.shading.Lighting, optional
        The light, material and slope scale of the shading modes (default ``Lighting()``).

    Use ``serve_forever()`` (blocking) or :meth:`start` (a daemon thread) and
    :meth:`close`.
    """

    daemon_threads = True
    allow_reuse_address = True

    def __init__(self, cache: Cache, initial: dict, *, port: int = 0, verbose: bool = False,
                 defaults: dict | None = None, lighting=None):
        if not 0 <= int(port) <= 65535:
            raise MicropatternsError(f"port {port} is out of range: use 0 (any free port) to 65535")
        self.cache = cache
        self.initial = initial
        self.verbose = verbose
        self.defaults = dict(defaults or {})
        self.lighting = lighting
        self.static = {p.name for p in VIEWER_DIR.iterdir() if p.is_file() and not p.name.startswith(".")}
        self._thread = None
        try:
            super().__init__((HOST, int(port)), _Handler)
        except OSError as e:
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
        if self._thread is not None:
            self.shutdown()
            self._thread.join(timeout=10)
            self._thread = None
        self.server_close()
