"""The viewer's design side: bake a design into the cache, zip a bake for download, the
preset gallery's thumbnails and palette import from an image. Every bake goes through the
:class:`~micropatterns.viewer.cache.Cache` (its lock, queue bound and LRU bound); nothing
here writes outside it (a bake's zip is a file of its entry; thumbnails are made in memory)."""

from __future__ import annotations

import functools
import io
import json
import os
import re
import shutil
import zipfile
from http import HTTPStatus
from pathlib import Path, PurePosixPath
from typing import Callable
from urllib.parse import parse_qs

import numpy as np
from PIL import Image

from ..core.colormap import linear_to_srgb
from ..core.settings import REALTIME
from ..design.build import design_examples, design_pattern, input_names
from ..design.cost import Cost, design_cost
from ..design.palette import palette_keys, palette_stops
from ..design.spec import Design, parse_design
from ..errors import MicropatternsError
from ..figures.report import colormap_image, to_display
from ..export.bake import MANIFEST, bin_name, manifest_text, prepare_bake
from ..export.encodings import DEFAULT, TEXELS, compress
from ..io.atomic import MARKER, marker_text
from ..io.images import path_label, read_image
from ..presets import PRESETS, preset_inputs
from .cache import DOWNLOAD_BAKE, VIEW_BAKE, ZIP_NAME, Cache, entry_of
from .errors import ViewerError
from .inputs import MAX_UPLOAD_PIXELS, check_pixels, image_kind
from .live import Live
from .pictures import picture_files, picture_name

#: Side of a design's noise pictures at most (the inputs panel).
PICTURE_SIDE = 256
#: Side of the gallery's thumbnails (the examples they are made of, and the picture).
THUMBNAIL_SIDE = 96
#: Colours a palette import may ask for (stops), and key grid sides (keys).
PALETTE_COLOURS = range(2, 17)
PALETTE_SIDES = range(2, 5)
#: What one design may cost the viewer's bake worker (:func:`micropatterns.design.cost.design_cost`,
#: CPU seconds and peak bytes on the reference machine): while it bakes, every other design
#: and upload waits. 20 s takes every size with keys up to ~400 and 4096 dabs at 128; 0.9 GB
#: keeps the server under 1 GB resident. ``micropatterns bake --design`` has no such bound.
BUDGET = Cost(seconds=20.0, bytes=900_000_000)
#: Bytes of a palette image at most (it is decoded to 128² at most).
MAX_PALETTE_BYTES = 16 * 1024 * 1024


def command_line(settings: dict) -> str:
    """The command that bakes the same bytes as the page's 'download bake' of a design saved
    as ``design.json`` (the cache's moment form, when it is not the default)."""
    form = "" if settings["form"] == "centred" else f" --moments {settings['form']}"
    # The download holds DOWNLOAD_BAKE (the covariance always: the page can switch filters).
    cov = "" if DOWNLOAD_BAKE.covariance == DEFAULT.covariance else f" --covariance {DOWNLOAD_BAKE.covariance}"
    return f"micropatterns bake --design design.json{form}{cov} -o out/design"


def bake_design(cache: Cache, text, *, budget: Cost | None) -> dict:
    """Validate and bake a design document (``bytes`` or ``str``) into ``cache``; returns its
    entry. A bad design raises :class:`ViewerError` with the validator's one line; one not in
    the cache whose :func:`~micropatterns.design.cost.design_cost` is over ``budget`` (the
    server's :data:`BUDGET`; None: no bound, the command's own ``--design``) is refused before
    it is queued (413)."""
    try:
        design = parse_design(text, "the design")
    except MicropatternsError as e:
        raise ViewerError(str(e)) from None
    s = cache.settings
    pid = cache._key("design", [design.canonical()])
    cached = cache._cached(pid)
    if cached is not None:
        return cached
    cost = design_cost(design)
    if budget is not None and (cost.seconds > budget.seconds or cost.bytes > budget.bytes):
        raise ViewerError(
            f"the design would take about {cost.seconds:.0f} s and {cost.bytes / 1e9:.1f} GB to bake, over "
            f"the viewer's budget of {budget.seconds:.0f} s and {budget.bytes / 1e9:.1f} GB a design: lower "
            f"{cost.largest} (or the size), or bake it with micropatterns bake --design",
            HTTPStatus.REQUEST_ENTITY_TOO_LARGE)
    return cache.bake_live(pid, lambda: _prepare(cache, pid, design, s))


