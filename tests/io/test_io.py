"""Tests for micropatterns.io: reading, validating and atomically writing images."""

from __future__ import annotations

import os
import stat
import warnings
from pathlib import Path

import numpy as np
import pytest
from conftest import ImageFactory, read_png_raw16
from hypothesis import HealthCheck, given, settings, strategies as st
from hypothesis.extra import numpy as hnp
from PIL import Image, ImageFile

from micropatterns.errors import MicropatternsError
from micropatterns.io import atomic as io_atomic, examples as io_examples, images as io_images, png as io_png

LOSSY = {"jpeg": 0.04, "jpeg_grey": 0.02, "jpeg_cmyk": 0.04}


def assert_one_line_error(excinfo: pytest.ExceptionInfo, *needles: object) -> str:
    """The error is a MicropatternsError on one line containing every needle."""
    assert excinfo.type is MicropatternsError
    msg = str(excinfo.value)
    assert msg and "\n" not in msg and "\r" not in msg, msg
    for needle in needles:
        assert str(needle) in msg, (needle, msg)
    return msg


def no_temp_files(directory: Path) -> bool:
    return not [p for p in directory.iterdir() if p.name.startswith(".") and (".tmp" in p.name or ".old-" in p.name)]


# --------------------------------------------------------------------------- read_image: good files


@pytest.mark.parametrize("kind", ImageFactory.GOOD)
def test_read_image_supported_kinds(make_image, kind):
    path = make_image(kind)
    img = io_images.read_image(path)
    expected = make_image.pixels(kind)
    assert img.dtype == np.float64
    assert img.flags.c_contiguous
    assert img.shape == expected.shape
    if kind in LOSSY:
        assert np.abs(img - expected).max() <= LOSSY[kind]
        assert np.abs(img - expected).mean() <= 0.01
    else:
        np.testing.assert_array_equal(img, expected)
    if not kind.startswith("npy"):
        assert img.min() >= 0.0 and img.max() <= 1.0


def test_read_image_16bit_full_range(make_image):
    img = io_images.read_image(make_image("grey16"))
    assert img.shape[2] == 1
    assert img.max() == 1.0 and img.min() == 0.0
    # 16-bit precision is kept: values are not multiples of 1/255.
    codes = np.rint(img * 65535)
    np.testing.assert_array_equal(codes / 65535, img)
    assert not np.allclose(img * 255, np.rint(img * 255))


def test_read_image_palette_colours(make_image):
    img = io_images.read_image(make_image("palette"))
    assert img.shape == (8, 8, 3)
    colours = {tuple(np.rint(c * 255).astype(int)) for c in img.reshape(-1, 3)}
    assert colours == {(255, 0, 0), (0, 255, 0), (0, 0, 255), (10, 20, 30)}
    rgba = io_images.read_image(make_image("palette_alpha"))
    assert rgba.shape == (8, 8, 4)
    transparent = rgba[..., 3] == 0
    assert transparent.any() and (rgba[~transparent, 3] == 1).all()
    np.testing.assert_array_equal(np.rint(rgba[transparent, :3] * 255), [[10, 20, 30]] * transparent.sum())


def test_read_image_bilevel_is_zero_or_one(make_image):
    img = io_images.read_image(make_image("bilevel"))
    assert set(np.unique(img)) == {0.0, 1.0}


def test_read_image_npy_values_unscaled(make_image, tmp_path):
    img = io_images.read_image(make_image("npy2d"))
    assert img.min() == -3.5 and img.max() == 12.25
    ints = tmp_path / "ints.npy"
    np.save(ints, np.arange(16, dtype=np.int16).reshape(4, 4) * 1000)
    got = io_images.read_image(ints)
    assert got.dtype == np.float64 and got.shape == (4, 4, 1) and got.max() == 15000.0
    # Recognised by content, not by suffix.
    odd = tmp_path / "noise.data"
    np.save(odd, np.eye(4))
    (tmp_path / "noise.data.npy").rename(odd)
    assert io_images.read_image(odd).shape == (4, 4, 1)


def test_read_image_accepts_str_and_pathlike(make_image):
    path = make_image("rgb")
    np.testing.assert_array_equal(io_images.read_image(str(path)), io_images.read_image(path))


# --------------------------------------------------------------------------- read_image: bad files


@pytest.mark.parametrize("kind", ImageFactory.BAD)
def test_read_image_bad_files(make_image, kind):
    path = make_image(kind)
    with pytest.raises(MicropatternsError) as excinfo:
        io_images.read_image(path)
    assert_one_line_error(excinfo, path)


