"""The viewer's bake cache: keyed by content, bounded in bytes (least recently used out),
one bake at a time with a short queue, uploads capped in pixels before they are decoded
(:mod:`micropatterns.viewer.inputs`)."""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import re
import shutil
import sys
import threading
import uuid
from http import HTTPStatus
from pathlib import Path

from ..core.colormap import Colormap
from ..core.field import NoiseField
from ..core.pattern import Pattern
from ..errors import MicropatternsError
from ..figures.report import colormap_image, to_display
from ..export.bake import MANIFEST, PreparedBake, write_bake, write_prepared
from ..export.encodings import DEFAULT
from ..export.load import load_bake
from ..io.atomic import PARTIAL, atomic_directory, pid_alive, remove_if_orphaned
from ..presets import PRESETS, preset_inputs, preset_pattern
from .errors import ViewerError
from .inputs import NAME, check_pixels, digest, head, image_kind, safe_name, size_of
from .live import Live, LiveBakes
from .pictures import bake_inputs, picture_files, png_bytes, preset_pictures
from .progress import BakeCancelled, BakeProgress

#: Largest request body accepted (an upload of two noises and a colour map).
MAX_UPLOAD = 32 * 1024 * 1024
#: Default bound of the cache folder (``view --cache-size``), least recently used entries first out.
DEFAULT_CACHE_BYTES = 1 << 30
#: Requests that may wait behind the bake in progress; more are answered 503 (busy).
MAX_WAITING_BAKES = 2
#: Upload fields: the noises, in order, then the colour map.
UPLOAD_FIELDS = ("noise1", "noise2", "colormap")
#: What the viewer's downloads hold (``micropatterns bake --design --covariance always``): the
#: default light bake (.bin files, float16 moments and a float16 table, filterable in every
#: WebGL2), with the covariance pyramid whatever the filter: the page toggles the correlated
#: colour filter, which reads it.
DOWNLOAD_BAKE = DEFAULT.with_(covariance="always")
#: What the cache's bakes hold: the same, uncompressed. The page reads them from this machine,
#: and zlib was 0.23 of the 0.35 CPU seconds of a 512² design's noise edit (level 1: 0.13); a
#: download compresses them (:func:`micropatterns.viewer.designs.bake_zip`).
VIEW_BAKE = DOWNLOAD_BAKE.with_(compress=False)

#: The file of an entry that holds its bake as a zip (:func:`micropatterns.viewer.designs.bake_zip`).
ZIP_NAME = "bake.zip"

#: An entry's id, as the cache names it and as the server accepts it in a URL.
ENTRY_ID = re.compile(r"^[a-z0-9][a-z0-9-]{0,95}$")


def _owner(tmp: Path) -> int | None:
    """The process id an :func:`atomic_directory` temporary records (None: not one)."""
    with contextlib.suppress(OSError, ValueError, TypeError, KeyError):
        return int(json.loads((tmp / PARTIAL).read_text(encoding="utf-8"))["pid"])
    return None


def entry_of(pid: str, label: str, source: dict, pictures) -> dict:
    """An entry's ``entry.json``: its id, label, source and the ``(role, label, file name)``
    of each input picture."""
    return {"id": pid, "label": label, "source": source,
            "inputs": [{"role": r, "label": t, "file": n} for r, t, n in pictures]}


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/micropatterns/view`` (default ``~/.cache/micropatterns/view``)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "micropatterns" / "view"


