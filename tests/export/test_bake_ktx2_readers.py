"""micropatterns.bake's KTX2 files, read by independent readers.

The npm package ktx-parse (run by ``tests/js/check_ktx2.mjs`` with node; installed into
``tests/js/node_modules`` with ``npm ci`` on first use) reads them, and three's zstddec (the
decoder of three's KTX2Loader, from the npm package three pinned there) decodes their
Zstandard levels. libktx's Python binding pyktx is not used: it is published as source only
and needs a system libktx, which Debian does not package here.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess

import numpy as np
import pytest
from npm import JS_DIR, npm_package
from test_bake import camo, green  # noqa: F401 (fixtures)

from micropatterns.errors import MicropatternsError
from micropatterns.export import bake
from micropatterns.export.bake import write_bake
from micropatterns.export.encodings import FULL
from micropatterns.export.ktx2 import VK_FORMATS, encode_ktx2
from micropatterns.export.load import load_bake


@pytest.fixture(scope="session")
def ktx_parse():
    """Run ``tests/js/check_ktx2.mjs`` (node + the npm package ktx-parse) on .ktx2 files."""
    npm_package("ktx-parse", "the KTX2 check", "package.json")
    npm_package("three", "the KTX2 check (three's zstd decoder)", "examples/jsm/libs/zstddec.module.js")
    node = shutil.which("node")

    def run(paths):
        r = subprocess.run([node, str(JS_DIR / "check_ktx2.mjs"), *map(str, paths)],
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
        return json.loads(r.stdout)

    return run


def _check_texture(info, entries, blobs, encoded, dtype, colour, channels_key):
    """Compare ktx-parse's view of one .ktx2 with the arrays it should hold."""
    c = blobs[entries[0]].shape[-1]
    vk, _ = VK_FORMATS[(dtype, c)]
    nbytes = 2 if dtype == "float16" else 4
    h, w = blobs[entries[0]].shape[:2]
    assert (info["vkFormat"], info["typeSize"]) == (vk, nbytes)
    assert (info["pixelWidth"], info["pixelHeight"], info["pixelDepth"]) == (w, h, 0)
    assert (info["layerCount"], info["faceCount"], info["levelCount"]) == (0, 1, len(entries))
    assert info["supercompressionScheme"] == 0
    dfd = info["dfd"]
    assert (dfd["vendorId"], dfd["descriptorType"], dfd["versionNumber"]) == (0, 0, 2)
    assert (dfd["colorModel"], dfd["transferFunction"], dfd["flags"]) == (1, 1, 0)
    assert dfd["colorPrimaries"] == (1 if colour else 0)
    assert dfd["texelBlockDimension"] == [0, 0, 0, 0]
    assert dfd["bytesPlane"] == [c * nbytes, 0, 0, 0, 0, 0, 0, 0]
    assert [s["channelType"] for s in dfd["samples"]] == [0xC0 | i for i in (0, 1, 2, 15)[:c]]
    for i, s in enumerate(dfd["samples"]):
        assert (s["bitOffset"], s["bitLength"]) == (8 * nbytes * i, 8 * nbytes - 1)
        assert (s["sampleLower"], s["sampleUpper"]) == (0xBF800000, 0x3F800000)
    assert info["keyValue"] == {"KTXorientation": "ru", "KTXwriter": "micropatterns 0.1.0",
                                "micropatterns.channels": channels_key}
    assert info["rewriteIdentical"], "ktx-parse's writer lays the same container out differently"
    assert len(info["levels"]) == len(entries)
    for lv, (name, level) in enumerate(zip(entries, info["levels"])):
        a = blobs[name]
        assert level["byteLength"] == level["uncompressedByteLength"] == a.size * nbytes
        assert level["byteOffset"] % (c * nbytes if c == 4 else 4) == 0
        assert level["sha256"] == hashlib.sha256(encoded[name]).hexdigest(), name
        stored = a.astype(np.float16 if dtype == "float16" else np.float32).astype(np.float64)
        assert level["first"] == stored[0, 0].tolist(), name
        assert level["last"] == stored[-1, -1].tolist(), name
    # Level data is stored smallest level first.
    offsets = [lv["byteOffset"] for lv in info["levels"]]
    assert offsets == sorted(offsets, reverse=True)