@pytest.mark.parametrize(
    "kind, words",
    [
        ("truncated_png", "truncated"),
        ("truncated_jpeg", "truncated"),
        ("garbage", "not a readable image"),
        ("empty", "empty"),
        ("text", "not a readable image"),
        ("npy_nan", "NaN"),
        ("npy_inf", "inf"),
        ("npy_complex", "complex"),
        ("npy_4d", "(2, 2, 2, 2)"),
    ],
)
def test_read_image_bad_files_say_why(make_image, kind, words):
    with pytest.raises(MicropatternsError) as excinfo:
        io_images.read_image(make_image(kind))
    assert_one_line_error(excinfo, words)


def test_truncated_images_are_not_tolerated_globally(make_image):
    assert ImageFile.LOAD_TRUNCATED_IMAGES is False
    with pytest.raises(MicropatternsError):
        io_images.read_image(make_image("truncated_jpeg"))
    assert ImageFile.LOAD_TRUNCATED_IMAGES is False


def test_missing_file_and_directory(tmp_path):
    missing = tmp_path / "nope.png"
    with pytest.raises(MicropatternsError) as excinfo:
        io_images.read_image(missing)
    assert_one_line_error(excinfo, missing, "does not exist")
    with pytest.raises(MicropatternsError) as excinfo:
        io_images.read_image(tmp_path)
    assert_one_line_error(excinfo, tmp_path, "directory")


def test_not_a_path():
    with pytest.raises(MicropatternsError):
        io_images.read_image(12)  # type: ignore[arg-type]


def test_unreadable_file(make_image, monkeypatch):
    path = make_image("rgb")
    path.chmod(0)
    if os.geteuid() == 0:
        # root reads any file (CI runs as root): refuse the open the way the kernel would
        # (every read opens through micropatterns.io.files.open_regular, with os.open).
        real_open = os.open

        def refuse(file, *a, **kw):
            if os.fspath(file) == os.fspath(path):
                raise PermissionError(13, "Permission denied", os.fspath(file))
            return real_open(file, *a, **kw)

        monkeypatch.setattr(os, "open", refuse)
    with pytest.raises(MicropatternsError) as excinfo:
        io_images.read_image(path)
    assert_one_line_error(excinfo, path, "ermission")


def test_oversized_refused_from_header(make_image, monkeypatch):
    path = make_image("oversized")  # header says 9000x9000, the data is 8x8
    # Refused from the header alone: decoding the pixels would fail this test.
    from PIL import ImageFile

    def no_decode(self):
        raise AssertionError("an oversized image was decoded")

    monkeypatch.setattr(ImageFile.ImageFile, "load", no_decode)
    with pytest.raises(MicropatternsError) as excinfo:
        io_images.read_image(path)
    assert_one_line_error(excinfo, path, "9000x9000", "8192")


def test_decompression_bomb_refused_from_header(make_image, monkeypatch):
    path = make_image("bomb")  # header says 20000x20000: Pillow's own error
    from PIL import ImageFile

    def no_decode(self):
        raise AssertionError("a decompression bomb was decoded")

    monkeypatch.setattr(ImageFile.ImageFile, "load", no_decode)
    with pytest.raises(MicropatternsError) as excinfo:
        io_images.read_image(path, max_side=100_000)
    assert_one_line_error(excinfo, path, "400000000 pixels", "decompression-bomb")


def test_decompression_bomb_warning_is_an_error(make_image, monkeypatch):
    path = make_image("rgb")  # 64 pixels: over 50 warns, under 100 does not raise in Pillow
    monkeypatch.setattr(Image, "MAX_IMAGE_PIXELS", 50)
    filters = list(warnings.filters)
    with pytest.raises(MicropatternsError) as excinfo:
        io_images.read_image(path)
    assert_one_line_error(excinfo, path, "decompression-bomb")
    assert warnings.filters == filters


def test_max_side_argument(make_image):
    path = make_image("rgb")
    with pytest.raises(MicropatternsError) as excinfo:
        io_images.read_image(path, max_side=4)
    assert_one_line_error(excinfo, path, "8x8")
    npy = make_image("npy2d")
    with pytest.raises(MicropatternsError) as excinfo:
        io_images.read_image(npy, max_side=4)
    assert_one_line_error(excinfo, npy, "8x8")


