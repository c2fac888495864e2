"""Strict JSON documents (designs, palettes): one reader, so both are read equally strictly.

Python's ``json`` keeps the last of two equal keys and takes ``NaN`` and ``Infinity``; a
document that does either is refused here, as is one nested deeper than its kind can be
(checked without recursion) or one that is not UTF-8 JSON.
"""

from __future__ import annotations

import json

from ..errors import MicropatternsError


class _Refused(Exception):
    """A strictness rule broken inside ``json.loads`` (its message is the rule)."""


def _no_duplicates(pairs):
    out = {}
    for k, v in pairs:
        if k in out:
            raise _Refused(f"key \"{k}\" is given twice")
        out[k] = v
    return out


def _no_constant(name):
    raise _Refused(f"{name} is not a number: give finite numbers")


def depth(v, limit: int) -> int:
    """Nesting depth of a parsed JSON value, stopping past ``limit`` (no recursion)."""
    stack, deepest = [(v, 1)], 0
    while stack:
        x, d = stack.pop()
        if isinstance(x, (dict, list)):
            deepest = max(deepest, d)
            if deepest > limit:
                return deepest
            stack.extend((c, d + 1) for c in (x.values() if isinstance(x, dict) else x))
    return deepest


def strict_json(raw: bytes, source: str, kind: str, fix: str, max_depth: int):
    """The JSON value of ``raw`` (UTF-8), a ``kind`` document ("design", "palette").

    Raises
    ------
    MicropatternsError
        One line naming ``source``: not UTF-8 JSON (with ``fix``), a duplicate key, NaN or
        Infinity, nesting deeper than ``max_depth``.
    """
    try:
        doc = json.loads(raw.decode("utf-8"), object_pairs_hook=_no_duplicates, parse_constant=_no_constant)
    except _Refused as e:
        raise MicropatternsError(f"{source}: {e}") from None
    except (UnicodeDecodeError, ValueError, RecursionError) as e:
        why = e.msg if isinstance(e, json.JSONDecodeError) else type(e).__name__
        raise MicropatternsError(f"{source} is not a JSON {kind} ({why}): {fix}") from None
    if depth(doc, max_depth) > max_depth:
        raise MicropatternsError(f"{source} is nested more than {max_depth} deep: it is not a {kind}")
    return doc
