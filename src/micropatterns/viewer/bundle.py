"""A design's answer that carries its texels: one round trip, and fewer bytes.

A noise edit's page asked for the pattern (``POST /api/design``), parsed it, then asked for its
texels (``GET /cache/ID/texels``). A page that sends ``X-Page-Texels`` (the digest of the colour
table it holds, or nothing) gets both in one answer while the bake is live
(:mod:`micropatterns.viewer.live`): :data:`MEDIA_TYPE`, a 4-byte little-endian length, the
pattern's JSON (with a ``bundle`` block: the names, sizes and channels sent) and the texel files
one after the other (:func:`micropatterns.viewer.page.texel_names`; the colour table only when
the page does not hold it). An entry already on disk is answered with its JSON alone, and the
page fetches its texels as before.

What is sent of each file: its channels but the trailing ones whose every texel is zero (all
bits clear). Level 0 of the centred moment pyramid is ``(E1, E2, 0, 0)`` (a texel's own
variance is 0) and the covariance's level 0 is 0: 1.5 MB of a 512² pattern's 3.5 MB. The page
puts the zeros back (``upload.js``), so it uploads the files' bytes.
"""

from __future__ import annotations

import json
import struct

import numpy as np

from ..export.encodings import TEXELS
from .page import texel_names
from .send import send_files

#: The media type of an answer with its texels.
MEDIA_TYPE = "application/x-micropatterns-pattern"


def trim(data: bytes, entry: dict) -> tuple[bytes, int]:
    """``(bytes sent, channels sent)`` of a ``.bin`` file's ``data`` (``entry``: its manifest
    entry): without its trailing channels that are zero everywhere; a compressed file whole."""
    channels = int(entry["shape"][2])
    if entry.get("compression", "none") != "none":
        return data, channels
    item = TEXELS[entry["dtype"]]
    texels = np.frombuffer(data, f"<u{item}").reshape(-1, channels)
    kept = channels
    while kept and not texels[:, kept - 1].any():
        kept -= 1
    if kept in (0, channels):
        return (data if kept else b""), kept
    # Each texel's kept channels as one opaque item: a 512² level 0's two channels copied as
    # 4-byte items in 0.3 ms, where copied channel by channel they took 3-4 ms of the answer.
    rows = np.dtype({"names": ["kept"], "formats": [f"V{kept * item}"], "itemsize": channels * item})
    return np.frombuffer(data, rows)["kept"].tobytes(), kept


def bundle(cache, info: dict, held: str) -> tuple[dict, list[bytes]] | None:
    """The ``bundle`` block and the bytes of the texels of ``info``'s pattern (a
    :func:`~micropatterns.viewer.page.page_pattern`) while it is live, for a page that holds
    the colour table of digest ``held``; None when it is not live (its files are on disk)."""
    live = cache.live.get(info["id"])
    if live is None:
        return None
    manifest = live.prepared.manifest
    parts, sent = [], []
    names = texel_names(manifest, table=held != info["texels"]["table"])
    for name in names:
        data, kept = trim(live.prepared.encoded[name], manifest["files"][name])
        parts.append(data)
        sent.append(kept)
    return {"names": names, "bytes": [len(p) for p in parts], "sent": sent}, parts


def send_pattern(handler, cache, info: dict, held: str | None) -> None:
    """Answer ``info`` (``handler``: the server's request handler) as JSON, or, where the page
    sent ``X-Page-Texels`` (``held``) and the pattern is live, with its texels. The entry's
    writer is not started here: it waits for the page's next request that needs the entry
    (its input pictures, asked for after the new pattern's first frame), another bake or
    :data:`~micropatterns.viewer.live.WRITE_DELAY`, so that its CPU shares the cores neither
    with the page reading this answer nor with its frame."""
    found = None if held is None else bundle(cache, info, held)
    if found is None:
        return send_files(handler, [json.dumps(info, allow_nan=False).encode("utf-8")], "application/json")
    block, parts = found
    head = json.dumps({**info, "bundle": block}, allow_nan=False).encode("utf-8")
    send_files(handler, [struct.pack("<I", len(head)) + head, *parts], MEDIA_TYPE)