def test_bad_npy_files(tmp_path):
    obj = tmp_path / "obj.npy"
    np.save(obj, np.array([[None, 1], [2, 3]], dtype=object), allow_pickle=True)
    trunc = tmp_path / "trunc.npy"
    np.save(trunc, np.zeros((16, 16)))
    trunc.write_bytes(trunc.read_bytes()[:200])
    header_only = tmp_path / "header.npy"
    header_only.write_bytes(b"\x93NUMPY\x01\x00garbage")
    empty = tmp_path / "empty.npy"
    np.save(empty, np.zeros((0, 4)))
    channels = tmp_path / "channels.npy"
    np.save(channels, np.zeros((4, 4, 5)))
    for path in (obj, trunc, header_only, empty, channels):
        with pytest.raises(MicropatternsError) as excinfo:
            io_images.read_image(path)
        assert_one_line_error(excinfo, path)


def test_file_name_with_newline_stays_one_line(tmp_path):
    path = tmp_path / "bad\nname.png"
    path.write_bytes(b"nope")
    with pytest.raises(MicropatternsError) as excinfo:
        io_images.read_image(path)
    assert_one_line_error(excinfo, "bad\\nname.png")


# --------------------------------------------------------------------------- to_grey


def test_to_grey_luma_weights():
    img = np.zeros((1, 3, 3))
    img[0, 0] = [1, 0, 0]
    img[0, 1] = [0, 1, 0]
    img[0, 2] = [0, 0, 1]
    np.testing.assert_allclose(io_images.to_grey(img), [[0.2126, 0.7152, 0.0722]])
    rgba = np.concatenate([img, np.full((1, 3, 1), 0.25)], axis=2)
    np.testing.assert_allclose(io_images.to_grey(rgba), [[0.2126, 0.7152, 0.0722]])


def test_to_grey_grey_pixels_exact():
    v = np.arange(256) / 255.0
    rgb = np.repeat(v[None, :, None], 3, axis=2)
    np.testing.assert_array_equal(io_images.to_grey(rgb), v[None, :])


def test_to_grey_channels():
    rgba = np.random.default_rng(0).random((4, 5, 4))
    for i, ch in enumerate("rgba"):
        np.testing.assert_array_equal(io_images.to_grey(rgba, ch), rgba[:, :, i])
    rgb = rgba[:, :, :3]
    for i, ch in enumerate("rgb"):
        np.testing.assert_array_equal(io_images.to_grey(rgb, ch), rgb[:, :, i])
    with pytest.raises(MicropatternsError) as excinfo:
        io_images.to_grey(rgb, "a", name="pic.png")
    assert_one_line_error(excinfo, "pic.png", "alpha")


def test_to_grey_grey_and_la():
    grey = np.random.default_rng(1).random((4, 4))
    for ch in ("luma", "r", "g", "b"):
        np.testing.assert_array_equal(io_images.to_grey(grey, ch), grey)
        np.testing.assert_array_equal(io_images.to_grey(grey[:, :, None], ch), grey)
    la = np.stack([grey, 1 - grey], axis=2)
    np.testing.assert_array_equal(io_images.to_grey(la), grey)
    np.testing.assert_array_equal(io_images.to_grey(la, "a"), 1 - grey)
    with pytest.raises(MicropatternsError):
        io_images.to_grey(grey, "a")


def test_to_grey_returns_new_float64():
    img = np.arange(16, dtype=np.uint8).reshape(4, 4)
    out = io_images.to_grey(img)
    assert out.dtype == np.float64 and not np.shares_memory(out, img)
    f = np.random.default_rng(2).random((4, 4))
    out = io_images.to_grey(f)
    out[0, 0] = 99
    assert f[0, 0] != 99


@pytest.mark.parametrize("bad", ["lum", "R ", "alpha", 3, None])
def test_to_grey_unknown_channel(bad):
    with pytest.raises(MicropatternsError) as excinfo:
        io_images.to_grey(np.zeros((4, 4, 3)), bad)
    assert_one_line_error(excinfo, "luma")


@pytest.mark.parametrize(
    "bad", [np.zeros((4, 4, 5)), np.zeros(4), np.zeros((2, 2, 2, 2)), np.zeros((0, 4, 3)), np.zeros((4, 4), complex)]
)
def test_to_grey_bad_shapes(bad):
    with pytest.raises(MicropatternsError):
        io_images.to_grey(bad)


# --------------------------------------------------------------------------- check_example


def test_check_example_ok_returns_copy():
    a = np.random.default_rng(3).random((16, 16)).astype(np.float32)
    out = io_examples.check_example(a)
    assert out.dtype == np.float64 and out.shape == (16, 16)
    assert not np.shares_memory(out, a)
    np.testing.assert_array_equal(out, a.astype(np.float64))
    b = np.random.default_rng(3).random((8, 8))
    out = io_examples.check_example(b)
    out[0, 0] = 5
    assert b[0, 0] != 5