@pytest.mark.parametrize("which,dtype", [("camo", "float16"), ("camo", "float32"),
                                         ("green", "float16"), ("green", "float32")])
def test_ktx2_read_by_ktx_parse(which, dtype, camo, green, tmp_path, ktx_parse):
    p = {"camo": camo, "green": green}[which]
    out = write_bake(p, tmp_path / "b", dtype=dtype, settings=FULL).path
    m, blobs, encoded = bake._bake(p, FULL.with_dtype(dtype))
    k = m["channels"]
    names = ["moments.ktx2", "colour_table.ktx2"] + (["covariance.ktx2"] if k == 2 else [])
    got = ktx_parse([out / n for n in names])
    nlev = m["levels"]
    main = ",".join(m["layout"]["moments"]["channels"])
    _check_texture(got[str(out / "moments.ktx2")], [f"moments_l{lv}" for lv in range(nlev)], blobs, encoded,
                   dtype, False, main)
    _check_texture(got[str(out / "colour_table.ktx2")], ["colour_table"], blobs, encoded, dtype, True, "R,G,B,A")
    if k == 2:
        _check_texture(got[str(out / "covariance.ktx2")], [f"covariance_l{lv}" for lv in range(nlev)], blobs,
                       encoded, dtype, False, "C12")
    for n in names:
        info = json.loads((out / "manifest.json").read_text())["ktx2"][n]
        assert info["bytes"] == got[str(out / n)]["fileBytes"]


def test_ktx2_zstd_and_srgb8_read_by_ktx_parse(camo, tmp_path, ktx_parse):
    """A light bake's KTX2 files: Zstandard supercompression (scheme 2, one frame per level,
    decoded by three's zstddec), the sRGB8 table as VK_FORMAT_R8G8B8A8_SRGB with an sRGB
    transfer and a linear alpha."""
    from micropatterns.export.encodings import DEFAULT, decode_texels, encode_texels

    settings = DEFAULT.with_(formats=("ktx2",), table="srgb8")
    out = write_bake(camo, tmp_path / "b", settings=settings).path
    m, blobs, _ = bake._bake(camo, settings)
    got = ktx_parse([out / "moments.ktx2", out / "colour_table.ktx2"])
    mom, tab = got[str(out / "moments.ktx2")], got[str(out / "colour_table.ktx2")]
    assert mom["supercompressionScheme"] == tab["supercompressionScheme"] == 2
    written = json.loads((out / "manifest.json").read_text())
    assert {i["compression"] for i in written["ktx2"].values()} == {"zstd"} == {
        written["encodings"]["compression"]["ktx2"]}
    assert (tab["vkFormat"], tab["typeSize"]) == (43, 1) and tab["rewriteIdentical"]
    dfd = tab["dfd"]
    assert (dfd["colorModel"], dfd["colorPrimaries"], dfd["transferFunction"]) == (1, 1, 2)
    assert [s["channelType"] for s in dfd["samples"]] == [0, 1, 2, 15 | 0x10]
    assert all((s["bitLength"], s["sampleLower"], s["sampleUpper"]) == (7, 0, 255) for s in dfd["samples"])
    assert dfd["bytesPlane"][0] == 4
    table = encode_texels("colour_table", blobs["colour_table"], "srgb8")
    level = tab["levels"][0]
    assert level["inflatedSha256"] == hashlib.sha256(table.tobytes()).hexdigest()
    assert level["uncompressedByteLength"] == level["inflatedLength"] == table.nbytes > level["byteLength"]
    assert level["first"] == table[0, 0].tolist() and level["last"] == table[-1, -1].tolist()
    for lv, info in enumerate(mom["levels"]):
        raw = encode_texels("m", blobs[f"moments_l{lv}"], "float16").tobytes()
        assert info["inflatedSha256"] == m["files"][f"moments_l{lv}"]["sha256"] == hashlib.sha256(raw).hexdigest()
        data = (out / "moments.ktx2").read_bytes()[info["byteOffset"]:info["byteOffset"] + info["byteLength"]]
        # One Zstandard frame (RFC 8878 magic number) holding the level.
        assert data[:4] == b"\x28\xb5\x2f\xfd" and info["inflatedLength"] == len(raw)
    # The project's reader reads what it wrote: the stored texels, decoded.
    _, back = load_bake(out)
    for name, a in blobs.items():
        texel = "srgb8" if name == "colour_table" else "float16"
        np.testing.assert_array_equal(back[name], decode_texels(encode_texels(name, a, texel), texel, a.shape),
                                      err_msg=name)


