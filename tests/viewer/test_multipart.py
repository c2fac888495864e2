"""The upload's multipart body is streamed into files (viewer.multipart): parts match what
was sent whatever the read sizes, every malformed body is one ViewerError, and a large
upload costs a buffer, not its size in memory."""

from __future__ import annotations

import time
import tracemalloc

import pytest
from hypothesis import given, settings, strategies as st
from test_view_server import multipart

from micropatterns.viewer.cache import ViewerError
from micropatterns.viewer.multipart import MAX_PART_HEADER, receive


class Pieces:
    """An rfile that hands out ``data`` in pieces of the given sizes (cycled)."""

    def __init__(self, data: bytes, sizes=(1 << 16,)):
        self.data, self.sizes, self.pos, self.i = data, list(sizes), 0, 0

    def read(self, n: int) -> bytes:
        k = min(n, self.sizes[self.i % len(self.sizes)])
        self.i += 1
        out = self.data[self.pos:self.pos + k]
        self.pos += len(out)
        return out


def _receive(tmp_path, ctype: str, body: bytes, sizes=(1 << 16,), max_parts: int = 8):
    stage = tmp_path / f"stage{time.monotonic_ns()}"
    stage.mkdir()
    out = receive(Pieces(body, sizes), ctype, len(body), stage, deadline=time.monotonic() + 30,
                  max_parts=max_parts)
    return {k: (name, path.read_bytes()) for k, (name, path) in out.items()}


_FILES = st.dictionaries(st.sampled_from(["noise1", "noise2", "colormap", "x"]),
                         st.tuples(st.sampled_from(["a.png", "b c.jpg", "ü.png"]),
                                   st.binary(max_size=300) | st.just(b"\r\n------mp-test-boundary-7f3")),
                         min_size=1, max_size=4)


@settings(max_examples=80, deadline=None)
@given(files=_FILES, sizes=st.lists(st.integers(1, 97), min_size=1, max_size=5))
def test_parts_are_received_whatever_the_read_sizes(tmp_path_factory, files, sizes):
    ctype, body = multipart(files)
    got = _receive(tmp_path_factory.mktemp("m"), ctype, body, sizes)
    assert got == files


@settings(max_examples=80, deadline=None)
@given(cut=st.integers(0, 400), junk=st.binary(max_size=40), sizes=st.lists(st.integers(1, 50), min_size=1, max_size=3))
def test_a_cut_or_spliced_body_is_one_viewer_error(tmp_path_factory, cut, junk, sizes):
    files = {"noise1": ("a.png", b"x" * 100), "colormap": ("c.png", b"y" * 100)}
    ctype, body = multipart(files)
    bad = body[:cut] + junk + body[cut + len(junk):] if junk else body[:cut]
    try:
        got = _receive(tmp_path_factory.mktemp("m"), ctype, bad, sizes)
    except ViewerError as e:
        assert bad != body, f"the intact body was refused: {e}"
        assert str(e) and "\n" not in str(e), repr(str(e))   # one line naming the problem
        return
    # Accepted: each part's bytes stand in the body as sent (a splice may rename a field; the
    # cache reads only the fields it knows), and a cut body is accepted only when the cut
    # spared every part.
    assert got and all(field and data in bad for field, (_, data) in got.items()), got
    if not junk:
        assert got == files and bad.startswith(body[:body.rindex(b"--\r\n")]), cut
    if bad == body:
        assert got == files


@pytest.mark.parametrize("make, words", [
    (lambda b: b.replace(b"Content-Type: application/octet-stream", b"Content-Type: multipart/mixed; boundary=z"),
     "itself multipart"),
    (lambda b: b.replace(b"Content-Type: application/octet-stream", b"Content-Transfer-Encoding: base64"),
     "Content-Transfer-Encoding"),
    (lambda b: b[:-30], "closing boundary"),
    (lambda b: b.replace(b"Content-Type: application/octet-stream", b"X: " + b"a" * (MAX_PART_HEADER + 10)),
     "headers are too long"),
    (lambda b: b"junk without any boundary", "not a readable multipart"),
])
def test_malformed_bodies_name_the_problem(tmp_path, make, words):
    ctype, body = multipart({"noise1": ("a.png", b"x" * 100)})
    with pytest.raises(ViewerError, match=words):
        _receive(tmp_path, ctype, make(body))


def test_parts_are_counted_and_fields_given_once(tmp_path):
    ctype, body = multipart({f"f{i}": ("a", b"1") for i in range(9)})
    with pytest.raises(ViewerError, match="more than 8 parts"):
        _receive(tmp_path, ctype, body)
    b = "----mp-test-boundary-7f3a"
    part = f'--{b}\r\nContent-Disposition: form-data; name="noise1"; filename="a"\r\n\r\n1\r\n'
    with pytest.raises(ViewerError, match="given twice"):
        _receive(tmp_path, f"multipart/form-data; boundary={b}", (2 * part + f"--{b}--\r\n").encode())


def test_a_large_upload_costs_a_buffer_not_its_size(tmp_path):
    big = bytes(range(256)) * (20 << 12)      # 20 MB
    ctype, body = multipart({"noise1": ("a.png", big), "colormap": ("c.png", b"c")})
    stage = tmp_path / "s"
    stage.mkdir()
    src = Pieces(body)
    tracemalloc.start()
    try:
        out = receive(src, ctype, len(body), stage, deadline=time.monotonic() + 60, max_parts=8)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert out["noise1"][1].read_bytes() == big
    assert peak < 1 << 20, f"receiving a 20 MB body allocated {peak / 2**20:.1f} MB"


def test_the_epilogue_is_read_not_left_for_a_next_request(tmp_path):
    """Bytes after the closing delimiter belong to the body: all of Content-Length is read."""
    ctype, body = multipart({"noise1": ("a.png", b"x" * 100)})
    body += b"GET /smuggled HTTP/1.1\r\nHost: x\r\n\r\n" * 3
    src = Pieces(body, (7,))
    stage = tmp_path / "s"
    stage.mkdir()
    out = receive(src, ctype, len(body), stage, deadline=time.monotonic() + 30, max_parts=8)
    assert out["noise1"][1].read_bytes() == b"x" * 100 and src.pos == len(body)