@pytest.mark.parametrize("shape, size", [((200, 300), "300x200"), ((12, 12), "12x12"), ((16, 8), "8x16")])
def test_check_example_not_square_pow2(shape, size):
    a = np.random.default_rng(4).random(shape)
    with pytest.raises(MicropatternsError) as excinfo:
        io_examples.check_example(a, "a.png")
    msg = assert_one_line_error(excinfo, f"a.png is {size}", "power-of-two", "--resize")
    assert msg.startswith("a.png is ")


def test_check_example_too_small_and_too_large(monkeypatch):
    with pytest.raises(MicropatternsError) as excinfo:
        io_examples.check_example(np.array([[0.0, 1.0], [1.0, 0.0]]), "tiny.png")
    assert_one_line_error(excinfo, "tiny.png", "2x2", "4x4")
    monkeypatch.setattr(io_examples, "MAX_SIDE", 16)
    big = np.random.default_rng(5).random((32, 32))
    with pytest.raises(MicropatternsError) as excinfo:
        io_examples.check_example(big, "big.png")
    assert_one_line_error(excinfo, "big.png", "32x32", "16x16")
    out = io_examples.check_example(big, "big.png", resize=True)
    assert out.shape == (16, 16)


def test_check_example_constant():
    with pytest.raises(MicropatternsError) as excinfo:
        io_examples.check_example(np.full((8, 8), 0.3), "flat.png")
    assert_one_line_error(excinfo, "flat.png is constant (zero variance): a noise example needs contrast")


@pytest.mark.parametrize("value, word", [(np.nan, "NaN"), (np.inf, "inf"), (-np.inf, "inf")])
def test_check_example_non_finite(value, word):
    a = np.random.default_rng(6).random((8, 8))
    a[3, 4] = value
    with pytest.raises(MicropatternsError) as excinfo:
        io_examples.check_example(a, "n.npy")
    assert_one_line_error(excinfo, "n.npy", word)


@pytest.mark.parametrize(
    "bad",
    [np.zeros((8, 8, 3)), np.zeros(16), np.zeros((0, 0)), np.zeros((8, 8), complex), np.full((4, 4), "x"), [[1, 2], [3]]],
)
def test_check_example_bad_inputs(bad):
    with pytest.raises(MicropatternsError) as excinfo:
        io_examples.check_example(bad, "thing")
    assert_one_line_error(excinfo, "thing")


@pytest.mark.parametrize(
    "shape, side", [((12, 12), 16), ((8, 16), 16), ((16, 32), 32), ((200, 300), 256), ((2, 2), 4), ((1, 3), 4), ((5, 700), 64)]
)
def test_check_example_resize(shape, side):
    a = np.random.default_rng(7).random(shape)
    out = io_examples.check_example(a, resize=True)
    assert out.shape == (side, side) and out.dtype == np.float64
    assert out.min() >= a.min() and out.max() <= a.max()
    assert out.std() > 0


def test_check_example_resize_smooth_is_close():
    y, x = np.mgrid[0:96, 0:96] / 95.0
    a = 0.5 + 0.25 * np.sin(3 * x) * np.cos(2 * y)
    out = io_examples.check_example(a, resize=True)
    assert out.shape == (128, 128)
    y2, x2 = (np.mgrid[0:128, 0:128] + 0.5) * (96 / 128) - 0.5
    ref = 0.5 + 0.25 * np.sin(3 * x2 / 95) * np.cos(2 * y2 / 95)
    assert np.abs(out - ref)[8:-8, 8:-8].max() < 2e-3


def test_check_example_resize_huge_values():
    a = np.random.default_rng(8).random((12, 12)) * 1e300
    out = io_examples.check_example(a, resize=True)
    assert np.isfinite(out).all() and out.max() > 1e299


def test_check_example_resize_leaves_good_input_alone():
    a = np.random.default_rng(9).random((8, 8))
    np.testing.assert_array_equal(io_examples.check_example(a, resize=True), a)


# --------------------------------------------------------------------------- property test

DTYPES = [np.bool_, np.int8, np.uint16, np.float32, np.float64, np.complex128, object]