# ------------------------------------------------------------------------------ the cache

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
    max_bytes : int
        Bound of the folder's entries: after a bake, the least recently used entries go until
        the rest fit (never the one just baked, nor a pinned one: :meth:`pin`).
    """

    def __init__(self, root, *, preset_size: int = 512, seed: int = 0, gaussianize: bool = True,
                 form: str = "centred", max_bytes: int = DEFAULT_CACHE_BYTES):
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
        if isinstance(max_bytes, bool) or not isinstance(max_bytes, int) or max_bytes < 1:
            raise MicropatternsError(f"cache size {max_bytes!r}: give a positive number of bytes")
        self.max_bytes = int(max_bytes)
        self._lock = threading.Lock()          # one bake at a time
        self.zip_lock = threading.Lock()       # one bake zip built at a time
        self._evict_lock = threading.Lock()
        self._count_lock = threading.Lock()    # guards _waiting
        self._waiting = 0
        self._pinned: set[str] = set()
        self.progress = BakeProgress()     # the bake in hand (GET /api/progress)
        self.live = LiveBakes()            # bakes answered from memory while their entry is written
        self._external: dict[str, Path] = {}   # id -> a user's bake directory (read only)
        self._sizes: dict[tuple[str, bool], int] = {}   # (id, zip there) -> bytes (_size)
        self._sweep()

    def _sweep(self, *, own: bool = False) -> None:
        """What a server killed mid-bake left in its folder (it is ours): orphaned temporaries
        of :func:`atomic_directory` and staged uploads of a process that is gone; with
        ``own``, this process's too (:meth:`close`)."""
        me = os.getpid()
        for q in self.root.glob(".*.tmp"):
            if not (own and _owner(q) == me):
                remove_if_orphaned(q)
            elif q.is_dir() and not q.is_symlink():
                shutil.rmtree(q, ignore_errors=True)
        for q in (self.root / ".uploads").iterdir():
            owner = q.name.split("-", 1)[0]
            if q.is_dir() and not q.is_symlink() and owner.isdigit() and (
                    not pid_alive(int(owner)) or (own and int(owner) == me)):
                shutil.rmtree(q, ignore_errors=True)

    def close(self, timeout: float = 5.0) -> None:
        """The server stops: the bake in hand is cancelled at its next step (it unwinds and
        its atomic writer deletes its temporary), waited for up to ``timeout`` seconds, and
        what this process still has in the folder (temporaries, staged uploads) is deleted."""
        self.progress.cancel()
        self.live.hurry()
        got = self._lock.acquire(timeout=timeout)
        try:
            self._sweep(own=True)
        finally:
            if got:
                self._lock.release()

    # ---------------------------------------------------------------- bounds
    def pin(self, pid: str) -> None:
        """Never evict ``pid`` (the page's initial pattern)."""
        self._pinned.add(pid)

    def _cached(self, pid: str) -> dict | None:
        """The entry of ``pid`` if it is baked, marked as just used (LRU); else None."""
        path = self.root / pid / "entry.json"
        if not path.is_file():
            return None
        with contextlib.suppress(OSError):
            os.utime(path)
        return self.entry(pid)

    @contextlib.contextmanager
    def _baking(self, what: str = "the pattern"):
        """The bake lock, with at most :data:`MAX_WAITING_BAKES` requests waiting for it;
        ``what`` names the bake in the progress (the terminal's stage line)."""
        with self._count_lock:
            if self._waiting >= MAX_WAITING_BAKES:
                raise ViewerError("the viewer is busy baking other patterns: try again in a moment",
                                  HTTPStatus.SERVICE_UNAVAILABLE)
            self._waiting += 1
        self.live.hurry()      # a live bake's writer holds the lock: it need not wait for its page
        try:
            self._lock.acquire()
        finally:
            with self._count_lock:
                self._waiting -= 1
        try:
            self.progress.start(what=what)
            yield
        finally:
            self.progress.finish()
            self._lock.release()

    def _once(self, pid: str, what: str, bake) -> dict:
        """The entry of ``pid``, calling ``bake()`` under the bake lock to write it first if
        it is not in the cache (another request may have written it while this one waited)."""
        # Cached: served without the bake lock (another request may be baking for minutes).
        cached = self._cached(pid)
        if cached is not None:
            return cached
        with self._baking(what):
            if not (self.root / pid / "entry.json").is_file():
                bake()
            return self.entry(pid)

    def bake_live(self, pid: str, prepare) -> dict:
        """The entry of ``pid``, baked if it is not in the cache: under the bake lock,
        ``prepare()`` returns ``(Live, write)``; the entry is answered from memory
        (:mod:`micropatterns.viewer.live`) while a thread calls ``write()``, which stores
        it, and releases the lock after."""
        with contextlib.ExitStack() as stack:
            stack.enter_context(self._baking())
            if (self.root / pid / "entry.json").is_file():
                return self.entry(pid)
            live, write = prepare()
            self.live.add(pid, live)
            held = stack.pop_all()      # the writer's now: released once the entry is written
        threading.Thread(target=self._write_live, args=(pid, live, write, held), daemon=True).start()
        return live.entry

    def _write_live(self, pid: str, live: Live, write, held: contextlib.ExitStack) -> None:
        # Not written (the server stops, the disk is full): the next request bakes it again.
        with held:
            try:
                self.live.write(pid, live, write)
            except BakeCancelled:
                pass
            except Exception as e:     # noqa: BLE001 - a thread of the server never ends in a traceback
                print(f"micropatterns view: pattern {pid} was not written to the cache: {e}", file=sys.stderr)

    def _evict(self, keep: str, incoming: int = 0) -> None:
        """Delete least recently used entries until the folder's entries, and ``incoming``
        bytes about to be written, fit ``max_bytes`` (one eviction at a time: a bake's and a
        zip's; an entry deleted under the count is skipped)."""
        with self._evict_lock:
            entries = []
            for d in self.root.iterdir():
                try:
                    if d.name.startswith(".") or not d.is_dir() or not (d / "entry.json").is_file():
                        continue
                    entries.append(((d / "entry.json").stat().st_mtime, d.name, self._size(d)))
                except OSError:
                    continue
            total = sum(e[2] for e in entries) + int(incoming)
            for _, name, size in sorted(entries):
                if total <= self.max_bytes:
                    break
                if name == keep or name in self._pinned or name in self._external:
                    continue
                shutil.rmtree(self.root / name, ignore_errors=True)
                self._forget(name)
                total -= size

    def _size(self, d: Path) -> int:
        """Bytes of entry folder ``d``, counted once per content: an entry is written whole and
        then gains only its zip, so (entry id, whether the zip is there) keys the count (a walk
        of every entry's files took 0.05-0.08 s of each re-bake with a dozen entries)."""
        key = (d.name, (d / ZIP_NAME).is_file())
        if key not in self._sizes:
            self._sizes[key] = sum(f.stat().st_size for f in d.rglob("*") if f.is_file())
        return self._sizes[key]

    def _forget(self, pid: str) -> None:
        """Count entry ``pid`` again (deleted or written again)."""
        for zipped in (False, True):
            self._sizes.pop((pid, zipped), None)

    def reserve(self, keep: str, incoming: int) -> None:
        """Make room for ``incoming`` bytes about to be written into entry ``keep``."""
        self._evict(keep, incoming)

    # ---------------------------------------------------------------- paths
    def bake_dir(self, pid: str) -> Path:
        return self._external.get(pid) or self.root / pid / "bake"

    def entry(self, pid: str) -> dict:
        """The pattern description the page loads (see :func:`page_pattern`)."""
        path = self.root / pid / "entry.json"
        try:
            return json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError, RecursionError):
            raise ViewerError(f"pattern {pid} is not in the cache", HTTPStatus.NOT_FOUND) from None

    def _key(self, kind: str, parts) -> str:
        return self._key_of_digests(kind, [hashlib.sha256(p if isinstance(p, bytes) else str(p).encode()).digest()
                                           for p in parts])

    def _key_of_digests(self, kind: str, digests) -> str:
        h = hashlib.sha256(json.dumps([kind, self.settings], sort_keys=True).encode())
        for d in digests:
            h.update(d)
        return f"{kind}-{h.hexdigest()[:20]}"

    def new_stage(self) -> Path:
        """An empty staging folder for an upload, named with this process's id: a later
        server removes it if this one dies before removing it itself."""
        stage = self.root / ".uploads" / f"{os.getpid()}-{uuid.uuid4().hex}"
        stage.mkdir(parents=True)
        return stage

    # ---------------------------------------------------------------- baking
    def store(self, pid: str, label: str, pattern, pictures, source: dict, inputs=None) -> dict:
        """Write ``ID/`` atomically: the bake of ``pattern`` (None: the bake is elsewhere; a
        :class:`PreparedBake`: that bake, its manifest's ``inputs`` recorded), the input ``pictures`` ``(role, label, file name, bytes or a path to copy)`` and the entry;
        the bake's manifest records ``inputs`` (default ``source``)."""

        # The cache owns its hashed entries (ID = kind + content hash): a rewrite replaces its own.
        with atomic_directory(self.root / pid, kind="view", force=True) as tmp:
            reserve = functools.partial(self._evict, pid)     # (keep, incoming bytes)
            if isinstance(pattern, PreparedBake):    # a live bake's (its inputs recorded already)
                write_prepared(pattern, tmp / "bake", progress=self.progress, reserve=reserve)
            elif pattern is not None:
                write_bake(pattern, tmp / "bake", settings=VIEW_BAKE, inputs=source if inputs is None else inputs,
                           progress=self.progress, reserve=reserve)
            (tmp / "inputs").mkdir()
            for _, _, name, data in pictures:
                if isinstance(data, Path):
                    shutil.copyfile(data, tmp / "inputs" / name)
                else:
                    (tmp / "inputs" / name).write_bytes(data)
            entry = entry_of(pid, label, source, [p[:3] for p in pictures])
            (tmp / "entry.json").write_text(json.dumps(entry, sort_keys=True), encoding="utf-8")
        self._forget(pid)
        self._evict(keep=pid)
        return entry

    def preset(self, name: str) -> dict:
        """Bake preset ``name`` (once; later calls reuse the cache); returns its entry."""

        if not isinstance(name, str) or name not in PRESETS:
            raise ViewerError(f"unknown preset {name!r}: choose one of {', '.join(PRESETS)}")
        s = self.settings
        label = f"{name} (preset, {s['preset_size']}²)"
        pid = self._key("preset", [name])

        def bake():
            examples, cmap = preset_inputs(name, s["preset_size"], s["seed"])
            pattern = preset_pattern(name, examples, cmap, s["seed"], gaussianize_examples=s["gaussianize"],
                                     form=s["form"])
            self.store(pid, label, pattern, picture_files(preset_pictures(examples, cmap)), {"preset": name, **s})

        return self._once(pid, f"preset {label}", bake)

    def files(self, examples, colormap, *, channel: str = "luma", resize: bool = False) -> dict:
        """Bake the pattern of the files ``examples`` (one or two noises: images or .npy) and
        ``colormap`` (an image or a .json palette) once, read with ``channel`` and ``resize``
        (:meth:`NoiseField.from_images`); returns its entry. The key is the files' content,
        how they are read and the cache's settings: the same command reuses the bake, in
        this process or a later one."""

        paths = [Path(os.fspath(p)) for p in [*examples, colormap]]
        roles = [f"noise{i + 1}" for i in range(len(paths) - 1)] + ["colormap"]
        reading = json.dumps({"channel": channel, "resize": bool(resize)}, sort_keys=True).encode()
        pid = self._key_of_digests("files", [hashlib.sha256(reading).digest(),
                                             *(digest(r.encode() + b"\0", p) for r, p in zip(roles, paths))])
        label = " + ".join(p.name for p in paths)
        source = {"noise": [str(p) for p in paths[:-1]], "colormap": str(paths[-1])}
        return self._once(pid, label, lambda: self.pattern_files(pid, paths[:-1], paths[-1], label, source,
                                                                   channel=channel, resize=resize))

    def pattern_files(self, pid: str, examples, colormap, label: str, source: dict, *, channel: str = "luma",
                      resize: bool = False) -> dict:
        """Bake the pattern of files ``examples`` + ``colormap`` under ``pid``."""

        s = self.settings
        field = NoiseField.from_images([str(p) for p in examples], seed=s["seed"],
                                       gaussianize_examples=s["gaussianize"], channel=channel, resize=resize,
                                       form=s["form"])
        cmap = Colormap.load(str(colormap))
        pattern = Pattern(field, cmap)
        # The pictures of PNG and JPEG files are the files as given (the browser decodes them);
        # of the others (a .npy noise, a .json palette), the pattern's own data as pictures.
        pictures = []
        for i, (role, text, p) in enumerate([*[(f"noise{i + 1}", f"noise {i + 1}", p) for i, p in enumerate(examples)],
                                             ("colormap", "colour map", colormap)]):
            p = Path(p)
            kind = image_kind(head(p))
            if kind is not None:
                pictures.append((role, f"{text} ({p.name})", f"{role}.{kind}", p))
                continue
            if role == "colormap":
                img = colormap_image(cmap)
            else:
                e = field.examples[i]      # (k, W, W), in field units: shown as ±3σ
                img = to_display(e, "mean", mean=float(e.mean()), sigma=float(e.std()) or 1.0)
            pictures.append((role, f"{text} ({p.name})", f"{role}.png", png_bytes(img)))
        return self.store(pid, label, pattern, pictures, source)

    def upload(self, files: dict) -> dict:
        """Validate and bake an upload: ``files`` maps a field of :data:`UPLOAD_FIELDS` to
        ``(file name, bytes)`` or ``(file name, path)`` (a part the server streamed to a file
        of :meth:`new_stage`: it is moved, not copied). Returns the entry; bad files raise
        :class:`ViewerError` (one line naming the file)."""
        unknown = [f for f in files if f not in UPLOAD_FIELDS]
        if unknown:
            raise ViewerError(f"unknown upload field {unknown[0]!r}: send {', '.join(UPLOAD_FIELDS)}")
        if "noise1" not in files or "colormap" not in files:
            raise ViewerError("an upload needs noise1 and colormap (and optionally noise2)")
        roles = [r for r in UPLOAD_FIELDS if r in files]
        for role in roles:
            fname, data = files[role]
            if not size_of(data):
                raise ViewerError(f"{fname} ({role}) is empty: pick a PNG or JPEG image")
            if image_kind(head(data)) is None:
                raise ViewerError(f"{fname} ({role}) is not a PNG or JPEG image: convert it to PNG")
        pid = self._key_of_digests("upload", [digest(r.encode() + b"\0", files[r][1]) for r in roles])
        names = {r: safe_name(files[r][0], r) for r in roles}
        label = " + ".join(names[r] for r in roles)
        cached = self._cached(pid)
        if cached is not None:
            return cached
        for r in roles:
            check_pixels(files[r][1], names[r], r)
        with self._baking():
            if (self.root / pid / "entry.json").is_file():
                return self.entry(pid)
            stage = self.new_stage()
            try:
                paths = {}
                for r in roles:
                    # The suffix the loaders go by is the content's, whatever the name says.
                    data = files[r][1]
                    ext = {"png": ".png", "jpeg": ".jpg"}[image_kind(head(data))]
                    paths[r] = stage / r / (Path(names[r]).stem + ext)
                    paths[r].parent.mkdir()
                    if isinstance(data, Path):
                        os.replace(data, paths[r])
                    else:
                        paths[r].write_bytes(data)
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

        src = Path(os.fspath(path)).resolve()
        manifest, blobs = load_bake(src, check_ktx2=False)
        if not all(f.get("bin") for f in manifest["files"].values()):
            # The page uploads .bin files; a KTX2- or DDS-only bake (bake --formats ktx2) has none.
            held = " and ".join(f.upper() for f in manifest.get("encodings", {}).get("formats", ["ktx2"]))
            raise MicropatternsError(f"{src} holds {held} textures only: the viewer reads .bin files; "
                                     "bake it again with --formats bin (or ktx2,bin)")
        digest = hashlib.sha256((src / MANIFEST).read_bytes()).hexdigest()[:20]
        pid = f"bake-{digest}"
        with self._lock:
            entry = self.store(pid, f"bake {src.name}", None, picture_files(bake_inputs(manifest, blobs)),
                                {"bake": str(src)})
            self._external[pid] = src
        return entry

    # ---------------------------------------------------------------- reading
    def manifest(self, pid: str) -> dict:
        try:
            return json.loads((self.bake_dir(pid) / MANIFEST).read_text(encoding="utf-8"))
        except (OSError, ValueError, RecursionError):
            raise ViewerError(f"the bake of pattern {pid} cannot be read", HTTPStatus.NOT_FOUND) from None

    def file(self, pid: str, sub: str, name: str) -> Path:
        """The path of a servable file, or :class:`ViewerError` (404): bake files named in
        the manifest, input pictures named in the entry."""
        if not ENTRY_ID.match(pid) or not NAME.match(name) or sub not in ("bake", "inputs"):
            raise ViewerError("not found", HTTPStatus.NOT_FOUND)
        self.live.settle(pid)      # a live bake's files: once its writer has put them on disk
        if sub == "bake":
            root = self.bake_dir(pid)
            allowed = {MANIFEST} | {f["bin"] for f in self.manifest(pid).get("files", {}).values() if f.get("bin")}
        else:
            root = self.root / pid / "inputs"
            allowed = {p["file"] for p in self.entry(pid)["inputs"]}
        path = (root / name).resolve()
        if name not in allowed or path.parent != root.resolve() or not path.is_file():
            raise ViewerError("not found", HTTPStatus.NOT_FOUND)
        return path
