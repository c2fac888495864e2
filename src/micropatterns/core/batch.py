"""Evaluate a pointwise function over a large batch in cache-sized chunks, on all cores.

Every stage of the CPU path is a pure function of per-point arrays, so a batch can be cut
anywhere. Chunks of ~64k points keep the temporaries in cache and out of the allocator's
page-fault path (a 1M-point call is ~3× slower in one piece); numpy's gathers release the
GIL, so a small thread pool uses the second core.
"""

from __future__ import annotations

import os
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np

CHUNK = 1 << 16
_PREFIX = "micropatterns"
_pool: ThreadPoolExecutor | None = None


def workers() -> int:
    """Threads to use: ``MICROPATTERNS_THREADS`` or the CPU count (at most 8)."""
    env = os.environ.get("MICROPATTERNS_THREADS")
    if env:
        return max(1, int(env))
    return max(1, min(8, os.cpu_count() or 1))


def _executor() -> ThreadPoolExecutor:
    global _pool
    if _pool is None:
        _pool = ThreadPoolExecutor(workers(), thread_name_prefix=_PREFIX)
    return _pool


def map_points(fn, *arrays, chunk: int = CHUNK):
    """Apply ``fn(*chunks) -> array or tuple of arrays`` over the leading axis of ``arrays``.

    The arrays must share their leading dimension (flatten them first); results are
    concatenated in order, so the output is identical to ``fn(*arrays)``.
    """
    n = arrays[0].shape[0]
    if n <= chunk:
        return fn(*arrays)
    bounds = [(a, min(n, a + chunk)) for a in range(0, n, chunk)]
    parts = list(_executor().map(lambda ab: fn(*(x[ab[0]:ab[1]] for x in arrays)), bounds))
    if isinstance(parts[0], tuple):
        return tuple(np.concatenate([p[i] for p in parts]) for i in range(len(parts[0])))
    return np.concatenate(parts)


def row_bands(rows: int, smallest: int) -> list[tuple[int, int]]:
    """``rows`` cut into bands ``(r0, r1)`` for :func:`map_tasks`, one per thread, each an even
    number of rows (a pyramid's band halves into its own rows of the next level) from
    ``smallest`` rows up; below it one band (a task would cost more than it saves)."""
    n = min(workers(), rows // 2) if rows >= smallest else 1
    if n <= 1:
        return [(0, rows)]
    cuts = [2 * ((rows // 2) * i // n) for i in range(n)] + [rows]
    return list(zip(cuts, cuts[1:]))


def map_tasks(fn, items) -> list:
    """``[fn(item) for item in items]`` on the pool's threads (for independent tasks whose
    work lets go of the GIL: zlib, hashlib, numpy's loops), in order. Called from one of the
    pool's own threads it runs them there, one after the other: a task waiting on the pool it
    runs in could wait forever."""
    items = list(items)
    inside = threading.current_thread().name.startswith(_PREFIX)
    if len(items) <= 1 or workers() == 1 or inside:
        return [fn(item) for item in items]
    return list(_executor().map(fn, items))