@st.composite
def weird_arrays(draw):
    dtype = np.dtype(draw(st.sampled_from(DTYPES)))
    shape = draw(
        st.one_of(
            hnp.array_shapes(min_dims=0, max_dims=4, min_side=0, max_side=9),
            st.sampled_from([(4, 4), (8, 8), (4, 4, 3), (8, 8, 4), (8, 8, 2), (16, 16), (4, 8), (0, 4)]),
        )
    )
    if dtype.kind == "f":
        # Huge finite values, each exactly representable in the dtype (hypothesis rejects an
        # element that the dtype would round, such as 3e38 for float32): the dtype's largest
        # finite value and a large one rounded to the dtype.
        top = float(np.finfo(dtype).max)
        large = float(dtype.type(1e300 if dtype.itemsize == 8 else 3e38))
        elements = st.one_of(
            st.floats(width=dtype.itemsize * 8, allow_nan=True, allow_infinity=True),
            st.sampled_from([0.0, 1.0, large, -large, top, -top]),
        )
    elif dtype.kind == "c":
        elements = st.complex_numbers(allow_nan=True, allow_infinity=True)
    elif dtype.kind == "O":
        elements = st.one_of(st.none(), st.integers(-5, 5), st.floats(), st.text(max_size=2))
    else:
        elements = None
    if draw(st.booleans()):
        value = draw(elements) if elements is not None else draw(hnp.from_dtype(dtype))
        arr = np.empty(shape, dtype=dtype)
        arr[...] = value
        return arr
    return draw(hnp.arrays(dtype=dtype, shape=shape, elements=elements))


def _assert_unchanged(arr, before):
    """The input was not modified. Object arrays are compared by identity: NaN != NaN
    element-wise, and a copy of an object array shares its elements."""
    assert arr.shape == before.shape and arr.dtype == before.dtype
    if arr.dtype == object:
        assert all(a is b for a, b in zip(arr.ravel(), before.ravel()))
    else:
        np.testing.assert_array_equal(arr, before)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(arr=weird_arrays(), resize=st.booleans())
def test_check_example_property(arr, resize):
    before = arr.copy()
    try:
        out = io_examples.check_example(arr, "prop", resize=resize)
    except MicropatternsError as e:
        assert "\n" not in str(e)
    else:
        assert isinstance(out, np.ndarray) and out.dtype == np.float64
        assert out.ndim == 2 and out.shape[0] == out.shape[1]
        n = out.shape[0]
        assert io_images.MIN_SIDE <= n <= io_images.MAX_SIDE and n & (n - 1) == 0
        assert np.isfinite(out).all() and out.max() > out.min()
        assert not np.shares_memory(out, arr)
    _assert_unchanged(arr, before)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(arr=weird_arrays(), channel=st.sampled_from(["luma", "r", "g", "b", "a", "x"]))
def test_to_grey_property(arr, channel):
    try:
        out = io_images.to_grey(arr, channel)
    except MicropatternsError as e:
        assert "\n" not in str(e)
    else:
        assert isinstance(out, np.ndarray) and out.dtype == np.float64
        assert out.ndim == 2 and out.shape == arr.shape[:2] and out.size > 0
        # Feeding the result on must also only ever give a valid example or our error.
        try:
            io_examples.check_example(out)
        except MicropatternsError:
            pass


# --------------------------------------------------------------------------- load_example(s)


def test_load_example_rgb_luma(make_image):
    path = make_image("rgb")
    out = io_examples.load_example(path)
    expected = make_image.pixels("rgb") @ np.array(io_images.LUMA_WEIGHTS)
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-15)
    assert out.min() >= 0 and out.max() <= 1
    np.testing.assert_array_equal(io_examples.load_example(path, channel="g"), make_image.pixels("rgb")[:, :, 1])


def test_load_example_errors_name_the_file(make_image):
    rgb = make_image("rgb")
    with pytest.raises(MicropatternsError) as excinfo:
        io_examples.load_example(rgb, channel="a")
    assert_one_line_error(excinfo, rgb, "alpha")
    wide = make_image("non_square")  # 16 wide, 8 high
    with pytest.raises(MicropatternsError) as excinfo:
        io_examples.load_example(wide)
    assert_one_line_error(excinfo, f"{wide} is 16x8", "--resize")
    assert io_examples.load_example(wide, resize=True).shape == (16, 16)
    flat = make_image("constant")
    with pytest.raises(MicropatternsError) as excinfo:
        io_examples.load_example(flat)
    assert_one_line_error(excinfo, flat, "constant (zero variance)")


def test_load_example_16bit_and_npy(make_image):
    grey16 = io_examples.load_example(make_image("grey16"))
    assert grey16.max() == 1.0
    npy = io_examples.load_example(make_image("npy2d"))
    assert npy.min() == -3.5 and npy.max() == 12.25


