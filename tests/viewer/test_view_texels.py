"""What a noise edit's answers carry (micropatterns.viewer.page, server): the page's texel
files in one answer, ``GET /cache/ID/texels`` (the bake's files one after the other, in the
order and at the sizes the pattern's JSON gives; ``?table=0`` without the colour table), the
shaders left out of the JSON when the page holds the same ones (``X-Page-Shaders``), the
colour table's digest the page keeps its table by, the bake's parts in ``Server-Timing``, and a
design's answer with its texels (micropatterns.viewer.bundle: one round trip, no zero channels)."""

from __future__ import annotations

import copy
import json
import struct

import numpy as np
from test_view_design import DESIGN, post_design, served  # noqa: F401 - the module's server fixture

from micropatterns.export.encodings import TEXELS
from micropatterns.viewer import live as viewer_live
from micropatterns.viewer.bundle import MEDIA_TYPE, trim


def _info(client, design, **headers) -> tuple[dict, dict]:
    status, h, body = post_design(client, design, **headers)
    assert status == 200, body
    return json.loads(body), h


def _noise_edit(design: dict, scale: float) -> dict:
    d = copy.deepcopy(design)
    d["noise"]["noise2"]["scale"] = scale
    return d


def test_texels_are_the_bake_files_in_one_answer(served):  # noqa: F811
    _, client, _ = served
    info, _ = _info(client, DESIGN)
    t = info["texels"]
    manifest = info["bake_manifest"]
    assert manifest == json.loads(client.request("GET", info["manifest"])[2])
    assert t["names"][0] == "moments_l0" and t["names"][-1] == "colour_table" and "covariance_l0" in t["names"]
    assert len(t["names"]) == 2 * manifest["levels"] + 1
    files = [client.request("GET", info["base"] + manifest["files"][n]["bin"])[2] for n in t["names"]]
    assert [len(f) for f in files] == t["bytes"]
    status, headers, data = client.request("GET", t["url"])
    assert status == 200 and headers["Content-Type"] == "application/octet-stream"
    assert data == b"".join(files)
    status, _, data = client.request("GET", t["url"] + "?table=0")
    assert status == 200 and data == b"".join(files[:-1])
    for bad in ("/cache/nope/texels", "/cache/design-0/texels", "/cache/../texels"):
        assert client.request("GET", bad)[0] in (400, 404), bad


def test_a_noise_edit_leaves_out_what_the_page_holds(served):  # noqa: F811
    _, client, _ = served
    first, headers = _info(client, _noise_edit(DESIGN, 5))
    assert set(first["shaders"]) >= {"vertex", "plane", "present", "footprint"} and first["shaders_id"]
    timing = dict(part.split(";dur=") for part in headers["Server-Timing"].split(", "))
    assert set(timing) == {"bake", "cpu", "pattern"} and all(float(v) >= 0 for v in timing.values())
    # The page holds these shaders: the next pattern of the kind comes without them.
    edit, _ = _info(client, _noise_edit(DESIGN, 6), **{"X-Page-Shaders": first["shaders_id"]})
    assert edit["id"] != first["id"] and edit["shaders"] is None and edit["shaders_id"] == first["shaders_id"]
    # The same map over another noise: the same table; another map: another.
    assert edit["texels"]["table"] == first["texels"]["table"]
    other = copy.deepcopy(DESIGN)
    other["colormap"]["keys"][0][0] = "#102030"
    recoloured, _ = _info(client, other, **{"X-Page-Shaders": "0" * 32})
    assert recoloured["texels"]["table"] != first["texels"]["table"]
    assert recoloured["shaders"] == first["shaders"]      # a digest it does not hold: the sources
    # One noise: other shaders, another digest.
    one = {**copy.deepcopy(DESIGN), "colormap": {"stops": [[0, "#000000"], [1, "#ffffff"]]}}
    del one["noise"]["noise2"]
    one["noise"]["correlation"] = 0
    single, _ = _info(client, one, **{"X-Page-Shaders": first["shaders_id"]})
    assert single["shaders_id"] != first["shaders_id"] and single["shaders"]["correlated"] == {}


