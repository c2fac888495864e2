"""Fuzz suite (issue 16): whatever a user passes, the palette parser, the image loader and the
public API answer with a result or one MicropatternsError, never another exception or a
RuntimeWarning."""

from __future__ import annotations

import io
import json
import warnings
import zlib

import numpy as np
from hypothesis import HealthCheck, given, settings, strategies as st
from PIL import Image

import micropatterns as mp
from micropatterns.errors import MicropatternsError
from micropatterns.io import images as io_images

_JSON = st.recursive(
    st.none() | st.booleans() | st.integers(-10**40, 10**40) | st.floats(allow_nan=True) | st.text(max_size=12),
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
    max_leaves=25)
_COLOURS = st.one_of(st.sampled_from(["#000000", "#ffffff", "##000000", "#+1+2+3", "# 1 2 3", "#12345", "red"]),
                     st.lists(st.floats(-2, 2) | st.just(float("nan")), min_size=0, max_size=4), _JSON)
_KEYS = st.lists(st.one_of(st.tuples(st.floats(-1, 2) | st.just(float("nan")) | st.integers(-3, 3) | st.text(max_size=3),
                                     _COLOURS).map(list), _JSON), max_size=6)
_PALETTES = st.one_of(st.fixed_dictionaries({"keys": _KEYS}, optional={"smooth": _JSON}), _JSON)


def _quiet(fn, *a):
    """``fn(*a)`` with warnings as errors: a result, or MicropatternsError; anything else fails."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            return fn(*a)
        except MicropatternsError as e:
            assert "\n" not in str(e) and str(e)
            return None


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(spec=_PALETTES)
def test_palette_parser(tmp_path, spec):
    p = tmp_path / "p.json"
    try:
        p.write_text(json.dumps(spec))
    except (ValueError, OverflowError):     # not JSON-encodable (NaN is, as NaN)
        return
    cmap = _quiet(mp.Colormap.load, p)
    if cmap is not None:
        assert np.all(np.isfinite(cmap.texels)) and np.all((cmap.texels >= 0) & (cmap.texels <= 1))


def _png(a: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(a).save(buf, format="PNG")
    return buf.getvalue()


_SEED_PNG = _png(np.arange(64, dtype=np.uint8).reshape(8, 8) * 4)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(edits=st.lists(st.tuples(st.integers(0, len(_SEED_PNG) - 1), st.integers(0, 255)), max_size=6),
       cut=st.integers(0, len(_SEED_PNG)), extra=st.binary(max_size=16))
def test_image_loader_on_mutated_pngs(tmp_path, edits, cut, extra):
    data = bytearray(_SEED_PNG)
    for i, v in edits:
        data[i] = v
    p = tmp_path / "n.png"
    p.write_bytes(bytes(data[:cut]) + extra)
    img = _quiet(io_images.read_image, p)
    if img is not None:
        assert img.dtype == np.float64 and np.all(np.isfinite(img))


@settings(max_examples=60, deadline=None)
@given(w=st.integers(0, 2**31 - 1), h=st.integers(0, 2**31 - 1), depth=st.sampled_from([1, 2, 4, 8, 16, 3]),
       colour=st.sampled_from([0, 2, 3, 4, 6, 5]), rows=st.integers(0, 4))
def test_image_loader_on_lying_png_headers(tmp_path_factory, w, h, depth, colour, rows):
    """Headers that claim any size, depth and colour type over a few real rows."""
    import struct

    def chunk(kind, body):
        return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF)

    ihdr = struct.pack(">IIBBBBB", w, h, depth, colour, 0, 0, 0)
    raw = b"".join(b"\x00" + b"\x80" * 8 for _ in range(rows))
    data = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b"")
    p = tmp_path_factory.mktemp("png") / "h.png"
    p.write_bytes(data)
    _quiet(io_images.read_image, p)


_PATTERN = mp.load_preset("camo", 16)
_POINTS = st.one_of(
    st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), min_size=0, max_size=6).map(
        lambda v: np.array(v).reshape(-1, 2) if len(v) % 2 == 0 else np.array(v)),
    st.sampled_from([None, "uv", [[1, 2], [3]], np.zeros((2, 3)), np.zeros(()), np.array([[1 + 1j, 0]]),
                     np.full((1, 2), 1e7), np.zeros((0, 2))]))


@settings(max_examples=120, deadline=None)
@given(uv=_POINTS, d=_POINTS, probes=st.sampled_from([0, 1, 2, -1, 1.5, "2", None, 65]),
       split=st.sampled_from([1, 2, 0, 5, None]), gradient=st.sampled_from([True, False, None, 2]))
def test_api_filtered_and_naive(uv, d, probes, split, gradient):
    out = _quiet(lambda: _PATTERN.filtered(uv, d, d, probes=probes, split=split, gradient=gradient))
    if out is not None:
        assert np.all(np.isfinite(out))
    _quiet(lambda: _PATTERN.naive(uv, d, d, probes=probes, split=split))