def test_load_examples(make_image):
    a = make_image("grey8", "a.png", size=8)
    b = make_image("rgb", "b.png", size=8)
    c = make_image("grey8", "c.png", size=16)
    out = io_examples.load_examples([a, b])
    assert len(out) == 2 and all(x.shape == (8, 8) for x in out)
    assert len(io_examples.load_examples(a)) == 1
    with pytest.raises(MicropatternsError) as excinfo:
        io_examples.load_examples([a, b, c])
    msg = assert_one_line_error(excinfo, "the noises of one field must have the same size")
    assert f"{a} is 8x8 but {c} is 16x16" in msg
    with pytest.raises(MicropatternsError):
        io_examples.load_examples([])


# --------------------------------------------------------------------------- colour maps


def test_colormap_rows_flipped(tmp_path):
    h, w = 3, 5
    rgb = np.zeros((h, w, 3), np.uint8)
    rgb[..., 0] = np.arange(w)[None, :] * 50  # red grows to the right
    rgb[..., 1] = np.arange(h)[:, None] * 100  # green grows downwards in the file
    path = tmp_path / "cm.png"
    Image.fromarray(rgb).save(path)
    cm = io_images.read_colormap_image(path)
    assert cm.shape == (h, w, 3) and cm.dtype == np.float64 and cm.flags.c_contiguous
    np.testing.assert_array_equal(cm, rgb[::-1] / 255.0)
    # Row 0 is the image's bottom row: noise 2 low.
    np.testing.assert_array_equal(cm[0, :, 1], 200 / 255)
    np.testing.assert_array_equal(cm[-1, :, 1], 0)
    np.testing.assert_array_equal(cm[:, 0, 0], 0)


def test_colormap_alpha_dropped_grey_expanded(make_image):
    rgba = io_images.read_colormap_image(make_image("rgba"))
    np.testing.assert_array_equal(rgba, make_image.pixels("rgba")[::-1, :, :3])
    grey = io_images.read_colormap_image(make_image("grey16"))
    assert grey.shape == (8, 8, 3)
    np.testing.assert_array_equal(grey, np.repeat(make_image.pixels("grey16")[::-1], 3, axis=2))
    la = io_images.read_colormap_image(make_image("la"))
    np.testing.assert_array_equal(la, np.repeat(make_image.pixels("la")[::-1, :, :1], 3, axis=2))


@pytest.mark.parametrize("shape", [(1, 7), (7, 1), (1, 1), (3, 200)])
def test_colormap_any_size(tmp_path, shape):
    rgb = np.random.default_rng(10).integers(0, 256, shape + (3,), dtype=np.uint8)
    path = tmp_path / "cm.png"
    Image.fromarray(rgb).save(path)
    np.testing.assert_array_equal(io_images.read_colormap_image(path), rgb[::-1] / 255.0)


def test_colormap_bad(make_image, tmp_path):
    big = make_image("oversized")
    with pytest.raises(MicropatternsError) as excinfo:
        io_images.read_colormap_image(big)
    assert_one_line_error(excinfo, big, "9000x9000")
    out_of_range = tmp_path / "cm.npy"
    np.save(out_of_range, np.full((4, 4, 3), 2.0))
    with pytest.raises(MicropatternsError) as excinfo:
        io_images.read_colormap_image(out_of_range)
    assert_one_line_error(excinfo, out_of_range, "[0, 1]")
    ok = tmp_path / "ok.npy"
    np.save(ok, np.full((2, 4, 3), 0.5))
    assert io_images.read_colormap_image(ok).shape == (2, 4, 3)


# --------------------------------------------------------------------------- writing


@pytest.mark.parametrize("channels", [None, 1, 2, 3, 4])
def test_write_png_uint8_roundtrip(tmp_path, channels):
    shape = (5, 7) if channels is None else (5, 7, channels)
    img = np.random.default_rng(11).integers(0, 256, shape, dtype=np.uint8)
    path = io_png.write_png(tmp_path / "sub" / "dir" / "x.png", img)
    assert path == tmp_path / "sub" / "dir" / "x.png"
    back = io_images.read_image(path)
    expected = img.reshape(5, 7, -1) / 255.0
    np.testing.assert_array_equal(back, expected)
    assert no_temp_files(path.parent)


def test_write_png_float_rounds_and_clips(tmp_path):
    img = np.array([[-0.5, 0.0, 0.5 / 255, 1.49 / 255, 0.5, 1.0, 7.0, np.inf]])
    path = io_png.write_png(tmp_path / "f.png", img)
    with Image.open(path) as im:
        assert im.mode == "L"
        codes = np.asarray(im)
    np.testing.assert_array_equal(codes, [[0, 0, 0, 1, 128, 255, 255, 255]])