def _unbundle(body: bytes) -> tuple[dict, bytes]:
    n = struct.unpack("<I", body[:4])[0]
    return json.loads(body[4:4 + n]), body[4 + n:]


def _with_zeros(data: bytes, entry: dict, sent: int) -> bytes:
    """What the page's upload.js makes of a file sent with ``sent`` channels (the rest zero)."""
    h, w, c = entry["shape"]
    item = TEXELS[entry["dtype"]]
    out = np.zeros((h * w, c * item), np.uint8)
    out[:, :sent * item] = np.frombuffer(data, np.uint8).reshape(h * w, sent * item)
    return out.tobytes()


def test_a_design_answer_carries_its_texels_without_zero_channels(served, monkeypatch):  # noqa: F811
    _, client, _ = served
    monkeypatch.setattr(viewer_live, "WRITE_DELAY", 120.0)     # live until its texels are taken
    status, headers, body = post_design(client, _noise_edit(DESIGN, 11), **{"X-Page-Texels": ""})
    assert status == 200 and headers["Content-Type"] == MEDIA_TYPE
    info, data = _unbundle(body)
    b, manifest = info["bundle"], info["bake_manifest"]
    assert b["names"] == info["texels"]["names"] and len(data) == sum(b["bytes"])   # the table too: none held
    # Level 0 of the centred moments is (E1, E2, 0, 0), of the covariance 0: not sent.
    assert b["sent"][0] == 2 and b["sent"][b["names"].index("covariance_l0")] == 0
    assert b["sent"][1] == 4 and b["sent"][-1] == 4
    at, got = 0, []
    for name, size, sent in zip(b["names"], b["bytes"], b["sent"]):
        got.append(_with_zeros(data[at:at + size], manifest["files"][name], sent))
        at += size
    # With the zeros put back: the files of the entry, written after the answer, byte for byte.
    status, _, files = client.request("GET", info["texels"]["url"])
    assert status == 200 and b"".join(got) == files
    # A page holding this table gets the texels without it; one holding another, with it.
    for held, table in ((info["texels"]["table"], False), ("0" * 32, True)):
        status, headers, body = post_design(client, _noise_edit(DESIGN, 12 + table), **{"X-Page-Texels": held})
        again, _ = _unbundle(body)
        assert ("colour_table" in again["bundle"]["names"]) is table
    # Without the header, or for an entry already on disk: the JSON alone.
    for extra in ({}, {"X-Page-Texels": ""}):
        status, headers, body = post_design(client, _noise_edit(DESIGN, 11), **extra)
        assert headers["Content-Type"] == "application/json" and "bundle" not in json.loads(body)


def test_trim_drops_only_trailing_channels_of_zero_bits():
    entry = {"shape": [2, 2, 4], "dtype": "float16", "compression": "none"}
    a = np.zeros((2, 2, 4), "<f2")
    a[..., 0] = 1.0
    a[1, 1, 2] = -0.0       # a sign bit: not zero bits, kept (and channel 1 between, zero, with it)
    data, kept = trim(a.tobytes(), entry)
    assert kept == 3 and data == a[..., :3].tobytes()
    a[1, 1, 2] = 0.0
    assert trim(a.tobytes(), entry) == (a[..., :1].tobytes(), 1)
    assert trim(np.zeros(16, "<f2").tobytes(), entry) == (b"", 0)
    f = np.zeros((2, 2, 4), "<f4")
    f[0, 1, 1] = 2.0 ** -140       # a float32 subnormal: its bits are not zero
    assert trim(f.tobytes(), {**entry, "dtype": "float32"}) == (f[..., :2].tobytes(), 2)
    packed = {**entry, "compression": "zlib"}
    assert trim(b"\x00" * 7, packed) == (b"\x00" * 7, 4)       # a compressed file is sent whole