def test_ktx2_zlib_of_earlier_bakes_still_read(camo, tmp_path, ktx_parse):
    """Bakes before Zstandard wrote ZLIB levels (scheme 3): their files still load, the same
    arrays, since each KTX2 header names its scheme (three cannot read them: bake again for it)."""
    from micropatterns.export.encodings import DEFAULT

    settings = DEFAULT.with_(formats=("ktx2",))
    out = write_bake(camo, tmp_path / "b", settings=settings).path
    manifest, want = load_bake(out)
    nlev = manifest["levels"]
    for fname, names in (("moments.ktx2", [f"moments_l{lv}" for lv in range(nlev)]),
                         ("colour_table.ktx2", ["colour_table"])):
        lvls = [want[n] for n in names]
        colour = fname == "colour_table.ktx2"
        meta = {"micropatterns.channels": "R,G,B,A" if colour else manifest["ktx2"][fname]["vk_format_name"]}
        (out / fname).write_bytes(encode_ktx2(lvls, "float16", colour=colour, compression="zlib", metadata=meta))
        manifest["ktx2"][fname]["sha256"] = hashlib.sha256((out / fname).read_bytes()).hexdigest()
    (out / "manifest.json").write_text(json.dumps(manifest))
    assert ktx_parse([out / "moments.ktx2"])[str(out / "moments.ktx2")]["supercompressionScheme"] == 3
    _, got = load_bake(out)
    for name, a in want.items():
        np.testing.assert_array_equal(got[name], a, err_msg=name)


def test_ktx2_odd_sizes_read_by_ktx_parse(tmp_path, ktx_parse):
    """Non-square levels and 1-channel half floats (2-byte texels, 4-byte level alignment)."""
    rng = np.random.default_rng(3)
    levels = [rng.standard_normal((8 >> lv, 32 >> lv, 1)).astype(np.float32) for lv in range(4)]
    (tmp_path / "r16.ktx2").write_bytes(encode_ktx2(levels, "float16", metadata={"a.b": "x"}))
    info = ktx_parse([tmp_path / "r16.ktx2"])[str(tmp_path / "r16.ktx2")]
    assert (info["pixelWidth"], info["pixelHeight"], info["levelCount"]) == (32, 8, 4)
    assert info["rewriteIdentical"] and info["keyValue"]["a.b"] == "x"
    for a, lv in zip(levels, info["levels"]):
        h = a.astype(np.float16)
        assert lv["sha256"] == hashlib.sha256(h.astype("<f2").tobytes()).hexdigest()
        assert lv["byteOffset"] % 4 == 0
    with pytest.raises(MicropatternsError, match="reserved"):
        encode_ktx2(levels, "float16", metadata={"KTXfoo": "x"})
    with pytest.raises(MicropatternsError, match="level 1"):
        encode_ktx2([levels[0], levels[2]], "float32")