def test_write_png_uint16(tmp_path):
    grey = np.array([[0, 1, 256, 65535]], dtype=np.uint16)
    path = io_png.write_png(tmp_path / "g16.png", grey)
    np.testing.assert_array_equal(io_images.read_image(path)[:, :, 0], grey / 65535.0)
    for c in (2, 3, 4):
        img = np.random.default_rng(c).integers(0, 65536, (3, 5, c), dtype=np.uint16)
        path = io_png.write_png(tmp_path / f"c{c}.png", img)
        w, h, depth, ctype, raw = read_png_raw16(path.read_bytes())
        assert (w, h, depth) == (5, 3, 16) and ctype == {2: 4, 3: 2, 4: 6}[c]
        np.testing.assert_array_equal(raw, img)
        with Image.open(path) as im:  # Pillow opens it too
            im.load()


@pytest.mark.parametrize(
    "bad",
    [np.full((2, 2), np.nan), np.zeros((2, 2), np.int32), np.zeros((0, 3)), np.zeros((2, 2, 5), np.uint8), np.zeros(4, np.uint8)],
)
def test_write_png_bad(tmp_path, bad):
    path = tmp_path / "bad.png"
    with pytest.raises(MicropatternsError) as excinfo:
        io_png.write_png(path, bad)
    assert_one_line_error(excinfo, path)
    assert not path.exists() and no_temp_files(tmp_path)


def test_atomic_write_text_and_bytes(tmp_path):
    path = io_atomic.atomic_write_text(tmp_path / "a" / "b.txt", "héllo\nworld\n")
    assert path.read_bytes() == "héllo\nworld\n".encode()
    io_atomic.atomic_write_bytes(path, b"\x00\x01")
    assert path.read_bytes() == b"\x00\x01"
    umask = os.umask(0o022)
    os.umask(umask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~umask
    assert no_temp_files(path.parent)


def test_atomic_write_failure_leaves_old_file(tmp_path, monkeypatch):
    path = tmp_path / "out.txt"
    path.write_text("old")

    def boom(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", boom)
    with pytest.raises(MicropatternsError) as excinfo:
        io_atomic.atomic_write_text(path, "new content")
    assert_one_line_error(excinfo, path, "No space left")
    assert path.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


def test_atomic_write_failure_mid_write_no_partial_file(tmp_path, monkeypatch):
    path = tmp_path / "new.png"
    real_replace = os.replace

    def interrupted(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", interrupted)
    with pytest.raises(KeyboardInterrupt):
        io_png.write_png(path, np.zeros((4, 4), np.uint8))
    monkeypatch.setattr(os, "replace", real_replace)
    assert list(tmp_path.iterdir()) == []


def test_atomic_write_into_directory_or_file_parent(tmp_path):
    with pytest.raises(MicropatternsError) as excinfo:
        io_atomic.atomic_write_text(tmp_path, "x")
    assert_one_line_error(excinfo, tmp_path)
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(MicropatternsError) as excinfo:
        io_atomic.atomic_write_text(blocker / "inside.txt", "x")
    assert_one_line_error(excinfo, blocker / "inside.txt")


def test_atomic_directory_success_and_replace(tmp_path):
    target = tmp_path / "deep" / "out"
    with io_atomic.atomic_directory(target) as d:
        assert d.is_dir() and d != target and d.parent == target.parent
        assert not target.exists()
        (d / "one.txt").write_text("1")
    assert (target / "one.txt").read_text() == "1"
    with io_atomic.atomic_directory(target) as d:
        (d / "two.txt").write_text("2")
    assert sorted(p.name for p in target.iterdir()) == [io_atomic.MARKER, "two.txt"]
    assert sorted(p.name for p in target.parent.iterdir()) == ["out"]
    umask = os.umask(0o022)
    os.umask(umask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o777 & ~umask


def test_atomic_directory_failure_cleans_up(tmp_path):
    target = tmp_path / "out"
    target.mkdir()
    (target / "keep.txt").write_text("keep")
    with pytest.raises(RuntimeError, match="boom"):
        with io_atomic.atomic_directory(target, force=True) as d:
            (d / "partial.txt").write_text("x")
            (d / "nested").mkdir()
            raise RuntimeError("boom")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    assert sorted(p.name for p in target.iterdir()) == ["keep.txt"]


def test_atomic_directory_never_replaces_what_it_did_not_write(tmp_path):
    """Refused, and kept as it was: a foreign folder, another command's output, an output with a
    file added, a link, a forged or corrupt marker; replaced: an empty folder, its own output."""
    def write(target, kind="bake", **kw):
        with io_atomic.atomic_directory(target, kind=kind, **kw) as d:
            (d / "new.txt").write_text("new")

    def refused(target, *words, kind="bake"):
        before = sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*"))
        with pytest.raises(MicropatternsError) as excinfo:
            write(target, kind)
        assert_one_line_error(excinfo, target, *words)
        assert sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*")) == before

    empty = tmp_path / "empty"
    empty.mkdir()
    write(empty)
    assert (empty / "new.txt").exists()
    write(empty)                          # its own output, same command: replaced
    refused(empty, "evaluate", "bake", "--force", kind="evaluate")
    (empty / "sub").mkdir()
    refused(empty, "'sub'", "did not write")
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "thesis.txt").write_text("precious")
    refused(foreign, "was not written by micropatterns", "--force")
    (foreign / io_atomic.MARKER).write_text('{"kind": "bake", "paths": [')   # corrupt
    refused(foreign, "was not written by micropatterns")
    (foreign / io_atomic.MARKER).write_text("[" * 100000 + "]" * 100000)   # too deep for json
    refused(foreign, "was not written by micropatterns")
    (foreign / io_atomic.MARKER).write_text('{"kind": "bake", "paths": ["thesis.txt"]}')  # forged
    write(foreign)   # a marker is a promise: what it lists may go
    link = tmp_path / "link"
    link.symlink_to(foreign, target_is_directory=True)
    refused(link, "symbolic link", "--force")
    write(foreign, force=True)
    assert sorted(p.name for p in foreign.iterdir()) == [io_atomic.MARKER, "new.txt"]


def test_atomic_directory_refuses_file(tmp_path):
    target = tmp_path / "out"
    target.write_text("not a dir")
    with pytest.raises(MicropatternsError) as excinfo:
        with io_atomic.atomic_directory(target):
            pass
    assert_one_line_error(excinfo, target, "not a directory")
    assert target.read_text() == "not a dir"


# --------------------------------------------------------------------------- authors' inputs


@pytest.mark.authors
def test_authors_inputs_load(authors_dir):
    noise = io_examples.load_example(authors_dir / "noise_256_1.png")
    assert noise.shape == (256, 256) and 0 <= noise.min() < noise.max() <= 1
    pair = io_examples.load_examples([authors_dir / "n1.png", authors_dir / "n2.png"])
    assert [p.shape for p in pair] == [(1024, 1024)] * 2
    for cm in sorted((authors_dir / "colormap").glob("*.png")):
        img = io_images.read_colormap_image(cm)
        assert img.shape == (256, 256, 3)
        assert 0 <= img.min() and img.max() <= 1


def _lying_png(path, w, h, rows, colour_type=0, fill=None):
    """A PNG whose header says ``w × h`` but whose (valid) zlib stream holds ``rows`` rows."""
    import struct
    import zlib

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    c = {0: 1, 2: 3, 6: 4}[colour_type]
    px = (np.random.default_rng(1).integers(0, 256, (rows, w * c)) if fill is None
          else np.full((rows, w * c), fill)).astype(np.uint8)
    raw = np.concatenate([np.zeros((rows, 1), np.uint8), px], 1).tobytes()
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, colour_type, 0, 0, 0))
                     + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))
    return path