def _prepare(cache: Cache, pid: str, design: Design, settings: dict) -> tuple[Live, Callable[[], dict]]:
    """The design's bake in memory and its entry (what the page draws), and the call that
    writes its cache entry (after the answer: the pictures, the includes, the files)."""
    cache.progress.set_postfix_str("generating the noises")
    examples = design_examples(design)
    cache.progress.set_postfix_str("building the pattern (moments, colour table)")
    # What `micropatterns bake` records: the real-time estimator and the inputs' names.
    pattern = design_pattern(design, examples, form=settings["form"], estimator=REALTIME)
    noises, cmap_name = input_names(design)
    prepared = prepare_bake(pattern, settings=VIEW_BAKE, inputs={"noise": noises, "colormap": cmap_name},
                            progress=cache.progress)
    source = {"design": design.to_dict(), "command": command_line(settings)}
    label = f"design {design.digest()[:8]} ({design.size}², {design.channels} noise{'s' * (design.channels > 1)})"
    roles = [(f"noise{i + 1}", f"noise {i + 1}") for i in range(len(examples))] + [("colormap", "colour map")]
    entry = entry_of(pid, label, source, [(r, t, picture_name(r)) for r, t in roles])

    def write() -> dict:
        # The panel shows 84 px pictures and their histograms: 256² at most is plenty, and a
        # 512² PNG each would be a fifth of the re-bake.
        step = max(1, design.size // PICTURE_SIDE)
        pictures = [to_display(e[::step, ::step], "grey") for e in examples] + [colormap_image(pattern.cmap)]
        return cache.store(pid, label, prepared, picture_files([(r, t, p) for (r, t), p in zip(roles, pictures)]),
                           source)

    return Live(prepared, entry), write


def bake_zip(cache: Cache, pid: str) -> tuple[str, Path]:
    """``(file name, path)`` of a cached bake's zip, ``ID/bake.zip`` in the cache, built once
    (the first download; later ones send the same file): every file of its bake folder,
    its .bin files compressed as ``micropatterns bake`` stores them (:func:`_download_files`),
    sorted, stored uncompressed (float texels barely compress) with a fixed date, so the same
    bake zips to the same bytes. The zip is written from the files in 1 MB pieces and served
    from its file: 32 downloads of a 25.8 MB zip built in memory took the server to 1.42 GB.
    Bakes the cache only points at (``view DIR``) are not offered; an entry evicted before or
    while it is zipped is a 404."""
    cache.live.settle(pid)      # a design answered from memory: once its entry is written
    cache.entry(pid)    # a 404 when it is not in the cache
    if pid in cache._external:
        raise ViewerError("this bake is a folder of yours: it is already on disk", HTTPStatus.NOT_FOUND)
    target = cache.root / pid / ZIP_NAME
    name = f"{pid}.zip"
    if target.is_file():
        return name, target
    with cache.zip_lock:        # one build at a time: 32 first downloads make one zip
        if target.is_file():
            return name, target
        stage = cache.new_stage()
        try:
            root = cache.bake_dir(pid)
            files = _download_files(root)
            cache.reserve(pid, sum(len(f) if isinstance(f, bytes) else f.stat().st_size for f in files.values()))
            tmp = stage / ZIP_NAME
            with zipfile.ZipFile(tmp, "w", zipfile.ZIP_STORED) as z:
                for rel, src in files.items():
                    info = zipfile.ZipInfo(f"{pid}/{rel}", date_time=(1980, 1, 1, 0, 0, 0))
                    info.external_attr = 0o644 << 16
                    if isinstance(src, bytes):
                        z.writestr(info, src)
                        continue
                    info.file_size = src.stat().st_size    # as writestr sets it: the same bytes
                    with open(src, "rb") as f, z.open(info, "w") as dst:
                        shutil.copyfileobj(f, dst, 1 << 20)
            os.replace(tmp, target)
        except (OSError, ValueError, KeyError):
            # The entry was evicted under the zip (another bake needed the room), or its
            # manifest went with it half way (cut short, it is not JSON or lacks a file).
            raise ViewerError(f"pattern {pid} is not in the cache any more: load it again",
                              HTTPStatus.NOT_FOUND) from None
        finally:
            shutil.rmtree(stage, ignore_errors=True)
    return name, target


def _download_files(root: Path) -> dict:
    """``{relative path: bytes or the path of its file}`` of the download of the cache's bake
    in ``root``, sorted as the folder of ``micropatterns bake`` would be: the cache stores its
    .bin files uncompressed (:data:`~micropatterns.viewer.cache.VIEW_BAKE`), the download
    holds them compressed as :data:`~micropatterns.viewer.cache.DOWNLOAD_BAKE` says, and
    the manifest and output marker that name them (compressed, a few MB: held in memory
    while the zip is written); the other files as they are."""
    manifest = json.loads((root / MANIFEST).read_text(encoding="utf-8"))
    files = {p.relative_to(root).as_posix(): p for p in root.rglob("*") if p.is_file()}
    scheme = DOWNLOAD_BAKE.compression("bin")
    renamed = {}
    for name, entry in manifest["files"].items():
        if entry.get("bin") and entry.get("compression", "none") != scheme:
            data = compress(files.pop(entry["bin"]).read_bytes(), scheme, TEXELS[entry["dtype"]], entry["shape"][-1])
            renamed[entry["bin"]] = bin_name(name, scheme)
            entry.update({"bin": renamed[entry["bin"]], "compression": scheme, "bytes": len(data)})
            files[entry["bin"]] = data
    manifest["encodings"] = DOWNLOAD_BAKE.record()
    files[MANIFEST] = manifest_text(manifest).encode("utf-8")
    if MARKER in files:     # the listing of what the bake wrote, under the download's names
        marker = json.loads(files[MARKER].read_text(encoding="utf-8"))
        files[MARKER] = marker_text(marker["kind"], [renamed.get(p, p) for p in marker["paths"]]).encode("utf-8")
    return {rel: files[rel] for rel in sorted(files, key=PurePosixPath)}


@functools.lru_cache(maxsize=len(PRESETS) * 2)
def thumbnail(name: str, seed: int = 0) -> bytes:
    """PNG of a preset's look: its generated examples (:data:`THUMBNAIL_SIDE`²) through its
    colour map, unfiltered (a flat top view)."""
    if name not in PRESETS:
        raise ViewerError(f"unknown preset {name!r}", HTTPStatus.NOT_FOUND)
    examples, cmap = preset_inputs(name, 128, seed)
    values = np.stack([e[:THUMBNAIL_SIDE, :THUMBNAIL_SIDE] for e in examples], axis=-1)
    lo, hi = np.array([d[0] for d in cmap.domain]), np.array([d[1] for d in cmap.domain])
    rgb = cmap.lookup(lo + values * (hi - lo))
    img = np.round(linear_to_srgb(rgb) * 255).astype(np.uint8)
    buf = io.BytesIO()
    Image.fromarray(img).save(buf, format="PNG")
    return buf.getvalue()


def palette_import(cache: Cache, data: bytes, query: str) -> dict:
    """k-means of an image's colours (:mod:`micropatterns.design.palette`): ``data`` is the
    PNG/JPEG, ``query`` the request's ``kind=stops|keys&colours=N`` (stops: 2-16 colours,
    default 6; keys: the grid's side, 2-4, default 3). Returns ``{"stops": ...}`` or
    ``{"keys": ...}``. The image is read by the CLI's reader
    (:func:`micropatterns.io.images.read_image`: a truncated PNG, a bomb and a corrupt file
    are refused in its words) from a staging file of ``cache``, removed after."""
    try:
        fields = parse_qs(query, keep_blank_values=True, strict_parsing=bool(query), max_num_fields=4)
    except ValueError:
        raise ViewerError("the palette query is not kind=stops|keys&colours=N") from None
    unknown = sorted(set(fields) - {"kind", "colours"})
    if unknown or any(len(v) > 1 for v in fields.values()):
        raise ViewerError(f"palette query {query[:80]!r}: give kind=stops|keys and colours=N once each")
    kind = fields.get("kind", ["stops"])[0]
    if kind not in ("stops", "keys"):
        raise ViewerError(f"palette kind {kind[:20]!r}: use stops or keys")
    allowed = PALETTE_COLOURS if kind == "stops" else PALETTE_SIDES
    count_text = fields.get("colours", [str(6 if kind == "stops" else 3)])[0]
    # ASCII digits only: str.isdigit takes "²", which int() then refuses.
    if not re.fullmatch(r"[0-9]{1,3}", count_text) or int(count_text) not in allowed:
        raise ViewerError(f"colours {count_text[:20]!r}: give {allowed.start} to {allowed.stop - 1} for {kind}")
    image = image_kind(data)
    if image is None:
        raise ViewerError("the palette image is not a PNG or JPEG image: convert it to PNG")
    # read_image decodes to float64: 8 bytes per channel of each pixel.
    check_pixels(data, "the palette image", "palette", cost=lambda n: 32 * n)
    stage = cache.new_stage()
    try:
        path = stage / f"palette.{'png' if image == 'png' else 'jpg'}"
        path.write_bytes(data)
        try:
            img = read_image(path, max_side=int(MAX_UPLOAD_PIXELS ** 0.5))
        except MicropatternsError as e:
            raise ViewerError(str(e).replace(path_label(path), "the palette image")) from None
    finally:
        shutil.rmtree(stage, ignore_errors=True)
    rgb = img[..., :3] if img.shape[2] >= 3 else np.repeat(img[..., :1], 3, axis=2)
    im = Image.fromarray(np.round(rgb * 255.0).astype(np.uint8))
    im.thumbnail((128, 128), Image.Resampling.BOX)
    srgb = np.asarray(im, dtype=np.float64) / 255.0
    n = int(count_text)
    return {"stops": palette_stops(srgb, n)} if kind == "stops" else {"keys": palette_keys(srgb, n)}
