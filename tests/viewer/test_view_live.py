"""A design answered from memory (micropatterns.viewer.live): the page's pattern and texels
before its cache entry is on disk, the entry written after (the same bytes as a bake that
was not live), its files and its zip waiting for the writer, one bake at a time, and a
cancelled write leaving nothing behind."""

from __future__ import annotations

import copy
import json
import time

import pytest
from test_view_design import DESIGN, post_design, served  # noqa: F401 - the module's server fixture

from micropatterns.core.settings import REALTIME
from micropatterns.design.build import design_examples, design_pattern
from micropatterns.design.spec import parse_design
from micropatterns.export.bake import MANIFEST, write_bake
from micropatterns.viewer import cache as viewer_cache, live as viewer_live
from micropatterns.viewer.designs import bake_design
from micropatterns.viewer.page import page_pattern, texel_parts


@pytest.fixture
def slow_writer(monkeypatch):
    """The writer waits for the page (or a request that needs the entry) as long as a test takes."""
    monkeypatch.setattr(viewer_live, "WRITE_DELAY", 120.0)


def _design(scale: float) -> str:
    d = copy.deepcopy(DESIGN)
    d["noise"]["noise2"]["scale"] = scale
    return json.dumps(d)


def test_the_page_gets_the_pattern_before_its_entry_is_written(tmp_path, slow_writer):
    cache = viewer_cache.Cache(tmp_path / "c", preset_size=32)
    entry = bake_design(cache, _design(5), budget=None)
    pid = entry["id"]
    assert cache.live.get(pid) is not None and not (cache.root / pid).exists()
    info = json.loads(json.dumps(page_pattern(cache, entry)))      # as the page gets it
    parts = texel_parts(cache, pid)             # from memory: the writer may start now
    assert all(isinstance(p, bytes) for p in parts) and [len(p) for p in parts] == info["texels"]["bytes"]
    cache.live.settle(pid)
    assert cache.live.get(pid) is None and cache.entry(pid) == entry
    # The entry on disk: the texels the page got, and the bake `write_bake` makes of the design.
    assert [p.read_bytes() for p in texel_parts(cache, pid)] == parts
    assert json.loads((cache.bake_dir(pid) / MANIFEST).read_text()) == info["bake_manifest"]
    design = parse_design(_design(5), "the design")
    pattern = design_pattern(design, design_examples(design), estimator=REALTIME)
    ref = write_bake(pattern, tmp_path / "ref", settings=viewer_cache.VIEW_BAKE,
                     inputs=json.loads((cache.bake_dir(pid) / MANIFEST).read_text())["inputs"])
    for rel in ref.files:
        assert (cache.bake_dir(pid) / rel).read_bytes() == (tmp_path / "ref" / rel).read_bytes(), rel
    assert json.loads(json.dumps(page_pattern(cache, entry))) == info     # from the files now: the same


def test_a_second_bake_waits_for_the_first_entry_not_the_page(tmp_path, slow_writer):
    cache = viewer_cache.Cache(tmp_path / "c", preset_size=32)
    first = bake_design(cache, _design(5), budget=None)
    t0 = time.monotonic()
    second = bake_design(cache, _design(6), budget=None)     # the first's writer starts at once
    assert time.monotonic() - t0 < 60
    assert (cache.root / first["id"] / "entry.json").is_file() and cache.live.get(first["id"]) is None
    cache.live.settle(second["id"])
    assert cache.entry(second["id"]) == second


def test_files_and_zip_wait_for_the_writer(served, slow_writer):  # noqa: F811
    _, client, _ = served
    status, _, body = post_design(client, json.loads(_design(7)))
    assert status == 200, body
    info = json.loads(body)
    # No texels fetched: the picture's request starts the writer and waits for it.
    for url in (info["inputs"][0]["url"], info["manifest"], info["download"]):
        status, _, data = client.request("GET", url)
        assert status == 200 and data, url


def test_a_cancelled_write_leaves_nothing(tmp_path, slow_writer):
    cache = viewer_cache.Cache(tmp_path / "c", preset_size=32)
    entry = bake_design(cache, _design(8), budget=None)
    cache.close()       # the writer is cancelled at its next step and unwinds
    cache.live.settle(entry["id"])
    assert cache.live.get(entry["id"]) is None
    assert not (cache.root / entry["id"]).exists() and not list(cache.root.glob(".*.tmp"))


def test_a_failed_write_is_one_line_and_the_design_bakes_again(tmp_path, slow_writer, monkeypatch, capsys):
    cache = viewer_cache.Cache(tmp_path / "c", preset_size=32)
    real = cache.store

    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(cache, "store", full)
    entry = bake_design(cache, _design(9), budget=None)
    cache.live.settle(entry["id"])
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "was not written to the cache" in err and "Traceback" not in err, err
    assert cache.live.get(entry["id"]) is None and not (cache.root / entry["id"]).exists()
    monkeypatch.setattr(cache, "store", real)
    again = bake_design(cache, _design(9), budget=None)
    cache.live.settle(again["id"])
    assert cache.entry(again["id"]) == entry