@pytest.mark.parametrize("colour_type, fill", [(0, None), (2, None), (6, None), (0, 0)])
def test_png_with_fewer_rows_than_its_header_is_truncated(tmp_path, colour_type, fill):
    """Pillow fills the missing rows with zeros silently; we report the file as truncated (and
    an image of zero rows is truncated, not 'constant') (issue 16)."""
    path = _lying_png(tmp_path / "lying.png", 64, 64, 16, colour_type, fill)
    with pytest.raises(MicropatternsError) as excinfo:
        io_images.read_image(path)
    assert_one_line_error(excinfo, path, "truncated", "16 of the 64 rows")
    with pytest.raises(MicropatternsError, match="truncated"):
        io_examples.load_example(path)


def test_png_with_all_its_rows_loads(tmp_path):
    path = _lying_png(tmp_path / "honest.png", 32, 32, 32)
    assert io_images.read_image(path).shape == (32, 32, 1)


def test_png_data_size_of_interlaced_images():
    from micropatterns.io.pngdata import expected_bytes

    assert expected_bytes(8, 8, 8, 0, 0) == 8 * (1 + 8)
    # Adam7 passes of 8×8: 1×1, 1×1, 2×1, 2×2, 4×2, 4×4, 8×4 pixels, a filter byte per row
    assert expected_bytes(8, 8, 8, 0, 1) == 2 + 2 + 3 + 6 + 10 + 20 + 36
    assert expected_bytes(3, 1, 1, 0, 0) == 1 + 1   # 3 one-bit pixels fit one byte
