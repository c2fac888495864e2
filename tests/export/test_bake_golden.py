"""Bakes stay byte for byte what they were: the SHA-256 of every file of three tiny bakes (a
1D and a 2D preset and a 2D one with a slope pair, the real-time estimator as ``micropatterns
bake`` records it, .bin and KTX2 uncompressed so that no zlib version enters the digests)
against a golden file.

A change that is meant to change the bytes regenerates it, and says so in its commit:

    MP_REGENERATE_GOLDEN=1 .venv/bin/python -m pytest -q tests/export/test_bake_golden.py
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

from micropatterns.core.settings import REALTIME
from micropatterns.export.bake import write_bake
from micropatterns.export.encodings import DEFAULT
from micropatterns.presets import load_preset

GOLDEN = Path(__file__).with_name("golden") / "bakes.json"
PRESETS = ("green", "camo", "shiny-stone")   # shiny-stone: a slope pair (core.slopes)


def _digests(tmp_path) -> dict:
    settings = DEFAULT.with_(compress=False, formats=("bin", "ktx2"))
    out = {}
    for name in PRESETS:
        bake = write_bake(load_preset(name, 16, estimator=REALTIME), tmp_path / name, settings=settings,
                          inputs=[f"preset:{name}@16"])
        out[name] = {rel: hashlib.sha256((bake.path / rel).read_bytes()).hexdigest() for rel in sorted(bake.files)}
    return out


def test_bakes_are_byte_identical_to_the_golden_file(tmp_path):
    got = _digests(tmp_path)
    if os.environ.get("MP_REGENERATE_GOLDEN"):
        GOLDEN.parent.mkdir(exist_ok=True)
        GOLDEN.write_text(json.dumps(got, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    want = json.loads(GOLDEN.read_text(encoding="utf-8"))
    for name in PRESETS:
        changed = sorted(f for f in set(got[name]) | set(want[name]) if got[name].get(f) != want[name].get(f))
        assert not changed, f"preset {name}: these files changed: {changed} (see the module docstring)"
