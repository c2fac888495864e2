"""The thread pool's helpers: chunked points and independent tasks."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from micropatterns.core import batch


def test_map_tasks_keeps_the_order_and_uses_the_pool():
    names = []

    def task(i):
        names.append(threading.current_thread().name)
        return i * i

    assert batch.map_tasks(task, range(6)) == [i * i for i in range(6)]
    if batch.workers() > 1:
        assert all(n.startswith("micropatterns") for n in names)


def test_map_tasks_inside_the_pool_runs_in_place():
    """A task of the pool that maps tasks itself (a field built inside map_points) runs them on
    its own thread: every worker waiting on the pool would never finish."""
    def outer(_):
        return batch.map_tasks(lambda j: j + 1, range(3))

    futures = [batch._executor().submit(outer, i) for i in range(2 * batch.workers())]
    assert [f.result(timeout=30) for f in futures] == [[1, 2, 3]] * len(futures)


@pytest.mark.parametrize("threads", ["1", "2", "3", "8"])
def test_row_bands_cover_the_rows_in_even_bands(threads, monkeypatch):
    monkeypatch.setenv("MICROPATTERNS_THREADS", threads)
    for rows in (2, 4, 6, 64, 128, 512):
        bands = batch.row_bands(rows, 4)
        assert bands[0][0] == 0 and bands[-1][1] == rows
        assert all(a[1] == b[0] for a, b in zip(bands, bands[1:]))
        assert all((r1 - r0) % 2 == 0 and r1 > r0 for r0, r1 in bands), bands
        assert len(bands) == (1 if rows < 4 else min(int(threads), rows // 2))
    assert batch.row_bands(2, 4) == [(0, 2)] and batch.row_bands(1, 1) == [(0, 1)]


def test_map_points_is_the_whole_call():
    x = np.arange(3 * batch.CHUNK + 5, dtype=np.float64)
    assert np.array_equal(batch.map_points(lambda a: a * 2.0, x), x * 2.0)
